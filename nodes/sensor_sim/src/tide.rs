//! Tidal current: a divergence-free velocity field from a stream function, modulated in time.
//!
//! The stream function psi (the authors' Rosenbrock function over x in [-2, 2], y in [-1, 3]) is
//! sampled at the cell corners and differenced onto the cell faces (an Arakawa C grid):
//! u = d(psi)/dy on the vertical faces, v = -d(psi)/dx on the horizontal ones. The flux
//! through every cell's four faces then sums to zero exactly, whatever psi is. The field is scaled
//! so that its fastest cell-centre speed is the scenario's peak tidal speed.

use crate::lanes::{MAX_LANES, clamp, clamp_lanes, floor_lanes, load, low_u32s, whole_bits};
use pulp::Simd;

/// Face velocities of the tidal current, in cells per second at peak tide.
#[derive(Debug, Clone)]
pub struct TideField {
    n: usize,
    /// x-velocity on vertical faces: `u[r * (n + 1) + c]` at x = c, y = r + 1/2.
    u: Vec<f64>,
    /// y-velocity on horizontal faces: `v[r * n + c]` at x = c + 1/2, y = r.
    v: Vec<f64>,
    /// `n` and `n - 1`.
    bounds: (f64, f64),
    /// `u` and `v` as the four corners of each lattice cell, so a lookup reads one entry.
    u_corners: Corners,
    v_corners: Corners,
}

impl TideField {
    /// The Rosenbrock stream function on an `n x n` grid, in one of its 8 orientations
    /// (rotations and mirrorings, `orientation % 8`), scaled to `peak_cells_per_s`.
    pub fn rosenbrock(n: usize, orientation: u8, peak_cells_per_s: f64) -> Self {
        let nodes = n + 1;
        let psi_at = |r: usize, c: usize| {
            let x = -2.0 + 4.0 * c as f64 / n as f64;
            let y = -1.0 + 4.0 * r as f64 / n as f64;
            (1.0 - x) * (1.0 - x) + 100.0 * (y - x * x) * (y - x * x)
        };
        let last = n;
        let mut psi = vec![0.0; nodes * nodes];
        for r in 0..nodes {
            for c in 0..nodes {
                let (mut rr, mut cc) = (r, c);
                if orientation & 1 != 0 {
                    cc = last - cc;
                }
                if orientation & 2 != 0 {
                    rr = last - rr;
                }
                if orientation & 4 != 0 {
                    std::mem::swap(&mut rr, &mut cc);
                }
                psi[r * nodes + c] = psi_at(rr, cc);
            }
        }
        Self::from_stream_function(n, &psi, peak_cells_per_s)
    }

    /// Face velocities of the stream function `psi` given at the `(n + 1)^2` cell corners, scaled
    /// so the fastest cell centre moves at `peak_cells_per_s` (a zero field stays zero).
    pub fn from_stream_function(n: usize, psi: &[f64], peak_cells_per_s: f64) -> Self {
        let nodes = n + 1;
        let mut u = vec![0.0; n * nodes];
        let mut v = vec![0.0; nodes * n];
        for r in 0..n {
            for c in 0..nodes {
                u[r * nodes + c] = psi[(r + 1) * nodes + c] - psi[r * nodes + c];
            }
        }
        for r in 0..nodes {
            for c in 0..n {
                v[r * n + c] = -(psi[r * nodes + c + 1] - psi[r * nodes + c]);
            }
        }
        let mut field = TideField::new(n, u, v);
        let peak = (0..n)
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .map(|(r, c)| {
                let (x, y) = field.velocity(c as f64 + 0.5, r as f64 + 0.5);
                (x * x + y * y).sqrt()
            })
            .fold(0.0, f64::max);
        if peak > 0.0 {
            let k = peak_cells_per_s / peak;
            field.u.iter_mut().for_each(|x| *x *= k);
            field.v.iter_mut().for_each(|x| *x *= k);
            // The corners are copies of u and v: scaled alike, they are what u and v give now.
            field.u_corners.scale(k);
            field.v_corners.scale(k);
        }
        field
    }

    fn new(n: usize, u: Vec<f64>, v: Vec<f64>) -> Self {
        let nodes = n + 1;
        let (u_corners, v_corners) = (Corners::new(&u, nodes, n), Corners::new(&v, n, nodes));
        TideField {
            n,
            u,
            v,
            bounds: (n as f64, (n - 1) as f64),
            u_corners,
            v_corners,
        }
    }

    /// Velocity (dx/dt, dy/dt) at position (x, y) in cells, by linear interpolation of the face
    /// velocities (clamped at the map edge).
    #[inline(always)]
    pub fn velocity(&self, x: f64, y: f64) -> (f64, f64) {
        // u lives at (x = c, y = r + 1/2): c in 0..=n, r in 0..n.
        let (edge, last) = self.bounds;
        let (ux, uy) = (clamp(x, edge), clamp(y - 0.5, last));
        // v lives at (x = c + 1/2, y = r): c in 0..n, r in 0..=n.
        let (vx, vy) = (clamp(x - 0.5, last), clamp(y, edge));
        (self.u_corners.at(ux, uy), self.v_corners.at(vx, vy))
    }

    /// [`TideField::velocity`] on every lane, the same operations in the same order.
    #[inline(always)]
    pub(crate) fn velocity_lanes<S: Simd>(
        &self,
        simd: S,
        x: S::f64s,
        y: S::f64s,
    ) -> (S::f64s, S::f64s) {
        let (edge, last) = self.bounds;
        let half = simd.splat_f64s(0.5);
        let (ux, uy) = (
            clamp_lanes(simd, x, edge),
            clamp_lanes(simd, simd.sub_f64s(y, half), last),
        );
        let (vx, vy) = (
            clamp_lanes(simd, simd.sub_f64s(x, half), last),
            clamp_lanes(simd, y, edge),
        );
        (
            self.u_corners.at_lanes(simd, ux, uy),
            self.v_corners.at_lanes(simd, vx, vy),
        )
    }

    /// Net outward flux of each cell (cells/s): zero for a divergence-free field.
    pub fn cell_divergence(&self) -> Vec<f64> {
        let n = self.n;
        let nodes = n + 1;
        let mut div = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                div[r * n + c] = self.u[r * nodes + c + 1] - self.u[r * nodes + c]
                    + self.v[(r + 1) * n + c]
                    - self.v[r * n + c];
            }
        }
        div
    }
}

/// A row-major `width x height` lattice as its `(width - 1) x (height - 1)` cells, each the four
/// values at its corners (top-left, top-right, bottom-left, bottom-right; a lattice one value wide
/// or high repeats its edge), for bilinear interpolation with one lookup.
#[derive(Debug, Clone)]
struct Corners {
    cols: usize,
    /// The last column and row of cells, as indices and as numbers.
    last: (u32, u32),
    last_f64: (f64, f64),
    cells: Vec<[f64; 4]>,
}

impl Corners {
    fn new(data: &[f64], width: usize, height: usize) -> Self {
        let (cols, rows) = (width.saturating_sub(2) + 1, height.saturating_sub(2) + 1);
        let mut cells = Vec::with_capacity(cols * rows);
        for r0 in 0..rows {
            let r1 = (r0 + 1).min(height - 1);
            for c0 in 0..cols {
                let c1 = (c0 + 1).min(width - 1);
                cells.push([
                    data[r0 * width + c0],
                    data[r0 * width + c1],
                    data[r1 * width + c0],
                    data[r1 * width + c1],
                ]);
            }
        }
        let last = ((cols - 1) as u32, (rows - 1) as u32);
        Corners {
            cols,
            last,
            last_f64: (f64::from(last.0), f64::from(last.1)),
            cells,
        }
    }

    fn scale(&mut self, k: f64) {
        self.cells.iter_mut().flatten().for_each(|x| *x *= k);
    }

    /// Bilinear interpolation at fractional (x, y) inside the lattice (x, y >= 0: the callers
    /// clamp, so the floor is the truncation; `f64::floor` is a call into libm on CPUs without a
    /// rounding instruction).
    #[inline(always)]
    fn at(&self, x: f64, y: f64) -> f64 {
        let (c0, r0) = ((x as u32).min(self.last.0), (y as u32).min(self.last.1));
        let (fx, fy) = (x - f64::from(c0), y - f64::from(r0));
        let [d00, d01, d10, d11] = self.cells[r0 as usize * self.cols + c0 as usize];
        let top = d00 * (1.0 - fx) + d01 * fx;
        let bottom = d10 * (1.0 - fx) + d11 * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// [`Corners::at`] on every lane: the cells' corners read lane by lane, the rest in vectors.
    #[inline(always)]
    fn at_lanes<S: Simd>(&self, simd: S, x: S::f64s, y: S::f64s) -> S::f64s {
        let c0 = simd.min_f64s(floor_lanes(simd, x), simd.splat_f64s(self.last_f64.0));
        let r0 = simd.min_f64s(floor_lanes(simd, y), simd.splat_f64s(self.last_f64.1));
        let (fx, fy) = (simd.sub_f64s(x, c0), simd.sub_f64s(y, r0));
        let cols = simd.splat_f64s(self.last_f64.0 + 1.0);
        let index = low_u32s::<S>(whole_bits(simd, simd.add_f64s(simd.mul_f64s(r0, cols), c0)));
        let lanes = S::F64_LANES;
        let mut corners = [[0.0; MAX_LANES]; 4];
        for (j, &i) in index[..lanes].iter().enumerate() {
            for (corner, &value) in corners.iter_mut().zip(&self.cells[i as usize]) {
                corner[j] = value;
            }
        }
        let [d00, d01, d10, d11] = [
            load::<S>(&corners[0]),
            load::<S>(&corners[1]),
            load::<S>(&corners[2]),
            load::<S>(&corners[3]),
        ];
        let one = simd.splat_f64s(1.0);
        let (gx, gy) = (simd.sub_f64s(one, fx), simd.sub_f64s(one, fy));
        let top = simd.add_f64s(simd.mul_f64s(d00, gx), simd.mul_f64s(d01, fx));
        let bottom = simd.add_f64s(simd.mul_f64s(d10, gx), simd.mul_f64s(d11, fx));
        simd.add_f64s(simd.mul_f64s(top, gy), simd.mul_f64s(bottom, fy))
    }
}

/// Tidal modulation at time `t_s`: cos(2 pi t / period + phase).
pub fn modulation(t_s: f64, period_s: f64, phase_rad: f64) -> f64 {
    libm::cos(2.0 * std::f64::consts::PI * t_s / period_s + phase_rad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_orientation_is_divergence_free() {
        for o in 0..8 {
            let t = TideField::rosenbrock(100, o, 0.004);
            let scale = t.u.iter().chain(&t.v).fold(0.0f64, |m, x| m.max(x.abs()));
            let worst = t
                .cell_divergence()
                .iter()
                .fold(0.0f64, |m, d| m.max(d.abs()));
            assert!(scale > 0.0);
            assert!(
                worst <= 1e-12 * scale,
                "orientation {o}: {worst} vs {scale}"
            );
        }
    }

    #[test]
    fn peak_speed_is_the_requested_one_and_the_flow_is_not_trivial() {
        let t = TideField::rosenbrock(100, 0, 0.004);
        let speeds: Vec<f64> = (0..100)
            .flat_map(|r| (0..100).map(move |c| (r, c)))
            .map(|(r, c)| {
                let (u, v) = t.velocity(c as f64 + 0.5, r as f64 + 0.5);
                (u * u + v * v).sqrt()
            })
            .collect();
        let max = speeds.iter().fold(0.0f64, |m, &s| m.max(s));
        assert!((max - 0.004).abs() < 1e-12);
        assert!(speeds.iter().filter(|&&s| s > 0.0004).count() > 1000);
    }

    #[test]
    fn the_scaled_corners_are_the_scaled_lattices_corners() {
        for o in 0..8 {
            let t = TideField::rosenbrock(30, o, 0.004);
            let (u, v) = (Corners::new(&t.u, 31, 30), Corners::new(&t.v, 30, 31));
            assert_eq!(t.u_corners.cells, u.cells, "orientation {o}");
            assert_eq!(t.v_corners.cells, v.cells, "orientation {o}");
        }
    }

    #[test]
    fn a_field_with_net_flux_is_caught() {
        // Guard for the check above: a source-like field must show divergence.
        let mut t = TideField::rosenbrock(10, 0, 1.0);
        t.u[5 * 11 + 6] += 0.1;
        assert!(t.cell_divergence().iter().any(|d| d.abs() > 0.05));
    }

    #[test]
    fn modulation_has_the_tidal_period() {
        assert!((modulation(0.0, 44_712.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((modulation(22_356.0, 44_712.0, 0.0) + 1.0).abs() < 1e-12);
    }
}
