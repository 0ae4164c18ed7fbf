//! One module per `asv` subcommand.

pub mod dataset;
pub mod eval;
pub mod mission;
pub mod scenario;
pub mod train;

use anyhow::{Context, Result};
use sensor_sim::SensorSimParams;
use std::path::{Path, PathBuf};

/// The default parameter file of the simulator.
pub const DEFAULT_SCENARIO_PARAMS: &str = "params/scenario.yaml";

/// Loads the simulator's parameters from `path`, or the defaults when no file is named and
/// `params/scenario.yaml` is not there.
pub fn load_sensor_sim_params(path: Option<&Path>) -> Result<SensorSimParams> {
    let path: Option<PathBuf> = match path {
        Some(p) => Some(p.to_owned()),
        None => Some(PathBuf::from(DEFAULT_SCENARIO_PARAMS)).filter(|p| p.exists()),
    };
    match path {
        Some(p) => Ok(asv_runtime::params::load_file(&p)?),
        None => Ok(SensorSimParams::default()),
    }
}

/// Writes `bytes` to `path` atomically, creating its directory.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create directory {}", dir.display()))?;
    }
    // Through a temporary file and a rename, so a reader (or a crash) never sees half a file.
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}
