//! `asv eval`: the paper's experiment: every (model, policy) pair over the same held-out
//! scenarios, in process and in parallel, with Tables I and II and the figures.

use crate::plot::{
    LinePanel, MapPicture, Series, write_boxplot_png, write_lines_png, write_panels_png,
};
use anyhow::{Context, Result, bail};
use asv_core::Split;
use asv_mission::stats::{Ratio, Statistic, mean_std, median, over_distance, paired_ratio};
use asv_mission::{Estimate, MissionSetup, episode};
use clap::{Args, Subcommand};
use field_estimator::{FieldEstimatorParams, ModelKind};
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use planner::PlannerParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    #[command(subcommand)]
    command: Option<EvalCommand>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand)]
enum EvalCommand {
    /// Combine the shards of one evaluation (`asv eval --shard K/N`, each in its own --out) into
    /// the tables, files and figures of the unsharded run.
    Merge {
        /// The shards' output directories, all N of them, in any order.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Args)]
struct RunArgs {
    /// Directory of the parameter files (scenario.yaml, field_estimator.yaml, planner.yaml).
    #[arg(long, default_value = "params")]
    params: PathBuf,
    /// Field models, comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = super::trimmed::<ModelKind>, default_value = "ensemble,gp,myopic")]
    models: Vec<ModelKind>,
    /// Policies, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = super::trimmed::<planner::Algorithm>,
        default_value = "eps_greedy,value_greedy,uncertainty_greedy,orienteering,mcts"
    )]
    policies: Vec<planner::Algorithm>,
    /// Scenarios per pair (seeds seed_base, seed_base + 1, ...).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// First scenario seed (default: the start of the held-out test partition).
    #[arg(long)]
    seed_base: Option<u64>,
    /// Path budget \[cells\] (default: params/planner.yaml, the paper's 300).
    #[arg(long)]
    budget: Option<f64>,
    /// Run only shard K of N (1 <= K <= N): every N-th (model, policy, scenario) episode from the
    /// K-th on, written to --out for `asv eval merge` (a cluster's job array runs the N shards).
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(u64, u64)>,
    /// Output directory (required).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn parse_shard(text: &str) -> std::result::Result<(u64, u64), String> {
    let (k, n) = text
        .split_once('/')
        .ok_or_else(|| format!("`{text}`: expected K/N, e.g. 3/10"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u64>()
            .map_err(|e| format!("`{text}`: {v}: {e}"))
    };
    let (k, n) = (parse(k)?, parse(n)?);
    if k == 0 || k > n {
        return Err(format!("`{text}`: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// What one evaluation is: everything its tables depend on besides its episodes. A shard writes
/// it (shard.json) beside its episodes, and a merge checks that every shard has the same one.
#[derive(Serialize, Deserialize, Clone, PartialEq, Debug)]
struct Setup {
    models: Vec<String>,
    policies: Vec<String>,
    episodes: u64,
    seed_base: u64,
    budget: f64,
    sensor_sampling: asv_core::Sampling,
    uncertainty_source: planner::UncertaintySource,
    sim: sensor_sim::SensorSimParams,
    field_estimator: FieldEstimatorParams,
    planner: PlannerParams,
}

/// A shard's record of itself (shard.json).
#[derive(Serialize, Deserialize)]
struct ShardFile {
    format: String,
    shard: (u64, u64),
    wall_s: f64,
    setup: Setup,
}

const SHARD_FORMAT: &str = "asv-eval-shard-1";

/// The paper's Table I (nRMSE per model, mean over policies) and Table II (ensemble per policy).
const PAPER_MODELS: [(&str, &str); 3] = [
    ("gp", "0.9350 ± 0.5623"),
    ("myopic", "0.6243 ± 0.2300"),
    ("ensemble", "0.1568 ± 0.2856"),
];
const PAPER_POLICIES: [(&str, &str, &str); 5] = [
    ("eps_greedy", "0.6774 ± 0.3024", "0.5053 ± 0.3043"),
    ("value_greedy", "0.2794 ± 0.2183", "0.7594 ± 0.1621"),
    ("uncertainty_greedy", "0.2097 ± 0.1823", "0.8085 ± 0.1315"),
    ("orienteering", "0.1434 ± 0.1385", "0.8491 ± 0.1122"),
    ("mcts", "0.1561 ± 0.1473", "0.8563 ± 0.1099"),
];

/// One episode of the evaluation, as a shard stores it (runs.jsonl: full precision, so that a
/// merge reproduces the unsharded tables exactly).
#[derive(Serialize, Deserialize)]
struct Run {
    model: String,
    policy: String,
    episode: u64,
    seed: u64,
    steps: Vec<episode::StepRecord>,
    /// Every position the vessel stopped at, the start first.
    path: Vec<planner::Cell>,
}

/// One claim of the paper: a ratio between two groups of paired episodes.
struct Claim {
    what: &'static str,
    /// The paper's figure, as the ratio (a relative difference r means 1 + r).
    paper: f64,
    /// The same ratio from our episodes.
    ours: Ratio,
    /// How the ratio reads: a relative difference of nRMSE, or a cost factor.
    kind: ClaimKind,
}

#[derive(Clone, Copy, PartialEq)]
enum ClaimKind {
    /// `statistic(a) / statistic(b) - 1`, in percent.
    Relative,
    /// `statistic(a) / statistic(b)`, a factor.
    Factor,
}

impl Claim {
    fn row(&self) -> String {
        match self.kind {
            ClaimKind::Relative => format!(
                "| {} | {:+.1} % | {:+.1} % ± {:.1} | {:+.1} points |",
                self.what,
                100.0 * (self.paper - 1.0),
                100.0 * (self.ours.value - 1.0),
                100.0 * self.ours.se,
                100.0 * (self.ours.value - self.paper)
            ),
            ClaimKind::Factor => format!(
                "| {} | {:.1}x | {:.3}x ± {:.3} | {:.4} of the paper's |",
                self.what,
                self.paper,
                self.ours.value,
                self.ours.se,
                self.ours.value / self.paper
            ),
        }
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "claim": self.what, "paper_ratio": self.paper,
            "ours_ratio": self.ours.value, "ours_ratio_se": self.ours.se,
        })
    }
}

pub fn run(args: EvalArgs) -> Result<()> {
    match args.command {
        Some(EvalCommand::Merge { shards, out }) => merge(&shards, &out),
        None => evaluate(args.run),
    }
}

fn evaluate(args: RunArgs) -> Result<()> {
    let Some(out) = args.out.clone() else {
        bail!("--out DIR is required: where the evaluation writes its tables and figures");
    };
    super::fresh_out(&out, &["summary.json", "shard.json"])?;
    let mut mission = super::load_mission_params(&args.params)?;
    if let Some(b) = args.budget {
        mission.planner.budget_cells = b;
    }
    let (fe, pp) = (&mission.field_estimator, &mission.planner);
    // The tables and the shards name them as they are written in parameter files.
    let models: Vec<String> = args.models.iter().map(ToString::to_string).collect();
    let policies: Vec<String> = args.policies.iter().map(ToString::to_string).collect();
    if models.is_empty() || policies.is_empty() || args.episodes == 0 {
        bail!("need at least one model, one policy and one episode");
    }
    // Every name checked before the long run starts; the ensemble read and set up once.
    let ensemble = check_names(&models, &args.policies, fe, pp)?;
    let seed_base = args.seed_base.unwrap_or(Split::Test.base());
    if Split::of_seed(seed_base) != Some(Split::Test) {
        eprintln!("warning: seed base {seed_base} is not in the held-out test partition");
    }
    let (shard, of) = args.shard.unwrap_or((1, 1));
    let jobs = shard_jobs(&models, &policies, args.episodes, (shard, of));

    let bar = ProgressBar::new(jobs.len() as u64).with_style(
        ProgressStyle::with_template(
            "eval [{bar:40}] {pos}/{len} episodes, elapsed {elapsed}, eta {eta}",
        )
        .context("progress bar template")?,
    );
    let started = std::time::Instant::now();
    // One episode per task: rayon otherwise runs a run of episodes as one sequential piece that
    // the other core cannot take from, and the last such piece ran alone for minutes.
    let runs: Vec<Run> = jobs
        .into_par_iter()
        .with_max_len(1)
        .progress_with(bar.clone())
        .map(|(model, policy, e)| -> Result<Run> {
            let seed = seed_base + e;
            let pair = MissionSetup {
                field_estimator: FieldEstimatorParams {
                    model: model.parse()?,
                    ..mission.field_estimator.clone()
                },
                planner: PlannerParams {
                    algorithm: policy.parse()?,
                    ..mission.planner.clone()
                },
                ..mission.clone()
            };
            let scenario = pair.scenario(seed)?;
            let mut m = field_estimator::build_with(&pair.field_estimator, ensemble.as_ref())?;
            let result = pair
                .run(&scenario, m.as_mut(), Estimate::WhenRead, &mut |_, _| {})
                .with_context(|| format!("{model} + {policy}, scenario {seed}"))?;
            Ok(Run {
                model,
                policy,
                episode: e,
                seed,
                steps: result.steps,
                path: result.path,
            })
        })
        .collect::<Result<_>>()?;
    bar.finish();
    let wall_s = started.elapsed().as_secs_f64();
    let setup = Setup {
        models,
        policies,
        episodes: args.episodes,
        seed_base,
        budget: pp.budget_cells,
        sensor_sampling: mission.sim.sensor.sampling,
        uncertainty_source: pp.uncertainty_source,
        sim: mission.sim.clone(),
        field_estimator: fe.clone(),
        planner: pp.clone(),
    };
    if args.shard.is_some() {
        return write_shard(&out, (shard, of), wall_s, setup, &runs);
    }
    report(&setup, &runs, &format!("{wall_s:.0} s wall"), &out)
}

/// Checks each policy's parameters and reads the ensemble, once, when a model needs it (each
/// episode gets a copy): an error naming the model or policy that cannot run.
fn check_names(
    models: &[String],
    policies: &[planner::Algorithm],
    fe: &FieldEstimatorParams,
    pp: &PlannerParams,
) -> Result<Option<field_estimator::ensemble::Ensemble>> {
    let mut ensemble = None;
    for m in models {
        if m == "ensemble" && ensemble.is_none() {
            if let Some(why) = super::weights_missing(&fe.weights_dir) {
                bail!("model `{m}`: {why}");
            }
            let dir = std::path::Path::new(&fe.weights_dir);
            let loaded = field_estimator::ensemble::Ensemble::load(dir)
                .with_context(|| format!("model `{m}`"))?;
            ensemble = Some(loaded);
        }
    }
    for &algorithm in policies {
        asv_core::NodeParams::validate(&PlannerParams {
            algorithm,
            ..pp.clone()
        })
        .with_context(|| format!("policy `{algorithm}`"))?;
    }
    Ok(ensemble)
}

/// The (model, policy, episode) jobs of shard `shard` of `of`: every `of`-th of them in the order
/// model, policy, episode, from the `shard`-th (1-based).
fn shard_jobs(
    models: &[String],
    policies: &[String],
    episodes: u64,
    (shard, of): (u64, u64),
) -> Vec<(String, String, u64)> {
    models
        .iter()
        .flat_map(|m| {
            policies
                .iter()
                .flat_map(move |p| (0..episodes).map(move |e| (m.clone(), p.clone(), e)))
        })
        .enumerate()
        .filter(|(i, _)| *i as u64 % of == shard - 1)
        .map(|(_, job)| job)
        .collect()
}

/// A shard's output: shard.json (the setup) and runs.jsonl (one episode per line).
fn write_shard(
    out: &Path,
    shard: (u64, u64),
    wall_s: f64,
    setup: Setup,
    runs: &[Run],
) -> Result<()> {
    let mut lines = String::new();
    for r in runs {
        lines.push_str(&serde_json::to_string(r)?);
        lines.push('\n');
    }
    super::write_file(&out.join("runs.jsonl"), lines.as_bytes())?;
    let file = ShardFile {
        format: SHARD_FORMAT.into(),
        shard,
        wall_s,
        setup,
    };
    super::write_json(&out.join("shard.json"), &file)?;
    println!(
        "shard {}/{}: {} episodes in {wall_s:.0} s; wrote {} (combine the shards with `asv eval merge`)",
        shard.0,
        shard.1,
        runs.len(),
        out.display()
    );
    Ok(())
}

/// `asv eval merge`: every shard of one evaluation, each once, with the same setup; their
/// episodes in the unsharded run's order, then its report.
fn merge(dirs: &[PathBuf], out: &Path) -> Result<()> {
    super::fresh_out(out, &["summary.json"])?;
    let mut shards: Vec<(ShardFile, Vec<Run>, &PathBuf)> = Vec::new();
    for dir in dirs {
        let path = dir.join("shard.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{}: not an `asv eval --shard` output", dir.display()))?;
        let file: ShardFile = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a shard record", path.display()))?;
        if file.format != SHARD_FORMAT {
            bail!(
                "{}: format {}, expected {SHARD_FORMAT}",
                path.display(),
                file.format
            );
        }
        let (k, n) = file.shard;
        if k == 0 || k > n {
            bail!("{}: shard {k}/{n} (need 1 <= K <= N)", path.display());
        }
        let path = dir.join("runs.jsonl");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let runs = text
            .lines()
            .enumerate()
            .map(|(i, l)| {
                serde_json::from_str::<Run>(l)
                    .with_context(|| format!("{} line {}", path.display(), i + 1))
            })
            .collect::<Result<Vec<_>>>()?;
        shards.push((file, runs, dir));
    }
    let Some((first, _, first_dir)) = shards.first() else {
        bail!("no shards to merge");
    };
    let (setup, of) = (first.setup.clone(), first.shard.1);
    // Shards may run on machines that keep the weights at other paths: the rest must agree.
    let comparable = |s: &Setup| {
        let mut s = s.clone();
        s.field_estimator.weights_dir.clear();
        s
    };
    let mut seen = vec![None; of as usize];
    for (file, _, dir) in &shards {
        if file.shard.1 != of {
            bail!(
                "{} is shard {}/{} but {} is one of {of}",
                dir.display(),
                file.shard.0,
                file.shard.1,
                first_dir.display()
            );
        }
        if comparable(&file.setup) != comparable(&setup) {
            bail!(
                "{} is a shard of another evaluation than {} (its models, policies, scenarios or parameters differ)",
                dir.display(),
                first_dir.display()
            );
        }
        let k = file.shard.0 as usize - 1;
        if let Some(other) = seen[k].replace(dir) {
            bail!(
                "shard {}/{of} twice: {} and {}",
                k + 1,
                other.display(),
                dir.display()
            );
        }
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        bail!("shard {}/{of} is missing", k + 1);
    }
    let index = |r: &Run| {
        let m = setup.models.iter().position(|x| *x == r.model);
        let p = setup.policies.iter().position(|x| *x == r.policy);
        (m, p, r.episode)
    };
    let expected = setup.models.len() * setup.policies.len() * setup.episodes as usize;
    let wall: Vec<f64> = shards.iter().map(|(file, _, _)| file.wall_s).collect();
    let mut runs: Vec<Run> = shards.into_iter().flat_map(|(_, runs, _)| runs).collect();
    runs.sort_by_key(index);
    let complete = runs.len() == expected
        && runs.iter().enumerate().all(|(i, r)| {
            let (m, p, e) = index(r);
            let per_model = setup.policies.len() * setup.episodes as usize;
            e < setup.episodes
                && r.seed == setup.seed_base + e
                && m.zip(p).is_some_and(|(m, p)| {
                    m * per_model + p * setup.episodes as usize + e as usize == i
                })
        });
    if !complete {
        bail!(
            "the shards hold {} episodes, not the {expected} distinct ones of their evaluation",
            runs.len()
        );
    }
    let total: f64 = wall.iter().sum();
    let longest = wall.iter().fold(0.0f64, |a, &b| a.max(b));
    let timing = format!("{of} shards, {total:.0} s wall in all, the longest {longest:.0} s");
    report(&setup, &runs, &timing, out)
}

/// The tables, files and figures of an evaluation from its episodes.
fn report(setup: &Setup, runs: &[Run], timing: &str, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let claims = claims(runs, &setup.models, &setup.policies);
    let summary = summary_json(setup, runs, &claims);
    super::write_json(&out.join("summary.json"), &summary)?;
    super::write_file(&out.join("episodes.csv"), episodes_csv(runs).as_bytes())?;
    let table_model = table_model(&setup.models);
    let md = table_md(setup, runs, timing, table_model, &claims);
    super::write_file(&out.join("table.md"), md.as_bytes())?;
    write_figures(setup, runs, table_model, out)?;
    print!("{md}");
    println!("wrote {}", out.display());
    Ok(())
}

/// The model of Table II, the curves and the trajectories: the ensemble when it ran, else the first.
fn table_model(models: &[String]) -> &str {
    if models.iter().any(|m| m == "ensemble") {
        "ensemble"
    } else {
        models[0].as_str()
    }
}

/// `summary.json`: each model / policy pair's figures, Table I and the paper's claims.
fn summary_json(setup: &Setup, runs: &[Run], claims: &[Claim]) -> serde_json::Value {
    let (models, policies) = (&setup.models, &setup.policies);
    let mut results = Vec::new();
    for m in models {
        for p in policies {
            let mine: Vec<&Run> = runs
                .iter()
                .filter(|r| &r.model == m && &r.policy == p)
                .collect();
            let last = |f: &dyn Fn(&episode::StepRecord) -> f64| -> Vec<f64> {
                mine.iter().filter_map(|r| r.steps.last().map(f)).collect()
            };
            let (nm, ns) = mean_std(&last(&|s| s.nrmse));
            let (im, is) = mean_std(&last(&|s| s.iou));
            // Decisions only: each episode's last record is the state after the last move.
            let all = |f: &dyn Fn(&episode::StepRecord) -> f64| -> Vec<f64> {
                mine.iter()
                    .flat_map(|r| {
                        let decisions = r.steps.len().saturating_sub(1);
                        r.steps[..decisions].iter().map(f)
                    })
                    .collect()
            };
            // The model's time: the decisions whose maps were estimated.
            let estimated = |f: &dyn Fn(&episode::StepRecord) -> f64| -> Vec<f64> {
                mine.iter()
                    .flat_map(|r| {
                        let decisions = r.steps.len().saturating_sub(1);
                        r.steps[..decisions].iter().filter(|s| s.estimated).map(f)
                    })
                    .collect()
            };
            results.push(serde_json::json!({
                "model": m, "policy": p,
                "nrmse_mean": nm, "nrmse_std": ns, "iou_mean": im, "iou_std": is,
                "nrmse_median": median(&last(&|s| s.nrmse)),
                "iou_median": median(&last(&|s| s.iou)),
                "plan_ms_median": median(&all(&|s| s.plan_ms)),
                "model_ms_median": median(&estimated(&|s| s.model_ms)),
                "n": mine.len(),
            }));
        }
    }
    let table1: Vec<serde_json::Value> = models
        .iter()
        .map(|m| {
            let v = pooled(runs, m, policies, &|s| s.nrmse);
            let (mean, std) = mean_std(&v);
            serde_json::json!({"model": m, "nrmse_median": median(&v), "nrmse_mean": mean, "nrmse_std": std, "n": v.len()})
        })
        .collect();
    serde_json::json!({
        "episodes": setup.episodes, "seed_base": setup.seed_base, "budget": setup.budget,
        "sensor_sampling": setup.sensor_sampling, "uncertainty_source": setup.uncertainty_source,
        "results": results, "table1": table1,
        "claims": claims.iter().map(Claim::json).collect::<Vec<_>>(),
    })
}

/// `episodes.csv`: every record of every episode.
fn episodes_csv(runs: &[Run]) -> String {
    let mut csv = String::from(
        "model,policy,episode,seed,step,row,col,distance_cells,observations,rmse,nrmse,iou,nll,within_2_sigma,estimated,plan_ms,model_ms\n",
    );
    for r in runs {
        for s in &r.steps {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{:.4},{},{:.6},{:.6},{:.6},{:.6},{:.6},{},{:.3},{:.3}\n",
                r.model,
                r.policy,
                r.episode,
                r.seed,
                s.step,
                s.position.0,
                s.position.1,
                s.distance_cells,
                s.observations,
                s.rmse,
                s.nrmse,
                s.iou,
                s.nll,
                s.within_2_sigma,
                u8::from(s.estimated),
                s.plan_ms,
                s.model_ms
            ));
        }
    }
    csv
}

/// `table.md`: Tables I and II beside the paper's, and the paper's claims.
fn table_md(
    setup: &Setup,
    runs: &[Run],
    timing: &str,
    table_model: &str,
    claims: &[Claim],
) -> String {
    let (models, policies) = (&setup.models, &setup.policies);
    let (seed_base, episodes) = (setup.seed_base, setup.episodes);
    let fmt = |v: &[f64]| {
        let (m, s) = mean_std(v);
        format!("{m:.4} ± {s:.4}")
    };
    let mut md = format!(
        "# Evaluation\n\n{} episodes per pair (seeds {seed_base}..{}), budget {} cells, {timing}.\n\n\
         ## Table I: normalised RMSE per model (all policies)\n\n| model | median | mean ± std | paper (median ± std) |\n|---|---|---|---|\n",
        episodes,
        seed_base + episodes - 1,
        setup.budget,
    );
    for m in models {
        let paper = PAPER_MODELS
            .iter()
            .find(|(k, _)| k == m)
            .map_or("-", |(_, v)| v);
        let v = pooled(runs, m, policies, &|s| s.nrmse);
        md.push_str(&format!(
            "| {m} | {:.4} | {} | {paper} |\n",
            median(&v),
            fmt(&v)
        ));
    }
    md.push_str(&format!(
        "\n## Table II: per policy, model `{table_model}`\n\n| policy | nRMSE | paper nRMSE | IoU | paper IoU |\n|---|---|---|---|---|\n"
    ));
    for p in policies {
        let (pn, pi) = PAPER_POLICIES
            .iter()
            .find(|(k, _, _)| k == p)
            .map_or(("-", "-"), |(_, n, i)| (*n, *i));
        let pn = if table_model == "ensemble" { pn } else { "-" };
        let pi = if table_model == "ensemble" { pi } else { "-" };
        md.push_str(&format!(
            "| {p} | {} | {pn} | {} | {pi} |\n",
            fmt(&pooled(runs, table_model, std::slice::from_ref(p), &|s| s.nrmse)),
            fmt(&pooled(runs, table_model, std::slice::from_ref(p), &|s| s.iou))
        ));
    }
    md.push_str(
        "\nEach episode's final nRMSE (RMSE over unobserved cells divided by its value at the first \
         decision) and IoU (tau = 0.05); ± is the population standard deviation (numpy's default). \
         Table I pools all episodes of all policies and, as the paper's (its plotting script takes \
         the median), leads with the median; Table II reports means, as the paper's does. The \
         paper's Table I ensemble value (0.1568) is not the mean of its own Table II (0.2932).\n",
    );
    if !claims.is_empty() {
        md.push_str(
            "\n## The paper's claims\n\n| claim | paper | ours ± SE | ours - paper |\n|---|---|---|---|\n",
        );
        for c in claims {
            md.push_str(&c.row());
            md.push('\n');
        }
        md.push_str(&format!(
            "\nEach claim is a ratio of two groups of episodes paired by scenario (and policy, for \
             Table I); SE: the standard deviation of that ratio over {} bootstrap resamples of the \
             pairs (seeded). Relative differences: ratio - 1.\n",
            asv_mission::stats::BOOTSTRAP
        ));
    }
    md
}

/// `boxplot.png`, `curves.png` and `trajectories.png`.
fn write_figures(setup: &Setup, runs: &[Run], table_model: &str, out: &Path) -> Result<()> {
    let (models, policies) = (&setup.models, &setup.policies);
    let seed_base = setup.seed_base;
    write_boxplot_png(
        "Final normalised RMSE per model / policy",
        "final nRMSE",
        &final_nrmse_groups(runs, models, policies),
        &out.join("boxplot.png"),
    )?;
    let panel = |name: &str, y_max, metric| LinePanel {
        title: format!("{name} over distance ({table_model}, mean ± 1 std)"),
        x_desc: "distance travelled [cells of the budget]".into(),
        y_desc: name.into(),
        y_max,
        series: distance_curves(runs, table_model, policies, setup.budget, metric),
    };
    write_lines_png(
        &[
            panel("nRMSE", None, |s| s.nrmse),
            panel("IoU", Some(1.0), |s| s.iou),
        ],
        &out.join("curves.png"),
    )?;
    let scenario = sensor_sim::generate(&setup.sim.scenario, seed_base)?;
    let pics: Vec<MapPicture> = policies
        .iter()
        .filter_map(|p| {
            runs.iter()
                .find(|r| r.model == table_model && &r.policy == p && r.episode == 0)
                .map(|r| MapPicture {
                    title: format!(
                        "{p}: nRMSE {:.3}",
                        r.steps.last().map_or(f64::NAN, |s| s.nrmse)
                    ),
                    size: scenario.field.size,
                    values: &scenario.field.data,
                    water: Some(&scenario.land.water),
                    marker: None,
                    arrow: None,
                    observed: &[],
                    path: &r.path,
                    colour_bar_label: String::new(),
                })
        })
        .collect();
    write_panels_png(&pics, 3, &out.join("trajectories.png"))?;
    Ok(())
}

/// Final nRMSE of every episode, grouped by model / policy.
fn final_nrmse_groups(
    runs: &[Run],
    models: &[String],
    policies: &[String],
) -> Vec<(String, Vec<f32>)> {
    models
        .iter()
        .flat_map(|m| policies.iter().map(move |p| (m, p)))
        .map(|(m, p)| {
            let v = runs
                .iter()
                .filter(|r| &r.model == m && &r.policy == p)
                .filter_map(|r| r.steps.last().map(|s| s.nrmse as f32))
                .collect();
            (format!("{m}/{p}"), v)
        })
        .collect()
}

/// Per policy and cell of distance travelled: mean and std of a metric over all episodes, each
/// holding its value from its last decision on to the end of the budget ([`over_distance`]), so
/// that policies with short and long steps compare at the same distance.
fn distance_curves(
    runs: &[Run],
    model: &str,
    policies: &[String],
    budget_cells: f64,
    metric: fn(&episode::StepRecord) -> f64,
) -> Vec<Series> {
    let until = budget_cells.ceil().max(0.0) as usize;
    policies
        .iter()
        .map(|p| {
            let eps: Vec<Vec<f64>> = runs
                .iter()
                .filter(|r| r.model == model && &r.policy == p)
                .map(|r| {
                    let points: Vec<(f64, f64)> = r
                        .steps
                        .iter()
                        .map(|s| (s.distance_cells, metric(s)))
                        .collect();
                    over_distance(&points, until)
                })
                .collect();
            let points = (0..=until)
                .map(|d| {
                    let v: Vec<f64> = eps.iter().map(|e| e[d]).collect();
                    let (m, s) = mean_std(&v);
                    (d as f64, m, s)
                })
                .collect();
            (p.clone(), points)
        })
        .collect()
}

/// Final values of a metric of `model`'s episodes over `policies`, policy by policy, each in
/// episode order (so two models' vectors pair episode by episode).
fn pooled(
    runs: &[Run],
    model: &str,
    policies: &[String],
    metric: &dyn Fn(&episode::StepRecord) -> f64,
) -> Vec<f64> {
    policies
        .iter()
        .flat_map(|p| {
            let mut mine: Vec<&Run> = runs
                .iter()
                .filter(|r| r.model == model && &r.policy == p)
                .collect();
            mine.sort_by_key(|r| r.episode);
            mine.into_iter()
                .filter_map(|r| r.steps.last().map(metric))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Mean planning time per decision of each of `model` + `policy`'s episodes, in episode order.
fn plan_ms_per_episode(runs: &[Run], model: &str, policy: &str) -> Vec<f64> {
    let mut mine: Vec<&Run> = runs
        .iter()
        .filter(|r| r.model == model && r.policy == policy)
        .collect();
    mine.sort_by_key(|r| r.episode);
    mine.iter()
        .map(|r| {
            let decisions = r.steps.len().saturating_sub(1);
            let v: Vec<f64> = r.steps[..decisions].iter().map(|s| s.plan_ms).collect();
            mean_std(&v).0
        })
        .collect()
}

/// The paper's claims that the models and policies of this run can test.
fn claims(runs: &[Run], models: &[String], policies: &[String]) -> Vec<Claim> {
    let has = |list: &[String], k: &str| list.iter().any(|x| x == k);
    let nrmse = |s: &episode::StepRecord| s.nrmse;
    let mut out = Vec::new();
    if has(models, "ensemble") {
        let ens = pooled(runs, "ensemble", policies, &nrmse);
        for (other, paper, label_median, label_mean) in [
            (
                "gp",
                0.1568 / 0.9350,
                "ensemble vs GP, Table I median nRMSE",
                "ensemble vs GP, Table I mean nRMSE",
            ),
            (
                "myopic",
                0.1568 / 0.6243,
                "ensemble vs myopic, Table I median nRMSE",
                "ensemble vs myopic, Table I mean nRMSE",
            ),
        ] {
            if has(models, other) {
                let base = pooled(runs, other, policies, &nrmse);
                for (label, stat, seed) in [
                    (label_median, Statistic::Median, 11),
                    (label_mean, Statistic::Mean, 12),
                ] {
                    out.push(Claim {
                        what: label,
                        paper,
                        ours: paired_ratio(&ens, &base, stat, seed),
                        kind: ClaimKind::Relative,
                    });
                }
            }
        }
        let one = |p: &str| pooled(runs, "ensemble", &[p.to_owned()], &nrmse);
        if has(policies, "uncertainty_greedy") {
            let greedy = one("uncertainty_greedy");
            for (p, paper, label) in [
                (
                    "orienteering",
                    0.1434 / 0.2097,
                    "orienteering vs uncertainty greedy, ensemble, mean nRMSE",
                ),
                (
                    "mcts",
                    0.1561 / 0.2097,
                    "MCTS vs uncertainty greedy, ensemble, mean nRMSE",
                ),
            ] {
                if has(policies, p) {
                    out.push(Claim {
                        what: label,
                        paper,
                        ours: paired_ratio(&one(p), &greedy, Statistic::Mean, 13),
                        kind: ClaimKind::Relative,
                    });
                }
            }
        }
        if has(policies, "orienteering") && has(policies, "mcts") {
            out.push(Claim {
                what: "planning time per decision, orienteering / MCTS (ensemble, means)",
                paper: 10.0,
                ours: paired_ratio(
                    &plan_ms_per_episode(runs, "ensemble", "orienteering"),
                    &plan_ms_per_episode(runs, "ensemble", "mcts"),
                    Statistic::Mean,
                    14,
                ),
                kind: ClaimKind::Factor,
            });
        }
    }
    out
}
