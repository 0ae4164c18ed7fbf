//! `asv train`: trains the Deep Ensemble's members on an `asv dataset` directory.

use super::{write_file, write_json};
use anyhow::{Context, Result, bail};
use clap::Args;
use field_estimator::ensemble::train::{EpochReport, TrainConfig, TrainData, train_member};
use field_estimator::ensemble::{
    EnsembleManifest, MANIFEST_FORMAT, UNetConfig, Upsample, save_weights_as,
};
use indicatif::{ProgressBar, ProgressStyle};
use sensor_sim::dataset::{read_npy_f32, read_npy_u8};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `--upsample` values.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum UpsampleArg {
    NearestConv,
    Transposed,
}

impl UpsampleArg {
    fn name(self) -> &'static str {
        match self {
            UpsampleArg::NearestConv => "nearest-conv",
            UpsampleArg::Transposed => "transposed",
        }
    }

    fn kind(self) -> Upsample {
        match self {
            UpsampleArg::NearestConv => Upsample::NearestConv,
            UpsampleArg::Transposed => Upsample::Transposed,
        }
    }
}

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
    /// The decoder's upsampling: nearest-conv (nearest-neighbour 2x then conv3x3-BN-ReLU) or
    /// transposed (2x2 stride-2 transposed convolution, the first shipped weights).
    #[arg(long, value_enum, default_value_t = UpsampleArg::NearestConv)]
    upsample: UpsampleArg,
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
    /// Store the weights in float16 (half the size, for shipped weights; trained in float32).
    #[arg(long)]
    half: bool,
    /// Members trained at once, each in its own process (default: one per CPU core).
    #[arg(long)]
    jobs: Option<usize>,
    /// One line per epoch instead of a progress bar (the member processes use it).
    #[arg(long, hide = true)]
    plain: bool,
}

/// glibc malloc settings for the member processes: keep freed memory instead of returning it to
/// the kernel. candle allocates a fresh buffer for every tensor; with the defaults a training step
/// spent about a third of its time in page faults and munmap (4.0 -> 6.2 samples/s, measured).
const MALLOC_TUNABLES: &str = "glibc.malloc.mmap_threshold=1073741824:glibc.malloc.trim_threshold=4294967296:glibc.malloc.top_pad=268435456";

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

pub fn run(args: TrainArgs) -> Result<()> {
    let Dataset {
        count,
        n,
        k,
        fields,
        masks,
    } = Dataset::read(&args.data)?;
    let count = args.max_fields.map_or(count, |m| m.min(count));
    let cfg = UNetConfig {
        base_channels: args.base_channels,
        depth: args.depth,
        padded_size: n.div_ceil(1 << args.depth) * (1 << args.depth),
        upsample: args.upsample.kind(),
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
    if count < 2 {
        bail!("need at least 2 fields (one to train on, one to validate), got {count}");
    }
    // What a member's weights were trained from: skipping or resuming needs the same.
    // (The epoch count is not part of it: asking for more epochs resumes.)
    let identity = serde_json::json!({
        "data": args.data.display().to_string(),
        "fields": count,
        "masks_per_field": k,
        "train": TrainConfig { epochs: 0, ..tc.clone() },
        "unet": cfg,
        "seed": args.seed,
    });

    let which: Vec<usize> = match args.member {
        Some(m) if m < args.members => vec![m],
        Some(m) => bail!("--member {m} is outside 0..{}", args.members),
        None => return train_all(&args, &cfg, &tc, (count, k), &identity),
    };
    let steps_per_epoch = (data.count - split_val(count, tc.val_fraction)) * k;
    let steps_per_epoch = steps_per_epoch.div_ceil(tc.batch_size.max(1));
    for m in which {
        let member = Member {
            args: &args,
            cfg: &cfg,
            tc: &tc,
            data: &data,
            identity: &identity,
            steps_per_epoch,
        };
        member.train(m)?;
    }
    Ok(())
}

/// A dataset that `asv dataset` wrote: `count` fields of `n` x `n` cells, `k` masks each.
struct Dataset {
    count: usize,
    n: usize,
    k: usize,
    fields: Vec<f32>,
    masks: Vec<u8>,
}

impl Dataset {
    /// Reads `dir`'s fields.npy and masks.npy; an error when their shapes do not match.
    fn read(dir: &Path) -> Result<Dataset> {
        let (fshape, fields) = read_npy_f32(&read(&dir.join("fields.npy"))?)
            .with_context(|| format!("{}", dir.join("fields.npy").display()))?;
        let (mshape, masks) = read_npy_u8(&read(&dir.join("masks.npy"))?)
            .with_context(|| format!("{}", dir.join("masks.npy").display()))?;
        let [count, n, n2] = fshape[..] else {
            bail!("fields.npy has shape {fshape:?}, expected (count, n, n)");
        };
        let [mcount, k, mn, mn2] = mshape[..] else {
            bail!("masks.npy has shape {mshape:?}, expected (count, masks, n, n)");
        };
        if n != n2 || mcount != count || mn != n || mn2 != n {
            bail!("fields.npy {fshape:?} and masks.npy {mshape:?} do not match");
        }
        Ok(Dataset {
            count,
            n,
            k,
            fields,
            masks,
        })
    }
}

/// Trains every member not yet trained (in child processes), then writes the manifest (last: a
/// directory with one is a finished ensemble) and the report.
fn train_all(
    args: &TrainArgs,
    cfg: &UNetConfig,
    tc: &TrainConfig,
    (count, k): (usize, usize),
    identity: &serde_json::Value,
) -> Result<()> {
    let mut todo = Vec::new();
    for m in 0..args.members {
        let log = args.out.join(format!("member_{m}.json"));
        let done = !args.restart
            && same_training(&log, identity)?
            && finished(&log, args.epochs)
            && args.out.join(member_file(m)).exists();
        if done {
            println!("member {m}: already trained, skipping");
        } else {
            todo.push(m);
        }
    }
    run_members(args, &todo)?;
    for m in 0..args.members {
        let log = args.out.join(format!("member_{m}.json"));
        if !finished(&log, args.epochs) {
            bail!(
                "member {m} stopped before epoch {} (see {})",
                args.epochs,
                log.display()
            );
        }
    }
    let manifest = EnsembleManifest {
        format: MANIFEST_FORMAT.into(),
        unet: cfg.clone(),
        members: (0..args.members).map(member_file).collect(),
        variance_scale: 1.0,
        intervals: None,
    };
    write_json(&args.out.join("ensemble.json"), &manifest)?;
    write_report(args, cfg, tc, count, k)
}

/// Member `m`'s weights file in the ensemble's directory.
fn member_file(m: usize) -> String {
    format!("member_{m}.safetensors")
}

/// Whether the member log at `log` was trained from `identity` (false when there is none); a log
/// of other data or settings is an error.
fn same_training(log: &Path, identity: &serde_json::Value) -> Result<bool> {
    let Some(v) = read_json(log) else {
        return Ok(false);
    };
    if v["identity"] != *identity {
        bail!(
            "{} was trained with other data or settings ({}); use --restart to retrain it or another --out",
            log.display(),
            v["identity"]
        );
    }
    Ok(true)
}

/// What training one member of the ensemble takes.
struct Member<'a> {
    args: &'a TrainArgs,
    cfg: &'a UNetConfig,
    tc: &'a TrainConfig,
    data: &'a TrainData<'a>,
    identity: &'a serde_json::Value,
    steps_per_epoch: usize,
}

impl Member<'_> {
    /// Trains member `m` (or resumes it after its last finished epoch, or skips it when it is
    /// trained), checkpointing its weights and log every epoch.
    fn train(&self, m: usize) -> Result<()> {
        let Member {
            args,
            cfg,
            tc,
            data,
            identity,
            steps_per_epoch,
        } = *self;
        let log_path = args.out.join(format!("member_{m}.json"));
        let weights = args.out.join(member_file(m));
        let same = !args.restart && same_training(&log_path, identity)?;
        if same && finished(&log_path, args.epochs) && weights.exists() {
            println!(
                "member {m}: already trained ({}), skipping",
                log_path.display()
            );
            return Ok(());
        }
        // An interrupted member resumes after its last finished epoch.
        let (done_before, saved, mut curve) = if same && weights.exists() {
            resume_point(&log_path, &weights, args.epochs)?
        } else {
            (0, None, Vec::new())
        };
        if done_before > 0 {
            println!("member {m}: resuming after epoch {done_before}");
        }
        let bar = member_bar(args.plain, (steps_per_epoch * args.epochs) as u64, m)?;
        let started = Instant::now();
        let last_val = std::cell::Cell::new(f64::NAN);
        let mut save_error = None;
        let result = train_member(
            cfg,
            tc,
            data,
            args.seed + m as u64,
            saved
                .as_ref()
                .map(|w| field_estimator::ensemble::train::Resume {
                    epochs_done: done_before,
                    weights: w,
                }),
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
                // Without a terminal the bar is not drawn: a line per epoch instead.
                if args.plain || bar.is_hidden() {
                    println!(
                        "member {m} epoch {}: train NLL {:.4}, val RMSE {:.4}, val NLL {:.4}",
                        report.epoch + 1,
                        report.train_nll,
                        report.val_rmse,
                        report.val_nll
                    );
                }
                curve.push(*report);
                // Checkpoint every epoch: a killed run keeps its last finished epoch.
                match self.checkpoint(m, varmap, &curve) {
                    Ok(()) => true,
                    Err(e) => {
                        save_error = Some(e);
                        false
                    }
                }
            },
        );
        bar.finish();
        if let Some(e) = save_error {
            return Err(e.context(format!("cannot checkpoint member {m}")));
        }
        let (_, _, new_reports) = result?;
        let secs = started.elapsed().as_secs_f64();
        let samples = (steps_per_epoch * tc.batch_size * new_reports.len()) as f64;
        let log = serde_json::json!({
            "member": m, "seed": args.seed + m as u64, "epochs_done": curve.len(),
            "epochs": args.epochs, "curve": curve, "seconds_this_run": secs, "identity": identity,
            "samples_per_second": samples / secs.max(1e-9),
        });
        write_json(&log_path, &log)?;
        if let Some(r) = curve.last() {
            println!(
                "member {m}: {} epochs in {secs:.0} s ({:.1} samples/s), val RMSE {:.4}, val NLL {:.3}",
                curve.len(),
                samples / secs.max(1e-9),
                r.val_rmse,
                r.val_nll
            );
        }
        Ok(())
    }

    /// Saves member `m`'s weights (through a temporary file) and then the log that vouches for
    /// them: its finished epochs' `curve` and the training's identity.
    fn checkpoint(
        &self,
        m: usize,
        varmap: &field_estimator::ensemble::VarMap,
        curve: &[EpochReport],
    ) -> Result<()> {
        let args = self.args;
        let weights = args.out.join(member_file(m));
        let dtype = if args.half {
            candle_core::DType::F16
        } else {
            candle_core::DType::F32
        };
        let tmp = weights.with_extension("partial");
        save_weights_as(varmap, &tmp, dtype)?;
        std::fs::rename(&tmp, &weights)?;
        let log = serde_json::json!({
            "member": m, "seed": args.seed + m as u64, "epochs_done": curve.len(),
            "epochs": args.epochs, "curve": curve, "identity": self.identity,
        });
        write_file(
            &args.out.join(format!("member_{m}.json")),
            log.to_string().as_bytes(),
        )
    }
}

/// A member's weights by variable name, as read back from its checkpoint.
type Weights = std::collections::HashMap<String, candle_core::Tensor>;

/// A member's finished epochs (at most `epochs`) by its log, with its weights and curve when
/// there are any.
fn resume_point(
    log: &Path,
    weights: &Path,
    epochs: usize,
) -> Result<(usize, Option<Weights>, Vec<EpochReport>)> {
    let done = epochs_done(log).min(epochs);
    if done == 0 {
        return Ok((0, None, Vec::new()));
    }
    let saved = field_estimator::ensemble::read_weights(weights)?;
    Ok((done, Some(saved), read_curve(log)))
}

/// One member's progress bar over its `steps` (hidden with `--plain`).
fn member_bar(plain: bool, steps: u64, m: usize) -> Result<ProgressBar> {
    let bar = if plain {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(steps)
    };
    let bar = bar.with_style(
        ProgressStyle::with_template(
            "member {prefix} [{bar:30}] {pos}/{len} steps {msg} eta {eta}",
        )
        .context("progress bar template")?,
    );
    bar.set_prefix(m.to_string());
    Ok(bar)
}

/// Trains `members` in child processes (`asv train --member K`), `--jobs` at a time, each with one
/// compute thread per core share and the allocator settings above; shows one progress bar over
/// all of them, read from the per-member logs. A child's output goes to `member_K.log`.
fn run_members(args: &TrainArgs, members: &[usize]) -> Result<()> {
    if members.is_empty() {
        return Ok(());
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores).clamp(1, members.len());
    let threads = (cores / jobs).max(1);
    let exe = std::env::current_exe().context("cannot find the asv executable")?;
    let bar = ProgressBar::new((members.len() * args.epochs) as u64).with_style(
        ProgressStyle::with_template(
            "training [{bar:30}] {pos}/{len} member-epochs {msg} elapsed {elapsed} eta {eta}",
        )
        .context("progress bar template")?,
    );
    bar.set_message(format!("({jobs} processes x {threads} threads)"));
    let mut queue: std::collections::VecDeque<usize> = members.iter().copied().collect();
    let mut running: Vec<(usize, std::process::Child)> = Vec::new();
    loop {
        while running.len() < jobs {
            let Some(m) = queue.pop_front() else { break };
            let log = std::fs::File::create(args.out.join(format!("member_{m}.log")))
                .with_context(|| format!("cannot create the log of member {m}"))?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.arg("train")
                .arg("--data")
                .arg(&args.data)
                .arg("--out")
                .arg(&args.out)
                .args([
                    "--members",
                    &args.members.to_string(),
                    "--member",
                    &m.to_string(),
                ])
                .args(["--epochs", &args.epochs.to_string()])
                .args(["--batch-size", &args.batch_size.to_string()])
                .args(["--learning-rate", &args.learning_rate.to_string()])
                .args(["--base-channels", &args.base_channels.to_string()])
                .args(["--depth", &args.depth.to_string()])
                .args(["--upsample", args.upsample.name()])
                .args(["--noise-std", &args.noise_std.to_string()])
                .args(["--seed", &args.seed.to_string(), "--plain"]);
            if let Some(n) = args.max_fields {
                cmd.args(["--max-fields", &n.to_string()]);
            }
            if args.restart {
                cmd.arg("--restart");
            }
            if args.half {
                cmd.arg("--half");
            }
            let child = cmd
                .env("RAYON_NUM_THREADS", threads.to_string())
                .env("GLIBC_TUNABLES", MALLOC_TUNABLES)
                .stdout(log.try_clone()?)
                .stderr(log)
                .spawn()
                .with_context(|| format!("cannot start the process of member {m}"))?;
            running.push((m, child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut still = Vec::new();
        let mut failure = None;
        for (m, mut child) in running {
            match child.try_wait() {
                Ok(None) => still.push((m, child)),
                Ok(Some(status)) if status.success() => {}
                Ok(Some(status)) => failure = Some(format!("member {m} failed ({status})")),
                Err(e) => failure = Some(format!("cannot watch member {m}: {e}")),
            }
        }
        if let Some(reason) = failure {
            // Stop the others too: no member keeps writing after the run has failed.
            for (_, mut c) in still {
                let _ = c.kill();
                let _ = c.wait();
            }
            bail!("{reason}; see the member logs in {}", args.out.display());
        }
        running = still;
        let done: usize = members
            .iter()
            .map(|m| epochs_done(&args.out.join(format!("member_{m}.json"))))
            .sum();
        // Without a terminal the bar is not drawn (a log file, CI): a line at each epoch done.
        if bar.is_hidden() && done as u64 > bar.position() {
            println!(
                "training: {done}/{} member-epochs after {:.0} s",
                members.len() * args.epochs,
                bar.elapsed().as_secs_f64()
            );
        }
        bar.set_position(done as u64);
    }
    bar.finish();
    for &m in members {
        let log = args.out.join(format!("member_{m}.log"));
        if let Ok(text) = std::fs::read_to_string(&log)
            && let Some(last) = text.lines().rev().find(|l| l.contains("samples/s"))
        {
            println!("{last}");
        }
    }
    Ok(())
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
}

fn epochs_done(log: &Path) -> usize {
    read_json(log)
        .and_then(|v| v["epochs_done"].as_u64())
        .map_or(0, |d| d as usize)
}

fn split_val(count: usize, val_fraction: f64) -> usize {
    field_estimator::ensemble::train::split(count, val_fraction)
        .1
        .len()
}

fn read_curve(log: &Path) -> Vec<EpochReport> {
    std::fs::read_to_string(log)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| serde_json::from_value(v["curve"].clone()).ok())
        .unwrap_or_default()
}

fn finished(log: &Path, epochs: usize) -> bool {
    epochs_done(log) >= epochs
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
    write_json(&args.out.join("report.json"), &report)?;
    let panel = crate::plot::LinePanel {
        title: "Ensemble training: validation RMSE per member".into(),
        x_desc: "epoch".into(),
        y_desc: "validation RMSE".into(),
        y_max: None,
        series: curves
            .iter()
            .map(|(m, curve)| {
                let pts = curve
                    .iter()
                    .map(|r| ((r.epoch + 1) as f64, r.val_rmse, 0.0))
                    .collect();
                (format!("member {m}"), pts)
            })
            .collect(),
    };
    crate::plot::write_lines_png(&[panel], &args.out.join("training.png"))?;
    println!("wrote {}", args.out.join("report.json").display());
    Ok(())
}
