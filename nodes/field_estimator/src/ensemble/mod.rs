//! The Deep Ensemble: M U-Net members trained from different seeds. Per the paper, the mean map
//! is the mean of the members' means, epistemic = the variance of the members' means, aleatoric =
//! the mean of the members' predicted variances.
//!
//! Weights live in safetensors files, one per member, next to `ensemble.json` (the shape of the
//! members); initial weights are drawn from our own seeded generator, so a member seed gives the
//! same network on every machine.

pub mod channel;
pub mod conv;
pub mod direct;
pub mod fast;
pub mod step;
pub mod train;
pub mod unet;

use crate::{FieldMaps, FieldModel, ModelError, Sample, Stop, usable};
use asv_core::rng::SimRng;
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
/// A member's trainable variables (what training hands to its per-epoch callback).
pub use candle_nn::VarMap;
pub use fast::{FastUNet, ForwardError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
pub use unet::{UNet, UNetConfig, Upsample};

/// What a weights directory holds: the member shape and the member files.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EnsembleManifest {
    pub format: String,
    pub unet: UNetConfig,
    /// Member weight files, relative to the manifest.
    pub members: Vec<String>,
    /// Post-hoc recalibration: both variance maps are multiplied by it (fitted on validation
    /// scenarios by `asv calibrate --fit-scale`; 1 = as trained). One factor for both keeps the
    /// planners' min-max normalised maps, and so their decisions, unchanged.
    #[serde(default = "unit_scale")]
    pub variance_scale: f64,
    /// Post-hoc recalibration of the intervals (`asv calibrate --fit-scale --write-intervals`):
    /// the central interval holding each level of the errors, in predicted standard deviations
    /// (after `variance_scale`), fitted on validation scenarios. Absent: Gaussian intervals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervals: Option<Vec<crate::IntervalLevel>>,
}

fn unit_scale() -> f64 {
    1.0
}

/// The manifest's `format` value.
pub const MANIFEST_FORMAT: &str = "asv-ensemble-1";

/// Why an ensemble could not be built or loaded.
#[derive(Debug, thiserror::Error)]
pub enum EnsembleError {
    #[error("cannot read {path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{path} is not a valid ensemble manifest: {reason}")]
    Manifest { path: PathBuf, reason: String },
    #[error("weights file {path} is missing tensor `{tensor}`")]
    MissingTensor { path: PathBuf, tensor: String },
    #[error(
        "weights file {path}: tensor `{tensor}` has shape {found:?}, the network needs {expected:?}"
    )]
    ShapeMismatch {
        path: PathBuf,
        tensor: String,
        found: Vec<usize>,
        expected: Vec<usize>,
    },
    #[error("weights file {path}: tensor `{tensor}` is not finite")]
    NotFinite { path: PathBuf, tensor: String },
    #[error("an ensemble needs at least one member")]
    NoMembers,
    #[error("network error: {0}")]
    Candle(#[from] candle_core::Error),
    #[error("training step: {0}")]
    Training(String),
}

type Vars = std::collections::HashMap<String, candle_core::Var>;

/// The varmap's variables, locked.
fn lock(varmap: &VarMap) -> Result<std::sync::MutexGuard<'_, Vars>, EnsembleError> {
    varmap
        .data()
        .lock()
        .map_err(|_| EnsembleError::Candle(candle_core::Error::Msg("weights lock poisoned".into())))
}

/// The variables in name order (initialisation and checks must not depend on hash order).
fn sorted(vars: &Vars) -> Vec<(&String, &candle_core::Var)> {
    let mut v: Vec<_> = vars.iter().collect();
    v.sort_by(|a, b| a.0.cmp(b.0));
    v
}

/// Builds a member with seeded initial weights: Kaiming-normal convolutions, zero biases, unit
/// BatchNorm, and zero-weight heads whose biases start at `mean_bias` and `log_var_bias` (the
/// stable recipe: the variance head otherwise lags the mean).
pub fn init_member(
    cfg: &UNetConfig,
    seed: u64,
    mean_bias: f64,
    log_var_bias: f64,
    dtype: DType,
) -> Result<(VarMap, UNet), EnsembleError> {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, dtype, &Device::Cpu);
    let net = UNet::new(vb, cfg)?;
    let mut rng = SimRng::new(seed);
    let vars = lock(&varmap)?;
    for (name, var) in sorted(&vars) {
        let shape = var.dims().to_vec();
        let count: usize = shape.iter().product();
        let values: Vec<f64> = if name.starts_with("head_") && name.ends_with(".weight") {
            vec![0.0; count]
        } else if name == "head_mean.bias" {
            vec![mean_bias; count]
        } else if name == "head_log_var.bias" {
            vec![log_var_bias; count]
        } else if name.ends_with(".weight") && shape.len() == 4 {
            // Conv (out, in, k, k) and transposed conv (in, out, k, k): fan-in over dims 1..
            let fan_in = (shape[1] * shape[2] * shape[3]) as f64;
            let std = (2.0 / fan_in).sqrt();
            (0..count).map(|_| std * rng.normal()).collect()
        } else if name.ends_with("running_var")
            || (name.contains("bn") && name.ends_with(".weight"))
        {
            vec![1.0; count]
        } else {
            vec![0.0; count]
        };
        var.set(&Tensor::from_vec(values, shape.as_slice(), &Device::Cpu)?.to_dtype(dtype)?)?;
    }
    drop(vars);
    Ok((varmap, net))
}

/// Encodes observations as the network input (1, 2, P, P): channel 0 the mask, channel 1 the
/// values, the `size x size` grid centred in the zero-padded P x P frame.
pub fn encode(
    samples: &[Sample],
    size: usize,
    padded: usize,
) -> Result<Tensor, candle_core::Error> {
    let data = encode_planes(samples, size, padded);
    Tensor::from_vec(data, (1, 2, padded, padded), &Device::Cpu)
}

/// The input planes of [`encode`] as a flat vector (mask plane, then values plane).
pub fn encode_planes(samples: &[Sample], size: usize, padded: usize) -> Vec<f32> {
    let offset = (padded - size) / 2;
    let mut data = vec![0f32; 2 * padded * padded];
    for s in samples {
        let i = (s.cell.0 + offset) * padded + s.cell.1 + offset;
        data[i] = 1.0;
        data[padded * padded + i] = s.value;
    }
    data
}

/// The central `size x size` crop of a (B, 1, P, P) map.
pub fn crop(t: &Tensor, size: usize) -> Result<Tensor, candle_core::Error> {
    let padded = t.dim(3)?;
    let offset = (padded - size) / 2;
    t.narrow(2, offset, size)?.narrow(3, offset, size)
}

/// The Deep Ensemble field model. A clone shares the weights (the candle members' tensors and the
/// inference path's layers): nothing is copied or read again.
#[derive(Clone)]
pub struct Ensemble {
    cfg: UNetConfig,
    members: Vec<UNet>,
    /// The members on the inference path.
    fast: std::sync::Arc<[FastUNet]>,
    /// Factor on both variance maps ([`EnsembleManifest::variance_scale`]).
    variance_scale: f32,
    /// Recalibrated intervals ([`EnsembleManifest::intervals`]).
    intervals: Option<std::sync::Arc<[crate::IntervalLevel]>>,
}

impl Ensemble {
    /// An ensemble of already built members.
    pub fn from_members(cfg: UNetConfig, members: Vec<UNet>) -> Result<Self, EnsembleError> {
        if members.is_empty() {
            return Err(EnsembleError::NoMembers);
        }
        let fast = members
            .iter()
            .map(FastUNet::new)
            .collect::<Result<Vec<_>, _>>()?
            .into();
        Ok(Ensemble {
            cfg,
            members,
            fast,
            variance_scale: 1.0,
            intervals: None,
        })
    }

    /// The same ensemble with both variance maps multiplied by `scale` (finite, > 0).
    pub fn with_variance_scale(mut self, scale: f64) -> Result<Self, EnsembleError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(EnsembleError::Candle(candle_core::Error::Msg(format!(
                "variance scale {scale} is not a finite positive number"
            ))));
        }
        self.variance_scale = scale as f32;
        Ok(self)
    }

    /// The same ensemble with recalibrated intervals (checked by [`crate::check_intervals`]).
    pub fn with_intervals(
        mut self,
        table: Vec<crate::IntervalLevel>,
    ) -> Result<Self, crate::IntervalError> {
        crate::check_intervals(&table)?;
        self.intervals = Some(table.into());
        Ok(self)
    }

    /// The factor on both variance maps.
    pub fn variance_scale(&self) -> f64 {
        f64::from(self.variance_scale)
    }

    /// The members as candle networks (training, reference checks).
    pub fn networks(&self) -> &[UNet] {
        &self.members
    }

    pub fn members(&self) -> usize {
        self.members.len()
    }

    /// Loads `dir/ensemble.json` and every member file it names; any missing, truncated, corrupt
    /// or mismatched file is an error naming the file (and the tensor).
    pub fn load(dir: &Path) -> Result<Self, EnsembleError> {
        let manifest_path = dir.join("ensemble.json");
        let text = std::fs::read_to_string(&manifest_path).map_err(|e| EnsembleError::Read {
            path: manifest_path.clone(),
            reason: e.to_string(),
        })?;
        let manifest: EnsembleManifest =
            serde_json::from_str(&text).map_err(|e| EnsembleError::Manifest {
                path: manifest_path.clone(),
                reason: e.to_string(),
            })?;
        if !(manifest.variance_scale.is_finite() && manifest.variance_scale > 0.0) {
            return Err(EnsembleError::Manifest {
                path: manifest_path,
                reason: format!(
                    "variance_scale {} is not a finite positive number",
                    manifest.variance_scale
                ),
            });
        }
        if manifest.format != MANIFEST_FORMAT || manifest.members.is_empty() {
            return Err(EnsembleError::Manifest {
                path: manifest_path,
                reason: format!(
                    "format `{}` with {} members (expected `{MANIFEST_FORMAT}` and at least one)",
                    manifest.format,
                    manifest.members.len()
                ),
            });
        }
        if let Some(Err(e)) = manifest.intervals.as_deref().map(crate::check_intervals) {
            return Err(EnsembleError::Manifest {
                path: manifest_path,
                reason: e.to_string(),
            });
        }
        let mut members = Vec::new();
        for file in &manifest.members {
            let path = dir.join(file);
            let (varmap, net) = init_member(&manifest.unet, 0, 0.0, 0.0, DType::F32)?;
            load_weights(&varmap, &path)?;
            members.push(net);
        }
        let ensemble = Ensemble::from_members(manifest.unet, members)?
            .with_variance_scale(manifest.variance_scale)?;
        match manifest.intervals {
            Some(table) => ensemble
                .with_intervals(table)
                .map_err(|e| EnsembleError::Manifest {
                    path: manifest_path,
                    reason: e.to_string(),
                }),
            None => Ok(ensemble),
        }
    }
}

/// Saves a member's weights as safetensors (float32).
pub fn save_weights(varmap: &VarMap, path: &Path) -> Result<(), EnsembleError> {
    save_weights_as(varmap, path, DType::F32)
}

/// Saves a member's weights as safetensors in `dtype` (float16 halves the size of shipped
/// weights; loading converts back to float32).
pub fn save_weights_as(varmap: &VarMap, path: &Path, dtype: DType) -> Result<(), EnsembleError> {
    let vars = lock(varmap)?;
    let tensors = vars
        .iter()
        .map(|(name, var)| Ok((name.clone(), var.as_tensor().to_dtype(dtype)?)))
        .collect::<Result<std::collections::HashMap<String, Tensor>, candle_core::Error>>()?;
    candle_core::safetensors::save(&tensors, path).map_err(|e| EnsembleError::Read {
        path: path.to_owned(),
        reason: format!("cannot write: {e}"),
    })
}

/// Loads a safetensors file into `varmap`, checking every tensor the network needs.
pub fn load_weights(varmap: &VarMap, path: &Path) -> Result<(), EnsembleError> {
    let tensors = read_weights(path)?;
    set_weights(varmap, &tensors, path)
}

/// Reads a safetensors file (any error names the file).
pub fn read_weights(
    path: &Path,
) -> Result<std::collections::HashMap<String, Tensor>, EnsembleError> {
    candle_core::safetensors::load(path, &Device::Cpu).map_err(|e| {
        let reason = if path.exists() {
            format!("not a readable safetensors file ({e})")
        } else {
            "no such file".to_owned()
        };
        EnsembleError::Read {
            path: path.to_owned(),
            reason,
        }
    })
}

/// Copies `tensors` into `varmap`: every tensor the network needs must be there, with its shape
/// and finite values; `path` names their source in errors.
pub fn set_weights(
    varmap: &VarMap,
    tensors: &std::collections::HashMap<String, Tensor>,
    path: &Path,
) -> Result<(), EnsembleError> {
    let vars = lock(varmap)?;
    for (name, var) in sorted(&vars) {
        let t = tensors
            .get(name)
            .ok_or_else(|| EnsembleError::MissingTensor {
                path: path.to_owned(),
                tensor: name.clone(),
            })?;
        if t.dims() != var.dims() {
            return Err(EnsembleError::ShapeMismatch {
                path: path.to_owned(),
                tensor: name.clone(),
                found: t.dims().to_vec(),
                expected: var.dims().to_vec(),
            });
        }
        let t = t.to_dtype(var.dtype())?;
        let finite = t
            .flatten_all()?
            .to_dtype(DType::F32)?
            .to_vec1::<f32>()?
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return Err(EnsembleError::NotFinite {
                path: path.to_owned(),
                tensor: name.clone(),
            });
        }
        var.set(&t)?;
    }
    Ok(())
}

/// Ensemble statistics of the members' outputs (each (1, 1, n, n) after cropping).
pub fn combine(
    means: &[Tensor],
    log_vars: &[Tensor],
) -> Result<(Tensor, Tensor, Tensor), candle_core::Error> {
    let m = Tensor::cat(means, 0)?;
    let mean = m.mean_keepdim(0)?;
    let epistemic = m.broadcast_sub(&mean)?.sqr()?.mean_keepdim(0)?;
    let aleatoric = Tensor::cat(log_vars, 0)?.exp()?.mean_keepdim(0)?;
    Ok((mean, epistemic, aleatoric))
}

impl FieldModel for Ensemble {
    fn name(&self) -> &'static str {
        "ensemble"
    }

    fn estimate(&mut self, samples: &[Sample], size: usize) -> Result<FieldMaps, ModelError> {
        self.estimate_until(samples, size, &|| false)
    }

    fn intervals(&self) -> Option<&[crate::IntervalLevel]> {
        self.intervals.as_deref()
    }

    fn estimate_until(
        &mut self,
        samples: &[Sample],
        size: usize,
        stop: Stop<'_>,
    ) -> Result<FieldMaps, ModelError> {
        if size == 0 || size > self.cfg.padded_size {
            return Err(ModelError::EmptyGrid(size));
        }
        let (good, rejected) = usable(samples, size);
        let p = self.cfg.padded_size;
        let offset = (p - size) / 2;
        let input = encode_planes(&good, size, p);
        // Members in parallel, and each convolution in parallel over chunks of rows: rayon's
        // work stealing keeps both cores busy whatever the number of members.
        let outputs: Vec<(Vec<f32>, Vec<f32>)> = self
            .fast
            .par_iter()
            .map(|m| m.forward_window_until(&input, (offset, size), stop))
            .collect::<Result<_, _>>()
            .map_err(|e| match e {
                ForwardError::Stopped => ModelError::Superseded,
                other => ModelError::Network(other.to_string()),
            })?;
        let cells = size * size;
        let k = outputs.len().max(1) as f32;
        let (mut mean, mut epistemic, mut aleatoric) =
            (vec![0f32; cells], vec![0f32; cells], vec![0f32; cells]);
        // Each member's maps are the grid's window already.
        for i in 0..cells {
            let m = outputs.iter().map(|(mu, _)| mu[i]).sum::<f32>() / k;
            mean[i] = m;
            let spread = outputs
                .iter()
                .map(|(mu, _)| (mu[i] - m).powi(2))
                .sum::<f32>();
            epistemic[i] = self.variance_scale * spread / k;
            aleatoric[i] =
                self.variance_scale * outputs.iter().map(|(_, lv)| lv[i].exp()).sum::<f32>() / k;
        }
        Ok(FieldMaps {
            size,
            mean,
            epistemic,
            aleatoric,
            rejected,
        })
    }
}
