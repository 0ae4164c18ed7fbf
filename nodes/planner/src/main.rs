//! The `planner` node: the receding-horizon decision loop over DDS. It decides only when
//! [`planner::gate::DecisionGate`] says so (the vessel has reached its last waypoint and the map
//! contains every observation of that segment, counted by the map's `observations` and
//! `rejected` layers: [`GridFrame::readings`]), so the mission is the in-process one whatever the
//! latencies; a segment that stalls (a waypoint or readings lost) is the gate's watchdog's.
//! Publishes the next waypoint, the candidate trajectory, the path travelled (from the vessel's
//! odometry, on `track`) and the mission status.
//! `algorithm` and every algorithm parameter can change live: the planner is rebuilt at the next
//! decision; the mission budget is fixed once the node runs.

use anyhow::{Context, Result, anyhow, bail};
use asv_core::geo::MapOrigin;
use asv_core::grid::{FRAME, GridError, GridFrame};
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::geographic_msgs::{GeoPoint, GeoPose, GeoPoseStamped};
use asv_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::{MapInfo, MissionStatus};
use asv_msgs::nav_msgs::Path;
use asv_msgs::std_msgs::Header;
use asv_msgs::topics;
use asv_runtime::{ChangeGuard, NodeContext, Sub};
use planner::gate::{Check, DecisionGate};
use planner::mission::MissionLog;
use planner::travelled::Travelled;
use planner::{Cell, Maps, Mission, Planner, PlannerParams};
use std::collections::VecDeque;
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
    /// The map's stamp, which its MapInfo carries too.
    stamp: Time,
}

fn decode(map: &GridMap) -> Result<Estimate, GridError> {
    let frame = GridFrame::of(map)?;
    Ok(Estimate {
        frame,
        mean: frame.layer(map, "mean")?,
        epistemic: frame.layer(map, "epistemic")?,
        aleatoric: frame.layer(map, "aleatoric")?,
        observations: frame.readings(map)?,
        stamp: map.header.stamp,
    })
}

/// The model that made the map stamped `stamp`, from the MapInfo the estimator publishes right
/// after each map: those seen (`seen`, the latest few) or, for a map whose MapInfo has not come
/// yet, the next ones for up to a second. An empty name if none pairs up (it was lost).
async fn model_of(infos: &Sub<MapInfo>, seen: &mut VecDeque<MapInfo>, stamp: Time) -> String {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(1);
    let keep = |i: MapInfo, seen: &mut VecDeque<MapInfo>| {
        if seen.len() == 8 {
            seen.pop_front();
        }
        seen.push_back(i);
    };
    loop {
        while let Some(i) = infos.try_next() {
            keep(i, seen);
        }
        if let Some(i) = seen.iter().rev().find(|i| i.header.stamp == stamp) {
            return i.model.clone();
        }
        match tokio::time::timeout_at(deadline, infos.next()).await {
            Ok(i) => keep(i, seen),
            Err(_) => {
                tracing::warn!("no MapInfo for the map stamped {stamp:?}: its model is unknown");
                return String::new();
            }
        }
    }
}

/// The mission of a checkpoint, if there is one.
fn resume(path: &std::path::Path) -> Result<Option<(Mission, MissionLog, usize)>> {
    let Some(log) = asv_runtime::checkpoint::load::<MissionLog>(path)? else {
        return Ok(None);
    };
    let (m, readings) = log
        .replay()
        .with_context(|| format!("the checkpoint {} does not replay", path.display()))?;
    Ok(Some((m, log, readings)))
}

/// The mission this process runs, its log and the readings taken so far: a restarted planner
/// resumes the mission of its checkpoint; otherwise a new one starts at `start`. Land is closed to
/// every move from here on (a resumed mission's moves were all on water).
fn mission_of(
    params: &PlannerParams,
    checkpoint: Option<&std::path::Path>,
    frame: &GridFrame,
    start: Cell,
    water: Vec<bool>,
) -> Result<(Mission, MissionLog, u64)> {
    let resumed = match checkpoint {
        Some(path) => resume(path)?,
        None => None,
    };
    let (mission, log, expected) = match resumed {
        Some((m, log, readings)) => {
            tracing::info!(
                "resumed the mission of {} at decision {} ({:.1} cells travelled)",
                params.state_file,
                log.moves.len(),
                m.travelled()
            );
            (m, log, readings as u64)
        }
        None => {
            let m = Mission::new(
                frame.size,
                start,
                params.budget_cells,
                params.sensor_sampling,
            )?;
            let log = MissionLog::new(&m, params.budget_cells);
            (m, log, 0)
        }
    };
    if log.size != frame.size {
        bail!(
            "the checkpoint is for a {}-cell grid, the map has {}",
            log.size,
            frame.size
        );
    }
    Ok((mission.with_water(water)?, log, expected))
}

/// The water mask of the first valid navigation map on `frame` received within `wait_s`; after
/// that, every cell is water (said in the log: the planner then knows of no land).
async fn navigation_map(sub: &Sub<GridMap>, frame: &GridFrame, wait_s: f64) -> Vec<bool> {
    let receive = async {
        loop {
            match water_of(&sub.next().await, frame) {
                Ok(water) => return water,
                Err(e) => tracing::warn!("ignored a navigation map: {e:#}"),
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
    point_pose(x, y, stamp)
}

/// A pose at (x, y) in the map frame, heading east.
fn point_pose(x: f64, y: f64, stamp: Time) -> PoseStamped {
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

/// A waypoint as a latitude and longitude, for an autopilot that steers by them.
fn geo_pose(origin: &MapOrigin, waypoint: &PoseStamped) -> GeoPoseStamped {
    let p = waypoint.pose.position;
    let (latitude, longitude, altitude) = origin.to_geodetic(p.x, p.y);
    GeoPoseStamped {
        header: waypoint.header.clone(),
        pose: GeoPose {
            position: GeoPoint {
                latitude,
                longitude,
                altitude,
            },
            orientation: waypoint.pose.orientation,
        },
    }
}

/// A navigation map on `frame`, as its water mask.
fn water_of(map: &GridMap, frame: &GridFrame) -> Result<Vec<bool>> {
    let f = GridFrame::of(map)?;
    if f != *frame {
        bail!("it is on another grid");
    }
    Ok(f.water(map)?)
}

async fn run(mut ctx: NodeContext<PlannerParams>) -> Result<()> {
    let maps = ctx.subscription(topics::MAP)?;
    let infos = ctx.subscription(topics::MAP_INFO)?;
    let odom = ctx.subscription(topics::ODOMETRY)?;
    let arrivals = ctx.subscription(topics::ARRIVAL)?;
    let navigation = ctx.subscription(topics::NAVIGATION_MAP)?;
    let waypoint_pub = ctx.publisher(topics::WAYPOINT)?;
    let waypoint_geo_pub = ctx.publisher(topics::WAYPOINT_GEO)?;
    let plan_pub = ctx.publisher(topics::PLAN)?;
    let track_pub = ctx.publisher(topics::TRACK)?;
    let status_pub = ctx.publisher(topics::STATUS)?;
    let clock = ctx.clock()?;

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
        .ok_or_else(|| anyhow!("the vessel starts off the map at {start_xy:?}"))?;
    let mut travelled = Travelled::new(frame.resolution / 2.0);
    travelled.odometry(start_xy.0, start_xy.1);
    let mut params = ctx.params.get();
    let water = navigation_map(&navigation, &frame, params.watchdog.navigation_map_s).await;
    let mut planner: Box<dyn Planner> = planner::build(&params);
    let checkpoint =
        (!params.state_file.is_empty()).then(|| std::path::PathBuf::from(&params.state_file));
    let (mut mission, mut log, expected) =
        mission_of(&params, checkpoint.as_deref(), &frame, start, water)?;
    let resumed_target = log.moves.last().copied();
    // Whoever must hear the first waypoint (the vessel; a recorder) has matched, or the wait
    // is over (said): a waypoint sent before a match is never delivered to that reader.
    let want = params.watchdog.waypoint_subscribers as usize;
    let waited = std::time::Instant::now();
    while waypoint_pub.subscription_count(&ctx.node) < want
        && waited.elapsed().as_secs_f64() < params.watchdog.start_wait_s
    {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let have = waypoint_pub.subscription_count(&ctx.node);
    if have < want {
        tracing::warn!(
            "{have} of {want} waypoint subscriptions matched after {} s (watchdog.waypoint_subscribers): starting anyway",
            params.watchdog.start_wait_s
        );
    }
    if let Some(t) = resumed_target {
        // The waypoint may not have gone out before the old process died: send it (again).
        waypoint_pub.publish(pose(&frame, t, clock.now()))?;
    }
    let t0 = std::time::Instant::now();
    let now_s = || t0.elapsed().as_secs_f64();
    let mut gate = DecisionGate::new(frame, resumed_target, expected, now_s());
    gate.map(estimate.observations, now_s());
    // A resumed vessel may already be at its waypoint.
    gate.odometry(start_xy.0, start_xy.1, 0.0, now_s());
    let mut step = log.moves.len() as u32;
    tracing::info!(
        "mission from cell {:?}, budget {} cells, planner {}",
        log.start,
        params.budget_cells,
        planner.name()
    );
    let mut seen_infos = VecDeque::new();
    let mut rebuild = false;
    let mut check = tokio::time::interval(Duration::from_millis(250));
    check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        // Wait until the vessel is at its waypoint and the map holds the segment's observations.
        while !gate.ready() {
            tokio::select! {
                m = maps.next() => match decode(&m) {
                    Ok(e) if e.frame == frame => {
                        gate.map(e.observations, now_s());
                        estimate = e;
                    }
                    Ok(_) => tracing::warn!("ignored a map on another grid"),
                    Err(e) => tracing::warn!("ignored a map: {e}"),
                },
                m = navigation.next() => {
                    // A navigation map that comes late (or changes) counts from the next decision.
                    match water_of(&m, &frame) {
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
                        Err(e) => tracing::warn!("ignored a navigation map: {e:#}"),
                    }
                }
                a = arrivals.next() => gate.arrival(a.pose.position.x, a.pose.position.y, now_s()),
                o = odom.next() => {
                    // An arrival missed (a restart) shows in the odometry.
                    let p = o.pose.pose.position;
                    gate.odometry(p.x, p.y, o.twist.twist.linear.x, now_s());
                    travelled.odometry(p.x, p.y);
                }
                () = ctx.params.changed() => rebuild = true,
                _ = check.tick() => match gate.check(&ctx.params.get().watchdog, now_s()) {
                    Check::Wait => {}
                    Check::Resend { waypoint, idle_s, arrived } => {
                        // The follower or the sensor may not have had it.
                        tracing::warn!(
                            "step {step}: no progress for {idle_s:.1} s (waiting for {}; the map has {} of {} readings): waypoint {waypoint:?} sent again",
                            if arrived { "the map" } else { "the arrival" },
                            estimate.observations,
                            gate.expected()
                        );
                        // Not fatal: the next check tries again.
                        if let Err(e) = waypoint_pub.publish(pose(&frame, waypoint, clock.now())) {
                            tracing::warn!("step {step}: {e}");
                        }
                    }
                    Check::GiveUpReadings { have, expected, idle_s } => tracing::warn!(
                        "step {step}: the map has {have} of the {expected} readings taken {idle_s:.1} s after the arrival: readings were lost; deciding on the map as it is"
                    ),
                },
            }
        }
        let model = model_of(&infos, &mut seen_infos, estimate.stamp).await;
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
        track_pub.publish(Path {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            poses: travelled
                .points()
                .into_iter()
                .map(|(x, y)| point_pose(x, y, stamp))
                .collect(),
        })?;
        let next = plan.as_ref().and_then(|p| p.waypoints.first().copied());
        let Some(waypoint) = next.filter(|w| *w != mission.position()) else {
            status_pub.publish(status(true, &mission))?;
            tracing::info!(
                "mission finished after {step} decisions, {:.1} cells",
                mission.travelled()
            );
            // Stay up: the parameter services and the last status remain available.
            std::future::pending::<()>().await;
            return Ok(());
        };
        status_pub.publish(status(false, &mission))?;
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
        plan_pub.publish(path)?;
        let read = mission.move_to(waypoint)?;
        gate.sent(waypoint, read.len() as u64, now_s());
        log.moves.push(waypoint);
        if let Some(path) = &checkpoint {
            // A checkpoint that cannot be written (a full disk) does not stop the vessel: the
            // mission goes on, said at every decision; only a restart would lose it.
            if let Err(e) = asv_runtime::checkpoint::save(path, &log) {
                tracing::error!("step {step}: {e}; the mission goes on without a checkpoint");
            }
        }
        let sent = pose(&frame, waypoint, stamp);
        waypoint_geo_pub.publish(geo_pose(&params.map_origin, &sent))?;
        waypoint_pub.publish(sent)?;
        step += 1;
    }
}
