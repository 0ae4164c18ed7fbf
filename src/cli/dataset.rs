//! `asv dataset`: many scenarios of one partition plus observation masks, as numpy files.

use super::{load_sensor_sim_params, write_file, write_json};
use crate::plot::{MapPicture, write_map_png};
use anyhow::{Context, Result, bail};
use asv_core::Split;
use asv_core::rng::SimRng;
use asv_mission::MissionSetup;
use clap::Args;
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use rayon::prelude::*;
use sensor_sim::dataset::{MaskKind, npy_bytes, random_mask};
use sensor_sim::land::land_mask;
use sensor_sim::{LandMask, SensorSimParams};
use std::path::PathBuf;

#[derive(Args)]
pub struct DatasetArgs {
    /// Partition: train, val or test (disjoint seed ranges).
    #[arg(long)]
    split: Split,
    /// Number of scenarios.
    #[arg(long)]
    count: u64,
    /// Index of the first scenario in the partition.
    #[arg(long, default_value_t = 0)]
    start: u64,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Parameter file (ROS 2 form); default params/scenario.yaml if present.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Observation masks per scenario (vessel-like paths and scattered cells, alternating).
    #[arg(long, default_value_t = 5)]
    masks_per_field: usize,
    /// Smallest fraction of water cells a mask observes.
    #[arg(long, default_value_t = 0.02)]
    coverage_min: f64,
    /// Largest fraction of water cells a mask observes.
    #[arg(long, default_value_t = 0.30)]
    coverage_max: f64,
    /// Longest straight leg of a path mask \[cells\].
    #[arg(long, default_value_t = 30.0)]
    leg_radius_cells: f64,
    /// Kinds of masks, taken in turn over masks and fields: `path` (straight legs between random
    /// waypoints), `scatter` (random cells), `policy` (the cells a planner's vessel read up to a
    /// random one of its decisions: value greedy and epsilon greedy in turn, on the myopic model,
    /// as the authors generated theirs).
    #[arg(long, value_delimiter = ',', default_value = "path,scatter")]
    mask_kinds: Vec<String>,
    /// Path budget of the missions that policy masks come from \[cells\] (the authors': 500).
    #[arg(long, default_value_t = 500.0)]
    policy_budget_cells: f64,
}

/// One kind of training mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Random(MaskKind),
    Policy,
}

fn parse_kinds(names: &[String]) -> Result<Vec<Kind>> {
    let kinds = names
        .iter()
        .map(|name| match name.trim() {
            "path" => Ok(Kind::Random(MaskKind::Path)),
            "scatter" => Ok(Kind::Random(MaskKind::Scatter)),
            "policy" => Ok(Kind::Policy),
            other => bail!(
                "unknown mask kind `{other}` in --mask-kinds (expected path, scatter or policy)"
            ),
        })
        .collect::<Result<Vec<_>>>()?;
    if kinds.is_empty() {
        bail!("--mask-kinds names no kind");
    }
    Ok(kinds)
}

/// The policies that policy masks come from, in turn.
const MASK_POLICIES: [planner::Algorithm; 2] = [
    planner::Algorithm::ValueGreedy,
    planner::Algorithm::EpsGreedy,
];

/// A policy mask: the mission of `algorithm` on the myopic model over the scenario, from the usual
/// start, and the water cells its vessel read up to a random one of its decisions (drawn from
/// `rng`, so that sparse and dense masks both occur).
fn policy_mask(
    scenario: &sensor_sim::Scenario,
    algorithm: planner::Algorithm,
    budget_cells: f64,
    sensor: &sensor_sim::SensorParams,
    rng: &mut SimRng,
) -> Result<Vec<u8>> {
    let field = &scenario.field;
    let n = field.size;
    let mut model = field_estimator::myopic::Myopic::new(Default::default());
    let setup = MissionSetup {
        sim: sensor_sim::SensorSimParams {
            sensor: sensor.clone(),
            ..Default::default()
        },
        // The planner draws from the scenario's own seed, not from
        // `MissionSetup::planner_params`: that one counts from the test partition's start, where
        // every training and validation scenario would get the same planner stream (and the
        // shipped training data were drawn so).
        planner: planner::PlannerParams {
            algorithm,
            seed: scenario.seed,
            sensor_sampling: sensor.sampling,
            ..Default::default()
        },
        ..MissionSetup::default()
    };
    let mut planner = planner::build(&setup.planner);
    let episode = asv_mission::episode::run(
        scenario,
        &mut setup.sensor(scenario.seed),
        &mut model,
        planner.as_mut(),
        asv_mission::episode::Terms {
            start: MissionSetup::start(n),
            budget_cells,
            sampling: sensor.sampling,
            estimate: asv_mission::Estimate::EveryStep,
        },
        &mut |_, _| {},
    )
    .with_context(|| format!("the {algorithm} mission of scenario {}", scenario.seed))?;
    let segments = episode.path.len().saturating_sub(1);
    let upto = 1 + ((rng.uniform() * segments as f64) as usize).min(segments.saturating_sub(1));
    let mut mask = vec![0u8; n * n];
    for leg in episode.path[..=upto.min(segments)].windows(2) {
        for (r, c) in sensor.sampling.cells(leg[0], leg[1]) {
            if scenario.land.water[r * n + c] {
                mask[r * n + c] = 1;
            }
        }
    }
    Ok(mask)
}

/// Mask draws use their own stream so a dataset's fields equal `asv scenario`'s.
const MASK_STREAM: u64 = 0x6d61_736b_0000_0000;

pub fn run(args: DatasetArgs) -> Result<()> {
    super::fresh_out(&args.out, &["meta.json"])?;
    if args.count == 0 {
        bail!("--count must be at least 1");
    }
    if !(0.0..=1.0).contains(&args.coverage_min)
        || !(args.coverage_min..=1.0).contains(&args.coverage_max)
    {
        bail!("need 0 <= --coverage-min <= --coverage-max <= 1");
    }
    let Some(last) = args
        .start
        .checked_add(args.count - 1)
        .and_then(|i| args.split.seed(i))
    else {
        bail!(
            "--start + --count runs past the end of the {} partition",
            args.split.name()
        );
    };
    let first = last + 1 - args.count;
    let params = load_sensor_sim_params(args.params.as_deref())?;
    let p = &params.scenario;
    p.validate()?;
    let land = land_mask(p);
    let k = args.masks_per_field;
    let kinds = parse_kinds(&args.mask_kinds)?;
    if kinds.contains(&Kind::Policy)
        && (args.policy_budget_cells.is_nan() || args.policy_budget_cells <= 0.0)
    {
        bail!("--policy-budget-cells must be positive");
    }

    let bar = ProgressBar::new(args.count).with_style(
        ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} scenarios, {per_sec}, eta {eta}",
        )
        .context("progress bar template")?,
    );
    bar.set_message(format!("dataset {}", args.split.name()));
    let started = std::time::Instant::now();
    let items: Vec<(Vec<f32>, Vec<u8>)> = (first..=last)
        .into_par_iter()
        .progress_with(bar.clone())
        .map(|seed| field_and_masks(&args, &params, &kinds, &land, seed))
        .collect::<Result<_>>()?;
    bar.finish();

    write_dataset(&args, &params, &land, &items, first)?;
    let secs = started.elapsed().as_secs_f64();
    println!(
        "wrote {} {} scenarios (seeds {first}..={last}) x {k} masks to {} in {secs:.1} s",
        args.count,
        args.split.name(),
        args.out.display()
    );
    Ok(())
}

/// One scenario's field and its masks (the kinds in turn), from the seed's own mask stream.
fn field_and_masks(
    args: &DatasetArgs,
    params: &SensorSimParams,
    kinds: &[Kind],
    land: &LandMask,
    seed: u64,
) -> Result<(Vec<f32>, Vec<u8>)> {
    let n = params.scenario.grid_cells as usize;
    let scenario = sensor_sim::generate(&params.scenario, seed)?;
    let mut rng = SimRng::new(seed ^ MASK_STREAM);
    let mut masks = Vec::with_capacity(args.masks_per_field * n * n);
    for m in 0..args.masks_per_field {
        // The kinds in turn over masks and fields: one mask per field still mixes them.
        let turn = seed as usize + m;
        match kinds[turn % kinds.len()] {
            Kind::Random(kind) => {
                let coverage = rng.uniform_in(args.coverage_min, args.coverage_max);
                masks.extend(random_mask(
                    land,
                    kind,
                    coverage,
                    args.leg_radius_cells,
                    &mut rng,
                ));
            }
            Kind::Policy => masks.extend(policy_mask(
                &scenario,
                MASK_POLICIES[turn / kinds.len() % MASK_POLICIES.len()],
                args.policy_budget_cells,
                &params.sensor,
                &mut rng,
            )?),
        }
    }
    Ok((scenario.field.data, masks))
}

/// The dataset's files: fields.npy, masks.npy, seeds.npy, water.npy, meta.json, preview.png.
fn write_dataset(
    args: &DatasetArgs,
    params: &SensorSimParams,
    land: &LandMask,
    items: &[(Vec<f32>, Vec<u8>)],
    first: u64,
) -> Result<()> {
    let n = params.scenario.grid_cells as usize;
    let k = args.masks_per_field;
    let last = first + args.count - 1;
    let count = args.count as usize;
    let mut fields = Vec::with_capacity(count * n * n);
    let mut masks = Vec::with_capacity(count * k * n * n);
    for (f, m) in items {
        fields.extend_from_slice(f);
        masks.extend_from_slice(m);
    }
    let seeds: Vec<u64> = (first..=last).collect();
    let water: Vec<u8> = land.water.iter().map(|&w| u8::from(w)).collect();
    let dir = &args.out;
    write_file(&dir.join("fields.npy"), &npy_bytes(&[count, n, n], &fields))?;
    write_file(
        &dir.join("masks.npy"),
        &npy_bytes(&[count, k, n, n], &masks),
    )?;
    write_file(&dir.join("seeds.npy"), &npy_bytes(&[count], &seeds))?;
    write_file(&dir.join("water.npy"), &npy_bytes(&[n, n], &water))?;
    let meta = serde_json::json!({
        "format": "asv-dataset-1",
        "split": args.split.name(),
        "count": count,
        "first_seed": first,
        "grid_cells": n,
        "masks_per_field": k,
        "mask_kinds": args.mask_kinds,
        "mask_kind_rule": "kind = mask_kinds[(seed + mask index) % len]; policy masks: value_greedy, eps_greedy in turn (by (seed + mask index) / len), myopic model",
        "policy_budget_cells": args.policy_budget_cells,
        "coverage_min": args.coverage_min,
        "coverage_max": args.coverage_max,
        "leg_radius_cells": args.leg_radius_cells,
        "files": {
            "fields.npy": "float32 (count, rows, cols), ground truth in [0, 1], row = y (north)",
            "masks.npy": "uint8 (count, masks_per_field, rows, cols), 1 = observed",
            "seeds.npy": "uint64 (count,), scenario seed of each field",
            "water.npy": "uint8 (rows, cols), 1 = water"
        },
        "params": params,
        "generator": format!("asv {}", env!("CARGO_PKG_VERSION")),
    });
    write_json(&dir.join("meta.json"), &meta)?;
    let observed: Vec<(usize, usize)> = items[0].1[..n * n]
        .iter()
        .enumerate()
        .filter(|&(_, &v)| v == 1)
        .map(|(i, _)| (i / n, i % n))
        .collect();
    write_map_png(
        &MapPicture {
            title: format!(
                "{} scenario seed {first} with its first mask",
                args.split.name()
            ),
            size: n,
            values: &items[0].0,
            water: Some(&land.water),
            marker: None,
            arrow: None,
            observed: &observed,
            path: &[],
            colour_bar_label: "normalised oil concentration".into(),
        },
        &dir.join("preview.png"),
    )?;
    Ok(())
}
