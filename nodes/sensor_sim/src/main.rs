//! The `sensor_sim` node: owns the scenario (the ground truth, published once, transient-local),
//! reads the point sensor in every cell the vessel crosses (from its waypoints and odometry) and
//! publishes `/clock` at `time_scale` sim seconds per wall second. With `state_file` it checkpoints
//! the next sequence number, sim time and the segment under way after each change, so a
//! restarted sensor_sim goes on with the next reading and the noise it would have drawn.

use asv_core::grid::{FRAME, GridFrame};
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::geometry_msgs::Point;
use asv_msgs::msg::Observation;
use asv_msgs::rosgraph_msgs::Clock;
use asv_msgs::std_msgs::Header;
use asv_msgs::topics;
use asv_runtime::{ChangeGuard, NodeContext};
use sensor_sim::SensorSimParams;
use sensor_sim::survey::{Survey, SurveyState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a restarted sensor_sim needs to go on where it stopped.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    /// The next reading's sequence number (and the readings made, whose noise is drawn).
    sequence: u64,
    sim_s: f64,
    survey: SurveyState,
}

/// Writes the checkpoint; a failure (a full disk) is said, not fatal.
fn save(path: &Path, c: &Checkpoint) {
    if let Err(e) = asv_runtime::checkpoint::save(path, c) {
        tracing::error!("{e}; the mission goes on without it");
    }
}

fn main() -> std::process::ExitCode {
    // The scenario, its seed and the sensor are the mission: they cannot change under it.
    let guard: ChangeGuard<SensorSimParams> = Arc::new(|_, _, name: &str| {
        if name == "time_scale" || name == "clock_rate_hz" {
            Ok(())
        } else {
            Err(format!(
                "`{name}` is fixed while the node runs (it defines the mission); restart sensor_sim to change it"
            ))
        }
    });
    asv_runtime::node_main(Some(guard), run)
}

async fn run(mut ctx: NodeContext<SensorSimParams>) -> anyhow::Result<()> {
    let p = ctx.params.get();
    let scenario = sensor_sim::generate(&p.scenario, p.seed)?;
    let frame = GridFrame {
        size: scenario.field.size,
        resolution: p.scenario.cell_size_m,
    };
    // Kept for the node's life: readers that join later get the scenario from them.
    let _scenario_pubs = publish_scenario(&mut ctx, &scenario, frame)?;
    tracing::info!(
        "scenario {} ({}x{} cells of {} m, {} particles)",
        p.seed,
        frame.size,
        frame.size,
        frame.resolution,
        scenario.particles
    );
    let clock_pub = ctx.publisher(topics::CLOCK)?;
    // The last 500 readings kept for a reader that joins later (a restarted estimator, whose
    // own state_file holds the older ones).
    let obs_pub = ctx.publisher_offering(topics::OBSERVATIONS, topics::OBSERVATIONS_KEPT)?;
    let odom = ctx.subscription(topics::ODOMETRY)?;
    let waypoints = ctx.subscription(topics::WAYPOINT)?;

    let mut reader = Reader::start(&p, frame)?;
    let mut rate = p.clock_rate_hz;
    let mut ticker = tokio::time::interval(std::time::Duration::from_secs_f64(1.0 / rate));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        let cells = tokio::select! {
            _ = ticker.tick() => {
                let now = ctx.params.get();
                if now.clock_rate_hz != rate {
                    rate = now.clock_rate_hz;
                    ticker = tokio::time::interval(std::time::Duration::from_secs_f64(1.0 / rate));
                }
                reader.sim_s += now.time_scale / rate;
                if let Err(e) = clock_pub.publish(Clock { clock: Time::from_secs_f64(reader.sim_s) }) {
                    tracing::warn!("{e}");
                }
                continue;
            }
            w = waypoints.next() => {
                let at = w.pose.position;
                match frame.cell(at.x, at.y) {
                    Some(cell) => {
                        let read = reader.survey.on_waypoint(cell);
                        if read.is_empty() {
                            reader.save();
                        }
                        read
                    }
                    None => {
                        waypoints.refuse(format_args!("ignored a waypoint off the map: ({}, {})", at.x, at.y));
                        continue;
                    }
                }
            }
            o = odom.next() => {
                let at = o.pose.pose.position;
                reader.survey.on_position(at.x, at.y)
            }
        };
        for obs in reader.read(&scenario.field, &cells) {
            obs_pub.publish(obs)?;
        }
        if !cells.is_empty() {
            reader.save();
        }
    }
}

/// Publishes what the scenario is: the ground truth (as a GridMap and a Foxglove grid) and the
/// navigation map (land and water), once; their publishers, which must live as long as the node
/// for readers that join later (transient local) to get them.
fn publish_scenario(
    ctx: &mut NodeContext<SensorSimParams>,
    scenario: &sensor_sim::Scenario,
    frame: GridFrame,
) -> anyhow::Result<ScenarioPubs> {
    let pubs = ScenarioPubs {
        truth: ctx.publisher(topics::GROUND_TRUTH)?,
        truth_grid: ctx.publisher(topics::GROUND_TRUTH_GRID)?,
        navigation: ctx.publisher(topics::NAVIGATION_MAP)?,
    };
    let truth_layer = [("ground_truth", scenario.field.data.as_slice())];
    pubs.truth
        .publish(frame.to_grid_map(Time::default(), &truth_layer))?;
    pubs.truth_grid
        .publish(frame.to_foxglove_grid(Time::default(), &truth_layer))?;
    pubs.navigation
        .publish(frame.navigation_map(&scenario.land.water))?;
    Ok(pubs)
}

/// The publishers of the scenario (see [`publish_scenario`]).
struct ScenarioPubs {
    truth: asv_runtime::Pub<asv_msgs::grid_map_msgs::GridMap>,
    truth_grid: asv_runtime::Pub<asv_msgs::foxglove_msgs::Grid>,
    navigation: asv_runtime::Pub<asv_msgs::grid_map_msgs::GridMap>,
}

/// The point sensor along the vessel's track: the survey (which cells are read), the sensor's
/// noise stream, the next sequence number and the sim time, checkpointed to `state_file`.
struct Reader {
    frame: GridFrame,
    sensor: sensor_sim::Sensor,
    survey: Survey,
    sequence: u64,
    sim_s: f64,
    noise_std: f64,
    checkpoint: Option<PathBuf>,
}

impl Reader {
    /// A fresh reader, or the one `state_file` holds (the next reading and its noise).
    fn start(p: &SensorSimParams, frame: GridFrame) -> anyhow::Result<Reader> {
        let mut reader = Reader {
            frame,
            sensor: sensor_sim::sensor::sensor_for(p.seed, p.sensor.noise_std),
            survey: Survey::new(frame, p.sensor.sampling),
            sequence: 0,
            sim_s: 0.0,
            noise_std: p.sensor.noise_std,
            checkpoint: (!p.state_file.is_empty()).then(|| PathBuf::from(&p.state_file)),
        };
        if let Some(path) = reader.checkpoint.as_deref()
            && let Some(c) = asv_runtime::checkpoint::load::<Checkpoint>(path)?
        {
            reader.sequence = c.sequence;
            reader.sim_s = c.sim_s;
            reader.survey = Survey::resume(frame, p.sensor.sampling, c.survey);
            reader.sensor.skip(reader.sequence);
            tracing::info!(
                "resumed from {}: reading {} next, sim time {:.1} s",
                path.display(),
                reader.sequence,
                reader.sim_s
            );
        }
        Ok(reader)
    }

    /// Reads `cells` of `truth` in order, numbering the readings; a cell that cannot be read
    /// is said and skipped.
    fn read(&mut self, truth: &sensor_sim::Field, cells: &[(usize, usize)]) -> Vec<Observation> {
        let mut out = Vec::with_capacity(cells.len());
        for &(r, c) in cells {
            let value = match self.sensor.read(truth, r, c) {
                Ok(v) => v,
                Err(e) => {
                    tracing::warn!("no reading: {e}");
                    continue;
                }
            };
            let (x, y) = self.frame.centre((r, c));
            out.push(Observation {
                header: Header {
                    stamp: Time::from_secs_f64(self.sim_s),
                    frame_id: FRAME.into(),
                },
                sequence: self.sequence,
                position: Point { x, y, z: 0.0 },
                value,
                noise_std: self.noise_std as f32,
            });
            self.sequence += 1;
        }
        out
    }

    /// Checkpoints where the reader is, when it has a `state_file`.
    fn save(&self) {
        if let Some(path) = &self.checkpoint {
            save(
                path,
                &Checkpoint {
                    sequence: self.sequence,
                    sim_s: self.sim_s,
                    survey: self.survey.state(),
                },
            );
        }
    }
}
