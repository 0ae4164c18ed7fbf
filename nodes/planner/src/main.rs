//! The `planner` node: the receding-horizon decision loop over DDS. It decides only when the
//! vessel has reached its last waypoint and the map contains every observation of that segment
//! (the map's `observations` and `rejected` layers count them: [`GridFrame::readings`]), so the mission is the in-process one whatever
//! the latencies; a segment that stalls (a waypoint or readings lost) is handled by the
//! [`planner::watchdog`]. Publishes the next waypoint, the candidate trajectory and the mission
//! status.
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
use asv_runtime::{ChangeGuard, NodeContext, Sub};
use planner::mission::MissionLog;
use planner::watchdog::{Stall, Watchdog};
use planner::{Cell, Maps, Mission, Planner, PlannerParams};
use std::sync::Arc;
use std::time::Duration;

fn main() -> std::process::ExitCode {
    let guard: ChangeGuard<PlannerParams> = Arc::new(|_, _, name: &str| {
        if name == "budget_cells" || name == "sensor_sampling" {
            Err(format!(
                "`{name}` is fixed once the mission runs; restart the planner to change it"
            ))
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
    let observations = frame.readings(map).map_err(|e| e.to_string())?;
    Ok(Estimate {
        frame,
        mean: frame.layer(map, "mean").map_err(|e| e.to_string())?,
        epistemic: frame.layer(map, "epistemic").map_err(|e| e.to_string())?,
        aleatoric: frame.layer(map, "aleatoric").map_err(|e| e.to_string())?,
        observations,
    })
}

/// Within 1 cm of the centre of `cell`.
fn at(frame: &GridFrame, cell: Cell, xy: (f64, f64)) -> bool {
    let (x, y) = frame.centre(cell);
    (x - xy.0).hypot(y - xy.1) < 0.01
}

/// The mission of a checkpoint, if there is one.
fn resume(path: &std::path::Path) -> Result<Option<(Mission, MissionLog, usize)>, String> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(format!(
                "cannot read the checkpoint {}: {e}",
                path.display()
            ));
        }
    };
    let log: MissionLog = serde_json::from_str(&text).map_err(|e| {
        format!(
            "the checkpoint {} is not a mission log: {e}",
            path.display()
        )
    })?;
    let (m, readings) = log
        .replay()
        .map_err(|e| format!("the checkpoint {} does not replay: {e}", path.display()))?;
    Ok(Some((m, log, readings)))
}

/// Writes the checkpoint through a temporary file and a rename (never half a file).
fn save(path: &std::path::Path, log: &MissionLog) -> Result<(), String> {
    let tmp = path.with_extension("partial");
    let text = serde_json::to_vec(log).map_err(|e| e.to_string())?;
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write the checkpoint {}: {e}", path.display()))
}

/// The water mask of the first valid navigation map on `frame` received within `wait_s`; after
/// that, every cell is water (said in the log: the planner then knows of no land).
async fn navigation_map(sub: &Sub<GridMap>, frame: &GridFrame, wait_s: f64) -> Vec<bool> {
    let receive = async {
        loop {
            let map = sub.next().await;
            match GridFrame::of(&map).map(|f| (f, f.water(&map))) {
                Ok((f, Ok(water))) if f == *frame => return water,
                Ok((_, Ok(_))) => tracing::warn!("ignored a navigation map on another grid"),
                Ok((_, Err(e))) | Err(e) => tracing::warn!("ignored a navigation map: {e}"),
            }
        }
    };
    match tokio::time::timeout(Duration::from_secs_f64(wait_s), receive).await {
        Ok(water) => {
            let land = water.iter().filter(|w| !**w).count();
            tracing::info!("navigation map: {land} land cells closed to the vessel");
            water
        }
        Err(_) => {
            tracing::warn!(
                "no navigation map on {} within {wait_s} s (watchdog.navigation_map_s): planning as if every cell were water",
                sub.name()
            );
            vec![true; frame.size * frame.size]
        }
    }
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
    let navigation = ctx
        .subscription(topics::NAVIGATION_MAP)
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
    let water = navigation_map(&navigation, &frame, params.watchdog.navigation_map_s).await;
    let mut planner: Box<dyn Planner> = planner::build(&params);
    let checkpoint =
        (!params.state_file.is_empty()).then(|| std::path::PathBuf::from(&params.state_file));
    // A restarted planner resumes the mission of its checkpoint; otherwise a new one starts here.
    let (mut mission, mut log, mut expected) = match checkpoint.as_deref().map(resume) {
        Some(Ok(Some((m, log, readings)))) => {
            tracing::info!(
                "resumed the mission of {} at decision {} ({:.1} cells travelled)",
                params.state_file,
                log.moves.len(),
                m.travelled()
            );
            (m, log, readings as u64)
        }
        Some(Err(e)) => return Err(e),
        Some(Ok(None)) | None => {
            let m = Mission::new(
                frame.size,
                start,
                params.budget_cells,
                params.sensor_sampling,
            )
            .map_err(|e| e.to_string())?;
            let log = MissionLog::new(&m, params.budget_cells);
            (m, log, 0)
        }
    };
    if log.size != frame.size {
        return Err(format!(
            "the checkpoint is for a {}-cell grid, the map has {}",
            log.size, frame.size
        ));
    }
    // Land is closed to every move from here on (a resumed mission's moves were all on water).
    mission = mission.with_water(water).map_err(|e| e.to_string())?;
    let mut target: Option<Cell> = log.moves.last().copied();
    let mut step = log.moves.len() as u32;
    if let Some(t) = target {
        // The waypoint may not have gone out before the old process died: send it (again), once
        // the follower has matched this new publisher.
        for _ in 0..50 {
            if waypoint_pub.subscription_count(&ctx.node) > 0 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        waypoint_pub
            .publish(pose(&frame, t, clock.now()))
            .map_err(|e| e.to_string())?;
        if at(&frame, t, start_xy) {
            target = None;
        }
    }
    tracing::info!(
        "mission from cell {:?}, budget {} cells, planner {}",
        log.start,
        params.budget_cells,
        planner.name()
    );
    let mut model = String::new();
    let mut rebuild = false;
    let t0 = std::time::Instant::now();
    let now_s = || t0.elapsed().as_secs_f64();
    let mut watchdog = Watchdog::new(now_s());
    let mut check = tokio::time::interval(Duration::from_millis(250));
    check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        // Wait until the vessel is at its waypoint and the map holds the segment's observations.
        while target.is_some() || estimate.observations < expected {
            tokio::select! {
                m = maps.next() => match decode(&m) {
                    Ok(e) if e.frame == frame => {
                        if e.observations > estimate.observations {
                            watchdog.progress(now_s());
                        }
                        estimate = e;
                    }
                    Ok(_) => tracing::warn!("ignored a map on another grid"),
                    Err(e) => tracing::warn!("ignored a map: {e}"),
                },
                i = infos.next() => model = i.model,
                m = navigation.next() => {
                    // A navigation map that comes late (or changes) counts from the next decision.
                    let water = GridFrame::of(&m)
                        .map_err(|e| e.to_string())
                        .and_then(|f| if f == frame { f.water(&m).map_err(|e| e.to_string()) } else { Err("it is on another grid".into()) });
                    match water {
                        Ok(w) if w.as_slice() != mission.water() => {
                            match mission.clone().with_water(w) {
                                Ok(m) => {
                                    tracing::info!("step {step}: a new navigation map");
                                    mission = m;
                                }
                                Err(e) => tracing::warn!("ignored a navigation map: {e}"),
                            }
                        }
                        Ok(_) => {}
                        Err(e) => tracing::warn!("ignored a navigation map: {e}"),
                    }
                }
                a = arrivals.next() => {
                    let p = a.pose.position;
                    if target.is_some() && frame.cell(p.x, p.y) == target {
                        target = None;
                        watchdog.progress(now_s());
                    }
                }
                o = odom.next() => {
                    // An arrival missed (a restart) shows in the odometry.
                    let p = o.pose.pose.position;
                    if target.is_some_and(|t| at(&frame, t, (p.x, p.y))) {
                        target = None;
                        watchdog.progress(now_s());
                    } else if target.is_some() && o.twist.twist.linear.x.abs() > 0.0 {
                        watchdog.progress(now_s());
                    }
                }
                () = ctx.params.changed() => rebuild = true,
                _ = check.tick() => {
                    let now = now_s();
                    match watchdog.check(&ctx.params.get().watchdog, now, target.is_none()) {
                        Stall::Wait => {}
                        Stall::Resend => {
                            // The follower or the sensor may not have had it.
                            if let Some(w) = target.or_else(|| log.moves.last().copied()) {
                                tracing::warn!(
                                    "step {step}: no progress for {:.1} s (waiting for {}; the map has {} of {expected} readings): waypoint {w:?} sent again",
                                    watchdog.idle_s(now),
                                    if target.is_some() { "the arrival" } else { "the map" },
                                    estimate.observations
                                );
                                // Not fatal: the next check tries again.
                                if let Err(e) = waypoint_pub.publish(pose(&frame, w, clock.now())) {
                                    tracing::warn!("step {step}: {e}");
                                }
                            }
                        }
                        Stall::Decide => {
                            tracing::warn!(
                                "step {step}: the map has {} of the {expected} readings taken {:.1} s after the arrival: readings were lost; deciding on the map as it is",
                                estimate.observations,
                                watchdog.idle_s(now)
                            );
                            expected = estimate.observations;
                        }
                    }
                }
            }
        }
        while let Some(i) = infos.try_next() {
            model = i.model;
        }
        if std::mem::take(&mut rebuild) || ctx.params.take_change() {
            // The parameters were validated when set: every value builds a planner.
            let now = ctx.params.get();
            if now.algorithm != params.algorithm {
                tracing::info!(
                    "step {step}: planner {} -> {}",
                    params.algorithm,
                    now.algorithm
                );
            }
            planner = planner::build(&now);
            params = now;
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
            let req = mission.request(
                Maps {
                    size: frame.size,
                    mean: &estimate.mean,
                    epistemic: &estimate.epistemic,
                    aleatoric: &estimate.aleatoric,
                },
                step,
            );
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
        let read = mission.move_to(waypoint).map_err(|e| e.to_string())?;
        expected += read.len() as u64;
        target = Some(waypoint);
        log.moves.push(waypoint);
        if let Some(path) = &checkpoint {
            save(path, &log)?;
        }
        waypoint_pub
            .publish(pose(&frame, waypoint, stamp))
            .map_err(|e| e.to_string())?;
        watchdog.progress(now_s());
        step += 1;
    }
}
