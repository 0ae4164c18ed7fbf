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

/// A network's work against this CPU's peak, for the benches' table cells.
pub struct Roofline {
    /// One core's f32 FMA peak, GFLOP/s.
    pub peak: f64,
    /// The f32 lanes it was measured on.
    pub lanes: usize,
    /// Multiply-adds of one forward pass.
    pub multiply_adds: u64,
}

impl Roofline {
    /// Measures the peak ([`f32_peak_gflops`]) for `cfg`'s network.
    pub fn measure(cfg: &UNetConfig) -> Self {
        let (peak, lanes) = f32_peak_gflops();
        Roofline {
            peak,
            lanes,
            multiply_adds: cfg.multiply_adds(),
        }
    }

    /// "rate | share" cells for `passes` passes of the network (two flops per multiply-add) in
    /// `seconds` on `cores` cores.
    pub fn cells(&self, passes: f64, seconds: f64, cores: usize) -> String {
        let g = 2.0 * self.multiply_adds as f64 * passes / seconds / 1e9;
        format!(
            "{g:.0} GFLOP/s | {:.0} %",
            100.0 * g / (cores as f64 * self.peak)
        )
    }

    /// The line under a table: the peak, the work per pass and what `goal` stands for.
    pub fn line(&self, work: &str, goal: &str, goal_cells: &str) -> String {
        format!(
            "roofline: one core's measured f32 FMA peak {:.0} GFLOP/s ({} lanes); {work}; issue 20's goal, {goal}, stands for {goal_cells}",
            self.peak, self.lanes
        )
    }
}
