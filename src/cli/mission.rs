//! `asv mission`: one mission in process (no DDS), with its metrics and pictures.

use super::{write_file, write_json};
use crate::plot::{MapPicture, write_map_png};
use anyhow::{Context, Result};
use asv_mission::{Estimate, MissionSetup, episode};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct MissionArgs {
    #[command(flatten)]
    choice: super::MissionChoice,
    /// Directory of the parameter files (scenario.yaml, field_estimator.yaml, planner.yaml).
    #[arg(long, default_value = "params")]
    params: PathBuf,
    /// Output directory: summary.json, steps.csv, mission.png, estimate.png, uncertainty.png.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: MissionArgs) -> Result<()> {
    super::fresh_out(&args.out, super::MISSION_MARKERS)?;
    let mut setup = super::load_mission_params(&args.params)?;
    let seed = args
        .choice
        .apply(&mut setup.field_estimator, &mut setup.planner);
    setup.validate()?;
    let scenario = setup.scenario(seed)?;
    let mut model = super::build_model(&setup.field_estimator)?;

    let bar = ProgressBar::new(1000).with_style(
        ProgressStyle::with_template("mission [{bar:40}] {percent}% of the budget {msg} eta {eta}")
            .context("progress bar template")?,
    );
    let ep = setup.run(
        &scenario,
        model.as_mut(),
        Estimate::EveryStep,
        &mut |rec, fraction| {
            bar.set_position((fraction * 1000.0) as u64);
            bar.set_message(format!(
                "step {} nRMSE {:.3} IoU {:.3}",
                rec.step, rec.nrmse, rec.iou
            ));
        },
    )?;
    bar.finish();

    let last = ep
        .steps
        .last()
        .context("a mission has at least one record")?;
    write_json(
        &args.out.join("summary.json"),
        &summary_json(&setup, seed, &ep, last),
    )?;
    write_file(&args.out.join("steps.csv"), steps_csv(&ep).as_bytes())?;
    write_pictures(&setup, seed, &scenario, &ep, last, &args.out)?;
    println!(
        "mission {} + {} on scenario {seed}: {} decisions, {:.1} cells, {} readings, final nRMSE {:.4}, IoU {:.4}; wrote {}",
        setup.field_estimator.model,
        setup.planner.algorithm,
        ep.steps.len() - 1,
        last.distance_cells,
        last.observations,
        last.nrmse,
        last.iou,
        args.out.display()
    );
    Ok(())
}

/// `summary.json`: the mission's final figures, its path and the final map's layer sums.
fn summary_json(
    setup: &MissionSetup,
    seed: u64,
    ep: &episode::Episode,
    last: &episode::StepRecord,
) -> serde_json::Value {
    let median = |f: &dyn Fn(&episode::StepRecord) -> f64| {
        let mut v: Vec<f64> = ep.steps.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    serde_json::json!({
        "seed": seed,
        "model": setup.field_estimator.model,
        "planner": setup.planner.algorithm,
        "budget_cells": setup.planner.budget_cells,
        "decisions": ep.steps.len() - 1,
        "observations": last.observations,
        "distance_cells": last.distance_cells,
        "final_nrmse": last.nrmse,
        "final_rmse": last.rmse,
        "final_iou": last.iou,
        "plan_ms_median": median(&|s| s.plan_ms),
        "model_ms_median": median(&|s| s.model_ms),
        "path": ep.path,
        "final_map_layer_sums": {
            "mean": layer_sum(&ep.maps.mean),
            "epistemic": layer_sum(&ep.maps.epistemic),
            "aleatoric": layer_sum(&ep.maps.aleatoric),
        },
    })
}

/// `steps.csv`: every record of the mission.
fn steps_csv(ep: &episode::Episode) -> String {
    let mut csv = String::from(
        "step,row,col,waypoint_row,waypoint_col,distance_cells,observations,rmse,nrmse,iou,plan_ms,model_ms\n",
    );
    for s in &ep.steps {
        csv.push_str(&format!(
            "{},{},{},{},{},{:.4},{},{:.6},{:.6},{:.6},{:.3},{:.3}\n",
            s.step,
            s.position.0,
            s.position.1,
            s.waypoint.0,
            s.waypoint.1,
            s.distance_cells,
            s.observations,
            s.rmse,
            s.nrmse,
            s.iou,
            s.plan_ms,
            s.model_ms
        ));
    }
    csv
}

/// `mission.png` (the truth and the path), `estimate.png` and `uncertainty.png`.
fn write_pictures(
    setup: &MissionSetup,
    seed: u64,
    scenario: &sensor_sim::Scenario,
    ep: &episode::Episode,
    last: &episode::StepRecord,
    out: &Path,
) -> Result<()> {
    let n = scenario.field.size;
    let start = MissionSetup::start(n);
    let observed: Vec<(usize, usize)> = (0..n * n)
        .filter(|&i| ep.observed[i])
        .map(|i| (i / n, i % n))
        .collect();
    let title = |what: &str| {
        format!(
            "{what}: {} + {}, scenario {seed}",
            setup.field_estimator.model, setup.planner.algorithm
        )
    };
    write_map_png(
        &MapPicture {
            title: title("Ground truth and path"),
            size: n,
            values: &scenario.field.data,
            water: Some(&scenario.land.water),
            marker: Some((start, "start".into())),
            arrow: None,
            observed: &observed,
            path: &ep.path,
            colour_bar_label: "normalised oil concentration".into(),
        },
        &out.join("mission.png"),
    )?;
    write_map_png(
        &MapPicture {
            title: format!(
                "{} (nRMSE {:.3}, IoU {:.3})",
                title("Estimate"),
                last.nrmse,
                last.iou
            ),
            size: n,
            values: &ep.maps.mean,
            water: Some(&scenario.land.water),
            marker: None,
            arrow: None,
            observed: &[],
            path: &ep.path,
            colour_bar_label: "estimated concentration".into(),
        },
        &out.join("estimate.png"),
    )?;
    let peak = ep
        .maps
        .epistemic
        .iter()
        .cloned()
        .fold(0.0f32, f32::max)
        .max(1e-12);
    let scaled: Vec<f32> = ep.maps.epistemic.iter().map(|v| v / peak).collect();
    write_map_png(
        &MapPicture {
            title: title("Epistemic uncertainty"),
            size: n,
            values: &scaled,
            water: Some(&scenario.land.water),
            marker: None,
            arrow: None,
            observed: &[],
            path: &ep.path,
            colour_bar_label: format!("epistemic variance / {peak:.3e}"),
        },
        &out.join("uncertainty.png"),
    )?;
    Ok(())
}

/// The sum of a map's values (as `asv launch` reports each layer of the last map).
fn layer_sum(values: &[f32]) -> f64 {
    values.iter().map(|&v| f64::from(v)).sum()
}
