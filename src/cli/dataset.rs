//! `asv dataset`: many scenarios of one partition plus observation masks, as numpy files.

use super::{load_sensor_sim_params, write_file};
use crate::plot::{MapPicture, write_map_png};
use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use rayon::prelude::*;
use sensor_sim::dataset::{MaskKind, npy_bytes, random_mask};
use sensor_sim::rng::SimRng;
use sensor_sim::{Split, land::land_mask};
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
    /// Longest straight leg of a path mask [cells].
    #[arg(long, default_value_t = 30.0)]
    leg_radius_cells: f64,
}

/// Mask draws use their own stream so a dataset's fields equal `asv scenario`'s.
const MASK_STREAM: u64 = 0x6d61_736b_0000_0000;

pub fn run(args: DatasetArgs) -> Result<()> {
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
    let n = p.grid_cells as usize;
    let k = args.masks_per_field;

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
        .map(|seed| -> Result<(Vec<f32>, Vec<u8>)> {
            let scenario = sensor_sim::generate(p, seed)?;
            let mut rng = SimRng::new(seed ^ MASK_STREAM);
            let mut masks = Vec::with_capacity(k * n * n);
            for m in 0..k {
                // Alternate the kinds over masks and fields: one mask per field still mixes them.
                let kind = if (seed as usize + m).is_multiple_of(2) {
                    MaskKind::Path
                } else {
                    MaskKind::Scatter
                };
                let coverage = rng.uniform_in(args.coverage_min, args.coverage_max);
                masks.extend(random_mask(
                    &land,
                    kind,
                    coverage,
                    args.leg_radius_cells,
                    &mut rng,
                ));
            }
            Ok((scenario.field.data, masks))
        })
        .collect::<Result<_>>()?;
    bar.finish();

    let count = args.count as usize;
    let mut fields = Vec::with_capacity(count * n * n);
    let mut masks = Vec::with_capacity(count * k * n * n);
    for (f, m) in &items {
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
        "mask_kinds": "path when (seed + mask index) is even, scatter when odd",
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
    write_file(
        &dir.join("meta.json"),
        serde_json::to_string_pretty(&meta)?.as_bytes(),
    )?;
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
    let secs = started.elapsed().as_secs_f64();
    println!(
        "wrote {count} {} scenarios (seeds {first}..={last}) x {k} masks to {} in {secs:.1} s",
        args.split.name(),
        dir.display()
    );
    Ok(())
}
