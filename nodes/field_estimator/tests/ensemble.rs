//! The Deep Ensemble's member network and its plumbing: gradients against finite differences,
//! the max-pool workaround, seeded initialisation, the ensemble statistics, weights files and a
//! short training run that learns.
#![allow(clippy::unwrap_used)]

use asv_core::rng::SimRng;
use candle_core::{DType, Device, Tensor, Var};
use candle_core::{Module, ModuleT};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use field_estimator::ensemble::step::Trainer;
use field_estimator::ensemble::train::{TrainConfig, TrainData, nll, train_member};
use field_estimator::ensemble::unet::{conv3x3, max_pool_2x2, tconv2x2};
use field_estimator::ensemble::{
    Ensemble, EnsembleError, EnsembleManifest, MANIFEST_FORMAT, UNetConfig, Upsample, combine,
    crop, init_member, save_weights,
};
use field_estimator::{FieldModel, ModelError, Sample};

fn small() -> UNetConfig {
    UNetConfig {
        base_channels: 2,
        depth: 2,
        padded_size: 8,
        upsample: Upsample::NearestConv,
    }
}

fn param_count(cfg: &UNetConfig) -> usize {
    let (varmap, _) = init_member(cfg, 0, 0.0, 0.0, DType::F32).unwrap();
    varmap.all_vars().iter().map(|v| v.elem_count()).sum()
}

#[test]
fn candle_max_pool_backward_is_wrong_and_ours_is_right() {
    // One 2x2 window with a unique maximum: d(sum of pooled)/dx is 1 at the maximum, 0 elsewhere.
    let x = Var::from_vec(vec![1.0f32, 5.0, 2.0, 3.0], (1, 1, 2, 2), &Device::Cpu).unwrap();
    let ours = max_pool_2x2(x.as_tensor())
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let g: Vec<f32> = ours
        .get(&x)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    assert_eq!(g, vec![0.0, 1.0, 0.0, 0.0]);
    let stock = x
        .as_tensor()
        .max_pool2d(2)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let g: Vec<f32> = stock
        .get(&x)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    // candle 0.11.1 gives 0.25 here. If this fails, candle fixed its max_pool2d backward.
    assert_eq!(g[1], 0.25, "{g:?}");
}

#[test]
fn fast_convolutions_equal_candles_in_value_and_gradient() {
    let vm = candle_nn::VarMap::new();
    let vb = candle_nn::VarBuilder::from_varmap(&vm, DType::F64, &Device::Cpu);
    let cfg = candle_nn::Conv2dConfig {
        padding: 1,
        ..Default::default()
    };
    let conv = candle_nn::conv2d(3, 5, 3, cfg, vb.pp("c")).unwrap();
    let tcfg = candle_nn::ConvTranspose2dConfig {
        stride: 2,
        ..Default::default()
    };
    let tconv = candle_nn::conv_transpose2d(5, 4, 2, tcfg, vb.pp("t")).unwrap();
    let mut rng = SimRng::new(1);
    let xv: Vec<f64> = (0..2 * 3 * 6 * 7).map(|_| rng.normal()).collect();
    let x = Var::from_vec(xv, (2, 3, 6, 7), &Device::Cpu).unwrap();
    let ours = tconv2x2(&conv3x3(x.as_tensor(), &conv).unwrap(), &tconv).unwrap();
    let stock = tconv
        .forward(&conv.forward(x.as_tensor()).unwrap())
        .unwrap();
    assert_eq!(ours.dims(), &[2, 4, 12, 14]);
    let diff = (&ours - &stock)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f64>()
        .unwrap();
    assert!(diff < 1e-12, "forward differs by {diff}");
    // A loss that weights every output differently, so every gradient path is exercised.
    let weights = Tensor::from_vec(
        (0..ours.elem_count())
            .map(|i| (i as f64 * 0.37).sin())
            .collect::<Vec<_>>(),
        ours.dims(),
        &Device::Cpu,
    )
    .unwrap();
    let go = (&ours * &weights)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let gs = (&stock * &weights)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    for var in vm.all_vars().iter().chain(std::iter::once(&x)) {
        let a = go.get(var).unwrap();
        let b = gs.get(var).unwrap();
        let d = (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f64>()
            .unwrap();
        assert!(d < 1e-10, "gradient of {:?} differs by {d}", var.dims());
    }
}

#[test]
fn a_whole_member_matches_finite_differences() {
    let cfg = small();
    let (varmap, net) = init_member(&cfg, 3, 0.2, -1.0, DType::F64).unwrap();
    // Non-zero heads, so gradients reach every layer.
    let mut rng = SimRng::new(9);
    for var in varmap.all_vars() {
        if var.dims().len() == 4 && var.dims()[0] == 1 {
            let n = var.elem_count();
            let w: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
            var.set(&Tensor::from_vec(w, var.dims(), &Device::Cpu).unwrap())
                .unwrap();
        }
    }
    let x: Vec<f64> = (0..2 * 2 * 64).map(|_| rng.uniform()).collect();
    let x = Tensor::from_vec(x, (2, 2, 8, 8), &Device::Cpu).unwrap();
    let y: Vec<f64> = (0..2 * 64).map(|_| rng.uniform()).collect();
    let y = Tensor::from_vec(y, (2, 1, 8, 8), &Device::Cpu).unwrap();
    let loss_of = || -> f64 {
        let (mu, lv) = net.forward_t(&x, true).unwrap();
        nll(&mu, &lv, &y).unwrap().to_scalar::<f64>().unwrap()
    };
    let (mu, lv) = net.forward_t(&x, true).unwrap();
    let grads = nll(&mu, &lv, &y).unwrap().backward().unwrap();

    let vars = varmap.data().lock().unwrap().clone();
    let mut names: Vec<&String> = vars.keys().filter(|n| !n.contains("running")).collect();
    names.sort();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for name in names {
        let var = &vars[name];
        let Some(g) = grads.get(var) else { continue };
        let g: Vec<f64> = g.flatten_all().unwrap().to_vec1().unwrap();
        let base: Vec<f64> = var.flatten_all().unwrap().to_vec1().unwrap();
        // Up to three entries per tensor, spread over it.
        for k in [0, base.len() / 2, base.len() - 1] {
            let h = 1e-6;
            let probe = |delta: f64| {
                let mut w = base.clone();
                w[k] += delta;
                var.set(&Tensor::from_vec(w, var.dims(), &Device::Cpu).unwrap())
                    .unwrap();
                loss_of()
            };
            let fd = (probe(h) - probe(-h)) / (2.0 * h);
            var.set(&Tensor::from_vec(base.clone(), var.dims(), &Device::Cpu).unwrap())
                .unwrap();
            let err = (fd - g[k]).abs() / (fd.abs().max(g[k].abs()).max(1e-4));
            assert!(
                err < 1e-3,
                "{name}[{k}]: autograd {} vs finite difference {fd}",
                g[k]
            );
            worst = worst.max(err);
            checked += 1;
        }
    }
    assert!(checked >= 60, "only {checked} gradient entries checked");
    println!("{checked} gradient entries, worst relative error {worst:.2e}");
}

#[test]
fn initial_weights_come_from_the_seed() {
    let cfg = small();
    let flat = |seed| {
        let (varmap, _) = init_member(&cfg, seed, 0.1, -6.0, DType::F32).unwrap();
        let data = varmap.data().lock().unwrap();
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        names
            .iter()
            .flat_map(|n| data[*n].flatten_all().unwrap().to_vec1::<f32>().unwrap())
            .collect::<Vec<f32>>()
    };
    assert_eq!(flat(1), flat(1));
    assert_ne!(flat(1), flat(2));
}

#[test]
fn the_paper_and_default_networks_have_their_sizes() {
    let default = param_count(&UNetConfig::default());
    assert!((2_100_000..2_250_000).contains(&default), "{default}");
    let first = param_count(&UNetConfig {
        upsample: Upsample::Transposed,
        ..UNetConfig::default()
    });
    assert!((1_900_000..2_000_000).contains(&first), "{first}");
    let paper = param_count(&UNetConfig::paper());
    assert!((30_000_000..32_000_000).contains(&paper), "{paper}");
}

/// The multiply-adds of one forward pass counted from the member's own weights: each weight of a
/// convolution once per pixel of its output level (the level read off the weight's name).
fn multiply_adds_of_the_weights(cfg: &UNetConfig) -> u64 {
    let (varmap, _) = init_member(cfg, 0, 0.0, 0.0, DType::F32).unwrap();
    let data = varmap.data().lock().unwrap();
    let mut total = 0;
    for (name, var) in data.iter() {
        let dims = var.dims();
        if dims.len() != 4 || !name.ends_with(".weight") {
            continue;
        }
        let level = match name.split('.').collect::<Vec<_>>().as_slice() {
            ["bottleneck", ..] => cfg.depth,
            ["down" | "up", level, ..] => level.parse().unwrap(),
            [head, ..] if head.starts_with("head_") => 0,
            _ => panic!("a weight of no level: {name}"),
        };
        let side = (cfg.padded_size >> level) as u64;
        // A transposed convolution's weights (in, out, 2, 2) each make one pixel in four.
        let per_pixel = if name.contains("tconv") { 4 } else { 1 };
        total += var.elem_count() as u64 * side * side / per_pixel;
    }
    total
}

#[test]
fn the_multiply_adds_are_the_weights_times_their_pixels() {
    for cfg in [
        UNetConfig::default(),
        UNetConfig::paper(),
        small(),
        UNetConfig {
            upsample: Upsample::Transposed,
            ..small()
        },
    ] {
        assert_eq!(
            cfg.multiply_adds(),
            multiply_adds_of_the_weights(&cfg),
            "{cfg:?}"
        );
    }
    // The shipped shape: 0.32 G multiply-adds per forward pass at 128 x 128.
    let shipped = UNetConfig::default().multiply_adds();
    assert!((310_000_000..330_000_000).contains(&shipped), "{shipped}");
}

#[test]
fn ensemble_statistics_are_the_papers() {
    let t = |v: [f32; 2]| Tensor::from_vec(v.to_vec(), (1, 1, 1, 2), &Device::Cpu).unwrap();
    let means = [t([0.0, 1.0]), t([0.2, 1.0]), t([0.4, 1.0])];
    let log_vars = [t([0.0, -1.0]), t([0.0, -1.0]), t([(2.0f32).ln(), -1.0])];
    let (mean, epi, ale) = combine(&means, &log_vars).unwrap();
    let v = |x: Tensor| x.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let m = v(mean);
    assert!((m[0] - 0.2).abs() < 1e-6 && (m[1] - 1.0).abs() < 1e-6);
    let e = v(epi);
    // Population variance of 0, 0.2, 0.4: 0.08 / 3.
    assert!((e[0] - 0.08 / 3.0).abs() < 1e-6 && e[1].abs() < 1e-7);
    let a = v(ale);
    assert!((a[0] - 4.0 / 3.0).abs() < 1e-5 && (a[1] - (-1.0f32).exp()).abs() < 1e-6);
}

fn write_ensemble(dir: &std::path::Path, cfg: &UNetConfig, members: usize) {
    let mut files = Vec::new();
    for k in 0..members {
        // Zero-weight heads at initialisation: the head biases make the members disagree.
        let mean_bias = 0.1 + 0.05 * k as f64;
        let (varmap, _) = init_member(cfg, k as u64, mean_bias, -3.0, DType::F32).unwrap();
        let name = format!("member_{k}.safetensors");
        save_weights(&varmap, &dir.join(&name)).unwrap();
        files.push(name);
    }
    let manifest = EnsembleManifest {
        format: MANIFEST_FORMAT.into(),
        unet: cfg.clone(),
        members: files,
        variance_scale: 1.0,
        intervals: None,
    };
    std::fs::write(
        dir.join("ensemble.json"),
        serde_json::to_string(&manifest).unwrap(),
    )
    .unwrap();
}

#[test]
fn a_first_format_manifest_loads_and_the_variance_scale_applies() {
    let cfg = UNetConfig {
        base_channels: 2,
        depth: 2,
        padded_size: 16,
        upsample: Upsample::Transposed,
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_ensemble(d, &cfg, 3);
    // The first shipped manifests have neither `upsample` nor `variance_scale`.
    let file = d.join("ensemble.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    v["unet"].as_object_mut().unwrap().remove("upsample");
    v.as_object_mut().unwrap().remove("variance_scale");
    std::fs::write(&file, v.to_string()).unwrap();
    let samples = [Sample {
        cell: (3, 4),
        value: 0.7,
    }];
    let mut first = Ensemble::load(d).unwrap();
    assert_eq!(first.variance_scale(), 1.0);
    let a = first.estimate(&samples, 12).unwrap();
    v["variance_scale"] = serde_json::json!(2.5);
    std::fs::write(&file, v.to_string()).unwrap();
    let b = Ensemble::load(d).unwrap().estimate(&samples, 12).unwrap();
    assert_eq!(a.mean, b.mean);
    for (x, y) in a
        .epistemic
        .iter()
        .zip(&b.epistemic)
        .chain(a.aleatoric.iter().zip(&b.aleatoric))
    {
        assert!((2.5 * x - y).abs() <= 1e-6 * y.abs().max(1e-12), "{x} {y}");
    }
    assert!(a.epistemic.iter().any(|&x| x > 0.0));
    for bad in [serde_json::json!(-1.0), serde_json::json!(0.0)] {
        v["variance_scale"] = bad;
        std::fs::write(&file, v.to_string()).unwrap();
        let err = Ensemble::load(d).err().unwrap().to_string();
        assert!(
            err.contains("ensemble.json") && err.contains("variance_scale"),
            "{err}"
        );
    }
    // Recalibrated intervals load and are the model's; a broken table is refused by name.
    v["variance_scale"] = serde_json::json!(1.0);
    v["intervals"] = serde_json::json!([{"level": 0.5, "z": 0.3}, {"level": 0.9, "z": 1.2}]);
    std::fs::write(&file, v.to_string()).unwrap();
    let with = Ensemble::load(d).unwrap();
    let table = with.intervals().unwrap();
    assert_eq!((table.len(), table[1].z), (2, 1.2));
    assert!(first.intervals().is_none());
    for bad in [
        serde_json::json!([]),
        serde_json::json!([{"level": 0.9, "z": 1.2}, {"level": 0.5, "z": 0.3}]),
        serde_json::json!([{"level": 0.5, "z": 1.3}, {"level": 0.9, "z": 1.2}]),
        serde_json::json!([{"level": 1.5, "z": 1.2}]),
        serde_json::json!([{"level": 0.5, "z": -1.0}]),
    ] {
        v["intervals"] = bad.clone();
        std::fs::write(&file, v.to_string()).unwrap();
        let err = Ensemble::load(d).err().unwrap().to_string();
        assert!(
            err.contains("ensemble.json") && err.contains("interval"),
            "{bad}: {err}"
        );
    }
    v.as_object_mut().unwrap().remove("intervals");
    // A nearest-conv manifest over first-format weights names the tensor it misses.
    v["unet"]["upsample"] = serde_json::json!("nearest_conv");
    std::fs::write(&file, v.to_string()).unwrap();
    let err = Ensemble::load(d).err().unwrap().to_string();
    assert!(err.contains("up.") && err.contains("member_0"), "{err}");
}

#[test]
fn weights_load_and_bad_files_are_named() {
    let cfg = UNetConfig {
        base_channels: 2,
        depth: 2,
        padded_size: 16,
        upsample: Upsample::NearestConv,
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_ensemble(d, &cfg, 3);
    let mut ens = Ensemble::load(d).unwrap();
    assert_eq!(ens.members(), 3);
    let samples = [
        Sample {
            cell: (3, 4),
            value: 0.7,
        },
        Sample {
            cell: (5, 5),
            value: f32::NAN,
        },
    ];
    let maps = ens.estimate(&samples, 12).unwrap();
    assert_eq!(maps.rejected, 1);
    assert_eq!(maps.mean.len(), 144);
    assert!(
        maps.mean
            .iter()
            .chain(&maps.epistemic)
            .chain(&maps.aleatoric)
            .all(|v| v.is_finite())
    );
    assert!(
        maps.epistemic.iter().any(|&v| v > 0.0),
        "members from different seeds must disagree"
    );

    // Truncated member file.
    let member = d.join("member_1.safetensors");
    let bytes = std::fs::read(&member).unwrap();
    std::fs::write(&member, &bytes[..bytes.len() / 2]).unwrap();
    let err = Ensemble::load(d).err().unwrap().to_string();
    assert!(err.contains("member_1.safetensors"), "{err}");
    // Missing member file.
    std::fs::remove_file(&member).unwrap();
    let err = Ensemble::load(d).err().unwrap().to_string();
    assert!(
        err.contains("member_1.safetensors") && err.contains("no such file"),
        "{err}"
    );
    // Weights of another shape.
    let other = UNetConfig {
        base_channels: 3,
        ..cfg.clone()
    };
    let (varmap, _) = init_member(&other, 0, 0.0, 0.0, DType::F32).unwrap();
    save_weights(&varmap, &member).unwrap();
    let err = Ensemble::load(d).err().unwrap();
    assert!(matches!(err, EnsembleError::ShapeMismatch { .. }), "{err}");
    assert!(err.to_string().contains("member_1.safetensors") && err.to_string().contains('`'));
    // A manifest that is not one.
    std::fs::write(d.join("ensemble.json"), "{\"format\": 3}").unwrap();
    let err = Ensemble::load(d).err().unwrap().to_string();
    assert!(err.contains("ensemble.json"), "{err}");
    let err = Ensemble::load(&d.join("nowhere"))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("nowhere"), "{err}");
}

#[test]
fn a_short_training_run_beats_predicting_the_mean() {
    // 40 blob fields of 12x12 with 2 masks each, a tiny member, 6 epochs.
    let n = 12;
    let count = 40;
    let mut rng = SimRng::new(4);
    let mut fields = Vec::new();
    let mut masks = Vec::new();
    for _ in 0..count {
        let (cr, cc) = (rng.uniform_in(2.0, 10.0), rng.uniform_in(2.0, 10.0));
        for i in 0..n * n {
            let (dr, dc) = ((i / n) as f64 - cr, (i % n) as f64 - cc);
            fields.push((-(dr * dr + dc * dc) / 8.0).exp() as f32);
        }
        for _ in 0..2 {
            masks.extend((0..n * n).map(|_| u8::from(rng.uniform() < 0.3)));
        }
    }
    let data = TrainData {
        size: n,
        count,
        masks_per_field: 2,
        fields: &fields,
        masks: &masks,
    };
    let cfg = UNetConfig {
        base_channels: 4,
        depth: 2,
        padded_size: 16,
        upsample: Upsample::NearestConv,
    };
    let tc = TrainConfig {
        epochs: 6,
        batch_size: 4,
        learning_rate: 3e-3,
        warmup_steps: 5,
        noise_std: 0.01,
        val_fraction: 0.2,
        ..TrainConfig::default()
    };
    let mut steps = 0;
    let (_, _, reports) = train_member(
        &cfg,
        &tc,
        &data,
        1,
        None,
        &mut |_| steps += 1,
        &mut |_, _| true,
    )
    .unwrap();
    assert_eq!(reports.len(), 6);
    assert_eq!(steps, 6 * (32 * 2usize).div_ceil(4));
    let val: Vec<f32> = fields[32 * n * n..].to_vec();
    let mean = val.iter().sum::<f32>() / val.len() as f32;
    let baseline = (val.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / val.len() as f32).sqrt();
    let last = reports.last().unwrap();
    assert!(
        last.val_rmse < 0.8 * f64::from(baseline),
        "validation RMSE {} vs {baseline} for the mean; curve {reports:?}",
        last.val_rmse
    );
    assert!(last.val_rmse.is_finite() && last.val_nll.is_finite());
}

/// A member with every tensor random (heads and BatchNorm statistics included), so that the
/// inference path's BatchNorm folding, padding, pooling, upsampling and heads are all exercised.
fn random_member(cfg: &UNetConfig, seed: u64) -> field_estimator::ensemble::UNet {
    random_vars(cfg, seed, DType::F32).1
}

/// [`random_member`] with its variables, in `dtype` (the same values in f32 and f64).
fn random_vars(
    cfg: &UNetConfig,
    seed: u64,
    dtype: DType,
) -> (VarMap, field_estimator::ensemble::UNet) {
    let (varmap, net) = init_member(cfg, seed, 0.0, 0.0, dtype).unwrap();
    let mut rng = SimRng::new(seed + 100);
    let data = varmap.data().lock().unwrap();
    let mut names: Vec<_> = data.keys().cloned().collect();
    names.sort();
    for name in names {
        let var = &data[&name];
        let n = var.elem_count();
        let values: Vec<f32> = (0..n)
            .map(|_| {
                let u = rng.uniform() as f32;
                if name.ends_with("running_var") {
                    0.5 + u
                } else {
                    u - 0.5
                }
            })
            .collect();
        let t = Tensor::from_vec(values, var.dims(), &Device::Cpu).unwrap();
        var.set(&t.to_dtype(dtype).unwrap()).unwrap();
    }
    drop(data);
    (varmap, net)
}

/// A training batch: `batch` inputs (mask, noisy values) at the padded side and targets on the
/// grid cropped from their middle.
fn random_batch(
    cfg: &UNetConfig,
    batch: usize,
    n: usize,
    rng: &mut SimRng,
) -> (Vec<f32>, Vec<f32>) {
    let p = cfg.padded_size;
    let o = (p - n) / 2;
    let mut x = vec![0f32; batch * 2 * p * p];
    let mut y = vec![0f32; batch * n * n];
    for b in 0..batch {
        for r in 0..n {
            for c in 0..n {
                let v = rng.uniform() as f32;
                y[(b * n + r) * n + c] = v;
                if rng.uniform() < 0.2 {
                    let q = (r + o) * p + c + o;
                    x[b * 2 * p * p + q] = 1.0;
                    x[b * 2 * p * p + p * p + q] = v + 0.05 * (rng.uniform() as f32 - 0.5);
                }
            }
        }
    }
    (x, y)
}

/// Whether `name` is the bias of a convolution that BatchNorm follows: its gradient is zero up
/// to rounding, so AdamW moves it by the sign of that rounding, on either path.
fn before_batch_norm(name: &str) -> bool {
    name.ends_with(".bias") && name.contains("conv")
}

/// The values of a tensor as f64.
fn f64s(t: &Tensor) -> Vec<f64> {
    t.to_dtype(DType::F64)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap()
}

/// The largest difference between two lists of values.
fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (p, q)| m.max((p - q).abs()))
}

#[test]
fn the_hand_written_training_step_is_candle_s() {
    let direct = UNetConfig {
        base_channels: 8,
        depth: 2,
        padded_size: 16,
        upsample: Upsample::NearestConv,
    };
    // base 8: the direct kernels' path (rows of 64, 32 and 16 pixels, and narrower ones spread
    // out); base 2: the im2col products'.
    let deeper = UNetConfig {
        depth: 3,
        padded_size: 64,
        ..direct.clone()
    };
    for cfg in [direct, deeper, small()] {
        // The reference: candle's graph and AdamW in f64 (in f32 it is itself off by up to 1e-3
        // of the largest gradient at depth 3; the hand-written f32 step by about 5e-6).
        let (graph_vars, graph_net) = random_vars(&cfg, 5, DType::F64);
        let (step_vars, step_net) = random_vars(&cfg, 5, DType::F32);
        let mut trainer = Trainer::new(&cfg, &step_vars, 1e-4).unwrap();
        let mut opt = AdamW::new(
            graph_vars.all_vars(),
            ParamsAdamW {
                lr: 1e-3,
                weight_decay: 1e-4,
                ..ParamsAdamW::default()
            },
        )
        .unwrap();
        let mut rng = SimRng::new(9);
        let (p, n) = (cfg.padded_size, cfg.padded_size - 4);
        for step in 0..3 {
            let (x, y) = random_batch(&cfg, 3, n, &mut rng);
            let xt = Tensor::from_vec(x.clone(), (3, 2, p, p), &Device::Cpu).unwrap();
            let yt = Tensor::from_vec(y.clone(), (3, 1, n, n), &Device::Cpu).unwrap();
            let (xt, yt) = (
                xt.to_dtype(DType::F64).unwrap(),
                yt.to_dtype(DType::F64).unwrap(),
            );
            let (mu, lv) = graph_net.forward_t(&xt, true).unwrap();
            let loss = nll(&crop(&mu, n).unwrap(), &crop(&lv, n).unwrap(), &yt).unwrap();
            let grads = loss.backward().unwrap();
            let want = loss.to_scalar::<f64>().unwrap();
            let got = trainer.loss_and_grads(&x, &y, n).unwrap();
            assert!(
                (got - want).abs() < 1e-5 * want.abs().max(1.0),
                "step {step}: {got} vs {want}"
            );
            let data = graph_vars.data().lock().unwrap();
            let mut checked = 0;
            for (name, var) in data.iter() {
                let Some(g) = grads.get(var) else { continue };
                let want = f64s(g);
                let got: Vec<f64> = trainer
                    .grad(name)
                    .unwrap_or_else(|| panic!("no gradient of {name}"))
                    .iter()
                    .map(|&v| f64::from(v))
                    .collect();
                let scale = want.iter().fold(0f64, |m, v| m.max(v.abs()));
                if before_batch_norm(name) {
                    let big = got.iter().fold(0f64, |m, v| m.max(v.abs()));
                    assert!(big < 1e-5 && scale < 1e-9, "{name}: {big} / {scale}");
                } else {
                    let err = largest_difference(&want, &got);
                    assert!(
                        err <= 1e-4 * scale + 1e-7,
                        "step {step}, {cfg:?}: {name} off by {err} (largest {scale})"
                    );
                    checked += 1;
                }
            }
            assert!(checked > 10, "{checked} gradients compared");
            // AdamW's step: the same move of every weight whose gradient is not nearly zero
            // (where it is, the move is lr times the sign that rounding gives the gradient).
            let before: Vec<(String, Vec<f64>, Vec<f64>)> = data
                .iter()
                .filter_map(|(name, var)| {
                    let g = f64s(grads.get(var)?);
                    Some((name.clone(), f64s(var.as_tensor()), g))
                })
                .collect();
            drop(data);
            opt.step(&grads).unwrap();
            trainer.update(1e-3);
            trainer.store(&step_vars).unwrap();
            let (a, b) = (
                graph_vars.data().lock().unwrap(),
                step_vars.data().lock().unwrap(),
            );
            for (name, old, g) in before.iter().filter(|b| !before_batch_norm(&b.0)) {
                let scale = g.iter().fold(0f64, |m, v| m.max(v.abs()));
                let (new_a, new_b) = (f64s(a[name].as_tensor()), f64s(b[name].as_tensor()));
                for i in (0..old.len()).filter(|&i| g[i].abs() > 1e-3 * scale) {
                    let (da, db) = (new_a[i] - old[i], new_b[i] - old[i]);
                    // Within 1 % (or 0.1 % of a full move of lr): the moments sum gradients of
                    // both signs, which can cancel.
                    assert!(
                        (da - db).abs() < 1e-2 * da.abs() + 1e-6,
                        "step {step}: {name}[{i}] moved {db}, not {da}"
                    );
                }
            }
            for name in a.keys().filter(|n| n.contains("running_")) {
                let err =
                    largest_difference(&f64s(a[name].as_tensor()), &f64s(b[name].as_tensor()));
                assert!(err < 1e-4, "step {step}: {name} off by {err}");
            }
            drop((a, b));
            // The next step from the same weights again.
            trainer.load(&graph_vars).unwrap();
        }
        let (x, _) = random_batch(&cfg, 2, n, &mut rng);
        let xt = Tensor::from_vec(x, (2, 2, p, p), &Device::Cpu).unwrap();
        let (mu_a, lv_a) = graph_net
            .forward_t(&xt.to_dtype(DType::F64).unwrap(), false)
            .unwrap();
        let (mu_b, lv_b) = step_net.forward_t(&xt, false).unwrap();
        for (a, b) in [(mu_a, mu_b), (lv_a, lv_b)] {
            let err = largest_difference(&f64s(&a), &f64s(&b));
            assert!(err < 1e-3, "{cfg:?}: maps off by {err}");
        }
    }
}

#[test]
fn the_inference_path_computes_what_the_candle_network_computes() {
    let kinds = [Upsample::NearestConv, Upsample::Transposed];
    for cfg in kinds.into_iter().flat_map(|upsample| {
        [
            small(),
            UNetConfig {
                base_channels: 4,
                depth: 3,
                padded_size: 32,
                upsample,
            },
            // Large enough that the widest convolutions run in several chunks of rows.
            UNetConfig {
                base_channels: 8,
                depth: 2,
                padded_size: 128,
                upsample,
            },
            // No levels: the window is cut out of the bottleneck's output.
            UNetConfig {
                base_channels: 2,
                depth: 0,
                padded_size: 8,
                upsample,
            },
        ]
        .map(|cfg| UNetConfig { upsample, ..cfg })
    }) {
        let net = random_member(&cfg, 7);
        let fast = field_estimator::ensemble::FastUNet::new(&net).unwrap();
        let p = cfg.padded_size;
        let mut rng = SimRng::new(3);
        let input: Vec<f32> = (0..2 * p * p)
            .map(|i| {
                if i < p * p {
                    f32::from(rng.uniform() < 0.2)
                } else {
                    rng.uniform() as f32
                }
            })
            .collect();
        let x = Tensor::from_vec(input.clone(), (1, 2, p, p), &Device::Cpu).unwrap();
        let (mu, lv) = net.forward_t(&x, false).unwrap();
        let flat = |t: Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let (mu, lv) = (flat(mu), flat(lv));
        let (fmu, flv) = fast.forward(&input).unwrap();
        let scale = mu.iter().map(|v| v.abs()).fold(1.0f32, f32::max);
        let err = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max)
        };
        assert!(
            err(&mu, &fmu) < 1e-5 * scale,
            "{cfg:?}: mean {}",
            err(&mu, &fmu)
        );
        assert!(
            err(&lv, &flv) < 1e-4,
            "{cfg:?}: log-variance {}",
            err(&lv, &flv)
        );
        assert!(matches!(
            fast.forward(&input[1..]),
            Err(field_estimator::ensemble::ForwardError::InputSize { .. })
        ));
        // A window of the frame: its last level runs on the window only, with the same values.
        for (o, s) in [
            (0, p),
            (1, p - 2),
            (p / 4, p / 2),
            (p - 3, 3),
            (0, 1),
            (3, 5),
        ] {
            let (wmu, wlv) = fast
                .forward_window_until(&input, (o, s), &|| false)
                .unwrap();
            let window = |full: &[f32]| -> Vec<f32> {
                (0..s * s)
                    .map(|i| full[(o + i / s) * p + o + i % s])
                    .collect()
            };
            assert_eq!((wmu.len(), wlv.len()), (s * s, s * s));
            assert!(
                err(&window(&mu), &wmu) < 1e-5 * scale,
                "{cfg:?} window ({o}, {s}): mean {}",
                err(&window(&mu), &wmu)
            );
            assert!(
                err(&window(&lv), &wlv) < 1e-4,
                "{cfg:?} window ({o}, {s}): log-variance {}",
                err(&window(&lv), &wlv)
            );
        }
        for bad in [(0, 0), (p - 1, 2), (p, 1)] {
            assert!(matches!(
                fast.forward_window_until(&input, bad, &|| false),
                Err(field_estimator::ensemble::ForwardError::Window { .. })
            ));
        }
    }
}

#[test]
fn the_ensemble_s_maps_are_the_statistics_of_its_candle_members() {
    let cfg = UNetConfig {
        base_channels: 2,
        depth: 2,
        padded_size: 16,
        upsample: Upsample::NearestConv,
    };
    let members: Vec<_> = (0..3).map(|k| random_member(&cfg, k)).collect();
    let mut ens = Ensemble::from_members(cfg.clone(), members.clone()).unwrap();
    let samples = [
        Sample {
            cell: (3, 4),
            value: 0.7,
        },
        Sample {
            cell: (9, 1),
            value: 0.2,
        },
    ];
    let size = 12;
    let maps = ens.estimate(&samples, size).unwrap();
    let x = field_estimator::ensemble::encode(&samples, size, 16).unwrap();
    let (mut means, mut log_vars) = (Vec::new(), Vec::new());
    for m in &members {
        let (mu, lv) = m.forward_t(&x, false).unwrap();
        means.push(field_estimator::ensemble::crop(&mu, size).unwrap());
        log_vars.push(field_estimator::ensemble::crop(&lv, size).unwrap());
    }
    let (mean, epi, ale) = combine(&means, &log_vars).unwrap();
    let flat = |t: Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for (ours, theirs) in [
        (&maps.mean, flat(mean)),
        (&maps.epistemic, flat(epi)),
        (&maps.aleatoric, flat(ale)),
    ] {
        let err = ours
            .iter()
            .zip(&theirs)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0f32, f32::max);
        assert!(err < 1e-4, "{err}");
    }
}

#[test]
fn an_estimate_gives_up_when_it_is_superseded_and_only_then() {
    let cfg = UNetConfig {
        base_channels: 2,
        depth: 2,
        padded_size: 16,
        upsample: Upsample::NearestConv,
    };
    let members: Vec<_> = (0..3).map(|k| random_member(&cfg, k)).collect();
    let mut ens = Ensemble::from_members(cfg, members).unwrap();
    let samples = [Sample {
        cell: (3, 4),
        value: 0.7,
    }];
    let whole = ens.estimate(&samples, 12).unwrap();
    let never = ens.estimate_until(&samples, 12, &|| false).unwrap();
    assert_eq!(whole, never);
    assert_eq!(
        ens.estimate_until(&samples, 12, &|| true),
        Err(ModelError::Superseded)
    );
    // Superseded part-way: after some blocks of the members have run.
    let asked = std::sync::atomic::AtomicUsize::new(0);
    let later = || asked.fetch_add(1, std::sync::atomic::Ordering::SeqCst) >= 4;
    assert_eq!(
        ens.estimate_until(&samples, 12, &later),
        Err(ModelError::Superseded)
    );
    // The model is whole afterwards.
    assert_eq!(ens.estimate(&samples, 12).unwrap(), whole);
}

#[test]
fn an_empty_ensemble_and_a_padding_that_does_not_fit_the_depth_are_errors() {
    let err = Ensemble::from_members(small(), Vec::new()).err().unwrap();
    assert!(matches!(err, EnsembleError::NoMembers), "{err}");
    let cfg = UNetConfig {
        base_channels: 2,
        depth: 2,
        padded_size: 10,
        upsample: Upsample::NearestConv,
    };
    let (_, net) = init_member(&cfg, 0, 0.0, 0.0, DType::F32).unwrap();
    let err = Ensemble::from_members(cfg, vec![net])
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("padded_size 10"), "{err}");
}

#[test]
fn the_conv3x3_op_and_its_gradients_are_candle_s_conv2d() {
    // A small image (products below matrixmultiply's threshold) and one wide enough to run in
    // several chunks of rows; both non-square.
    for (b, c, h, w, o) in [(2, 3, 5, 7, 4), (2, 40, 20, 80, 6)] {
        let mut rng = SimRng::new((c * h + o) as u64);
        let mut random = |shape: (usize, usize, usize, usize)| {
            let n = shape.0 * shape.1 * shape.2 * shape.3;
            let v: Vec<f32> = (0..n).map(|_| rng.uniform() as f32 - 0.5).collect();
            Var::from_tensor(&Tensor::from_vec(v, shape, &Device::Cpu).unwrap()).unwrap()
        };
        let x = random((b, c, h, w));
        let k = random((o, c, 3, 3));
        let r = random((b, o, h, w));
        let ours =
            field_estimator::ensemble::conv::conv3x3_op(x.as_tensor(), k.as_tensor()).unwrap();
        let theirs = x.as_tensor().conv2d(k.as_tensor(), 1, 1, 1, 1).unwrap();
        let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let worst = |a: &Tensor, b: &Tensor| {
            flat(a)
                .iter()
                .zip(flat(b))
                .map(|(p, q)| (p - q).abs() / q.abs().max(1.0))
                .fold(0.0f32, f32::max)
        };
        assert!(
            worst(&ours, &theirs) < 1e-5,
            "forward {}",
            worst(&ours, &theirs)
        );
        let grads = |y: &Tensor| {
            (y * r.as_tensor())
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap()
        };
        let (g_ours, g_theirs) = (grads(&ours), grads(&theirs));
        for (name, v) in [("input", &x), ("weights", &k)] {
            let (a, b) = (g_ours.get(v).unwrap(), g_theirs.get(v).unwrap());
            assert_eq!(a.dims(), b.dims(), "{name}");
            assert!(
                worst(a, b) < 1e-4,
                "{name} gradient {} ({b:?})",
                worst(a, b)
            );
        }
    }
    // Inputs that do not fit are errors, not panics.
    let x = Tensor::zeros((1, 3, 4, 4), DType::F32, &Device::Cpu).unwrap();
    let k = Tensor::zeros((2, 5, 3, 3), DType::F32, &Device::Cpu).unwrap();
    let err = field_estimator::ensemble::conv::conv3x3_op(&x, &k)
        .unwrap_err()
        .to_string();
    assert!(err.contains("do not fit"), "{err}");
    let err = field_estimator::ensemble::conv::conv3x3_op(&x.to_dtype(DType::F64).unwrap(), &k)
        .unwrap_err()
        .to_string();
    assert!(err.contains("differ in type"), "{err}");
    let err = field_estimator::ensemble::conv::conv3x3_op(
        &x.to_dtype(DType::F16).unwrap(),
        &k.to_dtype(DType::F16).unwrap(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("f32 or f64 only"), "{err}");
}

#[test]
fn the_batch_norm_and_bias_ops_are_candle_s_in_value_gradient_and_running_statistics() {
    use field_estimator::ensemble::channel::{BatchNormState, add_channel_bias, batch_norm_train};
    let dev = Device::Cpu;
    let (b, c, h, w) = (3, 4, 5, 6);
    let mut rng = SimRng::new(21);
    let mut random = |n: usize, scale: f64, offset: f64| -> Vec<f64> {
        (0..n).map(|_| offset + scale * rng.normal()).collect()
    };
    let x = Var::from_vec(random(b * c * h * w, 2.0, 0.7), (b, c, h, w), &dev).unwrap();
    let r = Tensor::from_vec(random(b * c * h * w, 1.0, 0.0), (b, c, h, w), &dev).unwrap();
    let loss = |y: &Tensor| (y * &r).unwrap().sum_all().unwrap();
    // Two BatchNorm layers with the same parameters: candle_nn's and ours.
    let layer = || {
        let vm = candle_nn::VarMap::new();
        let vb = candle_nn::VarBuilder::from_varmap(&vm, DType::F64, &dev);
        let bn = candle_nn::batch_norm(c, candle_nn::BatchNormConfig::default(), vb).unwrap();
        let (g, be) = bn.weight_and_bias().unwrap();
        Var::from_tensor(g)
            .unwrap()
            .set(&Tensor::new(&[0.5f64, 1.5, -1.0, 2.0], &dev).unwrap())
            .unwrap();
        Var::from_tensor(be)
            .unwrap()
            .set(&Tensor::new(&[0.1f64, -0.2, 0.3, 0.0], &dev).unwrap())
            .unwrap();
        (vm, bn)
    };
    let (_vm1, stock) = layer();
    let (_vm2, ours) = layer();
    let y_stock = stock.forward_t(x.as_tensor(), true).unwrap();
    let (gamma, beta) = ours.weight_and_bias().unwrap();
    let state = BatchNormState {
        gamma,
        beta,
        running_mean: Var::from_tensor(ours.running_mean()).unwrap(),
        running_var: Var::from_tensor(ours.running_var()).unwrap(),
        eps: ours.eps(),
        momentum: ours.momentum(),
    };
    let y_ours = batch_norm_train(x.as_tensor(), &state).unwrap();
    let max_diff = |a: &Tensor, b: &Tensor| {
        (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f64>()
            .unwrap()
    };
    assert!(max_diff(&y_ours, &y_stock) < 1e-12, "output");
    assert!(
        max_diff(ours.running_mean(), stock.running_mean()) < 1e-12,
        "running mean"
    );
    assert!(
        max_diff(ours.running_var(), stock.running_var()) < 1e-12,
        "running var"
    );
    let (g_stock, g_ours) = (
        loss(&y_stock).backward().unwrap(),
        loss(&y_ours).backward().unwrap(),
    );
    let (sg, sb) = stock.weight_and_bias().unwrap();
    for (name, a, s) in [
        ("input", x.as_tensor(), x.as_tensor()),
        ("gamma", gamma, sg),
        ("beta", beta, sb),
    ] {
        let d = max_diff(g_ours.get(a).unwrap(), g_stock.get(s).unwrap());
        assert!(d < 1e-10, "{name} gradient differs by {d}");
    }
    // The bias op against broadcast_add.
    let bias = Var::from_vec(random(c, 1.0, 0.0), c, &dev).unwrap();
    let ours = add_channel_bias(x.as_tensor(), bias.as_tensor()).unwrap();
    let stock = x
        .as_tensor()
        .broadcast_add(&bias.as_tensor().reshape((1, c, 1, 1)).unwrap())
        .unwrap();
    assert!(max_diff(&ours, &stock) < 1e-15);
    let (go, gs) = (
        loss(&ours).backward().unwrap(),
        loss(&stock).backward().unwrap(),
    );
    for v in [&x, &bias] {
        let d = max_diff(go.get(v).unwrap(), gs.get(v).unwrap());
        assert!(d < 1e-12, "bias op gradient differs by {d}");
    }
    // Shapes that do not fit are errors.
    let err = add_channel_bias(x.as_tensor(), &Tensor::zeros(3, DType::F64, &dev).unwrap())
        .unwrap_err()
        .to_string();
    assert!(err.contains("not (4)"), "{err}");
}
