//! The roofline the ensemble's peer benches print beside their times: one core's measured peak of
//! fused multiply-adds on the vector unit `pulp` dispatches to, and the rate a time stands for
//! (the network's multiply-adds over the seconds), so that a goal's time can be read against what
//! the CPU can do at all.

use field_estimator::ensemble::UNetConfig;
use pulp::{Simd, WithSimd};
use std::time::Instant;

/// Independent accumulator chains: more than an FMA's latency times its pipes (4 x 2 on the CPUs
/// measured), few enough for AVX2's 16 registers with the two constants.
const CHAINS: usize = 12;

struct Fmas {
    rounds: usize,
}

impl WithSimd for Fmas {
    /// (flops, lanes)
    type Output = (f64, usize);

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> (f64, usize) {
        let (a, b) = (simd.splat_f32s(0.999_999), simd.splat_f32s(1e-7));
        let mut acc = [simd.splat_f32s(1.0); CHAINS];
        for _ in 0..self.rounds {
            for x in acc.iter_mut() {
                *x = simd.mul_add_f32s(*x, a, b);
            }
        }
        let sum: f32 = acc.iter().map(|&x| simd.reduce_sum_f32s(x)).sum();
        std::hint::black_box(sum);
        let lanes = S::F32_LANES;
        ((self.rounds * CHAINS * lanes * 2) as f64, lanes)
    }
}

/// One core's f32 fused-multiply-add peak in GFLOP/s (best of five runs of about 0.2 s), and the
/// f32 lanes of the vectors it ran on.
pub fn f32_peak_gflops() -> (f64, usize) {
    let arch = pulp::Arch::new();
    let mut best: f64 = 0.0;
    let mut lanes = 1;
    for _ in 0..5 {
        let t0 = Instant::now();
        let (flops, l) = arch.dispatch(Fmas { rounds: 20_000_000 });
        best = best.max(flops / t0.elapsed().as_secs_f64() / 1e9);
        lanes = l;
    }
    (best, lanes)
}

/// GFLOP/s that `seconds` for `inputs` forward passes of `cfg` stand for (two flops per
/// multiply-add of its convolutions at the padded size).
pub fn forward_gflops(cfg: &UNetConfig, inputs: usize, seconds: f64) -> f64 {
    2.0 * cfg.multiply_adds() as f64 * inputs as f64 / seconds / 1e9
}
