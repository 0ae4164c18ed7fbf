//! When the planner node may decide: the vessel has reached its last waypoint and the map holds
//! every reading of that segment (the in-process mission decides on exactly that map, so the
//! node must too, whatever the latencies). The node feeds the gate what DDS brings (maps'
//! reading counts, arrivals, odometry, the time) and asks it [`DecisionGate::ready`]; a segment
//! that stalls is the [`Watchdog`]'s, whose answers the gate turns into what to do. Pure: the
//! caller passes positions and its monotonic clock; unit-tested with scripted events.

use crate::Cell;
use crate::params::WatchdogParams;
use crate::watchdog::{Stall, Watchdog};
use asv_core::grid::GridFrame;

/// How close to a cell's centre the odometry must be to count as an arrival \[m\].
pub const AT_CENTRE_M: f64 = 0.01;

/// What the node should do after a [`DecisionGate::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// Nothing: keep waiting.
    Wait,
    /// Send `waypoint` again: no progress for `idle_s` while waiting for the arrival
    /// (`arrived == false`) or for the map's readings.
    Resend {
        waypoint: Cell,
        idle_s: f64,
        arrived: bool,
    },
    /// The vessel is at its waypoint but the map still lacks readings after `idle_s`: they were
    /// lost; the gate now expects only the `have` readings the map holds, so it is ready.
    GiveUpReadings {
        have: u64,
        expected: u64,
        idle_s: f64,
    },
}

/// The decision gate of one mission.
#[derive(Debug, Clone)]
pub struct DecisionGate {
    frame: GridFrame,
    /// The waypoint the vessel drives to; `None` once it is there.
    target: Option<Cell>,
    /// The last waypoint sent (what a resend repeats once the vessel has arrived).
    last: Option<Cell>,
    /// Readings the map must hold before the next decision.
    expected: u64,
    /// Readings the latest map holds.
    have: u64,
    watchdog: Watchdog,
}

impl DecisionGate {
    /// A mission on `frame` at `now`, `expected` readings taken so far, driving to `target`
    /// (`None`: the vessel is where the next decision starts).
    pub fn new(frame: GridFrame, target: Option<Cell>, expected: u64, now: f64) -> Self {
        DecisionGate {
            frame,
            target,
            last: target,
            expected,
            have: 0,
            watchdog: Watchdog::new(now),
        }
    }

    /// True when the vessel is at its waypoint and the map holds the segment's readings.
    pub fn ready(&self) -> bool {
        self.target.is_none() && self.have >= self.expected
    }

    pub fn target(&self) -> Option<Cell> {
        self.target
    }

    /// Readings the map must hold before the next decision.
    pub fn expected(&self) -> u64 {
        self.expected
    }

    /// A map on the mission's grid holding `readings`.
    pub fn map(&mut self, readings: u64, now: f64) {
        if readings > self.have {
            self.watchdog.progress(now);
        }
        self.have = readings;
    }

    /// The follower says the vessel arrived at (x, y).
    pub fn arrival(&mut self, x: f64, y: f64, now: f64) {
        if self.target.is_some() && self.frame.cell(x, y) == self.target {
            self.target = None;
            self.watchdog.progress(now);
        }
    }

    /// The vessel is at (x, y) moving at `speed` [m/s]: at its waypoint's centre it has arrived
    /// (an arrival message missed across a restart shows here); moving, it makes progress.
    pub fn odometry(&mut self, x: f64, y: f64, speed: f64, now: f64) {
        let Some(t) = self.target else { return };
        if self.at(t, x, y) {
            self.target = None;
            self.watchdog.progress(now);
        } else if speed.abs() > 0.0 {
            self.watchdog.progress(now);
        }
    }

    /// Within [`AT_CENTRE_M`] of the centre of `cell`.
    pub fn at(&self, cell: Cell, x: f64, y: f64) -> bool {
        let (cx, cy) = self.frame.centre(cell);
        (cx - x).hypot(cy - y) < AT_CENTRE_M
    }

    /// The watchdog's turn, at `now`.
    pub fn check(&mut self, p: &WatchdogParams, now: f64) -> Check {
        let arrived = self.target.is_none();
        match self.watchdog.check(p, now, arrived) {
            Stall::Wait => Check::Wait,
            Stall::Resend => match self.target.or(self.last) {
                Some(waypoint) => Check::Resend {
                    waypoint,
                    idle_s: self.watchdog.idle_s(now),
                    arrived,
                },
                None => Check::Wait,
            },
            Stall::Decide => {
                let given_up = Check::GiveUpReadings {
                    have: self.have,
                    expected: self.expected,
                    idle_s: self.watchdog.idle_s(now),
                };
                self.expected = self.have;
                given_up
            }
        }
    }

    /// A decision sent the vessel to `waypoint`, along which the sensor takes `readings`.
    pub fn sent(&mut self, waypoint: Cell, readings: u64, now: f64) {
        self.expected += readings;
        self.target = Some(waypoint);
        self.last = Some(waypoint);
        self.watchdog.progress(now);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: GridFrame = GridFrame {
        size: 10,
        resolution: 25.0,
    };

    fn params() -> WatchdogParams {
        WatchdogParams {
            resend_after_s: 2.0,
            decide_after_s: 10.0,
            navigation_map_s: 0.0,
            ..WatchdogParams::default()
        }
    }

    /// The gate after the first decision: from (0, 0) to (0, 3), three readings on the way.
    fn under_way() -> DecisionGate {
        let mut g = DecisionGate::new(FRAME, None, 0, 0.0);
        assert!(g.ready(), "a new mission at its start decides at once");
        g.sent((0, 3), 3, 0.0);
        g
    }

    #[test]
    fn it_decides_only_once_the_vessel_is_there_and_the_map_holds_the_segment() {
        // The arrival first, the readings after.
        let mut g = under_way();
        g.map(2, 0.5);
        let (x, y) = FRAME.centre((0, 3));
        g.arrival(x, y, 1.0);
        assert!(!g.ready(), "a map short of a reading");
        g.map(3, 1.2);
        assert!(g.ready());
        // The readings first, the arrival after.
        let mut g = under_way();
        g.map(3, 0.5);
        assert!(!g.ready(), "the vessel is still under way");
        g.arrival(x, y, 1.0);
        assert!(g.ready());
        // An arrival elsewhere is not this one.
        let mut g = under_way();
        g.map(3, 0.5);
        let (ox, oy) = FRAME.centre((0, 2));
        g.arrival(ox, oy, 1.0);
        assert!(!g.ready() && g.target() == Some((0, 3)));
    }

    #[test]
    fn odometry_at_the_waypoint_counts_as_an_arrival_and_motion_as_progress() {
        let mut g = under_way();
        g.map(3, 0.1);
        let (x, y) = FRAME.centre((0, 3));
        g.odometry(x + 0.5, y, 1.0, 1.0);
        assert!(!g.ready(), "half a metre short is not there");
        // Moving resets the watchdog: no resend 2 s after the start.
        assert_eq!(g.check(&params(), 2.5), Check::Wait);
        g.odometry(x, y + 0.005, 0.0, 3.0);
        assert!(g.ready());
    }

    #[test]
    fn a_stalled_segment_gets_its_waypoint_again_and_lost_readings_are_given_up() {
        let mut g = under_way();
        // Nothing moves: the waypoint goes out again at 2 s.
        assert_eq!(
            g.check(&params(), 2.0),
            Check::Resend {
                waypoint: (0, 3),
                idle_s: 2.0,
                arrived: false
            }
        );
        // The vessel arrives with one reading lost: the last waypoint is resent (the sensor may
        // not have had it), then the gate gives the reading up and decides.
        let (x, y) = FRAME.centre((0, 3));
        g.map(2, 3.0);
        g.arrival(x, y, 3.0);
        assert!(!g.ready());
        assert!(matches!(
            g.check(&params(), 5.0),
            Check::Resend {
                waypoint: (0, 3),
                arrived: true,
                ..
            }
        ));
        assert!(matches!(g.check(&params(), 12.9), Check::Resend { .. }));
        assert_eq!(
            g.check(&params(), 13.0),
            Check::GiveUpReadings {
                have: 2,
                expected: 3,
                idle_s: 10.0
            }
        );
        assert!(g.ready() && g.expected() == 2);
        // The next segment counts from what the map holds.
        g.sent((3, 3), 3, 13.5);
        g.map(5, 14.0);
        let (x, y) = FRAME.centre((3, 3));
        g.arrival(x, y, 14.5);
        assert!(g.ready());
    }

    #[test]
    fn a_resumed_mission_waits_for_its_waypoint_and_its_readings() {
        // A restarted planner: 7 readings taken, the vessel on its way to (4, 4).
        let mut g = DecisionGate::new(FRAME, Some((4, 4)), 7, 0.0);
        g.map(7, 0.1);
        assert!(!g.ready());
        let (x, y) = FRAME.centre((4, 4));
        g.odometry(x, y, 0.0, 0.2);
        assert!(g.ready());
        // Nothing to resend before any waypoint.
        let mut fresh = DecisionGate::new(FRAME, None, 0, 0.0);
        assert_eq!(fresh.check(&params(), 2.0), Check::Wait);
    }
}
