//! `asv export`: a recorded run's final map, track and readings in GIS formats.

use anyhow::{Context, Result, bail};
use asv_core::grid::GridFrame;
use asv_mission::export::{self, Reading};
use asv_msgs::RosMessage;
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::Observation;
use asv_msgs::nav_msgs::Odometry;
use asv_runtime::bag;
use clap::Args;
use planner::PlannerParams;
use std::path::PathBuf;

#[derive(Args)]
pub struct ExportArgs {
    /// A run directory of `asv launch` (its bag) or its .mcap file.
    bag: PathBuf,
    /// Directory to write `map.tif` and `map.geojson` into (never overwritten).
    #[arg(long)]
    out: PathBuf,
}

/// Writes `map.tif` (the last map's mean, epistemic and aleatoric layers, EPSG:4326) and
/// `map.geojson` (the spill's extent in the last mean map, the track, the readings).
pub fn run(args: ExportArgs) -> Result<()> {
    super::fresh_out(&args.out, &["map.tif", "map.geojson"])?;
    let mut last_map: Option<GridMap> = None;
    let mut track = Vec::new();
    let mut readings = Vec::new();
    let mut undecodable = 0u64;
    let report = bag::read(&args.bag, |m| {
        let name = m.topic.rsplit('/').next().unwrap_or_default();
        let ok = match name {
            "map" => GridMap::from_cdr(&m.data)
                .map(|g| last_map = Some(g))
                .is_ok(),
            "odom" => Odometry::from_cdr(&m.data)
                .map(|o| track.push((o.pose.pose.position.x, o.pose.pose.position.y)))
                .is_ok(),
            "observations" => Observation::from_cdr(&m.data)
                .map(|o| {
                    readings.push(Reading {
                        sequence: o.sequence,
                        x_m: o.position.x,
                        y_m: o.position.y,
                        value: o.value,
                        noise_std: o.noise_std,
                    })
                })
                .is_ok(),
            _ => true,
        };
        undecodable += u64::from(!ok);
    })?;
    if undecodable > 0 {
        eprintln!(
            "warning: {undecodable} messages of {} did not decode; left out",
            report.file
        );
    }
    if !report.complete {
        eprintln!(
            "warning: {} is truncated; exporting what is readable",
            report.file
        );
    }
    let Some(map) = last_map else {
        bail!("{} holds no map (/asv/map): nothing to export", report.file);
    };
    let planner_yaml = report
        .metadata
        .get("asv_params")
        .and_then(|p| p.get("planner"))
        .with_context(|| {
            format!(
                "{} has no planner parameters (asv_params metadata): its map origin is unknown; export a run recorded by asv launch",
                report.file
            )
        })?;
    let source = format!("{} (asv_params)", report.file);
    let planner: PlannerParams = asv_runtime::params::from_yaml_str(planner_yaml, &source)?;
    let origin = planner.map_origin;
    let frame = GridFrame::of(&map).context("the last map")?;
    let layer = |name: &str| frame.layer(&map, name).context("the last map");
    let (mean, epistemic, aleatoric) = (layer("mean")?, layer("epistemic")?, layer("aleatoric")?);
    let tif = export::geotiff(
        &frame,
        &origin,
        &[
            ("mean", &mean),
            ("epistemic", &epistemic),
            ("aleatoric", &aleatoric),
        ],
    )?;
    let json = export::geojson(&frame, &origin, &mean, &track, &readings);
    super::write_file(&args.out.join("map.tif"), &tif)?;
    super::write_json(&args.out.join("map.geojson"), &json)?;
    println!(
        "exported the last map of {} ({} x {} cells, origin {:.6} N {:.6} E), its spill extent at {}, the track and {} readings to {}",
        report.file,
        frame.size,
        frame.size,
        origin.latitude_deg,
        origin.longitude_deg,
        export::SPILL_THRESHOLD,
        readings.len(),
        args.out.display()
    );
    Ok(())
}
