//! What the planner node does when a segment does not complete. Over DDS a waypoint or a reading
//! can be lost for good: a reliable, volatile topic does not deliver what was written before a
//! reader matched (a node that started late, a discovery that took a while on a loaded
//! computer). Without a remedy the node would wait for that segment forever.
//!
//! The remedy, in order: send the waypoint again (a repeated waypoint changes nothing
//! downstream: the follower drives to it, the sensor reads the segment it had missed), backing
//! off; once the vessel is at its waypoint and the map has gone without the segment's readings
//! for `decide_after_s`, decide on the map as it is. Pure: the caller passes the time.

use crate::params::WatchdogParams;

/// The watchdog's answer for now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stall {
    /// Progress is recent enough: keep waiting.
    Wait,
    /// Send the waypoint under way again.
    Resend,
    /// Decide on the map as it is: the missing readings are not coming.
    Decide,
}

/// Time since the segment last made progress, in seconds of the caller's monotonic clock.
#[derive(Debug, Clone)]
pub struct Watchdog {
    last_progress: f64,
    resends: u32,
}

impl Watchdog {
    /// A segment that starts (or made progress) at `now`.
    pub fn new(now: f64) -> Self {
        Watchdog {
            last_progress: now,
            resends: 0,
        }
    }

    /// The vessel moved or arrived, or the map took new readings.
    pub fn progress(&mut self, now: f64) {
        *self = Watchdog::new(now);
    }

    /// Seconds since the last progress.
    pub fn idle_s(&self, now: f64) -> f64 {
        now - self.last_progress
    }

    /// What to do at `now`; `arrived`: the vessel is at its waypoint and only readings are
    /// missing. Resends come at `resend_after_s`, twice that, four times, ... after the last
    /// progress.
    pub fn check(&mut self, p: &WatchdogParams, now: f64, arrived: bool) -> Stall {
        let idle = self.idle_s(now);
        if arrived && idle >= p.decide_after_s {
            return Stall::Decide;
        }
        let next = p.resend_after_s * 2f64.powi(self.resends.min(30) as i32);
        if idle >= next {
            self.resends += 1;
            return Stall::Resend;
        }
        Stall::Wait
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> WatchdogParams {
        WatchdogParams {
            resend_after_s: 2.0,
            decide_after_s: 10.0,
            navigation_map_s: 0.0,
            ..WatchdogParams::default()
        }
    }

    /// The answers of `check` every 0.5 s from `from` to `to` (exclusive), with their times.
    fn run(w: &mut Watchdog, from: f64, to: f64, arrived: bool) -> Vec<(f64, Stall)> {
        let mut out = Vec::new();
        let mut t = from;
        while t < to {
            let s = w.check(&params(), t, arrived);
            if s != Stall::Wait {
                out.push((t, s));
            }
            t += 0.5;
        }
        out
    }

    #[test]
    fn a_vessel_that_does_not_move_gets_its_waypoint_again_backing_off() {
        let mut w = Watchdog::new(0.0);
        let answers = run(&mut w, 0.0, 20.0, false);
        assert_eq!(
            answers,
            vec![
                (2.0, Stall::Resend),
                (4.0, Stall::Resend),
                (8.0, Stall::Resend),
                (16.0, Stall::Resend)
            ]
        );
    }

    #[test]
    fn progress_resets_the_clock_and_the_back_off() {
        let mut w = Watchdog::new(0.0);
        assert_eq!(w.check(&params(), 2.0, false), Stall::Resend);
        assert_eq!(w.check(&params(), 3.0, false), Stall::Wait);
        w.progress(3.0);
        assert_eq!(w.check(&params(), 4.5, false), Stall::Wait);
        assert_eq!(w.check(&params(), 5.0, false), Stall::Resend);
    }

    #[test]
    fn an_arrived_vessel_decides_on_the_map_after_resending() {
        let mut w = Watchdog::new(0.0);
        let answers = run(&mut w, 0.0, 10.5, true);
        assert_eq!(
            answers,
            vec![
                (2.0, Stall::Resend),
                (4.0, Stall::Resend),
                (8.0, Stall::Resend),
                (10.0, Stall::Decide)
            ]
        );
    }

    #[test]
    fn a_vessel_under_way_never_decides() {
        let mut w = Watchdog::new(0.0);
        assert!(
            run(&mut w, 0.0, 100.0, false)
                .iter()
                .all(|(_, s)| *s == Stall::Resend)
        );
    }
}
