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
    let truth = scenario.field;
    let frame = GridFrame {
        size: truth.size,
        resolution: p.scenario.cell_size_m,
    };
    let truth_pub = ctx.publisher(topics::GROUND_TRUTH)?;
    let truth_grid_pub = ctx.publisher(topics::GROUND_TRUTH_GRID)?;
    let clock_pub = ctx.publisher(topics::CLOCK)?;
    // Every reading kept for a reader that joins later (a restarted estimator).
    let obs_pub = ctx.publisher_offering(topics::OBSERVATIONS, topics::OBSERVATIONS_KEPT)?;
    let odom = ctx.subscription(topics::ODOMETRY)?;
    let waypoints = ctx.subscription(topics::WAYPOINT)?;
    let navigation_pub = ctx.publisher(topics::NAVIGATION_MAP)?;
    let truth_layer = [("ground_truth", truth.data.as_slice())];
    truth_pub.publish(frame.to_grid_map(Time::default(), &truth_layer))?;
    truth_grid_pub.publish(frame.to_foxglove_grid(Time::default(), &truth_layer))?;
    navigation_pub.publish(frame.navigation_map(&scenario.land.water))?;
    tracing::info!(
        "scenario {} ({}x{} cells of {} m, {} particles)",
        p.seed,
        frame.size,
        frame.size,
        frame.resolution,
        scenario.particles
    );

    let mut sensor = sensor_sim::sensor::sensor_for(p.seed, p.sensor.noise_std);
    let mut survey = Survey::new(frame, p.sensor.sampling);
    let mut sequence = 0u64;
    let mut sim_s = 0.0f64;
    let checkpoint = (!p.state_file.is_empty()).then(|| PathBuf::from(&p.state_file));
    if let Some(path) = checkpoint.as_deref()
        && let Some(c) = asv_runtime::checkpoint::load::<Checkpoint>(path)?
    {
        sequence = c.sequence;
        sim_s = c.sim_s;
        survey = Survey::resume(frame, p.sensor.sampling, c.survey);
        sensor.skip(sequence);
        tracing::info!(
            "resumed from {}: reading {sequence} next, sim time {sim_s:.1} s",
            path.display()
        );
    }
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
                sim_s += now.time_scale / rate;
                if let Err(e) = clock_pub.publish(Clock { clock: Time::from_secs_f64(sim_s) }) {
                    tracing::warn!("{e}");
                }
                continue;
            }
            w = waypoints.next() => {
                let at = w.pose.position;
                match frame.cell(at.x, at.y) {
                    Some(cell) => {
                        let read = survey.on_waypoint(cell);
                        if read.is_empty()
                            && let Some(path) = &checkpoint
                        {
                            save(path, &Checkpoint { sequence, sim_s, survey: survey.state() });
                        }
                        read
                    }
                    None => {
                        tracing::warn!("ignored a waypoint off the map: ({}, {})", at.x, at.y);
                        continue;
                    }
                }
            }
            o = odom.next() => {
                let at = o.pose.pose.position;
                survey.on_position(at.x, at.y)
            }
        };
        for &(r, c) in &cells {
            let value = match sensor.read(&truth, r, c) {
                Ok(v) => v,
                Err(e) => {
                    tracing::warn!("no reading: {e}");
                    continue;
                }
            };
            let (x, y) = frame.centre((r, c));
            let obs = Observation {
                header: Header {
                    stamp: Time::from_secs_f64(sim_s),
                    frame_id: FRAME.into(),
                },
                sequence,
                position: Point { x, y, z: 0.0 },
                value,
                noise_std: p.sensor.noise_std as f32,
            };
            obs_pub.publish(obs)?;
            sequence += 1;
        }
        if !cells.is_empty()
            && let Some(path) = &checkpoint
        {
            save(
                path,
                &Checkpoint {
                    sequence,
                    sim_s,
                    survey: survey.state(),
                },
            );
        }
    }
}
