//! What the launch's monitor makes of the mission's messages: the observed cells, the latest map
//! against the ground truth (the metrics of `asv mission`, from `asv_core::metrics`), the path,
//! the decisions and the stage latencies. Fed message by message with the wall-clock instant of
//! arrival; no DDS here, so it is unit-tested with scripted messages.

use anyhow::{Result, bail};
use asv_core::grid::{GridError, GridFrame};
use asv_core::metrics;
use asv_mission::summary::{Latencies, Percentiles, PlannerSpan, StatusRecord};
use asv_msgs::geometry_msgs::PoseStamped;
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::{MissionStatus, Observation};
use std::collections::BTreeMap;
use std::time::Instant;

/// What the monitor saw of a mission.
pub struct Watch {
    /// The ground truth, once someone publishes it.
    pub truth: Option<Vec<f32>>,
    pub frame: GridFrame,
    pub observed: Vec<bool>,
    observations: u64,
    /// The mean of the estimator's first map (no observations): the nRMSE's normaliser.
    prior: Option<Vec<f32>>,
    pub mean: Vec<f32>,
    /// Readings in the latest map.
    pub map_count: u64,
    /// Sum of each layer of the latest map (a fingerprint peers can check).
    pub map_sums: BTreeMap<String, f64>,
    pub decisions: Vec<StatusRecord>,
    pub history: Vec<PlannerSpan>,
    pub path: Vec<(usize, usize)>,
    model_ms: Vec<f64>,
    obs_to_map_ms: Vec<f64>,
    map_to_waypoint_ms: Vec<f64>,
    obs_to_waypoint_ms: Vec<f64>,
    /// The last observation's arrival; the map that completed a segment, and that segment's
    /// last observation (for the waypoint that follows).
    last_obs: Option<Instant>,
    last_map: Option<Instant>,
    segment_done: Option<Instant>,
    pub finished: Option<MissionStatus>,
}

impl Watch {
    /// A mission on `frame` whose vessel starts at `start`.
    pub fn new(frame: GridFrame, start: (usize, usize)) -> Self {
        let n = frame.size;
        Watch {
            truth: None,
            frame,
            observed: vec![false; n * n],
            observations: 0,
            prior: None,
            mean: vec![0.0; n * n],
            map_count: 0,
            map_sums: BTreeMap::new(),
            decisions: Vec::new(),
            history: Vec::new(),
            path: vec![start],
            model_ms: Vec::new(),
            obs_to_map_ms: Vec::new(),
            map_to_waypoint_ms: Vec::new(),
            obs_to_waypoint_ms: Vec::new(),
            last_obs: None,
            last_map: None,
            segment_done: None,
            finished: None,
        }
    }

    /// Takes a ground truth, which must lie on the run's grid.
    pub fn take_truth(&mut self, map: &GridMap) -> Result<()> {
        let frame = GridFrame::of(map)?;
        if frame != self.frame {
            bail!(
                "the ground truth's grid ({} cells of {} m) is not the run's ({} cells of {} m)",
                frame.size,
                frame.resolution,
                self.frame.size,
                self.frame.resolution
            );
        }
        self.truth = Some(frame.layer(map, "ground_truth")?);
        Ok(())
    }

    pub fn observation(&mut self, o: &Observation, now: Instant) {
        if let Some((r, c)) = self.frame.cell(o.position.x, o.position.y) {
            self.observed[r * self.frame.size + c] = true;
        }
        self.observations += 1;
        self.last_obs = Some(now);
    }

    /// Takes a map; the first must hold no readings (the nRMSE's normaliser: an error of the
    /// run). A map that holds every reading seen so far completes a segment:
    /// observation-to-map latency. A map that does not fit the run's grid (a stranger's, a
    /// broken one) is refused, the inner error, and changes nothing.
    pub fn map(&mut self, m: &GridMap, now: Instant) -> Result<Result<(), GridError>> {
        let fitted = GridFrame::of(m).and_then(|frame| {
            if frame != self.frame {
                return Err(GridError::OtherGrid {
                    size: frame.size,
                    resolution: frame.resolution,
                });
            }
            Ok((frame.readings(m)?, frame.layer(m, "mean")?))
        });
        let (count, mean) = match fitted {
            Ok(fitted) => fitted,
            Err(e) => return Ok(Err(e)),
        };
        self.mean = mean;
        self.map_count = count;
        self.map_sums = m
            .layers
            .iter()
            .zip(&m.data)
            .map(|(l, d)| (l.clone(), d.data.iter().map(|v| f64::from(*v)).sum::<f64>()))
            .collect();
        if self.prior.is_none() {
            if count != 0 {
                bail!(
                    "the monitor missed the field estimator's prior map (first map seen has {count} observations)"
                );
            }
            self.prior = Some(self.mean.clone());
        }
        if count == self.observations && count > 0 {
            if let Some(t) = self.last_obs {
                self.obs_to_map_ms.push(ms(now, t));
            }
            self.segment_done = self.last_obs;
            self.last_map = Some(now);
        }
        Ok(Ok(()))
    }

    pub fn model_ms(&mut self, ms: f64) {
        self.model_ms.push(ms);
    }

    /// A waypoint: the next point of the path (one sent again, by the planner's watchdog, is
    /// the same point), and the latencies from the segment's end to it.
    pub fn waypoint(&mut self, p: &PoseStamped, now: Instant) {
        if let Some(c) = self
            .frame
            .cell(p.pose.position.x, p.pose.position.y)
            .filter(|c| self.path.last() != Some(c))
        {
            self.path.push(c);
        }
        if let Some(t) = self.segment_done.take() {
            self.obs_to_waypoint_ms.push(ms(now, t));
        }
        if let Some(t) = self.last_map.take() {
            self.map_to_waypoint_ms.push(ms(now, t));
        }
    }

    pub fn status(&mut self, s: MissionStatus) {
        if self.history.last().map(|h| h.planner.as_str()) != Some(s.active_planner.as_str()) {
            self.history.push(PlannerSpan {
                step: s.step,
                planner: s.active_planner.clone(),
            });
        }
        self.decisions.push(StatusRecord {
            step: s.step,
            planner: s.active_planner.clone(),
            model: s.active_model.clone(),
            observations: s.observation_count,
            distance_m: s.distance_travelled_m,
            finished: s.finished,
        });
        if s.finished {
            self.finished = Some(s);
        }
    }

    /// The final status has come and the latest map holds every reading it counts.
    pub fn done(&self) -> bool {
        self.finished
            .as_ref()
            .is_some_and(|done| self.map_count >= done.observation_count)
    }

    /// (RMSE, nRMSE) of the latest map over the cells not observed, the nRMSE normalised by the
    /// prior map's RMSE (as `asv mission` does); None without a ground truth or a prior.
    pub fn nrmse(&self) -> Option<(f64, f64)> {
        let (truth, prior) = (self.truth.as_ref()?, self.prior.as_ref()?);
        let rmse = metrics::rmse_unobserved(truth, &self.mean, &self.observed);
        Some((rmse, rmse / metrics::nrmse_normaliser(truth, prior)))
    }

    /// IoU of the latest map against the ground truth (NaN without one).
    pub fn iou(&self) -> f64 {
        self.truth
            .as_ref()
            .map_or(f64::NAN, |t| metrics::iou(t, &self.mean))
    }

    /// The progress bar's message.
    pub fn progress(&self) -> String {
        match self.nrmse() {
            Some((_, nrmse)) => format!("{} observations, nRMSE {nrmse:.3}", self.map_count),
            None => format!("{} observations", self.map_count),
        }
    }

    /// The stage latencies of the mission.
    pub fn latencies(&self) -> Latencies {
        Latencies {
            model: Percentiles::of(&self.model_ms),
            observation_to_map: Percentiles::of(&self.obs_to_map_ms),
            map_to_waypoint: Percentiles::of(&self.map_to_waypoint_ms),
            observation_to_waypoint: Percentiles::of(&self.obs_to_waypoint_ms),
        }
    }

    /// The observed cells as (row, column).
    pub fn observed_cells(&self) -> Vec<(usize, usize)> {
        let n = self.frame.size;
        (0..n * n)
            .filter(|&i| self.observed[i])
            .map(|i| (i / n, i % n))
            .collect()
    }
}

fn ms(now: Instant, then: Instant) -> f64 {
    now.saturating_duration_since(then).as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;
    use asv_msgs::builtin_interfaces::Time;
    use std::time::Duration;

    fn frame() -> GridFrame {
        GridFrame {
            size: 4,
            resolution: 10.0,
        }
    }

    /// A map of `mean` with `readings` observations in cell 0.
    fn map(mean: f32, readings: f32) -> GridMap {
        let f = frame();
        let n = f.size * f.size;
        let mut counts = vec![0.0; n];
        counts[0] = readings;
        let layers: [(&str, &[f32]); 3] = [
            ("mean", &vec![mean; n]),
            (asv_core::grid::OBSERVATIONS, &counts),
            (asv_core::grid::REJECTED, &vec![0.0; n]),
        ];
        f.to_grid_map(Time::default(), &layers)
    }

    fn at(cell: (usize, usize)) -> PoseStamped {
        let (x, y) = frame().centre(cell);
        let mut p = PoseStamped::default();
        p.pose.position.x = x;
        p.pose.position.y = y;
        p
    }

    fn observation(cell: (usize, usize)) -> Observation {
        let (x, y) = frame().centre(cell);
        let mut o = Observation::default();
        o.position.x = x;
        o.position.y = y;
        o
    }

    #[test]
    fn a_mission_is_measured_as_asv_mission_measures_it() {
        let t0 = Instant::now();
        let later = |ms: u64| t0 + Duration::from_millis(ms);
        let mut w = Watch::new(frame(), (0, 0));
        let truth = vec![0.5f32; 16];
        w.take_truth(&frame().to_grid_map(Time::default(), &[("ground_truth", &truth)]))
            .unwrap();
        w.map(&map(0.0, 0.0), later(0)).unwrap().unwrap();
        w.waypoint(&at((0, 1)), later(5));
        w.observation(&observation((0, 1)), later(10));
        // A map that does not hold the reading yet completes nothing.
        w.map(&map(0.1, 0.0), later(20)).unwrap().unwrap();
        w.map(&map(0.4, 1.0), later(40)).unwrap().unwrap();
        // The same waypoint sent again: one point of the path, timed from the segment's end.
        w.waypoint(&at((0, 1)), later(45));
        assert_eq!(w.path, vec![(0, 0), (0, 1)], "a resend is one point");
        // The next waypoint before the next segment's map: a new point, not timed again.
        w.waypoint(&at((1, 1)), later(50));
        assert_eq!(w.path, vec![(0, 0), (0, 1), (1, 1)]);
        let l = w.latencies();
        assert_eq!(l.observation_to_map.p50, Some(30.0));
        assert_eq!(l.observation_to_waypoint.p50, Some(35.0));
        assert_eq!(l.map_to_waypoint.p50, Some(5.0));
        assert_eq!(l.map_to_waypoint.n, 1);
        // nRMSE over the 15 cells not observed, against the prior map's RMSE (0.5 everywhere).
        let (rmse, nrmse) = w.nrmse().unwrap();
        assert!(
            (rmse - 0.1).abs() < 1e-6 && (nrmse - 0.2).abs() < 1e-6,
            "{rmse} {nrmse}"
        );
        assert_eq!(w.iou(), 1.0);
        assert_eq!(w.observed_cells(), vec![(0, 1)]);
        assert!(!w.done());
        w.status(MissionStatus {
            step: 1,
            active_planner: "mcts".into(),
            observation_count: 1,
            finished: true,
            ..MissionStatus::default()
        });
        assert!(w.done());
        assert_eq!(w.history.len(), 1);
    }

    #[test]
    fn a_first_map_with_readings_or_a_truth_on_another_grid_is_refused() {
        let mut w = Watch::new(frame(), (0, 0));
        let err = w
            .map(&map(0.0, 3.0), Instant::now())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("missed the field estimator's prior map"),
            "{err}"
        );
        let other = GridFrame {
            size: 5,
            resolution: 10.0,
        };
        let t = other.to_grid_map(Time::default(), &[("ground_truth", &[0.0; 25])]);
        let err = w.take_truth(&t).unwrap_err().to_string();
        assert!(err.contains("is not the run's"), "{err}");
        assert!(w.nrmse().is_none() && w.iou().is_nan());
    }

    #[test]
    fn a_map_that_does_not_fit_the_run_s_grid_is_refused_and_changes_nothing() {
        let mut w = Watch::new(frame(), (0, 0));
        w.map(&map(0.25, 0.0), Instant::now()).unwrap().unwrap();
        let mut short = map(0.9, 7.0);
        short.data[0].data.truncate(3);
        let mut no_mean = map(0.9, 7.0);
        no_mean.layers[0] = "average".into();
        let other = GridFrame {
            size: 5,
            resolution: 10.0,
        }
        .to_grid_map(Time::default(), &[("mean", &[0.9; 25])]);
        let mut zero = map(0.9, 7.0);
        zero.info.resolution = 0.0;
        for (what, m, says) in [
            ("a short layer", short, "has 3 values, expected 16"),
            ("no mean", no_mean, "no layer `mean`"),
            ("another grid", other, "on another grid (5 cells of 10 m)"),
            ("zero resolution", zero, "positive resolution"),
        ] {
            let err = w.map(&m, Instant::now()).unwrap().unwrap_err().to_string();
            assert!(err.contains(says), "{what}: {err}");
        }
        assert_eq!(w.mean, vec![0.25; 16], "the last good map's mean");
        assert_eq!(w.map_count, 0);
    }
}
