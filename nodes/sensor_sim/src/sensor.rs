//! The point sensor of the simulation: Gaussian noise on the field, clipped to [0, 1]. Where it
//! reads along a move is [`asv_core::track::Sampling`].

use crate::field::Field;
use asv_core::rng::SimRng;

/// Why a reading could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    #[error("cell ({row}, {col}) is outside the {size}x{size} map")]
    OutsideMap { row: usize, col: usize, size: usize },
    #[error("the field is not finite at cell ({row}, {col}): {value}")]
    NotFinite { row: usize, col: usize, value: f32 },
}

/// A point sensor with Gaussian noise; readings are clipped to [0, 1].
#[derive(Debug, Clone)]
pub struct Sensor {
    noise_std: f64,
    rng: SimRng,
}

impl Sensor {
    pub fn new(noise_std: f64, seed: u64) -> Self {
        Sensor {
            noise_std,
            rng: SimRng::new(seed),
        }
    }

    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// field(row, col) + N(0, noise_std^2), clipped to [0, 1].
    /// Draws the noise of `readings` readings and forgets it: a restarted sensor that has made
    /// that many goes on with the noise the uninterrupted one would have.
    pub fn skip(&mut self, readings: u64) {
        for _ in 0..readings {
            self.rng.normal();
        }
    }

    pub fn read(&mut self, field: &Field, row: usize, col: usize) -> Result<f32, SensorError> {
        let value = field.get(row, col).ok_or(SensorError::OutsideMap {
            row,
            col,
            size: field.size,
        })?;
        if !value.is_finite() {
            return Err(SensorError::NotFinite { row, col, value });
        }
        let noisy = f64::from(value) + self.noise_std * self.rng.normal();
        Ok(noisy.clamp(0.0, 1.0) as f32)
    }
}

/// The sensor of a scenario's mission. Its noise stream comes from the scenario seed, so every
/// (model, policy) pair, in process or through the nodes, reads the same noise in the same cells.
pub fn sensor_for(scenario_seed: u64, noise_std: f64) -> Sensor {
    Sensor::new(noise_std, scenario_seed ^ 0x5e45_0000_0000_0001)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_are_noisy_clipped_and_bad_cells_are_errors() {
        let mut f = Field::zeros(4);
        f.data[5] = 0.5;
        f.data[6] = f32::NAN;
        let mut s = Sensor::new(0.1, 1);
        let xs: Vec<f32> = (0..20_000).map(|_| s.read(&f, 1, 1).unwrap()).collect();
        let mean = xs.iter().map(|&x| f64::from(x)).sum::<f64>() / xs.len() as f64;
        let var = xs
            .iter()
            .map(|&x| (f64::from(x) - mean).powi(2))
            .sum::<f64>()
            / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.005 && (var.sqrt() - 0.1).abs() < 0.005);
        assert!((0..1000).all(|_| s.read(&f, 0, 0).unwrap() >= 0.0));
        assert!(matches!(
            s.read(&f, 1, 2),
            Err(SensorError::NotFinite { .. })
        ));
        assert!(matches!(
            s.read(&f, 4, 0),
            Err(SensorError::OutsideMap { .. })
        ));
        let mut exact = Sensor::new(0.0, 1);
        assert_eq!(exact.read(&f, 1, 1).unwrap(), 0.5);
    }
}
