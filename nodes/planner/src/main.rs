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
use asv_msgs::nav_msgs::Odometry;
use asv_msgs::nav_msgs::Path;
use asv_msgs::std_msgs::Header;
use asv_msgs::topics;
use asv_runtime::{ChangeGuard, Clock, LiveParams, NodeContext, Pub, Sub};
use planner::gate::{Check, DecisionGate};
use planner::mission::MissionLog;
use planner::travelled::Travelled;
use planner::{Cell, Maps, Mission, Planner, PlannerParams, WatchdogParams};
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The points `track` carries: the last 1,000 of the path travelled (500 cells of way, the whole
/// of the README's 300-cell mission). Bounded, so that the track's messages stop growing and the
/// caches that keep them (ours, a recorder's: at least 64 samples a topic in rustdds) stay flat
/// on a long mission; the whole way is in the odometry (and `asv export`'s track).
const TRACK_POINTS: usize = 1000;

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
                Err(e) => sub.refuse(format_args!("ignored a navigation map: {e:#}")),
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

/// The node's topics and clock.
struct Io {
    maps: Sub<GridMap>,
    infos: Sub<MapInfo>,
    odom: Sub<Odometry>,
    arrivals: Sub<PoseStamped>,
    navigation: Sub<GridMap>,
    waypoint: Pub<PoseStamped>,
    waypoint_geo: Pub<GeoPoseStamped>,
    plan: Pub<Path>,
    track: Pub<Path>,
    status: Pub<MissionStatus>,
    clock: Clock,
}

impl Io {
    fn open(ctx: &mut NodeContext<PlannerParams>) -> Result<Self> {
        Ok(Io {
            maps: ctx.subscription(topics::MAP)?,
            infos: ctx.subscription(topics::MAP_INFO)?,
            odom: ctx.subscription(topics::ODOMETRY)?,
            arrivals: ctx.subscription(topics::ARRIVAL)?,
            navigation: ctx.subscription(topics::NAVIGATION_MAP)?,
            waypoint: ctx.publisher(topics::WAYPOINT)?,
            waypoint_geo: ctx.publisher(topics::WAYPOINT_GEO)?,
            plan: ctx.publisher(topics::PLAN)?,
            track: ctx.publisher(topics::TRACK)?,
            status: ctx.publisher(topics::STATUS)?,
            clock: ctx.clock()?,
        })
    }
}

/// The mission under way: what the gate waits on and the decisions act on.
struct Run {
    frame: GridFrame,
    mission: Mission,
    log: MissionLog,
    checkpoint: Option<std::path::PathBuf>,
    gate: DecisionGate,
    /// The latest map on the mission's grid.
    estimate: Estimate,
    travelled: Travelled,
    step: u32,
    t0: Instant,
}

impl Run {
    /// The mission's start: the vessel's first odometry on the grid of the first map, the
    /// navigation map (or open water after `watchdog.navigation_map_s`), the mission resumed from
    /// `state_file` if it holds one; then the wait for the first waypoint's readers.
    async fn start(
        io: &Io,
        node: &asv_runtime::ros2_client::Node,
        params: &PlannerParams,
    ) -> Result<Self> {
        let start_xy = {
            let o = io.odom.next().await;
            (o.pose.pose.position.x, o.pose.pose.position.y)
        };
        let estimate = loop {
            match decode(&io.maps.next().await) {
                Ok(e) => break e,
                Err(e) => io.maps.refuse(format_args!("ignored a map: {e}")),
            }
        };
        let frame = estimate.frame;
        let start = frame
            .cell(start_xy.0, start_xy.1)
            .ok_or_else(|| anyhow!("the vessel starts off the map at {start_xy:?}"))?;
        let mut travelled = Travelled::new(frame.resolution / 2.0);
        travelled.odometry(start_xy.0, start_xy.1);
        let water = navigation_map(&io.navigation, &frame, params.watchdog.navigation_map_s).await;
        let checkpoint =
            (!params.state_file.is_empty()).then(|| std::path::PathBuf::from(&params.state_file));
        let (mission, log, expected) =
            mission_of(params, checkpoint.as_deref(), &frame, start, water)?;
        let resumed_target = log.moves.last().copied();
        wait_for_subscribers(io, node, &params.watchdog).await;
        if let Some(t) = resumed_target {
            // The waypoint may not have gone out before the old process died: send it (again).
            io.waypoint.publish(pose(&frame, t, io.clock.now()))?;
        }
        let t0 = Instant::now();
        let mut gate = DecisionGate::new(frame, resumed_target, expected, 0.0);
        gate.map(estimate.observations, 0.0);
        // A resumed vessel may already be at its waypoint.
        gate.odometry(start_xy.0, start_xy.1, 0.0, 0.0);
        let step = log.moves.len() as u32;
        Ok(Run {
            frame,
            mission,
            log,
            checkpoint,
            gate,
            estimate,
            travelled,
            step,
            t0,
        })
    }

    fn now_s(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }

    /// Takes what DDS brings until the gate is ready (the vessel at its waypoint, the map holding
    /// the segment's readings), sending the waypoint again when the watchdog says so. True if a
    /// parameter changed meanwhile.
    async fn until_ready(&mut self, io: &Io, params: &mut LiveParams<PlannerParams>) -> bool {
        let mut changed = false;
        let mut check = tokio::time::interval(Duration::from_millis(250));
        check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        while !self.gate.ready() {
            tokio::select! {
                m = io.maps.next() => match decode(&m) {
                    Ok(e) if e.frame == self.frame => {
                        self.gate.map(e.observations, self.now_s());
                        self.estimate = e;
                    }
                    Ok(_) => io.maps.refuse("ignored a map on another grid"),
                    Err(e) => io.maps.refuse(format_args!("ignored a map: {e}")),
                },
                m = io.navigation.next() => self.navigation_map(&io.navigation, &m),
                a = io.arrivals.next() => {
                    let now = self.now_s();
                    self.gate.arrival(a.pose.position.x, a.pose.position.y, now);
                }
                o = io.odom.next() => {
                    // An arrival missed (a restart) shows in the odometry.
                    let p = o.pose.pose.position;
                    let now = self.now_s();
                    self.gate.odometry(p.x, p.y, o.twist.twist.linear.x, now);
                    self.travelled.odometry(p.x, p.y);
                }
                () = params.changed() => changed = true,
                _ = check.tick() => {
                    let now = self.now_s();
                    let c = self.gate.check(&params.get().watchdog, now);
                    self.watchdog(io, c);
                }
            }
        }
        changed
    }

    /// A navigation map that comes late (or changes) counts from the next decision.
    fn navigation_map(&mut self, sub: &Sub<GridMap>, m: &GridMap) {
        match water_of(m, &self.frame) {
            Ok(w) if w.as_slice() != self.mission.water() => {
                match self.mission.clone().with_water(w) {
                    Ok(m) => {
                        tracing::info!("step {}: a new navigation map", self.step);
                        self.mission = m;
                    }
                    Err(e) => sub.refuse(format_args!("ignored a navigation map: {e}")),
                }
            }
            Ok(_) => {}
            Err(e) => sub.refuse(format_args!("ignored a navigation map: {e:#}")),
        }
    }

    /// What the gate's watchdog answered.
    fn watchdog(&self, io: &Io, check: Check) {
        let step = self.step;
        match check {
            Check::Wait => {}
            Check::Resend {
                waypoint,
                idle_s,
                arrived,
            } => {
                // The follower or the sensor may not have had it.
                tracing::warn!(
                    "step {step}: no progress for {idle_s:.1} s (waiting for {}; the map has {} of {} readings): waypoint {waypoint:?} sent again",
                    if arrived { "the map" } else { "the arrival" },
                    self.estimate.observations,
                    self.gate.expected()
                );
                // Not fatal: the next check tries again.
                if let Err(e) = io
                    .waypoint
                    .publish(pose(&self.frame, waypoint, io.clock.now()))
                {
                    tracing::warn!("step {step}: {e}");
                }
            }
            Check::GiveUpReadings {
                have,
                expected,
                idle_s,
            } => tracing::warn!(
                "step {step}: the map has {have} of the {expected} readings taken {idle_s:.1} s after the arrival: readings were lost; deciding on the map as it is"
            ),
        }
    }

    /// The planner's request for this decision, on the latest map.
    fn request(&self) -> planner::PlanRequest<'_> {
        self.mission.request(
            Maps {
                size: self.frame.size,
                mean: &self.estimate.mean,
                epistemic: &self.estimate.epistemic,
                aleatoric: &self.estimate.aleatoric,
            },
            self.step,
        )
    }

    /// The mission's status at this decision.
    fn status(&self, stamp: Time, finished: bool, planner: &str, model: &str) -> MissionStatus {
        MissionStatus {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            step: self.step,
            distance_travelled_m: self.mission.travelled() * self.frame.resolution,
            budget_left_m: self.mission.budget_left() * self.frame.resolution,
            active_planner: planner.into(),
            active_model: model.into(),
            observation_count: self.estimate.observations,
            finished,
        }
    }

    /// The last [`TRACK_POINTS`] points of the path travelled so far, as `track` carries it.
    fn track(&self, stamp: Time) -> Path {
        let points = self.travelled.points();
        Path {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            poses: points[points.len().saturating_sub(TRACK_POINTS)..]
                .iter()
                .map(|&(x, y)| point_pose(x, y, stamp))
                .collect(),
        }
    }

    /// Executes the decision: the plan goes out, the move is taken into the mission and its
    /// checkpoint (before the waypoint leaves, so that a restart sends it again), then the
    /// waypoint, in the map frame and as a latitude and longitude.
    fn execute(
        &mut self,
        io: &Io,
        origin: &MapOrigin,
        waypoints: &[Cell],
        stamp: Time,
    ) -> Result<()> {
        let step = self.step;
        io.plan.publish(Path {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            poses: waypoints
                .iter()
                .map(|c| pose(&self.frame, *c, stamp))
                .collect(),
        })?;
        let waypoint = waypoints[0];
        let read = self.mission.move_to(waypoint)?;
        let now = self.now_s();
        self.gate.sent(waypoint, read.len() as u64, now);
        self.log.moves.push(waypoint);
        if let Some(path) = &self.checkpoint {
            // A checkpoint that cannot be written (a full disk) does not stop the vessel: the
            // mission goes on, said at every decision; only a restart would lose it.
            if let Err(e) = asv_runtime::checkpoint::save(path, &self.log) {
                tracing::error!("step {step}: {e}; the mission goes on without a checkpoint");
            }
        }
        let sent = pose(&self.frame, waypoint, stamp);
        io.waypoint_geo.publish(geo_pose(origin, &sent))?;
        io.waypoint.publish(sent)?;
        self.step += 1;
        Ok(())
    }
}

/// Whoever must hear the first waypoint (the vessel; a recorder) and the first status (a
/// recorder, a monitor) has matched, or the wait is over (said): a sample sent before a match is
/// never delivered to that reader.
async fn wait_for_subscribers(
    io: &Io,
    node: &asv_runtime::ros2_client::Node,
    watchdog: &WatchdogParams,
) {
    let want = (
        watchdog.waypoint_subscribers as usize,
        watchdog.status_subscribers as usize,
    );
    let have = || {
        (
            io.waypoint.subscription_count(node),
            io.status.subscription_count(node),
        )
    };
    let waited = Instant::now();
    while (have().0 < want.0 || have().1 < want.1)
        && waited.elapsed().as_secs_f64() < watchdog.start_wait_s
    {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (waypoints, statuses) = have();
    if waypoints < want.0 || statuses < want.1 {
        tracing::warn!(
            "{waypoints} of {} waypoint and {statuses} of {} status subscriptions matched after {} s (watchdog.waypoint_subscribers, status_subscribers): starting anyway",
            want.0,
            want.1,
            watchdog.start_wait_s
        );
    }
}

async fn run(mut ctx: NodeContext<PlannerParams>) -> Result<()> {
    let io = Io::open(&mut ctx)?;
    let mut params = ctx.params.get();
    let mut run = Run::start(&io, &ctx.node, &params).await?;
    let mut planner: Box<dyn Planner> = planner::build(&params);
    tracing::info!(
        "mission from cell {:?}, budget {} cells, planner {}",
        run.log.start,
        params.budget_cells,
        planner.name()
    );
    let mut seen_infos = VecDeque::new();
    let mut rebuild = false;
    loop {
        // Wait until the vessel is at its waypoint and the map holds the segment's observations.
        rebuild |= run.until_ready(&io, &mut ctx.params).await;
        let model = model_of(&io.infos, &mut seen_infos, run.estimate.stamp).await;
        if std::mem::take(&mut rebuild) || ctx.params.take_change() {
            // The parameters were validated when set: every value builds a planner.
            let now = ctx.params.get();
            if now.algorithm != params.algorithm {
                tracing::info!(
                    "step {}: planner {} -> {}",
                    run.step,
                    params.algorithm,
                    now.algorithm
                );
            }
            planner = planner::build(&now);
            params = now;
        }
        let stamp = io.clock.now();
        let plan = if run.mission.finished() {
            None
        } else {
            match planner.plan(&run.request()) {
                Ok(p) => Some(p),
                Err(e) => {
                    // Wait for an operator's change (another algorithm, other parameters).
                    tracing::error!(
                        "step {}: the {} planner failed: {e}; waiting for a parameter change",
                        run.step,
                        planner.name()
                    );
                    ctx.params.changed().await;
                    rebuild = true;
                    continue;
                }
            }
        };
        io.track.publish(run.track(stamp))?;
        let waypoints = plan.map(|p| p.waypoints).unwrap_or_default();
        if waypoints
            .first()
            .is_none_or(|w| *w == run.mission.position())
        {
            io.status
                .publish(run.status(stamp, true, planner.name(), &model))?;
            tracing::info!(
                "mission finished after {} decisions, {:.1} cells",
                run.step,
                run.mission.travelled()
            );
            // Stay up: the parameter services and the last status remain available.
            std::future::pending::<()>().await;
            return Ok(());
        }
        io.status
            .publish(run.status(stamp, false, planner.name(), &model))?;
        run.execute(&io, &params.map_origin, &waypoints, stamp)?;
    }
}
