//! Which cells the vessel has read, from its waypoints and its odometry: the sensor node reads
//! each sample of a straight segment ([`Sampling`]) as the vessel passes the point where it is
//! taken, in the same order as the in-process mission, so both read the same noise stream.
//! Pure: positions in, cells out.

use asv_core::Cell;
use asv_core::grid::GridFrame;
use asv_core::track::{Sampling, for_each_sample};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Slack on the along-track distance at which a cell counts as passed \[m\].
const SLACK_M: f64 = 1e-6;

/// The segment being driven and the cells of it not read yet.
#[derive(Debug, Clone)]
pub struct Survey {
    frame: GridFrame,
    sampling: Sampling,
    /// The cell the current segment starts from (the last waypoint, or the start).
    anchor: Option<Cell>,
    /// A waypoint received before the first position.
    waiting: VecDeque<Cell>,
    from_xy: (f64, f64),
    direction: (f64, f64),
    /// Cells still to read, with the along-track distance of their centre \[m\].
    pending: VecDeque<(Cell, f64)>,
}

/// What a [`Survey`] knows, for a checkpoint: a restarted sensor resumes the segment under way.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurveyState {
    anchor: Option<Cell>,
    waiting: Vec<Cell>,
    from_xy: (f64, f64),
    direction: (f64, f64),
    pending: Vec<(Cell, f64)>,
}

impl Survey {
    /// What the survey knows now.
    pub fn state(&self) -> SurveyState {
        SurveyState {
            anchor: self.anchor,
            waiting: self.waiting.iter().copied().collect(),
            from_xy: self.from_xy,
            direction: self.direction,
            pending: self.pending.iter().copied().collect(),
        }
    }

    /// The survey of `state`, on `frame` with `sampling`.
    pub fn resume(frame: GridFrame, sampling: Sampling, state: SurveyState) -> Self {
        Survey {
            frame,
            sampling,
            anchor: state.anchor,
            waiting: state.waiting.into(),
            from_xy: state.from_xy,
            direction: state.direction,
            pending: state.pending.into(),
        }
    }

    pub fn new(frame: GridFrame, sampling: Sampling) -> Self {
        Survey {
            frame,
            sampling,
            anchor: None,
            waiting: VecDeque::new(),
            from_xy: (0.0, 0.0),
            direction: (0.0, 0.0),
            pending: VecDeque::new(),
        }
    }

    /// A new waypoint: the rest of the current segment counts as crossed (the vessel turned
    /// early), then the segment to `target` begins. Returns the cells read now.
    pub fn on_waypoint(&mut self, target: Cell) -> Vec<Cell> {
        if self.anchor.is_none() {
            self.waiting.push_back(target);
            return Vec::new();
        }
        // The waypoint being driven to, sent again (a restarted planner does): nothing changes.
        if self.anchor == Some(target) {
            return Vec::new();
        }
        let mut read: Vec<Cell> = self.pending.drain(..).map(|(c, _)| c).collect();
        self.begin(target);
        read.extend(self.take_passed(None));
        read
    }

    /// The vessel is at (x, y) \[m\]; returns the cells it has passed since the last call. The first
    /// position anchors the survey (the start cell is not read, as in the mission semantics).
    pub fn on_position(&mut self, x: f64, y: f64) -> Vec<Cell> {
        if self.anchor.is_none() {
            let Some(cell) = self.frame.cell(x, y) else {
                return Vec::new();
            };
            self.anchor = Some(cell);
            let mut read = Vec::new();
            while let Some(t) = self.waiting.pop_front() {
                read.extend(self.pending.drain(..).map(|(c, _)| c));
                self.begin(t);
            }
            read.extend(self.take_passed(Some((x, y))));
            return read;
        }
        self.take_passed(Some((x, y)))
    }

    /// Cells of the current segment not read yet.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    fn begin(&mut self, target: Cell) {
        let Some(from) = self.anchor else { return };
        let (fx, fy) = self.frame.centre(from);
        let (tx, ty) = self.frame.centre(target);
        let len = (tx - fx).hypot(ty - fy);
        self.from_xy = (fx, fy);
        self.direction = if len > 0.0 {
            ((tx - fx) / len, (ty - fy) / len)
        } else {
            (0.0, 0.0)
        };
        let mut pending = VecDeque::new();
        for_each_sample(from, target, self.sampling, |c, t| {
            pending.push_back((c, t * len))
        });
        self.pending = pending;
        self.anchor = Some(target);
    }

    fn along(&self, (x, y): (f64, f64)) -> f64 {
        (x - self.from_xy.0) * self.direction.0 + (y - self.from_xy.1) * self.direction.1
    }

    fn take_passed(&mut self, at: Option<(f64, f64)>) -> Vec<Cell> {
        let Some(at) = at else { return Vec::new() };
        if !(at.0.is_finite() && at.1.is_finite()) {
            return Vec::new();
        }
        let s = self.along(at);
        let mut read = Vec::new();
        while let Some(&(cell, s_cell)) = self.pending.front() {
            if s_cell > s + SLACK_M {
                break;
            }
            read.push(cell);
            self.pending.pop_front();
        }
        read
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use asv_core::cells_crossed;

    const F: GridFrame = GridFrame {
        size: 100,
        resolution: 25.0,
    };

    #[test]
    fn a_resumed_survey_reads_the_rest_of_its_segment() {
        let mut s = Survey::new(F, Sampling::CellsTouched);
        let start = F.centre((50, 50));
        s.on_position(start.0, start.1);
        s.on_waypoint((50, 60));
        let half = F.centre((50, 55));
        let first = s.on_position(half.0, half.1);
        let mut resumed = Survey::resume(F, Sampling::CellsTouched, s.state());
        let end = F.centre((50, 60));
        let rest = resumed.on_position(end.0, end.1);
        assert_eq!(rest, s.on_position(end.0, end.1));
        assert_eq!(first.len() + rest.len(), 10, "{first:?} {rest:?}");
        // The waypoint sent again changes nothing in the resumed survey either.
        assert!(resumed.on_waypoint((50, 60)).is_empty());
    }

    #[test]
    fn cells_are_read_in_segment_order_as_the_vessel_passes_them() {
        let mut s = Survey::new(F, Sampling::CellsTouched);
        let start = F.centre((50, 50));
        assert!(s.on_position(start.0, start.1).is_empty());
        assert!(s.on_waypoint((50, 50 + 10)).is_empty());
        // Halfway: cells 51..=55 passed (their centres are at 25, 50, ..., 125 m).
        let read = s.on_position(start.0 + 125.0, start.1);
        assert_eq!(read, (51..=55).map(|c| (50, c)).collect::<Vec<_>>());
        let end = F.centre((50, 60));
        let read = s.on_position(end.0, end.1);
        assert_eq!(read, (56..=60).map(|c| (50, c)).collect::<Vec<_>>());
        assert_eq!(s.pending(), 0);
    }

    #[test]
    fn any_split_of_a_segment_reads_what_the_mission_reads() {
        for (from, to) in [((50, 50), (57, 41)), ((10, 3), (10, 3)), ((0, 0), (99, 98))] {
            let mut s = Survey::new(F, Sampling::CellsTouched);
            let a = F.centre(from);
            s.on_position(a.0, a.1);
            let mut read = s.on_waypoint(to);
            let b = F.centre(to);
            for k in 1..=37 {
                let t = f64::from(k) / 37.0;
                read.extend(s.on_position(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
            }
            assert_eq!(read, cells_crossed(from, to), "{from:?} -> {to:?}");
            for sampling in [Sampling::TrackLength, Sampling::LongerAxis] {
                let mut s = Survey::new(F, sampling);
                s.on_position(a.0, a.1);
                let mut read = s.on_waypoint(to);
                for k in 1..=37 {
                    let t = f64::from(k) / 37.0;
                    read.extend(s.on_position(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
                }
                assert_eq!(
                    read,
                    sampling.cells(from, to),
                    "{sampling:?} {from:?} -> {to:?}"
                );
            }
        }
    }

    #[test]
    fn an_early_turn_and_a_waypoint_before_the_first_position_lose_nothing() {
        let mut s = Survey::new(F, Sampling::CellsTouched);
        assert!(s.on_waypoint((50, 53)).is_empty());
        let a = F.centre((50, 50));
        assert!(s.on_position(a.0, a.1).is_empty());
        let mut read = s.on_waypoint((53, 53));
        read.extend(s.on_position(F.centre((53, 53)).0, F.centre((53, 53)).1));
        let mut want = cells_crossed((50, 50), (50, 53));
        want.extend(cells_crossed((50, 53), (53, 53)));
        assert_eq!(read, want);
        assert!(s.on_position(f64::NAN, 0.0).is_empty());
    }

    #[test]
    fn a_repeated_waypoint_changes_nothing() {
        let mut s = Survey::new(F, Sampling::CellsTouched);
        let a = F.centre((50, 50));
        s.on_position(a.0, a.1);
        s.on_waypoint((50, 56));
        let mut read = s.on_position(a.0 + 60.0, a.1);
        assert!(s.on_waypoint((50, 56)).is_empty());
        read.extend(s.on_position(F.centre((50, 56)).0, a.1));
        assert_eq!(read, cells_crossed((50, 50), (50, 56)));
    }
}
