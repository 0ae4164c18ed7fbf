//! What a mission run through the node set reports (`asv launch` writes it to summary.json): the
//! same metrics as the in-process episode ([`crate::episode`]), the statuses and planners the
//! planner node published, the nodes respawned, the latencies and the bag. Plain data that serde
//! writes and reads, so a test or a script reads it back typed.

use field_estimator::ModelKind;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

/// serde_json writes a number that is not finite as `null`: such a metric reads back as NaN.
fn null_is_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`null_is_nan`] for every value of a map.
fn nulls_are_nan<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
    Ok(BTreeMap::<String, Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

/// Percentiles of a latency \[ms\] (`None` when nothing was measured).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Percentiles {
    pub n: usize,
    pub p50: Option<f64>,
    pub p90: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

impl Percentiles {
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| (!v.is_empty()).then(|| v[((v.len() - 1) as f64 * q).round() as usize]);
        Percentiles {
            n: v.len(),
            p50: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            max: at(1.0),
        }
    }
}

/// The latencies of a launch's mission.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Latencies {
    /// The estimator's time per map (MapInfo's `model_ms`).
    pub model: Percentiles,
    /// The last reading of a segment to the map that holds it.
    pub observation_to_map: Percentiles,
    /// That map to the next waypoint.
    pub map_to_waypoint: Percentiles,
    /// The last reading of a segment to the next waypoint.
    pub observation_to_waypoint: Percentiles,
}

/// One mission status as the monitor saw it.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct StatusRecord {
    pub step: u32,
    pub planner: String,
    pub model: String,
    pub observations: u64,
    #[serde(deserialize_with = "null_is_nan")]
    pub distance_m: f64,
    pub finished: bool,
}

/// From `step` on, the planner was `planner`.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct PlannerSpan {
    pub step: u32,
    pub planner: String,
}

/// A node that exited and was started again (`--respawn`).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Respawn {
    pub node: String,
    pub exit: String,
}

/// The bag of the run: where, and how many messages of each topic.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct BagSummary {
    pub dir: String,
    pub messages: BTreeMap<String, u64>,
    /// Why the recording stopped before the mission's end (a full disk), if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One process's resident memory over a launch (sampled every second from /proc).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct MemoryUse {
    /// A node, or `asv_launch` (the recorder and monitor).
    pub process: String,
    pub samples: usize,
    /// At the first sample \[MiB\].
    pub first_mib: f64,
    /// At the end of the warm-up: the median of the samples from `WARM_UP` of the run to
    /// `WARM_UP + WARM_WINDOW` (one sample could fall in a moment's trough of the allocator) \[MiB\].
    pub warm_mib: f64,
    /// The largest sample from the end of the warm-up on \[MiB\].
    pub peak_after_warm_mib: f64,
    pub final_mib: f64,
}

impl MemoryUse {
    /// The share of the run counted as warm-up (models loaded, queues filled).
    pub const WARM_UP: f64 = 0.2;
    /// The share of the run after the warm-up whose median is the reference.
    pub const WARM_WINDOW: f64 = 0.05;

    /// Each process's figures from `(seconds since the start, process, resident MiB)` samples, in
    /// the order processes first appear; a process with no sample is left out.
    pub fn of(samples: &[(f64, String, f64)]) -> Vec<MemoryUse> {
        let mut names: Vec<&str> = Vec::new();
        for (_, name, _) in samples {
            if !names.contains(&name.as_str()) {
                names.push(name);
            }
        }
        names
            .into_iter()
            .filter_map(|name| {
                let own: Vec<(f64, f64)> = samples
                    .iter()
                    .filter(|s| s.1 == name)
                    .map(|s| (s.0, s.2))
                    .collect();
                let (t0, t1) = (own.first()?.0, own.last()?.0);
                let warm_t = t0 + Self::WARM_UP * (t1 - t0);
                let window_t = warm_t + Self::WARM_WINDOW * (t1 - t0);
                let after: Vec<f64> = own
                    .iter()
                    .filter(|(t, _)| *t >= warm_t)
                    .map(|s| s.1)
                    .collect();
                let mut window: Vec<f64> = own
                    .iter()
                    .filter(|(t, _)| *t >= warm_t && *t <= window_t)
                    .map(|s| s.1)
                    .collect();
                window.sort_by(f64::total_cmp);
                Some(MemoryUse {
                    process: name.to_owned(),
                    samples: own.len(),
                    first_mib: own[0].1,
                    // (A run too short for a sample in the window: the first after the warm-up.)
                    warm_mib: *window.get(window.len() / 2).or(after.first())?,
                    peak_after_warm_mib: after.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    final_mib: own[own.len() - 1].1,
                })
            })
            .collect()
    }

    /// How much the process grew after its warm-up: peak / warm - 1.
    pub fn growth_after_warm(&self) -> f64 {
        self.peak_after_warm_mib / self.warm_mib - 1.0
    }
}

/// What `asv launch` writes to summary.json (and what a test or a script reads back).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct LaunchSummary {
    pub seed: u64,
    pub model: ModelKind,
    pub planner: planner::Algorithm,
    #[serde(deserialize_with = "null_is_nan")]
    pub budget_cells: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub time_scale: f64,
    pub namespace: String,
    pub ros_domain_id: u16,
    /// The step of the final status: the decisions taken.
    pub decisions: u32,
    /// Readings the final map holds.
    pub observations: u64,
    #[serde(deserialize_with = "null_is_nan")]
    pub distance_cells: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub final_rmse: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub final_nrmse: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub final_iou: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub wall_s: f64,
    /// Sum of each layer of the final map (a fingerprint peers can check).
    #[serde(deserialize_with = "nulls_are_nan")]
    pub final_map_layer_sums: BTreeMap<String, f64>,
    pub planner_history: Vec<PlannerSpan>,
    pub respawned: Vec<Respawn>,
    pub statuses: Vec<StatusRecord>,
    /// Every cell the vessel was sent to, the start first.
    pub path: Vec<(usize, usize)>,
    pub latency_ms: Latencies,
    pub bag: Option<BagSummary>,
    /// Each process's resident memory (empty where /proc is not readable).
    #[serde(default)]
    pub memory: Vec<MemoryUse>,
    /// What the launch's own readers (its monitor and its recorder) refused, per topic; each
    /// node says its own in its log as it stops.
    #[serde(default)]
    pub refused: BTreeMap<String, asv_core::refused::RefusedInputs>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_is_summed_up_per_process_after_its_warm_up() {
        let mut samples = Vec::new();
        for t in 0..=10 {
            let t = f64::from(t);
            // The planner grows during its warm-up, then by 5 % at most; the estimator leaks.
            samples.push((
                t,
                "planner".to_owned(),
                if t < 2.0 { 10.0 + t } else { 20.0 + (t % 2.0) },
            ));
            samples.push((t, "field_estimator".to_owned(), 30.0 + 3.0 * t));
        }
        let m = MemoryUse::of(&samples);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].process, "planner");
        assert_eq!(
            (m[0].samples, m[0].first_mib, m[0].final_mib),
            (11, 10.0, 20.0)
        );
        assert_eq!((m[0].warm_mib, m[0].peak_after_warm_mib), (20.0, 21.0));
        assert!((m[0].growth_after_warm() - 0.05).abs() < 1e-12);
        assert_eq!((m[1].warm_mib, m[1].peak_after_warm_mib), (36.0, 60.0));
        assert!(m[1].growth_after_warm() > 0.6);
        assert!(MemoryUse::of(&[]).is_empty());
        // Two samples a second apart: no sample in the window, the process is still there.
        let short = [
            (0.0, "planner".to_owned(), 10.0),
            (1.0, "planner".to_owned(), 11.0),
        ];
        assert_eq!(MemoryUse::of(&short)[0].warm_mib, 11.0);
        // A trough of the allocator at the end of the warm-up is not the reference: the median
        // of the samples over the next 5 % of the run is (here 50 a second for 100 s).
        let trough: Vec<(f64, String, f64)> = (0..=5000)
            .map(|i| {
                let t = f64::from(i) / 50.0;
                let mib = if (20.0..20.5).contains(&t) {
                    40.0
                } else {
                    44.0
                };
                (t, "field_estimator".to_owned(), mib)
            })
            .collect();
        let m = MemoryUse::of(&trough);
        assert_eq!((m[0].warm_mib, m[0].peak_after_warm_mib), (44.0, 44.0));
    }

    #[test]
    fn percentiles_pick_the_nearest_rank_and_none_for_nothing() {
        let p = Percentiles::of(&[5.0, 1.0, 3.0, 2.0, 4.0]);
        assert_eq!(
            (p.n, p.p50, p.p90, p.max),
            (5, Some(3.0), Some(5.0), Some(5.0))
        );
        let none = Percentiles::of(&[]);
        assert_eq!((none.n, none.p50, none.max), (0, None, None));
        // An empty latency is null in summary.json, as before the struct.
        let json = serde_json::to_value(&none).unwrap();
        assert!(json["p50"].is_null(), "{json}");
    }

    #[test]
    fn a_metric_that_is_not_finite_reads_back_as_nan() {
        let status = StatusRecord {
            step: 3,
            planner: "mcts".into(),
            model: "ensemble".into(),
            observations: 7,
            distance_m: f64::NAN,
            finished: false,
        };
        let text = serde_json::to_string(&status).unwrap();
        assert!(text.contains("\"distance_m\":null"), "{text}");
        let back: StatusRecord = serde_json::from_str(&text).unwrap();
        assert!(back.distance_m.is_nan() && back.step == 3);
        #[derive(Deserialize)]
        struct Sums {
            #[serde(deserialize_with = "nulls_are_nan")]
            sums: BTreeMap<String, f64>,
        }
        let s: Sums =
            serde_json::from_str(r#"{"sums": {"mean": 2.5, "epistemic": null}}"#).unwrap();
        assert!(s.sums["mean"] == 2.5 && s.sums["epistemic"].is_nan());
    }
}
