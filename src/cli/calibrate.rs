//! `asv calibrate`: how well each field model's uncertainty matches its errors, on held-out
//! validation scenarios with mission-like sparse observations: RMSE, Gaussian NLL, ECE over
//! confidence levels, UCE over variance bins and the Spearman correlation between epistemic std
//! and absolute error, as a table and a reliability diagram; and each model's epistemic map with
//! no readings at all (`prior_epistemic.png`, with its [`roughness`]: a grid printed by the
//! network shows there first).

use super::{write_file, write_json};
use crate::plot::{LinePanel, MapPicture, write_lines_png, write_panels_png};
use anyhow::{Context, Result, bail};
use asv_core::Split;
use asv_core::rng::SimRng;
use asv_mission::MissionSetup;
use asv_mission::calibration::{ErrorPool, LEVELS, MIN_VARIANCE};
use clap::Args;
use field_estimator::{FieldEstimatorParams, IntervalLevel, Sample, roughness};
use indicatif::{ProgressBar, ProgressStyle};
use sensor_sim::dataset::{MaskKind, random_mask};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct CalibrateArgs {
    /// Directory of the parameter files (scenario.yaml, field_estimator.yaml).
    #[arg(long, default_value = "params")]
    params: PathBuf,
    /// Field models, comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = super::trimmed::<field_estimator::ModelKind>, default_value = "ensemble,gp,myopic")]
    models: Vec<field_estimator::ModelKind>,
    /// Validation scenarios (seeds from the start of the validation partition).
    #[arg(long, default_value_t = 20)]
    maps: u64,
    /// Smallest and largest fraction of the water cells observed (a 300-cell mission sees 2-3 %).
    #[arg(long, default_value_t = 0.01)]
    coverage_min: f64,
    #[arg(long, default_value_t = 0.03)]
    coverage_max: f64,
    /// Output directory: calibration.json, calibration.md, reliability.png, prior_epistemic.png.
    #[arg(long)]
    out: PathBuf,
    /// Also fit two recalibrations of each model on other validation scenarios (seeds from
    /// FIT_START on) and report the models with them beside them: one factor on the variance
    /// with the lowest ECE (Gaussian intervals), and the factor with the lowest UCE with
    /// intervals read off the errors (the quantiles of |error| / std at each level).
    #[arg(long)]
    fit_scale: bool,
    /// With --fit-scale: store the ensemble's ECE factor in its ensemble.json (`variance_scale`,
    /// multiplied into the one already there; Gaussian intervals), so every estimate applies it.
    #[arg(long, requires = "fit_scale", conflicts_with = "write_intervals")]
    write_scale: bool,
    /// With --fit-scale: store the ensemble's UCE factor and its fitted intervals in its
    /// ensemble.json (`variance_scale`, `intervals`).
    #[arg(long, requires = "fit_scale")]
    write_intervals: bool,
}

/// One model's recalibrations fitted on the FIT_START scenarios.
struct Fitted {
    /// The factor with the lowest ECE (Gaussian intervals).
    ece_scale: f64,
    /// The factor with the lowest UCE ...
    uce_scale: f64,
    /// ... and the intervals that hold each level of the errors after it.
    intervals: Vec<IntervalLevel>,
}

/// Index (in the validation partition) of the first scenario the variance factor is fitted on,
/// far from the scenarios the report is computed on.
const FIT_START: u64 = 1_000_000;
pub fn run(args: CalibrateArgs) -> Result<()> {
    super::fresh_out(&args.out, &["calibration.json"])?;
    if args.maps == 0 {
        bail!("--maps must be at least 1");
    }
    if !(0.0 < args.coverage_min
        && args.coverage_min <= args.coverage_max
        && args.coverage_max <= 1.0)
    {
        bail!("need 0 < --coverage-min <= --coverage-max <= 1");
    }
    let p = super::load_mission_params(&args.params)?;
    let models: Vec<String> = args.models.iter().map(ToString::to_string).collect();
    let mut built = Vec::new();
    for &m in &args.models {
        let fe = FieldEstimatorParams {
            model: m,
            ..p.field_estimator.clone()
        };
        asv_core::NodeParams::validate(&fe).with_context(|| format!("model `{m}`"))?;
        built.push(super::build_model(&fe)?);
    }
    let size = p.sim.scenario.grid_cells as usize;
    let priors = prior_maps(&mut built, &models, size);
    let pools = pool_errors(&mut built, &models, &p, (0, args.maps), &args)?;
    let fitted: Vec<Option<Fitted>> = if args.fit_scale {
        let fit = pool_errors(&mut built, &models, &p, (FIT_START, args.maps), &args)?;
        fit.iter()
            .map(|pool| {
                let uce_scale = pool.fit_uce_scale();
                Some(Fitted {
                    ece_scale: pool.fit_scale(),
                    uce_scale,
                    intervals: pool.scaled(uce_scale).fit_intervals(),
                })
            })
            .collect()
    } else {
        models.iter().map(|_| None).collect()
    };
    let results = scored(&models, pools, &fitted, &built, &priors)?;
    if args.write_scale || args.write_intervals {
        write_recalibration(&p, &models, &fitted, args.write_intervals)?;
    }
    let summary = serde_json::json!({
        "split": "val",
        "maps": args.maps,
        "seed_base": Split::Val.base(),
        "fit_seed_base": args.fit_scale.then(|| Split::Val.base() + FIT_START),
        "coverage": [args.coverage_min, args.coverage_max],
        "results": results,
    });
    write_json(&args.out.join("calibration.json"), &summary)?;
    let md = calibration_md(&args, &p, &results);
    write_file(&args.out.join("calibration.md"), md.as_bytes())?;
    write_figures(&results, &priors, &models, size, &args.out)?;
    print!("{md}");
    Ok(())
}

/// The report's rows, scored: one per model as it estimates (its own intervals), and, where a
/// recalibration was fitted, one with the ECE factor and one with the UCE factor and the fitted
/// intervals; each with its no-data map's roughness.
fn scored(
    models: &[String],
    pools: Vec<ErrorPool>,
    fitted: &[Option<Fitted>],
    built: &[Box<dyn field_estimator::FieldModel>],
    priors: &[std::result::Result<(Vec<f32>, f64), String>],
) -> Result<Vec<serde_json::Value>> {
    // (model, name, pool, factor, intervals)
    type Row<'a> = (
        usize,
        String,
        ErrorPool,
        Option<f64>,
        Option<&'a [IntervalLevel]>,
    );
    let mut rows: Vec<Row> = Vec::new();
    for (k, ((name, pool), fit)) in models.iter().zip(pools).zip(fitted).enumerate() {
        if let Some(f) = fit {
            let s = f.ece_scale;
            rows.push((k, name.clone(), pool.clone(), None, built[k].intervals()));
            rows.push((
                k,
                format!("{name} x {s:.3} (fitted)"),
                pool.scaled(s),
                Some(s),
                None,
            ));
            let u = f.uce_scale;
            rows.push((
                k,
                format!("{name} x {u:.3}, fitted intervals"),
                pool.scaled(u),
                Some(u),
                Some(&f.intervals),
            ));
        } else {
            rows.push((k, name.clone(), pool, None, built[k].intervals()));
        }
    }
    rows.iter()
        .map(
            |(k, name, pool, scale, intervals)| -> Result<serde_json::Value> {
                let metrics = pool
                    .metrics(*intervals)
                    .with_context(|| format!("model `{name}`"))?;
                let mut v = serde_json::to_value(metrics)?;
                v["model"] = serde_json::json!(name);
                v["variance_scale"] = serde_json::json!(scale.unwrap_or(1.0));
                v["prior_epistemic_roughness"] = match &priors[*k] {
                    Ok((_, r)) => serde_json::json!(r),
                    Err(e) => serde_json::json!({ "error": e }),
                };
                Ok(v)
            },
        )
        .collect()
}

/// The ensemble's fitted factor multiplied into its `ensemble.json`, with Gaussian intervals
/// (`--write-scale`) or with the fitted ones (`--write-intervals`).
fn write_recalibration(
    p: &MissionSetup,
    models: &[String],
    fitted: &[Option<Fitted>],
    intervals: bool,
) -> Result<()> {
    let i = models
        .iter()
        .position(|m| m == "ensemble")
        .context("--write-scale and --write-intervals need the ensemble among --models")?;
    let f = fitted[i]
        .as_ref()
        .context("no fitted recalibration for the ensemble")?;
    let file = PathBuf::from(&p.field_estimator.weights_dir).join("ensemble.json");
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("cannot read {}", file.display()))?;
    let mut manifest: field_estimator::ensemble::EnsembleManifest =
        serde_json::from_str(&text).with_context(|| format!("{}", file.display()))?;
    if intervals {
        manifest.variance_scale *= f.uce_scale;
        manifest.intervals = Some(f.intervals.clone());
    } else {
        manifest.variance_scale *= f.ece_scale;
        manifest.intervals = None;
    }
    write_json(&file, &manifest)?;
    eprintln!(
        "wrote variance_scale {:.4} and {} intervals into {}",
        manifest.variance_scale,
        if intervals { "fitted" } else { "Gaussian" },
        file.display()
    );
    Ok(())
}

/// `calibration.md`: one row per model (and per fitted factor).
fn calibration_md(args: &CalibrateArgs, p: &MissionSetup, results: &[serde_json::Value]) -> String {
    let mut md = format!(
        "# Calibration on {} validation scenarios (coverage {:.0}-{:.0} % of the water, noise std {})\n\n\
         | model | RMSE | NLL | ECE (its intervals) | ECE (Gaussian intervals) | UCE | Spearman(epistemic std, abs error) | ms per map | roughness of the no-data epistemic map |\n|---|---|---|---|---|---|---|---|---|\n",
        args.maps,
        args.coverage_min * 100.0,
        args.coverage_max * 100.0,
        p.sim.sensor.noise_std
    );
    for r in results {
        md.push_str(&format!(
            "| {} | {:.4} | {:.3} | {:.3} | {:.3} | {:.5} | {:.3} | {:.1} | {} |\n",
            r["model"].as_str().unwrap_or(""),
            r["rmse"].as_f64().unwrap_or(f64::NAN),
            r["nll"].as_f64().unwrap_or(f64::NAN),
            r["ece"].as_f64().unwrap_or(f64::NAN),
            r["ece_gaussian"].as_f64().unwrap_or(f64::NAN),
            r["uce"].as_f64().unwrap_or(f64::NAN),
            r["spearman_epistemic_std_vs_abs_error"]
                .as_f64()
                .unwrap_or(f64::NAN),
            r["model_ms_per_map"].as_f64().unwrap_or(f64::NAN),
            match r["prior_epistemic_roughness"].as_f64() {
                Some(v) => format!("{v:.3}"),
                None => format!(
                    "n/a ({})",
                    r["prior_epistemic_roughness"]["error"]
                        .as_str()
                        .unwrap_or("not computed")
                ),
            },
        ));
    }
    md
}

/// `reliability.png` (observed against expected coverage) and `prior_epistemic.png`.
fn write_figures(
    results: &[serde_json::Value],
    priors: &[std::result::Result<(Vec<f32>, f64), String>],
    models: &[String],
    size: usize,
    out: &Path,
) -> Result<()> {
    let mut series = vec![(
        "ideal".to_owned(),
        LEVELS.iter().map(|p| (*p, *p, 0.0)).collect(),
    )];
    for r in results {
        let pts = r["coverage"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|c| Some((c["level"].as_f64()?, c["observed"].as_f64()?, 0.0)))
                    .collect()
            })
            .unwrap_or_default();
        series.push((r["model"].as_str().unwrap_or("").to_owned(), pts));
    }
    write_lines_png(
        &[LinePanel {
            title: "Reliability: errors inside the central interval".into(),
            x_desc: "expected coverage (confidence level)".into(),
            y_desc: "observed coverage".into(),
            y_max: Some(1.0),
            series,
        }],
        &out.join("reliability.png"),
    )?;
    let pics: Vec<MapPicture> = priors
        .iter()
        .zip(models)
        .filter_map(|(prior, name)| {
            let (map, r) = prior.as_ref().ok()?;
            Some(MapPicture {
                title: format!("{name}: epistemic, no readings (roughness {r:.3})"),
                size,
                values: map,
                water: None,
                marker: None,
                arrow: None,
                observed: &[],
                path: &[],
                colour_bar_label: "epistemic variance / its maximum".into(),
            })
        })
        .collect();
    if !pics.is_empty() {
        write_panels_png(&pics, pics.len(), &out.join("prior_epistemic.png"))?;
    }
    Ok(())
}

/// Errors and variances of each model over the unobserved water cells of validation scenarios
/// `first .. first + count`, each with a mission-like mask (path and scatter in turn).
fn pool_errors(
    built: &mut [Box<dyn field_estimator::FieldModel>],
    models: &[String],
    p: &asv_mission::MissionSetup,
    (first, count): (u64, u64),
    args: &CalibrateArgs,
) -> Result<Vec<ErrorPool>> {
    let mut pools: Vec<ErrorPool> = models.iter().map(|_| ErrorPool::default()).collect();
    let bar = ProgressBar::new(count * models.len() as u64).with_style(
        ProgressStyle::with_template(
            "calibrate [{bar:40}] {pos}/{len} maps x models {msg} eta {eta}",
        )
        .context("progress bar template")?,
    );
    for i in 0..count {
        let seed = Split::Val.base() + first + i;
        let scenario = p.scenario(seed)?;
        let n = scenario.field.size;
        let mut rng = SimRng::new(seed ^ 0x6361_6c69_6200_0000);
        let kind = if i % 2 == 0 {
            MaskKind::Path
        } else {
            MaskKind::Scatter
        };
        let coverage = rng.uniform_in(args.coverage_min, args.coverage_max);
        let mask = random_mask(&scenario.land, kind, coverage, 30.0, &mut rng);
        let mut sensor = p.sensor(seed);
        let mut samples = Vec::new();
        for (c, _) in mask.iter().enumerate().filter(|(_, m)| **m == 1) {
            let (r, col) = (c / n, c % n);
            samples.push(Sample {
                cell: (r, col),
                value: sensor.read(&scenario.field, r, col)?,
            });
        }
        for ((model, pool), name) in built.iter_mut().zip(&mut pools).zip(models) {
            bar.set_message(format!("scenario {i}, {name}"));
            let t0 = std::time::Instant::now();
            let maps = model.estimate(&samples, n)?;
            pool.ms += t0.elapsed().as_secs_f64() * 1e3 / count as f64;
            for (c, &seen) in mask.iter().enumerate() {
                if seen == 1 || !scenario.land.water[c] {
                    continue;
                }
                pool.err
                    .push(f64::from(scenario.field.data[c] - maps.mean[c]));
                pool.var.push(
                    (f64::from(maps.epistemic[c]) + f64::from(maps.aleatoric[c])).max(MIN_VARIANCE),
                );
                pool.epi_std
                    .push(f64::from(maps.epistemic[c]).max(0.0).sqrt());
            }
            bar.inc(1);
        }
    }
    bar.finish();
    Ok(pools)
}

/// Each model's epistemic map with no readings, scaled by its maximum, and its roughness; a model
/// that cannot estimate without readings, or gives a constant map, says why.
fn prior_maps(
    models: &mut [Box<dyn field_estimator::FieldModel>],
    names: &[String],
    size: usize,
) -> Vec<std::result::Result<(Vec<f32>, f64), String>> {
    models
        .iter_mut()
        .zip(names)
        .map(|(model, name)| {
            let maps = model
                .estimate(&[], size)
                .map_err(|e| format!("{name} without readings: {e}"))?;
            let top = maps.epistemic.iter().copied().fold(0.0f32, f32::max);
            let r = roughness(&maps.epistemic, size)
                .ok_or_else(|| format!("{name}: the no-data epistemic map is constant"))?;
            Ok((maps.epistemic.iter().map(|v| v / top).collect(), r))
        })
        .collect()
}
