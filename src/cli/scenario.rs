//! `asv scenario`: one scenario's ground truth as .npy and/or .png.

use super::{load_sensor_sim_params, write_file};
use crate::plot::{MapPicture, write_map_png};
use anyhow::{Result, bail};
use clap::Args;
use sensor_sim::dataset::npy_bytes;
use std::path::PathBuf;

#[derive(Args)]
pub struct ScenarioArgs {
    /// Scenario seed (see `Split` for which seeds are train, val and test).
    #[arg(long)]
    seed: u64,
    /// Parameter file (ROS 2 form); default params/scenario.yaml if present.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Output file: `.npy` (float32 field, rows = y) or `.png` (picture); repeat for both.
    #[arg(long, required = true)]
    out: Vec<PathBuf>,
}

pub fn run(args: ScenarioArgs) -> Result<()> {
    for out in &args.out {
        match out.extension().and_then(|e| e.to_str()) {
            Some("npy" | "png") => {}
            _ => bail!("output {} must end in .npy or .png", out.display()),
        }
        if out.exists() {
            bail!("{} exists; choose another --out", out.display());
        }
    }
    let params = load_sensor_sim_params(args.params.as_deref())?;
    let p = &params.scenario;
    let scenario = sensor_sim::generate(p, args.seed)?;
    let d = &scenario.draw;
    let wind = d.wind_mps.0.hypot(d.wind_mps.1);
    let split = asv_core::Split::of_seed(args.seed).map_or("none", |s| s.name());
    println!(
        "scenario seed {} (split {split}): origin cell {:?}, wind {wind:.2} m/s towards {:.0} deg, \
         peak tide {:.3} m/s, {} steps of {} s, {} particles afloat",
        args.seed,
        d.origin_cell,
        d.wind_mps
            .1
            .atan2(d.wind_mps.0)
            .to_degrees()
            .rem_euclid(360.0),
        d.tide_speed_mps,
        d.steps,
        p.time_step_s,
        scenario.particles,
    );
    let n = scenario.field.size;
    for out in &args.out {
        if out.extension().is_some_and(|e| e == "npy") {
            write_file(out, &npy_bytes(&[n, n], &scenario.field.data))?;
        } else {
            // Arrow: where the wind pushes the oil over the whole scenario, in cells.
            let drift = p.wind_drift_factor * p.time_step_s * f64::from(d.steps) / p.cell_size_m;
            write_map_png(
                &MapPicture {
                    title: format!(
                        "Spill scenario {} ({split}): {} steps, wind {wind:.1} m/s",
                        args.seed, d.steps
                    ),
                    size: n,
                    values: &scenario.field.data,
                    water: Some(&scenario.land.water),
                    marker: Some((d.origin_cell, "source".into())),
                    arrow: Some((d.wind_mps.0 * drift, d.wind_mps.1 * drift)),
                    observed: &[],
                    path: &[],
                    colour_bar_label: "normalised oil concentration".into(),
                },
                out,
            )?;
        }
        println!("wrote {}", out.display());
    }
    Ok(())
}
