//! `field_estimator`: turns sparse observations into mean, epistemic and aleatoric maps.
//!
//! Today this crate holds the node's parameters; the `FieldModel` trait and its models (Deep
//! Ensemble, Gaussian Process, kNN/IDW) land with the field-models issue.

use asv_runtime::params::{InvalidParam, NodeParams};
use serde::{Deserialize, Serialize};

/// Names of the field models the node can run.
pub const MODELS: [&str; 3] = ["ensemble", "gp", "myopic"];

/// Parameters of the `field_estimator` node.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FieldEstimatorParams {
    /// Field model: `ensemble` (Deep Ensemble of U-Nets), `gp` or `myopic` (kNN + IDW).
    pub model: String,
}

impl Default for FieldEstimatorParams {
    fn default() -> Self {
        FieldEstimatorParams {
            model: "ensemble".into(),
        }
    }
}

impl NodeParams for FieldEstimatorParams {
    const NODE: &'static str = "field_estimator";

    fn validate(&self) -> Result<(), InvalidParam> {
        if MODELS.contains(&self.model.as_str()) {
            Ok(())
        } else {
            Err(InvalidParam::new(
                "model",
                format!(
                    "unknown model `{}` (expected one of {})",
                    self.model,
                    MODELS.join(", ")
                ),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_model_is_refused_by_name() {
        let p = FieldEstimatorParams {
            model: "kriging".into(),
        };
        let err = p.validate().unwrap_err().to_string();
        assert!(err.contains("kriging") && err.contains("`model`"), "{err}");
        assert!(FieldEstimatorParams::default().validate().is_ok());
    }
}
