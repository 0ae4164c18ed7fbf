//! The `field_estimator` node: collects every observation (in sequence order) and, after each
//! batch of new ones, publishes the model's estimate as a grid_map_msgs/GridMap with layers
//! `mean`, `epistemic`, `aleatoric`, `observations` (usable readings per cell) and `rejected`
//! (readings per cell that no model can use: a value that is not finite or outside [0, 1]), plus
//! its MapInfo. Sequence numbers are each writer's own: one that arrives again from its writer
//! with another reading (or the same reading from another writer, a restarted sensor) is a
//! duplicate: the first reading is kept, the repeat is counted in MapInfo's `rejected_count` and
//! nowhere else; the very same reading again from its writer is nothing new; a stranger's
//! readings under our sensor's numbers are readings of their own and displace none of ours. With
//! `state_file` every reading taken is appended there, and a restarted node takes them back.
//! Once a ground truth is published (a simulation's), each map is also scored against it on
//! `map_metrics` (RMSE over the cells without a reading, nRMSE against this node's first map,
//! IoU at tau = 0.05), for live plots; a vessel at sea has no truth, and the topic stays silent.
//! The parameter `model` (ensemble | gp | myopic), like every other, can change live: the model is
//! rebuilt and the map recomputed from all observations so far. A change whose model cannot be
//! built (weights missing or corrupt) is refused with the reason, and the node keeps its model.
//!
//! A map still being computed when newer observations arrive is given up (between two blocks of
//! the networks) and computed again with them: nobody wants the older map, and the vessel's
//! next decision waits for the newer one. So that maps keep coming while observations stream in
//! faster than a map takes, an estimate is given up only within [`SUPERSEDE_WITHIN`] of the
//! last map published.

use asv_core::grid::{FRAME, GridFrame, OBSERVATIONS, REJECTED};
use asv_core::metrics;
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::foxglove_msgs::Grid;
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::{MapInfo, MapMetrics, Observation};
use asv_msgs::std_msgs::Header;
use asv_msgs::topics;
use asv_runtime::{ChangeGuard, Clock, NodeContext, Pub};
use field_estimator::readings::{Line, Readings, Taken, Writer, hex};
use field_estimator::{
    FieldEstimatorParams, FieldMaps, FieldModel, ModelError, ObservationsDurability, Sample,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::mpsc::UnboundedReceiver;

/// How long the first map waits for a sensor's publisher to match.
const SENSOR_WAIT: Duration = Duration::from_secs(10);

/// How long after the last published map an estimate may still be given up for newer data.
const SUPERSEDE_WITHIN: Duration = Duration::from_secs(1);

fn main() -> std::process::ExitCode {
    // Built once here to be refused in the caller's answer, once more by the work loop: a model
    // is a few hundred milliseconds to load at most, and a change is rare.
    let guard: ChangeGuard<FieldEstimatorParams> = Arc::new(field_estimator::check_change);
    asv_runtime::node_main(Some(guard), run)
}

/// The latest ground truth on `frame` (row-major), kept up to date by a task: a simulation
/// publishes one, a vessel at sea none. One on another grid is logged and not used.
fn ground_truth(
    ctx: &mut NodeContext<FieldEstimatorParams>,
    frame: GridFrame,
) -> anyhow::Result<Arc<Mutex<Option<Vec<f32>>>>> {
    let sub = ctx.subscription(topics::GROUND_TRUTH)?;
    let latest = Arc::new(Mutex::new(None));
    let writer = latest.clone();
    tokio::spawn(async move {
        loop {
            let map = sub.next().await;
            let truth = GridFrame::of(&map)
                .map_err(|e| e.to_string())
                .and_then(|f| {
                    if f == frame {
                        frame.layer(&map, "ground_truth").map_err(|e| e.to_string())
                    } else {
                        Err(format!(
                            "on a grid of {} cells of {} m, not the maps' {} of {} m",
                            f.size, f.resolution, frame.size, frame.resolution
                        ))
                    }
                });
            match truth {
                Ok(t) => {
                    *writer
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(t);
                }
                Err(e) => sub.refuse(format_args!("ignored a ground truth: {e}")),
            }
        }
    });
    Ok(latest)
}

/// The observations subscription (`observations_durability`), read by a task of its own so that
/// an arrival is seen while a map is being computed: the readings come through the channel, and
/// the flag says one arrived.
async fn observations(
    ctx: &mut NodeContext<FieldEstimatorParams>,
) -> anyhow::Result<(UnboundedReceiver<(Observation, Writer)>, Arc<AtomicBool>)> {
    let durability = ctx.params.get().observations_durability;
    let subscription = match durability {
        ObservationsDurability::Volatile => ctx.subscription(topics::OBSERVATIONS)?,
        // The readings a sensor kept too (those a restarted node missed while it was down).
        ObservationsDurability::TransientLocal => {
            ctx.subscription_asking(topics::OBSERVATIONS, topics::OBSERVATIONS_ASKED)?
        }
    };
    // Readings written before this subscription has matched their writer never arrive (a
    // volatile topic); the vessel moves only once the planner has the first map, so the first
    // map waits for a sensor to match (over DDS Security the handshake takes a while), at most
    // SENSOR_WAIT (a sensor that starts later is taken when it comes).
    if !subscription
        .wait_for_publisher(&ctx.node, SENSOR_WAIT)
        .await
    {
        let why = match durability {
            ObservationsDurability::TransientLocal => {
                " (observations_durability is transient_local: a volatile sensor, a ROS 2 publisher's default, never matches it; set volatile for such a sensor)"
            }
            ObservationsDurability::Volatile => "",
        };
        tracing::warn!(
            "no sensor on {} after {} s{why}: publishing the first map anyway",
            subscription.name(),
            SENSOR_WAIT.as_secs()
        );
    }
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel::<(Observation, Writer)>();
    let arrived = Arc::new(AtomicBool::new(false));
    let flag = arrived.clone();
    tokio::spawn(async move {
        loop {
            let o = subscription.next_with_writer().await;
            if tx.send(o).is_err() {
                break;
            }
            flag.store(true, Ordering::Release);
        }
    });
    Ok((rx, arrived))
}

/// What the node publishes for each map, and the state that goes with it.
struct Out {
    frame: GridFrame,
    map: Pub<GridMap>,
    grid: Pub<Grid>,
    info: Pub<MapInfo>,
    metrics: Pub<MapMetrics>,
    clock: Clock,
    last_stamp: Time,
    /// The mean of the map of no readings: the nRMSE's normaliser.
    prior: Option<Vec<f32>>,
}

impl Out {
    /// The map (GridMap and Foxglove grid), its MapInfo and, with a ground truth, its metrics.
    fn publish(
        &mut self,
        model: &mut dyn FieldModel,
        samples: &[Sample],
        maps: &FieldMaps,
        model_ms: f64,
        refused: u64,
        truth: Option<Vec<f32>>,
    ) -> anyhow::Result<()> {
        let frame = self.frame;
        let (counts, unusable) = reading_layers(samples, frame.size);
        // A unique stamp per map, so that a map and its MapInfo pair up.
        let mut stamp = self.clock.now();
        if stamp <= self.last_stamp {
            stamp = Time::from_secs_f64(self.last_stamp.as_secs_f64() + 1e-6);
        }
        self.last_stamp = stamp;
        let header = Header {
            stamp,
            frame_id: FRAME.into(),
        };
        let layers: [(&str, &[f32]); 5] = [
            ("mean", &maps.mean),
            ("epistemic", &maps.epistemic),
            ("aleatoric", &maps.aleatoric),
            (OBSERVATIONS, &counts),
            (REJECTED, &unusable),
        ];
        self.map.publish(frame.to_grid_map(stamp, &layers))?;
        // Foxglove's form: the four layers an operator looks at.
        self.grid
            .publish(frame.to_foxglove_grid(stamp, &layers[..4]))?;
        self.info.publish(MapInfo {
            header: header.clone(),
            observation_count: samples.len() as u64,
            rejected_count: maps.rejected as u64 + refused,
            model: model.name().into(),
            model_ms,
        })?;
        if self.prior.is_none() {
            // The map of no readings (a restarted node's first map may hold many).
            self.prior = Some(if samples.is_empty() {
                maps.mean.clone()
            } else {
                match tokio::task::block_in_place(|| model.estimate(&[], frame.size)) {
                    Ok(m) => m.mean,
                    Err(e) => {
                        tracing::warn!(
                            "the map of no readings failed ({e}): map_metrics' nRMSE is against this first map"
                        );
                        maps.mean.clone()
                    }
                }
            });
        }
        let (Some(truth), Some(prior)) = (truth, self.prior.as_deref()) else {
            return Ok(());
        };
        // Every cell a reading was taken in, usable or not (as the missions count them).
        let observed: Vec<bool> = counts
            .iter()
            .zip(&unusable)
            .map(|(c, u)| *c > 0.0 || *u > 0.0)
            .collect();
        let rmse = metrics::rmse_unobserved(&truth, &maps.mean, &observed);
        self.metrics.publish(MapMetrics {
            header,
            observation_count: samples.len() as u64,
            rmse,
            nrmse: rmse / metrics::nrmse_normaliser(&truth, prior),
            iou: metrics::iou(&truth, &maps.mean),
        })?;
        Ok(())
    }
}

/// Takes `writer`'s observation into `readings`, saying what was refused or odd; its checkpoint
/// line if it is new.
fn take(
    readings: &mut Readings,
    frame: &GridFrame,
    writer: Writer,
    o: &Observation,
) -> Option<Line> {
    let cell = frame.cell(o.position.x, o.position.y);
    let taken = readings.take(writer, o.sequence, cell, o.value);
    let line = cell.map(|cell| {
        Line::new(
            writer,
            o.sequence,
            Sample {
                cell,
                value: o.value,
            },
        )
    });
    if let Taken::New { skipped } | Taken::Unusable { skipped } = taken
        && skipped > 0
    {
        tracing::warn!(
            "observation {} skips {skipped} sequence numbers of its writer {}: readings lost before it, or a faulty sensor",
            o.sequence,
            hex(&writer)
        );
    }
    match taken {
        Taken::New { .. } => line,
        Taken::Unusable { .. } => {
            tracing::warn!(
                "observation {} has the value {} (not in [0, 1]): counted as rejected, not used",
                o.sequence,
                o.value
            );
            line
        }
        Taken::Again => {
            tracing::debug!("observation {} again, as it was", o.sequence);
            None
        }
        Taken::Repeat { first } => {
            tracing::warn!(
                "observation {} arrived again (value {}, first {first}): the first is kept",
                o.sequence,
                o.value
            );
            None
        }
        Taken::Resent => {
            tracing::warn!(
                "observation {} came again from another writer {} (a restarted sensor?): kept once",
                o.sequence,
                hex(&writer)
            );
            None
        }
        Taken::OffGrid => {
            tracing::warn!(
                "observation {} is off the grid at ({}, {}): not used",
                o.sequence,
                o.position.x,
                o.position.y
            );
            None
        }
    }
}

/// The node's checkpoint (`state_file`): every reading it kept, one [`Line`] each, appended as
/// they come (a SIGKILLed node loses none: the lines are in the kernel's page cache at once).
struct ReadingsFile {
    path: PathBuf,
    file: std::fs::File,
    /// A write failed (a full disk): said once; the mission goes on without the checkpoint.
    failed: bool,
}

impl ReadingsFile {
    /// Takes the readings of `path` back into `readings` (a last line cut short by a crash is
    /// said and dropped), then opens it for appending; `None` for no `state_file`. A line that is
    /// not a reading is an error naming the file and the line.
    fn open(path: &str, readings: &mut Readings) -> anyhow::Result<Option<Self>> {
        if path.is_empty() {
            return Ok(None);
        }
        let path = PathBuf::from(path);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => {
                return Err(anyhow::anyhow!(
                    "cannot read the readings in {}: {e}",
                    path.display()
                ));
            }
        };
        let whole = text.rfind('\n').map_or(0, |i| i + 1);
        if whole < text.len() {
            tracing::warn!(
                "{}: dropped a last reading cut short ({} bytes; the node was stopped while writing it)",
                path.display(),
                text.len() - whole
            );
        }
        for (i, line) in text[..whole].lines().enumerate() {
            let line = Line::parse(line).map_err(|e| {
                anyhow::anyhow!("{} line {} is not a reading: {e}", path.display(), i + 1)
            })?;
            readings.restore(&line);
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .and_then(|f| f.set_len(whole as u64).map(|()| f))
            .map_err(|e| anyhow::anyhow!("cannot open {} for the readings: {e}", path.display()))?;
        if whole > 0 {
            tracing::info!(
                "took back {} readings from {}",
                readings.samples().len(),
                path.display()
            );
        }
        Ok(Some(ReadingsFile {
            path,
            file,
            failed: false,
        }))
    }

    /// Appends `lines`; a failure is said once, and the node maps on without its checkpoint.
    fn append(&mut self, lines: &[Line]) {
        if self.failed {
            return;
        }
        let mut text = String::new();
        for line in lines {
            text.push_str(&line.to_json());
            text.push('\n');
        }
        if let Err(e) = std::io::Write::write_all(&mut self.file, text.as_bytes()) {
            self.failed = true;
            tracing::error!(
                "cannot keep the readings in {} ({e}): a restart of this node would lose the later ones",
                self.path.display()
            );
        }
    }
}

async fn run(mut ctx: NodeContext<FieldEstimatorParams>) -> anyhow::Result<()> {
    let (mut observations, arrived) = observations(&mut ctx).await?;
    // The grid of its parameters (the vessel's survey area), not of any ground truth: a vessel
    // has none.
    let frame = ctx.params.get().frame();
    let mut out = Out {
        frame,
        map: ctx.publisher(topics::MAP)?,
        grid: ctx.publisher(topics::MAP_GRID)?,
        info: ctx.publisher(topics::MAP_INFO)?,
        metrics: ctx.publisher(topics::MAP_METRICS)?,
        clock: ctx.clock()?,
        last_stamp: Time::default(),
        prior: None,
    };
    tracing::info!("grid {0}x{0} cells of {1} m", frame.size, frame.resolution);
    let truth = ground_truth(&mut ctx, frame)?;

    let mut params = ctx.params.get();
    let mut model = field_estimator::build(&params)?;
    let mut readings = Readings::default();
    let mut kept = ReadingsFile::open(&params.state_file, &mut readings)?;
    let mut dirty = true;
    let mut rebuild = false;
    let mut published = Instant::now();
    let mut superseded = 0u64;
    loop {
        if std::mem::take(&mut rebuild) || ctx.params.take_change() {
            let now = ctx.params.get();
            match field_estimator::build(&now) {
                Ok(m) => {
                    tracing::info!("model {} -> {}", params.model, now.model);
                    model = m;
                    params = now;
                    dirty = true;
                }
                Err(e) => tracing::error!(
                    "kept model {}: cannot build {}: {e}",
                    params.model,
                    now.model
                ),
            }
        }
        if std::mem::take(&mut dirty) {
            let samples = readings.samples();
            let t0 = Instant::now();
            let may_stop = published.elapsed() < SUPERSEDE_WITHIN;
            let stop = || may_stop && arrived.load(Ordering::Acquire);
            let maps =
                tokio::task::block_in_place(|| model.estimate_until(&samples, frame.size, &stop));
            let model_ms = t0.elapsed().as_secs_f64() * 1e3;
            match maps {
                Ok(maps) => {
                    let truth = truth
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .clone();
                    out.publish(
                        model.as_mut(),
                        &samples,
                        &maps,
                        model_ms,
                        readings.refused(),
                        truth,
                    )?;
                    published = Instant::now();
                }
                Err(ModelError::Superseded) => {
                    superseded += 1;
                    tracing::debug!(
                        "map of {} readings superseded after {model_ms:.1} ms ({superseded} so far)",
                        samples.len()
                    );
                    // Take the newer observations, then start again.
                    dirty = true;
                }
                Err(e) => tracing::error!(
                    "the {} model failed on {} readings: {e}",
                    model.name(),
                    samples.len()
                ),
            }
        }
        // Wait for an observation or a parameter change, then take every observation waiting
        // (after clearing `arrived`, so that any later one stops the next estimate).
        let mut batch: Vec<(Observation, Writer)> = Vec::new();
        if !dirty {
            tokio::select! {
                o = observations.recv() => batch.extend(o),
                () = ctx.params.changed() => rebuild = true,
            }
        }
        arrived.store(false, Ordering::Release);
        while let Ok(o) = observations.try_recv() {
            batch.push(o);
        }
        let lines: Vec<Line> = batch
            .iter()
            .filter_map(|(o, writer)| take(&mut readings, &frame, *writer, o))
            .collect();
        if !lines.is_empty() {
            dirty = true;
            if let Some(file) = &mut kept {
                file.append(&lines);
            }
        }
    }
}

/// The `observations` and `rejected` layers: per cell, the readings a model can use (a value
/// in [0, 1]) and the ones it cannot.
fn reading_layers(samples: &[Sample], size: usize) -> (Vec<f32>, Vec<f32>) {
    let mut used = vec![0f32; size * size];
    let mut unusable = vec![0f32; size * size];
    for s in samples
        .iter()
        .filter(|s| s.cell.0 < size && s.cell.1 < size)
    {
        let layer = if s.usable() { &mut used } else { &mut unusable };
        layer[s.cell.0 * size + s.cell.1] += 1.0;
    }
    (used, unusable)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(sequence: u64, value: f32) -> Line {
        Line::new(
            [7; 16],
            sequence,
            Sample {
                cell: (1, 2),
                value,
            },
        )
    }

    #[test]
    fn the_readings_file_gives_every_reading_back_and_drops_a_line_cut_short() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("readings.jsonl");
        let name = path.display().to_string();
        let mut readings = Readings::default();
        let mut file = ReadingsFile::open(&name, &mut readings).unwrap().unwrap();
        assert!(readings.samples().is_empty(), "no file yet: no readings");
        file.append(&[line(0, 0.25), line(1, f32::NAN)]);
        file.append(&[line(2, 0.5)]);
        drop(file);
        // A node killed while writing: half a line at the end.
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str(&line(3, 0.75).to_json()[..20]);
        std::fs::write(&path, text).unwrap();
        let mut again = Readings::default();
        let mut file = ReadingsFile::open(&name, &mut again).unwrap().unwrap();
        let values: Vec<u32> = again.samples().iter().map(|s| s.value.to_bits()).collect();
        assert_eq!(
            values,
            vec![0.25f32.to_bits(), f32::NAN.to_bits(), 0.5f32.to_bits()]
        );
        // Appending goes on after the last whole line.
        file.append(&[line(3, 0.75)]);
        drop(file);
        let mut third = Readings::default();
        ReadingsFile::open(&name, &mut third).unwrap();
        assert_eq!(third.samples().len(), 4);
        assert_eq!(third.refused(), 0);
        // A line that is not a reading, before the end: the file and the line are named.
        std::fs::write(&path, "{\"writer\": 1}\n").unwrap();
        let err = ReadingsFile::open(&name, &mut Readings::default())
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("readings.jsonl line 1 is not a reading"),
            "{err}"
        );
        assert!(
            ReadingsFile::open("", &mut Readings::default())
                .unwrap()
                .is_none()
        );
    }
}
