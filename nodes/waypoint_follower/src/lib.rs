//! `waypoint_follower`: moves the vessel towards its waypoint with a simple kinematic model.
//!
//! A pure core: the caller passes the time step; no clock, no I/O.

use asv_core::params::{InvalidParam, NodeParams, in_range, positive};
use serde::{Deserialize, Serialize};

/// Parameters of the `waypoint_follower` node.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct WaypointFollowerParams {
    /// Cruise speed over ground [m/s].
    pub speed_mps: f64,
    /// Distance at which a waypoint counts as reached \[m\].
    pub arrival_tolerance_m: f64,
    /// Where the vessel starts in the map frame \[m\] (default: the centre of cell (50, 50) of the
    /// 100 x 100 grid of 25 m cells, the authors' start).
    pub start_x_m: f64,
    pub start_y_m: f64,
    /// Where the map origin is on the Earth, for the vessel's satellite fix (`fix`).
    pub map_origin: asv_core::geo::MapOrigin,
    /// The standard deviation of the fix's position, east and north \[m\] (its covariance).
    pub fix_std_m: f64,
    /// Where the node checkpoints the vessel (pose and waypoint; on each waypoint, each arrival
    /// and every 0.2 s under way), so that a restarted follower goes on from there; empty: none.
    pub state_file: String,
    /// Before its first odometry the node waits (up to `start_wait_s`) until `/tf` has this many
    /// subscriptions, so that a recorder that hears the first odometry also hears its transform (a
    /// sample sent before a reader matched never reaches it); `asv launch`: its recorder's, 1.
    pub tf_subscribers: u32,
    /// ... at most this long \[wall s\].
    pub start_wait_s: f64,
}

impl Default for WaypointFollowerParams {
    fn default() -> Self {
        WaypointFollowerParams {
            speed_mps: 2.0,
            arrival_tolerance_m: 0.01,
            start_x_m: 1262.5,
            start_y_m: 1262.5,
            map_origin: asv_core::geo::MapOrigin::default(),
            fix_std_m: 0.5,
            state_file: String::new(),
            tf_subscribers: 0,
            start_wait_s: 20.0,
        }
    }
}

impl NodeParams for WaypointFollowerParams {
    const NODE: &'static str = "waypoint_follower";

    fn validate(&self) -> Result<(), InvalidParam> {
        positive("speed_mps", self.speed_mps)?;
        positive("arrival_tolerance_m", self.arrival_tolerance_m)?;
        positive("fix_std_m", self.fix_std_m)?;
        in_range("start_wait_s", self.start_wait_s, 0.0, 3600.0)?;
        self.map_origin.validate("map_origin")?;
        for (key, v) in [("start_x_m", self.start_x_m), ("start_y_m", self.start_y_m)] {
            if !v.is_finite() {
                return Err(InvalidParam::new(key, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }
}

/// The vessel's kinematic state in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Vessel {
    pub x_m: f64,
    pub y_m: f64,
    /// Heading, counter-clockwise from +x \[rad\].
    pub heading_rad: f64,
}

impl Vessel {
    /// Moves at `speed_mps` for `dt_s` straight towards (`x_m`, `y_m`), stopping on it; returns
    /// true once the vessel is within `tolerance_m` of it. Non-finite inputs leave it in place.
    pub fn advance(
        &mut self,
        target: (f64, f64),
        speed_mps: f64,
        dt_s: f64,
        tolerance_m: f64,
    ) -> bool {
        let (dx, dy) = (target.0 - self.x_m, target.1 - self.y_m);
        let dist = dx.hypot(dy);
        if !dist.is_finite() || !speed_mps.is_finite() || !dt_s.is_finite() {
            return false;
        }
        let step = (speed_mps * dt_s).max(0.0);
        if dist > 0.0 {
            self.heading_rad = dy.atan2(dx);
        }
        // Within reach of this step (give or take the tolerance): snap onto the waypoint.
        if step + tolerance_m >= dist {
            self.x_m = target.0;
            self.y_m = target.1;
            return true;
        }
        self.x_m += dx / dist * step;
        self.y_m += dy / dist * step;
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_parameter_file_gives_the_defaults() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../params/waypoint_follower.yaml");
        let p: WaypointFollowerParams = asv_runtime::params::load_file(&file).unwrap();
        assert_eq!(p, WaypointFollowerParams::default());
        let bad = WaypointFollowerParams {
            start_x_m: f64::NAN,
            ..p
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("start_x_m")
        );
    }

    #[test]
    fn reaches_the_waypoint_in_distance_over_speed() {
        let mut v = Vessel {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
        };
        let mut t: f64 = 0.0;
        while !v.advance((30.0, 40.0), 2.0, 0.5, 0.01) {
            t += 0.5;
            assert!(t < 100.0);
        }
        assert_eq!((v.x_m, v.y_m), (30.0, 40.0));
        assert!((t - 24.5).abs() < 1e-9, "{t}");
        assert!((v.heading_rad - (40.0f64).atan2(30.0)).abs() < 1e-12);
        assert!(!v.advance((f64::NAN, 0.0), 2.0, 0.5, 0.01));
        assert_eq!((v.x_m, v.y_m), (30.0, 40.0));
    }
}
