//! The `planner` node: the receding-horizon decision loop over DDS. It decides only when the
//! vessel has reached its last waypoint and the map contains every observation of that segment
//! (the map's `observations` layer counts them), so the mission is the in-process one whatever
//! the latencies. Publishes the next waypoint, the candidate trajectory and the mission status.
//! `algorithm` and every algorithm parameter can change live: the planner is rebuilt at the next
//! decision; the mission budget is fixed once the node runs.

use asv_msgs::builtin_interfaces::Time;
use asv_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::MissionStatus;
use asv_msgs::nav_msgs::Path;
use asv_msgs::std_msgs::Header;
use asv_msgs::topics;
use asv_runtime::grid::{FRAME, GridFrame};
use asv_runtime::{ChangeGuard, NodeContext};
use planner::{Cell, Maps, Mission, PlanRequest, Planner, PlannerParams};
use std::sync::Arc;
use std::time::Duration;

fn main() -> std::process::ExitCode {
    let guard: ChangeGuard<PlannerParams> = Arc::new(|_, name: &str| {
        if name == "budget_cells" {
            Err(
                "`budget_cells` is fixed once the mission runs; restart the planner to change it"
                    .into(),
            )
        } else {
            Ok(())
        }
    });
    asv_runtime::node_main(Some(guard), run)
}

/// A received estimate, decoded.
struct Estimate {
    frame: GridFrame,
    mean: Vec<f32>,
    epistemic: Vec<f32>,
    aleatoric: Vec<f32>,
    observations: u64,
}

fn decode(map: &GridMap) -> Result<Estimate, String> {
    let frame = GridFrame::of(map).map_err(|e| e.to_string())?;
    let counts = frame
        .layer(map, "observations")
        .map_err(|e| e.to_string())?;
    Ok(Estimate {
        frame,
        mean: frame.layer(map, "mean").map_err(|e| e.to_string())?,
        epistemic: frame.layer(map, "epistemic").map_err(|e| e.to_string())?,
        aleatoric: frame.layer(map, "aleatoric").map_err(|e| e.to_string())?,
        observations: counts.iter().map(|c| f64::from(*c)).sum::<f64>().round() as u64,
    })
}

fn pose(frame: &GridFrame, cell: Cell, stamp: Time) -> PoseStamped {
    let (x, y) = frame.centre(cell);
    PoseStamped {
        header: Header {
            stamp,
            frame_id: FRAME.into(),
        },
        pose: Pose {
            position: Point { x, y, z: 0.0 },
            orientation: Quaternion::from_yaw(0.0),
        },
    }
}

async fn run(mut ctx: NodeContext<PlannerParams>) -> Result<(), String> {
    let maps = ctx.subscription(topics::MAP).map_err(|e| e.to_string())?;
    let infos = ctx
        .subscription(topics::MAP_INFO)
        .map_err(|e| e.to_string())?;
    let odom = ctx
        .subscription(topics::ODOMETRY)
        .map_err(|e| e.to_string())?;
    let arrivals = ctx
        .subscription(topics::ARRIVAL)
        .map_err(|e| e.to_string())?;
    let waypoint_pub = ctx.publisher(topics::WAYPOINT).map_err(|e| e.to_string())?;
    let plan_pub = ctx.publisher(topics::PLAN).map_err(|e| e.to_string())?;
    let status_pub = ctx.publisher(topics::STATUS).map_err(|e| e.to_string())?;
    let clock = ctx.sim_clock().map_err(|e| e.to_string())?;

    // The start: the vessel's first odometry, on the grid of the first map.
    let start_xy = {
        let o = odom.next().await;
        (o.pose.pose.position.x, o.pose.pose.position.y)
    };
    let mut estimate = loop {
        match decode(&maps.next().await) {
            Ok(e) => break e,
            Err(e) => tracing::warn!("ignored a map: {e}"),
        }
    };
    let frame = estimate.frame;
    let start = frame
        .cell(start_xy.0, start_xy.1)
        .ok_or_else(|| format!("the vessel starts off the map at {start_xy:?}"))?;
    let mut params = ctx.params.get();
    let mut mission =
        Mission::new(frame.size, start, params.budget_cells).map_err(|e| e.to_string())?;
    let mut planner: Box<dyn Planner> = planner::build(&params).map_err(|e| e.to_string())?;
    tracing::info!(
        "mission from cell {start:?}, budget {} cells, planner {}",
        params.budget_cells,
        planner.name()
    );
    let mut model = String::new();
    let mut expected = 0u64;
    let mut target: Option<Cell> = None;
    let mut step = 0u32;
    let mut rebuild = false;
    loop {
        // Wait until the vessel is at its waypoint and the map holds the segment's observations.
        while target.is_some() || estimate.observations < expected {
            tokio::select! {
                m = maps.next() => match decode(&m) {
                    Ok(e) if e.frame == frame => estimate = e,
                    Ok(_) => tracing::warn!("ignored a map on another grid"),
                    Err(e) => tracing::warn!("ignored a map: {e}"),
                },
                i = infos.next() => model = i.model,
                a = arrivals.next() => {
                    let p = a.pose.position;
                    if target.is_some() && frame.cell(p.x, p.y) == target {
                        target = None;
                    }
                }
                () = ctx.params.changed() => rebuild = true,
                () = tokio::time::sleep(Duration::from_secs(10)) => tracing::warn!(
                    "step {step}: still waiting for {} (map has {} of {expected} observations)",
                    if target.is_some() { "the arrival" } else { "the map" },
                    estimate.observations
                ),
            }
        }
        while let Some(i) = infos.try_next() {
            model = i.model;
        }
        if std::mem::take(&mut rebuild) || ctx.params.take_change() {
            let now = ctx.params.get();
            match planner::build(&now) {
                Ok(p) => {
                    if now.algorithm != params.algorithm {
                        tracing::info!(
                            "step {step}: planner {} -> {}",
                            params.algorithm,
                            now.algorithm
                        );
                    }
                    planner = p;
                    params = now;
                }
                Err(e) => tracing::error!("kept planner {}: {e}", params.algorithm),
            }
        }
        let stamp = clock.now();
        let active = planner.name();
        let status = |finished: bool, mission: &Mission| MissionStatus {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            step,
            distance_travelled_m: mission.travelled() * frame.resolution,
            budget_left_m: mission.budget_left() * frame.resolution,
            active_planner: active.into(),
            active_model: model.clone(),
            observation_count: estimate.observations,
            finished,
        };
        let plan = if mission.finished() {
            None
        } else {
            let req = PlanRequest {
                maps: Maps {
                    size: frame.size,
                    mean: &estimate.mean,
                    epistemic: &estimate.epistemic,
                    aleatoric: &estimate.aleatoric,
                },
                position: mission.position(),
                observed: mission.observed(),
                budget_left: mission.budget_left(),
                step,
            };
            match planner.plan(&req) {
                Ok(p) => Some(p),
                Err(e) => {
                    // Wait for an operator's change (another algorithm, other parameters).
                    tracing::error!(
                        "step {step}: the {} planner failed: {e}; waiting for a parameter change",
                        planner.name()
                    );
                    ctx.params.changed().await;
                    rebuild = true;
                    continue;
                }
            }
        };
        let next = plan.as_ref().and_then(|p| p.waypoints.first().copied());
        let Some(waypoint) = next.filter(|w| *w != mission.position()) else {
            status_pub
                .publish(status(true, &mission))
                .map_err(|e| e.to_string())?;
            tracing::info!(
                "mission finished after {step} decisions, {:.1} cells",
                mission.travelled()
            );
            // Stay up: the parameter services and the last status remain available.
            std::future::pending::<()>().await;
            return Ok(());
        };
        status_pub
            .publish(status(false, &mission))
            .map_err(|e| e.to_string())?;
        let path = Path {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            poses: plan
                .iter()
                .flat_map(|p| p.waypoints.iter())
                .map(|c| pose(&frame, *c, stamp))
                .collect(),
        };
        plan_pub.publish(path).map_err(|e| e.to_string())?;
        let crossed = mission.move_to(waypoint).map_err(|e| e.to_string())?;
        expected += crossed.len() as u64;
        target = Some(waypoint);
        waypoint_pub
            .publish(pose(&frame, waypoint, stamp))
            .map_err(|e| e.to_string())?;
        step += 1;
    }
}
