//! One module per `asv` subcommand.

pub mod bag;
pub mod calibrate;
pub mod dataset;
pub mod eval;
pub mod export;
pub mod launch;
pub mod mission;
pub mod param;
pub mod reevaluate;
pub mod scenario;
pub mod security;
pub mod topic;
pub mod train;

use anyhow::{Context, Result};
use asv_mission::MissionSetup;
use field_estimator::ModelKind;
use sensor_sim::SensorSimParams;
use std::path::{Path, PathBuf};

/// The default parameter file of the simulator.
pub const DEFAULT_SCENARIO_PARAMS: &str = "params/scenario.yaml";

/// Loads the simulator's parameters from `path` (which must exist), or from
/// `params/scenario.yaml` if there, else the defaults.
pub fn load_sensor_sim_params(path: Option<&Path>) -> Result<SensorSimParams> {
    match path {
        Some(p) => Ok(asv_runtime::params::load_file(p)?),
        None => load_or_default(&shipped(Path::new(DEFAULT_SCENARIO_PARAMS), "params")),
    }
}

/// A node's parameters from `path`, or its defaults when the file is not there.
pub fn load_or_default<P: asv_core::NodeParams>(path: &Path) -> Result<P> {
    if path.exists() {
        Ok(asv_runtime::params::load_file(path)?)
    } else {
        Ok(P::default())
    }
}

/// One node's parameters from `source`: a directory of parameter files (its `file` there; a
/// missing file means defaults) or one ROS 2 parameter file with a section per node (a node
/// without a section keeps its defaults). `Ok(None)` from a file without the node's section.
pub fn node_params<P: asv_core::NodeParams>(source: &Path, file: &str) -> Result<Option<P>> {
    if source.is_dir() {
        return Ok(Some(load_or_default(&source.join(file))?));
    }
    let text = std::fs::read_to_string(source)
        .with_context(|| format!("cannot read parameter file {}", source.display()))?;
    match asv_runtime::params::from_yaml_str::<P>(&text, &source.display().to_string()) {
        Err(asv_runtime::ParamsError::NoSection { .. }) => Ok(None),
        other => Ok(Some(other?)),
    }
}

/// The error for a parameter file that has a section for none of the nodes (`nodes`) that read it.
pub fn no_section(source: &Path, nodes: &str) -> anyhow::Error {
    anyhow::anyhow!("--params {}: has no section for {nodes}", source.display())
}

/// The set-up of an in-process mission from `--params`: a directory of parameter files
/// (`scenario.yaml`, `field_estimator.yaml`, `planner.yaml`; a missing file means defaults) or
/// one ROS 2 parameter file with a section per node, as `asv launch` takes.
pub fn load_mission_params(source: &Path) -> Result<MissionSetup> {
    let source = &shipped(source, "params");
    check_params_source(source)?;
    let sim = node_params(source, "scenario.yaml")?;
    let field_estimator = node_params(source, "field_estimator.yaml")?;
    let planner = node_params(source, "planner.yaml")?;
    if sim.is_none() && field_estimator.is_none() && planner.is_none() {
        return Err(no_section(source, "sensor_sim, field_estimator or planner"));
    }
    let mut p = MissionSetup {
        sim: sim.unwrap_or_default(),
        field_estimator: field_estimator.unwrap_or_default(),
        planner: planner.unwrap_or_default(),
    };
    locate_weights(&mut p.field_estimator);
    p.same_sampling()?;
    Ok(p)
}

/// The places a relative path to something the repository ships (`params/authors_code`,
/// `models/ensemble`) is looked for, in order: the working directory; for `models/...`, the
/// directory `$ASV_MODELS`; the repository that holds the running executable (`target/*/asv`),
/// then the one it was built from.
pub fn shipped_candidates(given: &Path) -> Vec<PathBuf> {
    if given.is_absolute() {
        return vec![given.to_path_buf()];
    }
    let mut out = vec![given.to_path_buf()];
    if let (Some(models), Ok(rest)) = (std::env::var_os("ASV_MODELS"), given.strip_prefix("models"))
    {
        out.push(PathBuf::from(models).join(rest));
    }
    let exe_repo = std::env::current_exe().ok().and_then(|exe| {
        exe.ancestors()
            .find(|d| d.join("Cargo.toml").is_file() && d.join("params").is_dir())
            .map(Path::to_path_buf)
    });
    let built_in = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for repo in exe_repo.into_iter().chain([built_in]) {
        let p = repo.join(given);
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// `given` where [`shipped_candidates`] first finds it (said on stderr when that is not the
/// working directory), or `given` itself when it is nowhere (its user then names it in an error).
pub fn shipped(given: &Path, what: &str) -> PathBuf {
    shipped_where(given, what, Path::exists)
}

/// [`shipped`], a candidate counting as found when `holds` says so.
fn shipped_where(given: &Path, what: &str, holds: impl Fn(&Path) -> bool) -> PathBuf {
    let candidates = shipped_candidates(given);
    match candidates.iter().position(|p| holds(p)) {
        Some(0) | None => given.to_path_buf(),
        Some(i) => {
            eprintln!(
                "note: {what} {} is not in the working directory; using {}",
                given.display(),
                candidates[i].display()
            );
            candidates[i].clone()
        }
    }
}

/// Points `weights_dir` at the first candidate of [`shipped_candidates`] that holds an ensemble
/// (an `ensemble.json`: an empty or half-written directory here does not hide the shipped one).
pub fn locate_weights(fe: &mut field_estimator::FieldEstimatorParams) {
    let found = shipped_where(Path::new(&fe.weights_dir), "weights_dir", |p| {
        p.join("ensemble.json").is_file()
    });
    fe.weights_dir = found.to_string_lossy().into_owned();
}

/// Why an ensemble's weights directory cannot be used, when it is not there: every place looked.
pub fn weights_missing(weights_dir: &str) -> Option<String> {
    let dir = Path::new(weights_dir);
    if dir.join("ensemble.json").is_file() {
        return None;
    }
    let looked: Vec<String> = shipped_candidates(dir)
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    Some(format!(
        "no ensemble at weights_dir {weights_dir}: looked in {} (set ASV_MODELS to the directory holding the models, or weights_dir to an absolute path)",
        looked.join(", ")
    ))
}

/// The field model `fe` names; an ensemble whose weights are nowhere is an error that says where
/// they were looked for.
pub fn build_model(
    fe: &field_estimator::FieldEstimatorParams,
) -> Result<Box<dyn field_estimator::FieldModel>> {
    if fe.model == ModelKind::Ensemble
        && let Some(why) = weights_missing(&fe.weights_dir)
    {
        anyhow::bail!(why);
    }
    Ok(field_estimator::build(fe)?)
}

/// The parameter files a directory of parameters may hold (`--params DIR`).
pub const PARAM_FILES: [&str; 4] = [
    "scenario.yaml",
    "field_estimator.yaml",
    "planner.yaml",
    "waypoint_follower.yaml",
];

/// `source` is a parameter file or a directory holding at least one of [`PARAM_FILES`]: a
/// missing or misspelled path or an unrelated directory is an error that names it, never a run
/// on the defaults.
pub fn check_params_source(source: &Path) -> Result<()> {
    let expected = PARAM_FILES.join(", ");
    if source.is_file() {
        return Ok(());
    }
    if !source.is_dir() {
        anyhow::bail!(
            "--params {}: no such file or directory (the shipped presets are params/ and params/authors_code/ at the repository root)",
            source.display()
        );
    }
    if !PARAM_FILES.iter().any(|f| source.join(f).is_file()) {
        anyhow::bail!(
            "--params {}: holds none of the parameter files ({expected})",
            source.display()
        );
    }
    Ok(())
}

/// The files that mark the directory of a mission, in process (`asv mission`) or through the
/// nodes (`asv launch`): neither command writes into the other's, or its own earlier, run.
pub const MISSION_MARKERS: &[&str] = &["summary.json", "steps.csv", "metadata.yaml"];

/// Refuses an output directory that holds an earlier run (any of its `markers` files): results
/// are never overwritten.
pub fn fresh_out(out: &Path, markers: &[&str]) -> Result<()> {
    if let Some(marker) = markers.iter().find(|m| out.join(m).exists()) {
        anyhow::bail!(
            "{} already holds a run ({marker}); choose another --out",
            out.display()
        );
    }
    Ok(())
}

/// The options that choose one mission, shared by `asv mission` (in process) and `asv launch`
/// (through the nodes), so the same options give the same mission.
#[derive(clap::Args)]
pub struct MissionChoice {
    /// Scenario seed (default: the first scenario of the held-out test partition).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Field model: ensemble, gp or myopic (default: the parameter files).
    #[arg(long)]
    pub model: Option<ModelKind>,
    /// Planner: eps_greedy, value_greedy, uncertainty_greedy, mcts, orienteering (default: the
    /// parameter files).
    #[arg(long)]
    pub planner: Option<planner::Algorithm>,
    /// Path budget \[cells\] (default: the parameter files, the paper's 300).
    #[arg(long)]
    pub budget: Option<f64>,
}

impl MissionChoice {
    /// The scenario seed, and the model, planner and budget applied to the parameters.
    pub fn apply(
        &self,
        fe: &mut field_estimator::FieldEstimatorParams,
        pp: &mut planner::PlannerParams,
    ) -> u64 {
        if let Some(m) = self.model {
            fe.model = m;
        }
        if let Some(p) = self.planner {
            pp.algorithm = p;
        }
        if let Some(b) = self.budget {
            pp.budget_cells = b;
        }
        self.seed.unwrap_or(asv_core::Split::Test.base())
    }
}

/// One name of a comma-separated option (`--models "gp, myopic"`): spaces around it are allowed.
pub fn trimmed<T: std::str::FromStr>(s: &str) -> Result<T, T::Err> {
    s.trim().parse()
}

/// Writes `value` to `path` as pretty-printed JSON, as [`write_file`] does.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    write_file(path, serde_json::to_string_pretty(value)?.as_bytes())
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
