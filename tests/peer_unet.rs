//! A U-Net member's outputs against an independent numpy implementation of the same layers,
//! reading the same safetensors file.
#![allow(clippy::unwrap_used)]

mod common;

use asv_core::rng::SimRng;
use candle_core::{DType, Device, Tensor};
use field_estimator::Sample;
use field_estimator::ensemble::{UNetConfig, Upsample, encode, init_member, save_weights};
use serde_json::json;

#[test]
fn member_forward_matches_numpy() {
    for upsample in [Upsample::NearestConv, Upsample::Transposed] {
        member_matches_numpy(&UNetConfig {
            base_channels: 3,
            depth: 2,
            padded_size: 16,
            upsample,
        });
    }
}

fn member_matches_numpy(cfg: &UNetConfig) {
    let (varmap, net) = init_member(cfg, 11, 0.3, -2.0, DType::F32).unwrap();
    // Give every parameter and running statistic non-trivial values, so each layer matters.
    let mut rng = SimRng::new(2);
    for var in varmap.all_vars() {
        let n = var.elem_count();
        let values: Vec<f32> = (0..n)
            .map(|_| {
                let u = rng.uniform() as f32;
                if var.dims().len() == 1 {
                    0.5 + u
                } else {
                    0.6 * (u - 0.5)
                }
            })
            .collect();
        var.set(&Tensor::from_vec(values, var.dims(), &Device::Cpu).unwrap())
            .unwrap();
    }
    let samples: Vec<Sample> = (0..40)
        .map(|_| Sample {
            cell: (
                (rng.uniform() * 12.0) as usize,
                (rng.uniform() * 12.0) as usize,
            ),
            value: rng.uniform() as f32,
        })
        .collect();
    let x = encode(&samples, 12, 16).unwrap();
    let (mean, log_var) = net.forward_t(&x, false).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("member.safetensors");
    save_weights(&varmap, &weights).unwrap();
    let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let data = json!({
        "weights": weights,
        "depth": cfg.depth,
        "input": flat(&x),
        "input_shape": x.dims(),
        "mean": flat(&mean),
        "log_var": flat(&log_var),
    });
    let file = dir.path().join("unet.json");
    std::fs::write(&file, serde_json::to_vec(&data).unwrap()).unwrap();
    let out = common::run_peer("check_unet.py", &[file.as_os_str()]);
    println!("{out}");
}
