//! The simulator's random numbers: ChaCha8 from a u64 seed and transcendental functions from `libm`,
//! so that a seed gives the same scenario on every machine and platform.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seeded, portable random source.
#[derive(Debug, Clone)]
pub struct SimRng {
    inner: ChaCha8Rng,
    spare_normal: Option<f64>,
}

impl SimRng {
    pub fn new(seed: u64) -> Self {
        SimRng {
            inner: ChaCha8Rng::seed_from_u64(seed),
            spare_normal: None,
        }
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        // 53 random bits: exact and platform independent.
        (self.inner.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Two independent uniforms in [-1, 1) from one 64-bit draw (32 bits each).
    pub fn symmetric_pair(&mut self) -> (f64, f64) {
        Self::symmetric_pair_of(self.inner.next_u64())
    }

    /// Fills `draws` with the 64-bit draws that as many calls of [`SimRng::symmetric_pair`] would
    /// make, in the same order; [`SimRng::symmetric_pair_of`] turns each into its pair.
    pub fn fill_draws(&mut self, draws: &mut [u64]) {
        draws.iter_mut().for_each(|d| *d = self.inner.next_u64());
    }

    /// The pair of [`SimRng::symmetric_pair`] from its 64-bit draw.
    #[inline(always)]
    pub fn symmetric_pair_of(bits: u64) -> (f64, f64) {
        let scale = 1.0 / (1u64 << 31) as f64;
        (
            f64::from((bits >> 32) as u32) * scale - 1.0,
            f64::from(bits as u32) * scale - 1.0,
        )
    }

    /// Uniform integer in [lo, hi] (inclusive).
    pub fn int_in(&mut self, lo: u32, hi: u32) -> u32 {
        self.inner.random_range(lo..=hi)
    }

    /// Standard normal (Marsaglia's polar method; the second value of each pair is kept).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        loop {
            let u = 2.0 * self.uniform() - 1.0;
            let v = 2.0 * self.uniform() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let k = libm::sqrt(-2.0 * libm::log(s) / s);
                self.spare_normal = Some(v * k);
                return u * k;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_has_unit_moments() {
        let mut rng = SimRng::new(3);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // Standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032; allow 5 of them.
        assert!(mean.abs() < 0.011, "{mean}");
        assert!((var - 1.0).abs() < 0.016, "{var}");
    }

    #[test]
    fn symmetric_pairs_have_variance_one_third() {
        let mut rng = SimRng::new(4);
        let n = 200_000;
        let (mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let (x, y) = rng.symmetric_pair();
            assert!((-1.0..1.0).contains(&x) && (-1.0..1.0).contains(&y));
            (sx, sy, sxx, syy, sxy) = (sx + x, sy + y, sxx + x * x, syy + y * y, sxy + x * y);
        }
        let n = n as f64;
        assert!((sx / n).abs() < 0.01 && (sy / n).abs() < 0.01);
        assert!((sxx / n - 1.0 / 3.0).abs() < 0.005 && (syy / n - 1.0 / 3.0).abs() < 0.005);
        assert!((sxy / n).abs() < 0.005, "the two halves are correlated");
    }

    #[test]
    fn filled_draws_are_the_pairs_one_by_one() {
        let (mut a, mut b) = (SimRng::new(5), SimRng::new(5));
        let mut draws = [0u64; 37];
        a.fill_draws(&mut draws);
        for &d in &draws {
            let (x, y) = SimRng::symmetric_pair_of(d);
            let (bx, by) = b.symmetric_pair();
            assert_eq!((x.to_bits(), y.to_bits()), (bx.to_bits(), by.to_bits()));
        }
        assert_eq!(a.uniform().to_bits(), b.uniform().to_bits());
    }

    #[test]
    fn same_seed_same_stream() {
        let (mut a, mut b) = (SimRng::new(9), SimRng::new(9));
        for _ in 0..100 {
            assert_eq!(a.normal().to_bits(), b.normal().to_bits());
        }
        assert_ne!(SimRng::new(1).uniform(), SimRng::new(2).uniform());
    }
}
