//! `asv eval`: the paper's experiment: every (model, policy) pair over the same held-out
//! scenarios, in process and in parallel, with Tables I and II and the figures.

use crate::episode::{self, Episode};
use crate::plot::{
    LinePanel, MapPicture, Series, write_boxplot_png, write_lines_png, write_panels_png,
};
use anyhow::{Context, Result, bail};
use clap::Args;
use field_estimator::FieldEstimatorParams;
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use planner::PlannerParams;
use rayon::prelude::*;
use sensor_sim::Split;
use std::path::PathBuf;

#[derive(Args)]
pub struct EvalArgs {
    /// Directory of the parameter files (scenario.yaml, field_estimator.yaml, planner.yaml).
    #[arg(long, default_value = "params")]
    params: PathBuf,
    /// Field models, comma-separated.
    #[arg(long, default_value = "ensemble,gp,myopic")]
    models: String,
    /// Policies, comma-separated.
    #[arg(
        long,
        default_value = "eps_greedy,value_greedy,uncertainty_greedy,orienteering,mcts"
    )]
    policies: String,
    /// Scenarios per pair (seeds seed_base, seed_base + 1, ...).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// First scenario seed (default: the start of the held-out test partition).
    #[arg(long)]
    seed_base: Option<u64>,
    /// Path budget [cells] (default: params/planner.yaml, the paper's 300).
    #[arg(long)]
    budget: Option<f64>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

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

struct Run {
    model: String,
    policy: String,
    episode: u64,
    seed: u64,
    result: Episode,
}

fn list(text: &str) -> Vec<String> {
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect()
}

/// Mean and (population) standard deviation.
fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt(),
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

pub fn run(args: EvalArgs) -> Result<()> {
    let super::MissionParams {
        sim,
        field_estimator: fe,
        planner: mut pp,
    } = super::load_mission_params(&args.params)?;
    if let Some(b) = args.budget {
        pp.budget_cells = b;
    }
    let models = list(&args.models);
    let policies = list(&args.policies);
    if models.is_empty() || policies.is_empty() || args.episodes == 0 {
        bail!("need at least one model, one policy and one episode");
    }
    // Check every name before the long run starts. The ensemble is read and set up here, once:
    // each episode gets a copy.
    let mut ensemble = None;
    for m in &models {
        asv_runtime::NodeParams::validate(&FieldEstimatorParams {
            model: m.clone(),
            ..fe.clone()
        })
        .with_context(|| format!("model `{m}`"))?;
        if m == "ensemble" && ensemble.is_none() {
            let dir = std::path::Path::new(&fe.weights_dir);
            let loaded = field_estimator::ensemble::Ensemble::load(dir)
                .with_context(|| format!("model `{m}`: the weights in {}", dir.display()))?;
            ensemble = Some(loaded);
        }
    }
    for p in &policies {
        asv_runtime::NodeParams::validate(&PlannerParams {
            algorithm: p.clone(),
            ..pp.clone()
        })
        .with_context(|| format!("policy `{p}`"))?;
    }
    let seed_base = args.seed_base.unwrap_or(Split::Test.base());
    if Split::of_seed(seed_base) != Some(Split::Test) {
        eprintln!("warning: seed base {seed_base} is not in the held-out test partition");
    }
    let jobs: Vec<(String, String, u64)> = models
        .iter()
        .flat_map(|m| {
            policies
                .iter()
                .flat_map(move |p| (0..args.episodes).map(move |e| (m.clone(), p.clone(), e)))
        })
        .collect();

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
            let scenario = sensor_sim::generate(&sim.scenario, seed)?;
            let mut sensor = episode::sensor_for(seed, sim.sensor.noise_std);
            let params = FieldEstimatorParams {
                model: model.clone(),
                ..fe.clone()
            };
            let mut m = field_estimator::build_with(&params, ensemble.as_ref())?;
            let mut p = planner::build(&PlannerParams {
                algorithm: policy.clone(),
                seed: episode::planner_seed(pp.seed, seed),
                ..pp.clone()
            })?;
            let n = scenario.field.size;
            let result = episode::run(
                &scenario.field,
                &mut sensor,
                m.as_mut(),
                p.as_mut(),
                episode::start_cell(n),
                pp.budget_cells,
                &mut |_, _| {},
            )
            .with_context(|| format!("{model} + {policy}, scenario {seed}"))?;
            Ok(Run {
                model,
                policy,
                episode: e,
                seed,
                result,
            })
        })
        .collect::<Result<_>>()?;
    bar.finish();
    let wall_s = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;

    // summary.json
    let mut results = Vec::new();
    for m in &models {
        for p in &policies {
            let mine: Vec<&Run> = runs
                .iter()
                .filter(|r| &r.model == m && &r.policy == p)
                .collect();
            let last = |f: &dyn Fn(&episode::StepRecord) -> f64| -> Vec<f64> {
                mine.iter()
                    .filter_map(|r| r.result.steps.last().map(f))
                    .collect()
            };
            let (nm, ns) = mean_std(&last(&|s| s.nrmse));
            let (im, is) = mean_std(&last(&|s| s.iou));
            // Decisions only: each episode's last record is the state after the last move.
            let all = |f: &dyn Fn(&episode::StepRecord) -> f64| -> Vec<f64> {
                mine.iter()
                    .flat_map(|r| {
                        let decisions = r.result.steps.len().saturating_sub(1);
                        r.result.steps[..decisions].iter().map(f)
                    })
                    .collect()
            };
            results.push(serde_json::json!({
                "model": m, "policy": p,
                "nrmse_mean": nm, "nrmse_std": ns, "iou_mean": im, "iou_std": is,
                "plan_ms_median": median(all(&|s| s.plan_ms)),
                "model_ms_median": median(all(&|s| s.model_ms)),
                "n": mine.len(),
            }));
        }
    }
    let summary = serde_json::json!({
        "episodes": args.episodes, "seed_base": seed_base, "budget": pp.budget_cells,
        "results": results,
    });
    super::write_file(
        &args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;

    // episodes.csv
    let mut csv = String::from(
        "model,policy,episode,seed,step,row,col,distance_cells,observations,rmse,nrmse,iou,nll,within_2_sigma,plan_ms,model_ms\n",
    );
    for r in &runs {
        for s in &r.result.steps {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{:.4},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.3},{:.3}\n",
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
                s.plan_ms,
                s.model_ms
            ));
        }
    }
    super::write_file(&args.out.join("episodes.csv"), csv.as_bytes())?;

    // table.md
    let finals = |m: &str, p: Option<&str>, f: &dyn Fn(&episode::StepRecord) -> f64| -> Vec<f64> {
        runs.iter()
            .filter(|r| r.model == m && p.is_none_or(|p| r.policy == p))
            .filter_map(|r| r.result.steps.last().map(f))
            .collect()
    };
    let fmt = |v: &[f64]| {
        let (m, s) = mean_std(v);
        format!("{m:.4} ± {s:.4}")
    };
    let mut md = format!(
        "# Evaluation\n\n{} episodes per pair (seeds {seed_base}..{}), budget {} cells, {:.0} s wall.\n\n\
         ## Table I: normalised RMSE per model (all policies)\n\n| model | ours | paper |\n|---|---|---|\n",
        args.episodes,
        seed_base + args.episodes - 1,
        pp.budget_cells,
        wall_s
    );
    for m in &models {
        let paper = PAPER_MODELS
            .iter()
            .find(|(k, _)| k == m)
            .map_or("-", |(_, v)| v);
        md.push_str(&format!(
            "| {m} | {} | {paper} |\n",
            fmt(&finals(m, None, &|s| s.nrmse))
        ));
    }
    let table_model = if models.iter().any(|m| m == "ensemble") {
        "ensemble"
    } else {
        models[0].as_str()
    };
    md.push_str(&format!(
        "\n## Table II: per policy, model `{table_model}`\n\n| policy | nRMSE | paper nRMSE | IoU | paper IoU |\n|---|---|---|---|---|\n"
    ));
    for p in &policies {
        let (pn, pi) = PAPER_POLICIES
            .iter()
            .find(|(k, _, _)| k == p)
            .map_or(("-", "-"), |(_, n, i)| (*n, *i));
        let pn = if table_model == "ensemble" { pn } else { "-" };
        let pi = if table_model == "ensemble" { pi } else { "-" };
        md.push_str(&format!(
            "| {p} | {} | {pn} | {} | {pi} |\n",
            fmt(&finals(table_model, Some(p), &|s| s.nrmse)),
            fmt(&finals(table_model, Some(p), &|s| s.iou))
        ));
    }
    md.push_str(
        "\nMeans ± population standard deviations (numpy's default) of each episode's final nRMSE \
         (RMSE over unobserved cells divided by its value at the first decision) and IoU (tau = \
         0.05). Table I pools all episodes of all policies. The paper's Table I ensemble value \
         (0.1568) is not the mean of its own Table II (0.2932), so even a faithful reproduction \
         cannot match both.\n",
    );
    super::write_file(&args.out.join("table.md"), md.as_bytes())?;

    // Figures.
    write_boxplot_png(
        "Final normalised RMSE per model / policy",
        "final nRMSE",
        &final_nrmse_groups(&runs, &models, &policies),
        &args.out.join("boxplot.png"),
    )?;
    let panel = |name: &str, y_max, metric| LinePanel {
        title: format!("{name} over decisions ({table_model}, mean ± 1 std)"),
        x_desc: "decision step".into(),
        y_desc: name.into(),
        y_max,
        series: step_curves(&runs, table_model, &policies, metric),
    };
    write_lines_png(
        &[
            panel("nRMSE", None, |s| s.nrmse),
            panel("IoU", Some(1.0), |s| s.iou),
        ],
        &args.out.join("curves.png"),
    )?;
    let scenario = sensor_sim::generate(&sim.scenario, seed_base)?;
    let pics: Vec<MapPicture> = policies
        .iter()
        .filter_map(|p| {
            runs.iter()
                .find(|r| r.model == table_model && &r.policy == p && r.episode == 0)
                .map(|r| MapPicture {
                    title: format!(
                        "{p}: nRMSE {:.3}",
                        r.result.steps.last().map_or(f64::NAN, |s| s.nrmse)
                    ),
                    size: scenario.field.size,
                    values: &scenario.field.data,
                    water: Some(&scenario.land.water),
                    marker: None,
                    arrow: None,
                    observed: &[],
                    path: &r.result.path,
                    colour_bar_label: String::new(),
                })
        })
        .collect();
    write_panels_png(&pics, 3, &args.out.join("trajectories.png"))?;
    print!("{md}");
    println!("wrote {}", args.out.display());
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
                .filter_map(|r| r.result.steps.last().map(|s| s.nrmse as f32))
                .collect();
            (format!("{m}/{p}"), v)
        })
        .collect()
}

/// Per policy and decision step: mean and std of a metric over the episodes that reached it.
fn step_curves(
    runs: &[Run],
    model: &str,
    policies: &[String],
    metric: fn(&episode::StepRecord) -> f64,
) -> Vec<Series> {
    policies
        .iter()
        .map(|p| {
            let eps: Vec<Vec<f64>> = runs
                .iter()
                .filter(|r| r.model == model && &r.policy == p)
                .map(|r| r.result.steps.iter().map(metric).collect())
                .collect();
            let len = eps.iter().map(Vec::len).max().unwrap_or(0);
            let points = (0..len)
                .map(|k| {
                    let v: Vec<f64> = eps.iter().filter_map(|e| e.get(k).copied()).collect();
                    let (m, s) = mean_std(&v);
                    (k as f64, m, s)
                })
                .collect();
            (p.clone(), points)
        })
        .collect()
}
