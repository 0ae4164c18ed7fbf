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
    let odom_pub = ctx.publisher(topics::ODOMETRY)?;
    let arrival_pub = ctx.publisher(topics::ARRIVAL)?;
    let tf_pub = ctx.publisher(topics::TF)?;
    let tf_static_pub = ctx.publisher(topics::TF_STATIC)?;
    let fix_pub = ctx.publisher(topics::FIX)?;
    // The odometry frame is the map frame here (no drift to correct): an identity transform.
    tf_static_pub.publish(TFMessage {
        transforms: vec![transform(
            header(Time::default()),
            ODOM_FRAME,
            Transform::default(),
        )],
    })?;
    let publish_odometry = |vessel: &Vessel,
                            stamp: Time,
                            speed: f64,
                            p: &WaypointFollowerParams|
     -> anyhow::Result<()> {
        let (odometry, tf) = odometry(vessel, stamp, speed);
        // The transform first: whoever reads the odometry can look the pose up in /tf.
        tf_pub.publish(tf)?;
        fix_pub.publish(fix(vessel, stamp, p))?;
        odom_pub.publish(odometry)?;
        Ok(())
    };
    let mut vessel = Vessel {
        x_m: p.start_x_m,
        y_m: p.start_y_m,
        heading_rad: 0.0,
    };
    let mut target: Option<(f64, f64)> = None;
    let checkpoint = (!p.state_file.is_empty()).then(|| std::path::PathBuf::from(&p.state_file));
    if let Some(path) = checkpoint.as_deref()
        && let Some(c) = asv_runtime::checkpoint::load::<Checkpoint>(path)?
    {
        vessel = c.vessel;
        target = c.target;
        tracing::info!(
            "resumed from {}: at ({:.1}, {:.1}), waypoint {:?}",
            path.display(),
            vessel.x_m,
            vessel.y_m,
            target
        );
    }
    let mut saved = std::time::Instant::now();
    let mut keep = |vessel: &Vessel, target: Option<(f64, f64)>, now: bool| {
        if let Some(path) = &checkpoint
            && (now || saved.elapsed() >= std::time::Duration::from_millis(200))
        {
            save(
                path,
                &Checkpoint {
                    vessel: *vessel,
                    target,
                },
            );
            saved = std::time::Instant::now();
        }
    };
    let mut last: Option<f64> = None;
    loop {
        tokio::select! {
            w = waypoints.next() => {
                let at = w.pose.position;
                if at.x.is_finite() && at.y.is_finite() {
                    target = Some((at.x, at.y));
                    keep(&vessel, target, true);
                } else {
                    tracing::warn!("ignored a non-finite waypoint ({}, {})", at.x, at.y);
                }
            }
            tick = clock.next() => {
                let now = tick.clock.as_secs_f64();
                let dt = last.map_or(0.0, |l| (now - l).max(0.0));
                last = Some(now);
                let p = ctx.params.get();
                let mut speed = 0.0;
                if let Some(t) = target {
                    let (x0, y0) = (vessel.x_m, vessel.y_m);
                    let arrived = vessel.advance(t, p.speed_mps, dt, p.arrival_tolerance_m);
                    if dt > 0.0 {
                        speed = (vessel.x_m - x0).hypot(vessel.y_m - y0) / dt;
                    }
                    if arrived {
                        target = None;
                        keep(&vessel, target, true);
                        let reached = PoseStamped {
                            header: header(tick.clock),
                            pose: Pose {
                                position: Point { x: t.0, y: t.1, z: 0.0 },
                                orientation: Quaternion::from_yaw(vessel.heading_rad),
                            },
                        };
                        // Odometry first, so the sensor has read the last cell before the planner hears.
                        publish_odometry(&vessel, tick.clock, speed, &p)?;
                        arrival_pub.publish(reached)?;
                        continue;
                    }
                }
                publish_odometry(&vessel, tick.clock, speed, &p)?;
                if target.is_some() {
                    keep(&vessel, target, false);
                }
            }
        }
    }
}
