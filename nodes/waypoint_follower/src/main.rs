//! The `waypoint_follower` node: drives the vessel towards the latest waypoint at `speed_mps`
//! in sim time (one kinematic step per `/clock` tick), publishes its odometry on every tick and
//! the waypoint on `arrival` once it is reached; and the transform tree: map -> odom (fixed, on
//! `/tf_static`) and odom -> base_link with every odometry (on `/tf`); and, as its satellite fix
//! (`fix`), the same position as a latitude and longitude.

use asv_core::grid::{BASE_FRAME, FRAME, ODOM_FRAME};
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::geometry_msgs::{
    Point, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped, Twist,
    TwistWithCovariance, Vector3,
};
use asv_msgs::nav_msgs::Odometry;
use asv_msgs::sensor_msgs::{NavSatFix, NavSatStatus};
use asv_msgs::std_msgs::Header;
use asv_msgs::tf2_msgs::TFMessage;
use asv_msgs::topics;
use asv_runtime::NodeContext;
use waypoint_follower::{Vessel, WaypointFollowerParams};

/// The vessel's satellite fix at `v`: its map position on the Earth, with the configured std.
fn fix(v: &Vessel, stamp: Time, p: &WaypointFollowerParams) -> NavSatFix {
    let (latitude, longitude, altitude) = p.map_origin.to_geodetic(v.x_m, v.y_m);
    let var = p.fix_std_m * p.fix_std_m;
    NavSatFix {
        header: Header {
            stamp,
            frame_id: BASE_FRAME.into(),
        },
        status: NavSatStatus {
            status: NavSatStatus::STATUS_FIX,
            service: NavSatStatus::SERVICE_GPS,
        },
        latitude,
        longitude,
        altitude,
        position_covariance: [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, 4.0 * var],
        position_covariance_type: NavSatFix::COVARIANCE_TYPE_KNOWN,
    }
}

fn main() -> std::process::ExitCode {
    asv_runtime::node_main(None, run)
}

fn header(stamp: Time) -> Header {
    Header {
        stamp,
        frame_id: FRAME.into(),
    }
}

/// The odometry of `v` and, for `/tf`, the same pose as the transform odom -> base_link.
fn odometry(v: &Vessel, stamp: Time, speed_mps: f64) -> (Odometry, TFMessage) {
    let pose = Pose {
        position: Point {
            x: v.x_m,
            y: v.y_m,
            z: 0.0,
        },
        orientation: Quaternion::from_yaw(v.heading_rad),
    };
    let odometry = Odometry {
        header: Header {
            stamp,
            frame_id: ODOM_FRAME.into(),
        },
        child_frame_id: BASE_FRAME.into(),
        pose: PoseWithCovariance {
            pose,
            ..Default::default()
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: speed_mps,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3::default(),
            },
            ..Default::default()
        },
    };
    let tf = TFMessage {
        transforms: vec![transform(
            odometry.header.clone(),
            BASE_FRAME,
            Transform {
                translation: Vector3 {
                    x: pose.position.x,
                    y: pose.position.y,
                    z: pose.position.z,
                },
                rotation: pose.orientation,
            },
        )],
    };
    (odometry, tf)
}

fn transform(header: Header, child: &str, transform: Transform) -> TransformStamped {
    TransformStamped {
        header,
        child_frame_id: child.into(),
        transform,
    }
}

/// What a restarted follower needs: where the vessel was and where it was going.
#[derive(serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    vessel: Vessel,
    target: Option<(f64, f64)>,
}

/// Writes the checkpoint; a failure (a full disk) is said, not fatal.
fn save(path: &std::path::Path, c: &Checkpoint) {
    if let Err(e) = asv_runtime::checkpoint::save(path, c) {
        tracing::error!("{e}; the vessel goes on without it");
    }
}

async fn run(mut ctx: NodeContext<WaypointFollowerParams>) -> anyhow::Result<()> {
    let p = ctx.params.get();
    let clock = ctx.subscription(topics::CLOCK)?;
    let waypoints = ctx.subscription(topics::WAYPOINT)?;
    let arrival_pub = ctx.publisher(topics::ARRIVAL)?;
    let pose_pubs = PosePublishers {
        odometry: ctx.publisher(topics::ODOMETRY)?,
        tf: ctx.publisher(topics::TF)?,
        fix: ctx.publisher(topics::FIX)?,
    };
    // The odometry frame is the map frame here (no drift to correct): an identity transform.
    // Kept for the node's life: /tf_static is latched for readers that join later.
    let tf_static_pub = ctx.publisher(topics::TF_STATIC)?;
    tf_static_pub.publish(TFMessage {
        transforms: vec![transform(
            header(Time::default()),
            ODOM_FRAME,
            Transform::default(),
        )],
    })?;
    let mut helm = Helm::start(&p)?;
    wait_for_tf_subscribers(&pose_pubs.tf, &ctx.node, &p).await;
    let mut last: Option<f64> = None;
    loop {
        tokio::select! {
            w = waypoints.next() => {
                let at = w.pose.position;
                if at.x.is_finite() && at.y.is_finite() {
                    helm.target = Some((at.x, at.y));
                    helm.keep(true);
                } else {
                    waypoints.refuse(format_args!("ignored a non-finite waypoint ({}, {})", at.x, at.y));
                }
            }
            tick = clock.next() => {
                let now = tick.clock.as_secs_f64();
                let dt = last.map_or(0.0, |l| (now - l).max(0.0));
                last = Some(now);
                let p = ctx.params.get();
                let (speed, reached) = helm.step(dt, &p);
                // Odometry first, so the sensor has read the last cell before the planner hears.
                pose_pubs.publish(&helm.vessel, tick.clock, speed, &p)?;
                if let Some(t) = reached {
                    arrival_pub.publish(PoseStamped {
                        header: header(tick.clock),
                        pose: Pose {
                            position: Point { x: t.0, y: t.1, z: 0.0 },
                            orientation: Quaternion::from_yaw(helm.vessel.heading_rad),
                        },
                    })?;
                }
            }
        }
    }
}

/// `tf_subscribers` readers of `/tf` have matched, or `start_wait_s` is over (said). Until then the
/// node takes no tick: a recorder whose `/odom` reader matched before its `/tf` reader would
/// otherwise record a first odometry without its transform (the vessel stands still until its
/// first waypoint, which the planner sends once the vessel's readers have matched).
async fn wait_for_tf_subscribers(
    tf: &asv_runtime::Pub<TFMessage>,
    node: &asv_runtime::ros2_client::Node,
    p: &WaypointFollowerParams,
) {
    let want = p.tf_subscribers as usize;
    let waited = std::time::Instant::now();
    while tf.subscription_count(node) < want && waited.elapsed().as_secs_f64() < p.start_wait_s {
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    let have = tf.subscription_count(node);
    if have < want {
        tracing::warn!(
            "{have} of {want} /tf subscriptions matched after {} s (tf_subscribers): starting anyway",
            p.start_wait_s
        );
    }
}

/// Where the vessel's pose goes on every tick: odometry, the transform odom -> base_link, the fix.
struct PosePublishers {
    odometry: asv_runtime::Pub<Odometry>,
    tf: asv_runtime::Pub<TFMessage>,
    fix: asv_runtime::Pub<NavSatFix>,
}

impl PosePublishers {
    fn publish(
        &self,
        vessel: &Vessel,
        stamp: Time,
        speed: f64,
        p: &WaypointFollowerParams,
    ) -> anyhow::Result<()> {
        let (odometry, tf) = odometry(vessel, stamp, speed);
        // The transform first: whoever reads the odometry can look the pose up in /tf.
        self.tf.publish(tf)?;
        self.fix.publish(fix(vessel, stamp, p))?;
        self.odometry.publish(odometry)?;
        Ok(())
    }
}

/// The vessel, the waypoint it is going to, and its checkpoint in `state_file` (written at once
/// when the waypoint changes, at most every 200 ms under way).
struct Helm {
    vessel: Vessel,
    target: Option<(f64, f64)>,
    checkpoint: Option<std::path::PathBuf>,
    saved: std::time::Instant,
}

impl Helm {
    /// At the start position, or where `state_file` says the vessel was and was going.
    fn start(p: &WaypointFollowerParams) -> anyhow::Result<Helm> {
        let mut helm = Helm {
            vessel: Vessel {
                x_m: p.start_x_m,
                y_m: p.start_y_m,
                heading_rad: 0.0,
            },
            target: None,
            checkpoint: (!p.state_file.is_empty()).then(|| std::path::PathBuf::from(&p.state_file)),
            saved: std::time::Instant::now(),
        };
        if let Some(path) = helm.checkpoint.as_deref()
            && let Some(c) = asv_runtime::checkpoint::load::<Checkpoint>(path)?
        {
            helm.vessel = c.vessel;
            helm.target = c.target;
            tracing::info!(
                "resumed from {}: at ({:.1}, {:.1}), waypoint {:?}",
                path.display(),
                helm.vessel.x_m,
                helm.vessel.y_m,
                helm.target
            );
        }
        Ok(helm)
    }

    /// Checkpoints the vessel and its waypoint: `now`, or when 200 ms have passed.
    fn keep(&mut self, now: bool) {
        if let Some(path) = &self.checkpoint
            && (now || self.saved.elapsed() >= std::time::Duration::from_millis(200))
        {
            save(
                path,
                &Checkpoint {
                    vessel: self.vessel,
                    target: self.target,
                },
            );
            self.saved = std::time::Instant::now();
        }
    }

    /// One clock tick of `dt` sim seconds towards the waypoint: the speed made good, and the
    /// waypoint when it was reached on this tick.
    fn step(&mut self, dt: f64, p: &WaypointFollowerParams) -> (f64, Option<(f64, f64)>) {
        let Some(t) = self.target else {
            return (0.0, None);
        };
        let (x0, y0) = (self.vessel.x_m, self.vessel.y_m);
        let arrived = self
            .vessel
            .advance(t, p.speed_mps, dt, p.arrival_tolerance_m);
        let speed = if dt > 0.0 {
            (self.vessel.x_m - x0).hypot(self.vessel.y_m - y0) / dt
        } else {
            0.0
        };
        if arrived {
            self.target = None;
            self.keep(true);
            return (speed, Some(t));
        }
        self.keep(false);
        (speed, None)
    }
}
