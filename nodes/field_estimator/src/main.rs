//! The `field_estimator` node: collects every observation (in sequence order) and, after each
//! batch of new ones, publishes the model's estimate as a grid_map_msgs/GridMap with layers
//! `mean`, `epistemic`, `aleatoric` and `observations` (readings per cell), plus its MapInfo.
//! The parameter `model` (ensemble | gp | myopic), like every other, can change live: the model is
//! rebuilt and the map recomputed from all observations so far.

use asv_msgs::builtin_interfaces::Time;
use asv_msgs::msg::{MapInfo, Observation};
use asv_msgs::std_msgs::Header;
use asv_msgs::topics;
use asv_runtime::NodeContext;
use asv_runtime::grid::{FRAME, GridFrame};
use field_estimator::{FieldEstimatorParams, Sample};
use std::collections::BTreeMap;
use std::time::Instant;

fn main() -> std::process::ExitCode {
    asv_runtime::node_main(None, run)
}

/// The grid the estimator works on: the ground truth's (it is published before any observation).
async fn grid_of(ctx: &mut NodeContext<FieldEstimatorParams>) -> Result<GridFrame, String> {
    let truth = ctx
        .subscription(topics::GROUND_TRUTH)
        .map_err(|e| e.to_string())?;
    loop {
        let map = truth.next().await;
        match GridFrame::of(&map) {
            Ok(f) => return Ok(f),
            Err(e) => tracing::warn!("ignored a ground truth map: {e}"),
        }
    }
}

async fn run(mut ctx: NodeContext<FieldEstimatorParams>) -> Result<(), String> {
    let observations = ctx
        .subscription(topics::OBSERVATIONS)
        .map_err(|e| e.to_string())?;
    let map_pub = ctx.publisher(topics::MAP).map_err(|e| e.to_string())?;
    let info_pub = ctx.publisher(topics::MAP_INFO).map_err(|e| e.to_string())?;
    let clock = ctx.sim_clock().map_err(|e| e.to_string())?;
    let frame = grid_of(&mut ctx).await?;
    tracing::info!("grid {0}x{0} cells of {1} m", frame.size, frame.resolution);

    let mut params = ctx.params.get();
    let mut model = field_estimator::build(&params).map_err(|e| e.to_string())?;
    // Readings by sequence number (duplicates of a sequence number are dropped).
    let mut readings: BTreeMap<u64, Sample> = BTreeMap::new();
    let mut off_grid = 0u64;
    let mut last_stamp = Time::default();
    let mut dirty = true;
    let mut rebuild = false;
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
        if dirty {
            dirty = false;
            let samples: Vec<Sample> = readings.values().copied().collect();
            let t0 = Instant::now();
            let maps = tokio::task::block_in_place(|| model.estimate(&samples, frame.size));
            let model_ms = t0.elapsed().as_secs_f64() * 1e3;
            let maps = match maps {
                Ok(m) => m,
                Err(e) => {
                    tracing::error!(
                        "the {} model failed on {} readings: {e}",
                        model.name(),
                        samples.len()
                    );
                    continue;
                }
            };
            let mut counts = vec![0f32; frame.size * frame.size];
            for s in &samples {
                if s.cell.0 < frame.size && s.cell.1 < frame.size {
                    counts[s.cell.0 * frame.size + s.cell.1] += 1.0;
                }
            }
            // A unique stamp per map, so that a map and its MapInfo pair up.
            let mut stamp = clock.now();
            if stamp <= last_stamp {
                stamp = Time::from_secs_f64(last_stamp.as_secs_f64() + 1e-6);
            }
            last_stamp = stamp;
            let info = MapInfo {
                header: Header {
                    stamp,
                    frame_id: FRAME.into(),
                },
                observation_count: samples.len() as u64,
                rejected_count: maps.rejected as u64 + off_grid,
                model: model.name().into(),
                model_ms,
            };
            let map = frame.to_grid_map(
                stamp,
                &[
                    ("mean", &maps.mean),
                    ("epistemic", &maps.epistemic),
                    ("aleatoric", &maps.aleatoric),
                    ("observations", &counts),
                ],
            );
            map_pub.publish(map).map_err(|e| e.to_string())?;
            info_pub.publish(info).map_err(|e| e.to_string())?;
        }
        // Wait for an observation or a parameter change, then take every observation waiting.
        let first = tokio::select! {
            o = observations.next() => Some(o),
            () = ctx.params.changed() => {
                rebuild = true;
                None
            }
        };
        let mut batch: Vec<Observation> = first.into_iter().collect();
        while let Some(o) = observations.try_next() {
            batch.push(o);
        }
        for o in batch {
            let Some(cell) = frame.cell(o.position.x, o.position.y) else {
                off_grid += 1;
                tracing::warn!(
                    "observation {} is off the grid at ({}, {}): not used",
                    o.sequence,
                    o.position.x,
                    o.position.y
                );
                continue;
            };
            if readings
                .insert(
                    o.sequence,
                    Sample {
                        cell,
                        value: o.value,
                    },
                )
                .is_some()
            {
                tracing::warn!(
                    "observation {} arrived twice: the later one is used",
                    o.sequence
                );
            }
            dirty = true;
        }
    }
}
