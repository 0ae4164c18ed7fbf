//! `field_estimator`: turns sparse observations into mean, epistemic and aleatoric maps.
//!
//! One trait, [`FieldModel`], for every model (one file or folder each): the Deep Ensemble of
//! U-Nets, the Gaussian Process and the kNN/IDW ("myopic") baselines. Pure cores: no clock; the
//! ensemble reads its weights files when it is built.

pub mod ensemble;
pub mod gp;
pub mod linalg;
pub mod myopic;
pub mod readings;

use asv_core::params::{InvalidParam, NodeParams};
use serde::{Deserialize, Serialize};

/// The field models the node can run, by the names the `model` parameter gives them (serde and
/// `FromStr` read those names, `Display` writes them): the one list of them.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[serde(try_from = "String", into = "String")]
pub enum ModelKind {
    /// The Deep Ensemble of U-Nets.
    #[default]
    Ensemble,
    /// The Gaussian Process baseline.
    Gp,
    /// The kNN + IDW baseline.
    Myopic,
}

/// Every field model (the order of the tables' rows).
pub const MODELS: [ModelKind; 3] = [ModelKind::Ensemble, ModelKind::Gp, ModelKind::Myopic];

asv_core::parameter_names!(ModelKind, MODELS, ModelError, ModelError::UnknownModel, {
    Ensemble => "ensemble",
    Gp => "gp",
    Myopic => "myopic",
});

pub use asv_core::Cell;

/// One reading at a cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub cell: Cell,
    pub value: f32,
}

impl Sample {
    /// A value a model can use: a normalised concentration in [0, 1], as the Observation
    /// message promises (NaN, infinities and values outside it are a broken or hostile sensor).
    pub fn usable(&self) -> bool {
        (0.0..=1.0).contains(&self.value)
    }
}

/// A model's estimate on the `size x size` grid, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMaps {
    pub size: usize,
    pub mean: Vec<f32>,
    /// Variance from what the model does not know (shrinks with data).
    pub epistemic: Vec<f32>,
    /// Variance of the noise in the readings themselves.
    pub aleatoric: Vec<f32>,
    /// Samples left out because they were outside the grid or not finite.
    pub rejected: usize,
}

/// Why a model could not produce maps.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("grid size must be at least 1, got {0}")]
    EmptyGrid(usize),
    #[error("unknown field model `{0}` (expected one of {names})", names = ModelKind::names())]
    UnknownModel(String),
    #[error("cannot load the ensemble: {0}")]
    Weights(String),
    #[error("the GP fit failed: {0}")]
    GpFit(String),
    #[error("the ensemble's network failed: {0}")]
    Network(String),
    #[error("given up: newer observations superseded the estimate")]
    Superseded,
}

/// One central-interval level of a model's recalibrated predictive distribution: the interval
/// holding `level` of the errors is the mean +- `z` predicted standard deviations (a Gaussian has
/// z = probit((1 + level) / 2), e.g. 1.645 at 0.9).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntervalLevel {
    pub level: f64,
    pub z: f64,
}

/// Why a table of [`IntervalLevel`]s cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("interval table: {0}")]
pub struct IntervalError(String);

/// Checks a table of interval levels: levels strictly increasing inside (0, 1), each `z` finite,
/// positive and not below the one before (a wider interval never holds fewer errors).
pub fn check_intervals(table: &[IntervalLevel]) -> Result<(), IntervalError> {
    if table.is_empty() {
        return Err(IntervalError("no levels".into()));
    }
    let mut prev: Option<IntervalLevel> = None;
    for l in table {
        if !(l.level > 0.0 && l.level < 1.0) {
            return Err(IntervalError(format!(
                "level {} is not inside (0, 1)",
                l.level
            )));
        }
        if !(l.z.is_finite() && l.z > 0.0) {
            return Err(IntervalError(format!(
                "z {} at level {} is not a finite positive number",
                l.z, l.level
            )));
        }
        if let Some(p) = prev
            && (l.level <= p.level || l.z < p.z)
        {
            return Err(IntervalError(format!(
                "level {} (z {}) after level {} (z {}): levels must increase and z must not fall",
                l.level, l.z, p.level, p.z
            )));
        }
        prev = Some(*l);
    }
    Ok(())
}

/// Asked between the stages of an estimate: true means its result is no longer wanted.
pub type Stop<'a> = &'a (dyn Fn() -> bool + Sync);

/// A field model: all observations so far in, maps out.
pub trait FieldModel: Send {
    /// The name the `model` parameter selects it by.
    fn name(&self) -> &'static str;

    /// Estimates the field from every observation so far. Samples outside the grid or with a
    /// non-finite value are left out and counted in `rejected`; with none left, the prior.
    fn estimate(&mut self, samples: &[Sample], size: usize) -> Result<FieldMaps, ModelError>;

    /// As [`FieldModel::estimate`], but gives up with [`ModelError::Superseded`] once `stop`
    /// says so (the node asks it when newer observations have arrived). Models that are fast
    /// anyway ignore `stop`.
    fn estimate_until(
        &mut self,
        samples: &[Sample],
        size: usize,
        stop: Stop<'_>,
    ) -> Result<FieldMaps, ModelError> {
        let _ = stop;
        self.estimate(samples, size)
    }

    /// The model's recalibrated central intervals in predicted standard deviations, where it has
    /// them (the ensemble's `intervals` in its manifest); `None`: Gaussian intervals.
    fn intervals(&self) -> Option<&[IntervalLevel]> {
        None
    }
}

/// The samples a model can use, one per cell (several readings of a cell enter as their mean),
/// and how many were rejected (off the grid, or a value outside [0, 1]: [`Sample::usable`]).
pub fn usable(samples: &[Sample], size: usize) -> (Vec<Sample>, usize) {
    let good: Vec<Sample> = samples
        .iter()
        .copied()
        .filter(|s| s.cell.0 < size && s.cell.1 < size && s.usable())
        .collect();
    let rejected = samples.len() - good.len();
    (average_per_cell(&good, size), rejected)
}

/// One value per observed cell: the mean of its readings, in cell order.
pub fn average_per_cell(samples: &[Sample], size: usize) -> Vec<Sample> {
    let mut sums: std::collections::BTreeMap<usize, (f64, u32)> = Default::default();
    for s in samples {
        let e = sums.entry(s.cell.0 * size + s.cell.1).or_default();
        e.0 += f64::from(s.value);
        e.1 += 1;
    }
    sums.into_iter()
        .map(|(i, (sum, count))| Sample {
            cell: (i / size, i % size),
            value: (sum / f64::from(count)) as f32,
        })
        .collect()
}

/// How much of a map's variation is cell to cell rather than smooth: the RMS of the map minus
/// its 3x3 mean, over the RMS of the map minus its mean, on the cells at least one cell from the
/// edge (`size x size`, row-major). About 0.94 for white noise, near 0 for a smooth map; a grid
/// or checkerboard printed by the network's upsampling shows as a large value on a map that
/// should be smooth (the epistemic map without readings). `None` for a constant map or one
/// smaller than 3 x 3.
pub fn roughness(map: &[f32], size: usize) -> Option<f64> {
    if size < 3 || map.len() != size * size {
        return None;
    }
    let at = |r: usize, c: usize| f64::from(map[r * size + c]);
    let (mut values, mut residuals) = (Vec::new(), Vec::new());
    for r in 1..size - 1 {
        for c in 1..size - 1 {
            let mut local = 0.0;
            for dr in 0..3 {
                for dc in 0..3 {
                    local += at(r + dr - 1, c + dc - 1);
                }
            }
            values.push(at(r, c));
            residuals.push(at(r, c) - local / 9.0);
        }
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let spread = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let rough = (residuals.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    (spread > 0.0 && spread.is_finite()).then(|| rough / spread)
}

/// Builds the model that `params.model` names.
pub fn build(params: &FieldEstimatorParams) -> Result<Box<dyn FieldModel>, ModelError> {
    build_with(params, None)
}

/// As [`build`], with the ensemble already loaded from `params.weights_dir` (a clone of it, for
/// runs of many episodes that would otherwise read the files and set up the members each time).
pub fn build_with(
    params: &FieldEstimatorParams,
    loaded: Option<&ensemble::Ensemble>,
) -> Result<Box<dyn FieldModel>, ModelError> {
    Ok(match params.model {
        ModelKind::Ensemble => match loaded {
            Some(e) => Box::new(e.clone()),
            None => Box::new(
                ensemble::Ensemble::load(std::path::Path::new(&params.weights_dir))
                    .map_err(|e| ModelError::Weights(e.to_string()))?,
            ),
        },
        ModelKind::Gp => Box::new(gp::GaussianProcess::new(params.gp.clone())),
        ModelKind::Myopic => Box::new(myopic::Myopic::new(params.myopic.clone())),
    })
}

/// The durability the node's observations reader asks for.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObservationsDurability {
    /// Live readings only: matches any sensor (a ROS 2 publisher is volatile by default).
    #[default]
    Volatile,
    /// Also the readings a sensor kept from before this node matched it (`sensor_sim` keeps the
    /// last 500; with its `state_file` a restarted estimator has all its readings again).
    /// Matches only a transient-local writer (`asv launch` sets it when it runs `sensor_sim`).
    TransientLocal,
}

/// Parameters of the `field_estimator` node.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FieldEstimatorParams {
    /// Field model: `ensemble` (Deep Ensemble of U-Nets), `gp` or `myopic` (kNN + IDW).
    pub model: ModelKind,
    /// Directory of the ensemble's weights (`ensemble.json` and one safetensors file per member).
    pub weights_dir: String,
    /// The grid of the maps: cells per side (the simulator's `scenario.grid_cells`; fixed once
    /// the node runs).
    pub grid_cells: u32,
    /// The grid's cell size \[m\] (the simulator's `scenario.cell_size_m`; fixed once the node runs).
    pub cell_size_m: f64,
    /// Whether the readings a sensor kept from before this node started are taken too (fixed
    /// once the node runs).
    pub observations_durability: ObservationsDurability,
    /// Where the node keeps every reading it has taken, one JSON line each, appended as they come
    /// (`readings::Line`); a restarted node takes them back before any new one ("": none; fixed
    /// once the node runs; `asv launch`: DIR/estimator_readings.jsonl).
    pub state_file: String,
    /// The Gaussian Process baseline.
    pub gp: gp::GpParams,
    /// The kNN + IDW baseline.
    pub myopic: myopic::MyopicParams,
}

impl Default for FieldEstimatorParams {
    fn default() -> Self {
        FieldEstimatorParams {
            model: ModelKind::Ensemble,
            weights_dir: "models/ensemble".into(),
            grid_cells: 100,
            cell_size_m: 25.0,
            observations_durability: ObservationsDurability::Volatile,
            state_file: String::new(),
            gp: gp::GpParams::default(),
            myopic: myopic::MyopicParams::default(),
        }
    }
}

impl NodeParams for FieldEstimatorParams {
    const NODE: &'static str = "field_estimator";

    fn validate(&self) -> Result<(), InvalidParam> {
        asv_core::params::in_range("grid_cells", f64::from(self.grid_cells), 1.0, 65_535.0)?;
        asv_core::params::positive("cell_size_m", self.cell_size_m)?;
        self.gp.validate()?;
        self.myopic.validate()
    }
}

/// Whether a running node takes a change of its parameters (`updated`, parameter `name` set):
/// the grid is fixed, and a model must be one that can be built (weights missing or corrupt are
/// refused with the reason).
pub fn check_change(
    now: &FieldEstimatorParams,
    updated: &FieldEstimatorParams,
    name: &str,
) -> Result<(), String> {
    if updated.frame() != now.frame() {
        return Err(format!(
            "`{name}` is fixed while the node runs: the maps are on a grid of {} cells of {} m",
            now.grid_cells, now.cell_size_m
        ));
    }
    if updated.state_file != now.state_file {
        return Err(format!(
            "`{name}` is fixed while the node runs: its readings are kept in {:?}",
            now.state_file
        ));
    }
    if updated.observations_durability != now.observations_durability {
        return Err(format!(
            "`{name}` is fixed while the node runs: its observations reader is {:?}",
            now.observations_durability
        ));
    }
    build(updated)
        .map(drop)
        .map_err(|e| format!("cannot build the `{}` model: {e}", updated.model))
}

impl FieldEstimatorParams {
    /// The grid the maps are on.
    pub fn frame(&self) -> asv_core::grid::GridFrame {
        asv_core::grid::GridFrame {
            size: self.grid_cells as usize,
            resolution: self.cell_size_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_checked_and_fixed_while_running() {
        let err = asv_runtime::params::from_yaml_str::<FieldEstimatorParams>(
            "field_estimator:\n  ros__parameters:\n    grid_cells: 0\n",
            "fe.yaml",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("`grid_cells`"), "{err}");
        let now = FieldEstimatorParams {
            model: ModelKind::Myopic,
            ..FieldEstimatorParams::default()
        };
        let bigger = FieldEstimatorParams {
            grid_cells: 200,
            ..now.clone()
        };
        let err = check_change(&now, &bigger, "grid_cells").unwrap_err();
        assert!(
            err.contains("`grid_cells` is fixed") && err.contains("100 cells of 25 m"),
            "{err}"
        );
        let gp = FieldEstimatorParams {
            model: ModelKind::Gp,
            ..now.clone()
        };
        assert_eq!(check_change(&now, &gp, "model"), Ok(()));
        let kept = FieldEstimatorParams {
            observations_durability: ObservationsDurability::TransientLocal,
            ..now.clone()
        };
        let err = check_change(&now, &kept, "observations_durability").unwrap_err();
        assert!(
            err.contains("`observations_durability` is fixed") && err.contains("Volatile"),
            "{err}"
        );
    }

    #[test]
    fn unknown_model_is_refused_by_name() {
        let err = asv_runtime::params::from_yaml_str::<FieldEstimatorParams>(
            "field_estimator:\n  ros__parameters:\n    model: kriging\n",
            "fe.yaml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("kriging")
                && err.contains("`model`")
                && err.contains("ensemble, gp, myopic"),
            "{err}"
        );
        assert!(FieldEstimatorParams::default().validate().is_ok());
        for m in MODELS {
            assert_eq!(m.name().parse::<ModelKind>().unwrap(), m);
        }
    }

    #[test]
    fn the_shipped_parameter_file_gives_the_defaults() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../params/field_estimator.yaml");
        let p: FieldEstimatorParams = asv_runtime::params::load_file(&file).unwrap();
        assert_eq!(p, FieldEstimatorParams::default());
    }

    #[test]
    fn bad_samples_are_counted_not_used() {
        let s = [
            Sample {
                cell: (1, 1),
                value: 0.5,
            },
            Sample {
                cell: (100, 1),
                value: 0.5,
            },
            Sample {
                cell: (1, 2),
                value: f32::NAN,
            },
            Sample {
                cell: (1, 3),
                value: f32::INFINITY,
            },
            Sample {
                cell: (1, 4),
                value: 1.5,
            },
            Sample {
                cell: (1, 5),
                value: -0.25,
            },
            Sample {
                cell: (1, 6),
                value: 1.0,
            },
        ];
        let (good, rejected) = usable(&s, 100);
        assert_eq!(
            (good.len(), rejected),
            (2, 5),
            "0.5 and 1.0 kept; off the grid, NaN, infinity, 1.5 and -0.25 rejected"
        );
        // Two readings of one cell become one sample, their mean.
        let twice = [s[0], Sample { value: 0.7, ..s[0] }];
        let (good, rejected) = usable(&twice, 100);
        assert_eq!(rejected, 0);
        assert_eq!(good.len(), 1);
        assert!((good[0].value - 0.6).abs() < 1e-6);
    }

    #[test]
    fn roughness_tells_a_grid_from_a_smooth_map() {
        let n = 40;
        let smooth: Vec<f32> = (0..n * n)
            .map(|i| ((i / n) as f32 / 10.0).sin() + ((i % n) as f32 / 13.0).cos())
            .collect();
        // The same map with a period-4 grid of lines on top, a tenth of its range.
        let grid: Vec<f32> = smooth
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v + if (i / n) % 4 == 0 || (i % n) % 4 == 0 {
                    0.3
                } else {
                    0.0
                }
            })
            .collect();
        let (s, g) = (roughness(&smooth, n).unwrap(), roughness(&grid, n).unwrap());
        assert!(s < 0.02, "smooth {s}");
        assert!(g > 0.15, "grid {g}");
        assert_eq!(roughness(&vec![0.5; n * n], n), None);
        assert_eq!(roughness(&smooth, n + 1), None);
    }
}
