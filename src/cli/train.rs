//! `asv train`: trains the Deep Ensemble's members on an `asv dataset` directory.

use super::write_file;
use anyhow::{Context, Result, bail};
use clap::Args;
use field_estimator::ensemble::train::{EpochReport, TrainConfig, TrainData, train_member};
use field_estimator::ensemble::{EnsembleManifest, MANIFEST_FORMAT, UNetConfig, save_weights};
use indicatif::{ProgressBar, ProgressStyle};
use sensor_sim::dataset::{read_npy_f32, read_npy_u8};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args)]
pub struct TrainArgs {
    /// Dataset directory written by `asv dataset` (fields.npy, masks.npy).
    #[arg(long)]
    data: PathBuf,
    /// Output directory: ensemble.json, member_K.safetensors, member_K.json, report.json, training.png.
    #[arg(long)]
    out: PathBuf,
    /// Members of the ensemble (seeds seed, seed + 1, ...).
    #[arg(long, default_value_t = 5)]
    members: usize,
    /// Train only this member (to run members in parallel processes).
    #[arg(long)]
    member: Option<usize>,
    #[arg(long, default_value_t = 5)]
    epochs: usize,
    #[arg(long, default_value_t = 8)]
    batch_size: usize,
    #[arg(long, default_value_t = 1e-3)]
    learning_rate: f64,
    /// Channels of the first U-Net level (the paper: 32).
    #[arg(long, default_value_t = 8)]
    base_channels: usize,
    /// Encoder levels (the paper: 5).
    #[arg(long, default_value_t = 5)]
    depth: usize,
    /// Sensor noise added to the training inputs (the paper: 0.1).
    #[arg(long, default_value_t = 0.1)]
    noise_std: f64,
    /// Use only the first N fields of the dataset.
    #[arg(long)]
    max_fields: Option<usize>,
    /// Seed of member 0.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Retrain members whose finished weights are already in --out (default: skip them, resume).
    #[arg(long)]
    restart: bool,
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

pub fn run(args: TrainArgs) -> Result<()> {
    let (fshape, fields) = read_npy_f32(&read(&args.data.join("fields.npy"))?)
        .with_context(|| format!("{}", args.data.join("fields.npy").display()))?;
    let (mshape, masks) = read_npy_u8(&read(&args.data.join("masks.npy"))?)
        .with_context(|| format!("{}", args.data.join("masks.npy").display()))?;
    let [count, n, n2] = fshape[..] else {
        bail!("fields.npy has shape {fshape:?}, expected (count, n, n)");
    };
    let [mcount, k, mn, mn2] = mshape[..] else {
        bail!("masks.npy has shape {mshape:?}, expected (count, masks, n, n)");
    };
    if n != n2 || mcount != count || mn != n || mn2 != n {
        bail!("fields.npy {fshape:?} and masks.npy {mshape:?} do not match");
    }
    let count = args.max_fields.map_or(count, |m| m.min(count));
    let cfg = UNetConfig {
        base_channels: args.base_channels,
        depth: args.depth,
        padded_size: n.div_ceil(1 << args.depth) * (1 << args.depth),
    };
    let tc = TrainConfig {
        epochs: args.epochs,
        batch_size: args.batch_size,
        learning_rate: args.learning_rate,
        noise_std: args.noise_std,
        ..TrainConfig::default()
    };
    let data = TrainData {
        size: n,
        count,
        masks_per_field: k,
        fields: &fields[..count * n * n],
        masks: &masks[..count * k * n * n],
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let member_file = |m: usize| format!("member_{m}.safetensors");
    let manifest = EnsembleManifest {
        format: MANIFEST_FORMAT.into(),
        unet: cfg.clone(),
        members: (0..args.members).map(member_file).collect(),
    };
    write_file(
        &args.out.join("ensemble.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;

    let which: Vec<usize> = match args.member {
        Some(m) if m < args.members => vec![m],
        Some(m) => bail!("--member {m} is outside 0..{}", args.members),
        None => (0..args.members).collect(),
    };
    let steps_per_epoch = (data.count - split_val(count, tc.val_fraction)) * k;
    let steps_per_epoch = steps_per_epoch.div_ceil(tc.batch_size.max(1));
    for m in which {
        let log_path = args.out.join(format!("member_{m}.json"));
        if !args.restart
            && finished(&log_path, args.epochs)
            && args.out.join(member_file(m)).exists()
        {
            println!(
                "member {m}: already trained ({}), skipping",
                log_path.display()
            );
            continue;
        }
        let bar = ProgressBar::new((steps_per_epoch * args.epochs) as u64).with_style(
            ProgressStyle::with_template(
                "member {prefix} [{bar:30}] {pos}/{len} steps {msg} eta {eta}",
            )
            .context("progress bar template")?,
        );
        bar.set_prefix(m.to_string());
        let started = Instant::now();
        let weights = args.out.join(member_file(m));
        let mut curve: Vec<EpochReport> = Vec::new();
        let last_val = std::cell::Cell::new(f64::NAN);
        let mut save_error = None;
        let result = train_member(
            &cfg,
            &tc,
            &data,
            args.seed + m as u64,
            &mut |s| {
                bar.inc(1);
                bar.set_message(format!(
                    "epoch {} loss {:.3} val RMSE {:.4}",
                    s.epoch + 1,
                    s.loss,
                    last_val.get()
                ));
            },
            &mut |report, varmap| {
                last_val.set(report.val_rmse);
                curve.push(*report);
                // Checkpoint every epoch: a killed run keeps its last finished epoch.
                if let Err(e) = save_weights(varmap, &weights) {
                    save_error = Some(e);
                    return false;
                }
                let log = serde_json::json!({
                    "member": m, "seed": args.seed + m as u64, "epochs_done": report.epoch + 1,
                    "epochs": args.epochs, "curve": curve,
                });
                std::fs::write(&log_path, log.to_string()).is_ok()
            },
        );
        bar.finish();
        if let Some(e) = save_error {
            return Err(e.into());
        }
        let (_, _, reports) = result?;
        let secs = started.elapsed().as_secs_f64();
        let samples = (steps_per_epoch * tc.batch_size * reports.len()) as f64;
        let last = reports.last().copied();
        let log = serde_json::json!({
            "member": m, "seed": args.seed + m as u64, "epochs_done": reports.len(),
            "epochs": args.epochs, "curve": reports, "seconds": secs,
            "samples_per_second": samples / secs.max(1e-9),
        });
        write_file(&log_path, serde_json::to_string_pretty(&log)?.as_bytes())?;
        if let Some(r) = last {
            println!(
                "member {m}: {} epochs in {secs:.0} s ({:.1} samples/s), val RMSE {:.4}, val NLL {:.3}",
                reports.len(),
                samples / secs.max(1e-9),
                r.val_rmse,
                r.val_nll
            );
        }
    }
    write_report(&args, &cfg, &tc, count, k)
}

fn split_val(count: usize, val_fraction: f64) -> usize {
    field_estimator::ensemble::train::split(count, val_fraction)
        .1
        .len()
}

fn finished(log: &Path, epochs: usize) -> bool {
    std::fs::read_to_string(log)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["epochs_done"].as_u64())
        .is_some_and(|done| done as usize >= epochs)
}

/// report.json (data, command, time, validation metrics) and training.png from the member logs.
fn write_report(
    args: &TrainArgs,
    cfg: &UNetConfig,
    tc: &TrainConfig,
    count: usize,
    k: usize,
) -> Result<()> {
    let mut members = Vec::new();
    let mut curves = Vec::new();
    for m in 0..args.members {
        let log = args.out.join(format!("member_{m}.json"));
        if let Some(v) = std::fs::read_to_string(&log)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        {
            let curve: Vec<EpochReport> =
                serde_json::from_value(v["curve"].clone()).unwrap_or_default();
            curves.push((m, curve));
            members.push(v);
        }
    }
    let report = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "data": args.data.display().to_string(),
        "fields": count,
        "masks_per_field": k,
        "unet": cfg,
        "train": tc,
        "members": members,
    });
    write_file(
        &args.out.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    crate::plot::write_curves_png(&curves, &args.out.join("training.png"))?;
    println!("wrote {}", args.out.join("report.json").display());
    Ok(())
}
