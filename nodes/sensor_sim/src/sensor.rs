//! The point sensor and the cells a straight move crosses (the vessel measures every one of them).

use crate::field::Field;
use crate::rng::SimRng;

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

/// The cells, as (row, col), that the straight segment between the centres of `from` and `to`
/// passes through, in order, `from` excluded and `to` included. Where the segment goes exactly
/// through a cell corner it steps diagonally. Exact integer arithmetic: no rounding ties.
pub fn cells_crossed(from: (usize, usize), to: (usize, usize)) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(from.0.abs_diff(to.0) + from.1.abs_diff(to.1));
    for_each_cell_crossed(from, to, |cell| out.push(cell));
    out
}

/// [`cells_crossed`] without the allocation: calls `visit` on each cell in order.
pub fn for_each_cell_crossed(
    from: (usize, usize),
    to: (usize, usize),
    mut visit: impl FnMut((usize, usize)),
) {
    let (dy, dx) = (to.0 as i64 - from.0 as i64, to.1 as i64 - from.1 as i64);
    let (ny, nx) = (dy.abs(), dx.abs());
    let (sy, sx) = (dy.signum(), dx.signum());
    let (mut r, mut c) = (from.0 as i64, from.1 as i64);
    let (mut iy, mut ix) = (0i64, 0i64);
    while ix < nx || iy < ny {
        // The next column boundary is at t = (2 ix + 1) / (2 nx), the next row boundary at
        // t = (2 iy + 1) / (2 ny); compare them cross-multiplied.
        let tx = (2 * ix + 1) * ny;
        let ty = (2 * iy + 1) * nx;
        if ix < nx && iy < ny && tx == ty {
            c += sx;
            r += sy;
            ix += 1;
            iy += 1;
        } else if iy >= ny || (ix < nx && tx < ty) {
            c += sx;
            ix += 1;
        } else {
            r += sy;
            iy += 1;
        }
        visit((r as usize, c as usize));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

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

    #[test]
    fn straight_lines_cross_the_expected_cells() {
        assert_eq!(cells_crossed((5, 5), (5, 5)), vec![]);
        assert_eq!(cells_crossed((5, 5), (5, 8)), vec![(5, 6), (5, 7), (5, 8)]);
        assert_eq!(cells_crossed((5, 5), (3, 3)), vec![(4, 4), (3, 3)]);
        assert_eq!(cells_crossed((0, 0), (1, 2)), vec![(0, 1), (1, 1), (1, 2)]);
    }

    proptest! {
        #[test]
        fn crossed_cells_form_a_connected_path_near_the_segment(
            r0 in 0usize..100, c0 in 0usize..100, r1 in 0usize..100, c1 in 0usize..100
        ) {
            let cells = cells_crossed((r0, c0), (r1, c1));
            let mut prev = (r0, c0);
            for &(r, c) in &cells {
                prop_assert!(r.abs_diff(prev.0) <= 1 && c.abs_diff(prev.1) <= 1 && (r, c) != prev);
                // Distance from the cell centre to the segment stays within half a diagonal.
                let (px, py) = (c as f64, r as f64);
                let (ax, ay, bx, by) = (c0 as f64, r0 as f64, c1 as f64, r1 as f64);
                let len2 = (bx - ax).powi(2) + (by - ay).powi(2);
                let t = (((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / len2).clamp(0.0, 1.0);
                let d = ((px - ax - t * (bx - ax)).powi(2) + (py - ay - t * (by - ay)).powi(2)).sqrt();
                prop_assert!(d <= std::f64::consts::FRAC_1_SQRT_2 + 1e-9);
                prev = (r, c);
            }
            prop_assert_eq!(prev, (r1, c1));
            let (dr, dc) = (r1.abs_diff(r0), c1.abs_diff(c0));
            prop_assert!(cells.len() >= dr.max(dc) && cells.len() <= dr + dc);
        }
    }
}
