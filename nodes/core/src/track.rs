//! Where a straight move goes on the grid: the cells its segment crosses ([`cells_crossed`]) and
//! the cells a point sensor reads along it ([`Sampling`]: one reading per cell length of track by
//! default; every cell touched, or the authors' one per step of the longer axis, as options).
//! Exact integer arithmetic: the same cells on every machine, for the simulator's sensor and the
//! planners' own account of a mission alike.

use crate::Cell;
use serde::{Deserialize, Serialize};

/// Where the sensor reads along a straight move from one cell centre to another.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// One reading per cell length of track, as a sensor sampling at a fixed rate on a vessel at
    /// a fixed speed does: a move of length L reads round(L) points (at least one) equally spaced
    /// along it, the last at its end, each in the cell it falls in. The count does not depend on
    /// the heading; a cell may be read twice.
    #[default]
    TrackLength,
    /// Every cell the segment touches ([`cells_crossed`]): |dr| + |dc| cells at most, so a
    /// diagonal leg reads up to twice as many cells per metre as a straight one.
    CellsTouched,
    /// One reading per cell step along the longer axis, max(|dr|, |dc|) cells (the authors' code).
    LongerAxis,
}

impl Sampling {
    /// The cells read by a move from `from` to `to` ([`for_each_sample`]), in order.
    pub fn cells(self, from: Cell, to: Cell) -> Vec<Cell> {
        let mut out = Vec::with_capacity(from.0.abs_diff(to.0) + from.1.abs_diff(to.1));
        for_each_sample(from, to, self, |cell, _| out.push(cell));
        out
    }
}

/// `a / n` rounded to the nearest integer, halves away from zero; `n > 0`. Exact.
fn round_div(a: i64, n: i64) -> i64 {
    a.signum() * ((2 * a.abs() + n) / (2 * n))
}

/// round(sqrt(q)) for q >= 0, exactly: the integer n with (n - 1/2)^2 <= q < (n + 1/2)^2.
fn round_sqrt(q: i64) -> i64 {
    let mut n = (q as f64).sqrt() as i64;
    while n * n > q {
        n -= 1;
    }
    while (n + 1) * (n + 1) <= q {
        n += 1;
    }
    // q >= n^2 + n + 1/4 <=> q > n^2 + n for integers.
    if q > n * n + n { n + 1 } else { n }
}

/// Calls `visit(cell, t)` for each reading of a move from `from` to `to` under `sampling`, in
/// order: the cell read and where along the segment it is read (`t` in (0, 1], the fraction of
/// the segment's length; for [`Sampling::CellsTouched`] the projection of the cell's centre).
/// The start cell is not read; a move to the same cell reads nothing. Integer arithmetic: the
/// same cells on every machine.
pub fn for_each_sample(from: Cell, to: Cell, sampling: Sampling, mut visit: impl FnMut(Cell, f64)) {
    let (dr, dc) = (to.0 as i64 - from.0 as i64, to.1 as i64 - from.1 as i64);
    let q = dr * dr + dc * dc;
    if q == 0 {
        return;
    }
    let points = |n: i64, visit: &mut dyn FnMut(Cell, f64)| {
        for k in 1..=n {
            let r = from.0 as i64 + round_div(dr * k, n);
            let c = from.1 as i64 + round_div(dc * k, n);
            visit((r as usize, c as usize), k as f64 / n as f64);
        }
    };
    match sampling {
        Sampling::TrackLength => points(round_sqrt(q).max(1), &mut visit),
        Sampling::LongerAxis => points(dr.abs().max(dc.abs()), &mut visit),
        Sampling::CellsTouched => for_each_cell_crossed(from, to, |(r, c)| {
            let along = (r as i64 - from.0 as i64) * dr + (c as i64 - from.1 as i64) * dc;
            visit((r, c), along as f64 / q as f64);
        }),
    }
}

/// The cells, as (row, col), that the straight segment between the centres of `from` and `to`
/// passes through, in order, `from` excluded and `to` included. Where the segment goes exactly
/// through a cell corner it steps diagonally. Exact integer arithmetic: no rounding ties.
pub fn cells_crossed(from: Cell, to: Cell) -> Vec<Cell> {
    let mut out = Vec::with_capacity(from.0.abs_diff(to.0) + from.1.abs_diff(to.1));
    for_each_cell_crossed(from, to, |cell| out.push(cell));
    out
}

/// [`cells_crossed`] without the allocation: calls `visit` on each cell in order.
pub fn for_each_cell_crossed(from: Cell, to: Cell, mut visit: impl FnMut(Cell)) {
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

/// The cells of an `n` x `n` map whose centres lie within `halfwidth` cells of the straight
/// segment from the centre of `from` to that of `to` and ahead of `from` (past the line through
/// `from` square to the segment), the end at `to` rounded: the swath a straight move sweeps with
/// a footprint of that radius, in row-major order. The rounded end holds every cell within
/// `halfwidth` of `to` that is ahead of `from`, so consecutive moves leave no gap at the corner
/// between them (at a sharp turn their swaths overlap: a caller counting cells marks them).
/// Exact integer arithmetic apart from the one comparison with `halfwidth` squared.
pub fn for_each_cell_near(
    from: Cell,
    to: Cell,
    halfwidth: f64,
    n: usize,
    mut visit: impl FnMut(Cell),
) {
    let (dr, dc) = (to.0 as i64 - from.0 as i64, to.1 as i64 - from.1 as i64);
    let q = dr * dr + dc * dc;
    if q == 0 || n == 0 || halfwidth.is_nan() || halfwidth < 0.0 {
        return;
    }
    let w2 = halfwidth * halfwidth + 1e-9;
    let span = halfwidth.min(n as f64) as usize;
    let rows = from.0.min(to.0).saturating_sub(span)..=(from.0.max(to.0) + span).min(n - 1);
    let cols = from.1.min(to.1).saturating_sub(span)..=(from.1.max(to.1) + span).min(n - 1);
    for r in rows {
        for c in cols.clone() {
            let (pr, pc) = (r as i64 - from.0 as i64, c as i64 - from.1 as i64);
            let along = pr * dr + pc * dc;
            if along <= 0 {
                continue;
            }
            let near = if along >= q {
                let (er, ec) = (r as i64 - to.0 as i64, c as i64 - to.1 as i64);
                ((er * er + ec * ec) as f64) <= w2
            } else {
                let across = pr * dc - pc * dr;
                ((across * across) as f64) <= w2 * q as f64
            };
            if near {
                visit((r, c));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn track_sampling_reads_one_cell_per_cell_of_length_whatever_the_heading() {
        let t = Sampling::TrackLength;
        assert_eq!(t.cells((5, 5), (5, 8)), vec![(5, 6), (5, 7), (5, 8)]);
        // A diagonal of length 4.24: 4 readings (cells touched: 3; the longer axis: 3).
        assert_eq!(
            t.cells((0, 0), (3, 3)),
            vec![(1, 1), (2, 2), (2, 2), (3, 3)]
        );
        assert_eq!(Sampling::CellsTouched.cells((0, 0), (3, 3)).len(), 3);
        assert_eq!(Sampling::LongerAxis.cells((0, 0), (3, 3)).len(), 3);
        // (0, 0) -> (1, 2): touched 3 cells, longer axis 2, track round(2.24) = 2.
        assert_eq!(Sampling::CellsTouched.cells((0, 0), (1, 2)).len(), 3);
        assert_eq!(
            Sampling::LongerAxis.cells((0, 0), (1, 2)),
            vec![(1, 1), (1, 2)]
        );
        assert_eq!(t.cells((0, 0), (1, 2)), vec![(1, 1), (1, 2)]);
        assert!(t.cells((4, 4), (4, 4)).is_empty());
        assert_eq!(round_sqrt(0), 0);
        assert_eq!(round_sqrt(2), 1);
        assert_eq!(round_sqrt(3), 2);
        assert_eq!(round_sqrt(6), 2);
        assert_eq!(round_sqrt(7), 3);
        assert_eq!(round_sqrt(90_000), 300);
        assert_eq!(round_div(-3, 2), -2);
        assert_eq!(round_div(3, 2), 2);
        assert_eq!(round_div(1, 3), 0);
    }

    #[test]
    fn straight_lines_cross_the_expected_cells() {
        assert_eq!(cells_crossed((5, 5), (5, 5)), vec![]);
        assert_eq!(cells_crossed((5, 5), (5, 8)), vec![(5, 6), (5, 7), (5, 8)]);
        assert_eq!(cells_crossed((5, 5), (3, 3)), vec![(4, 4), (3, 3)]);
        assert_eq!(cells_crossed((0, 0), (1, 2)), vec![(0, 1), (1, 1), (1, 2)]);
    }

    #[test]
    fn a_swath_is_the_cells_near_the_segment_ahead_of_its_start() {
        let mut cells = Vec::new();
        for_each_cell_near((5, 5), (5, 8), 1.0, 20, |c| cells.push(c));
        #[rustfmt::skip]
        let expected = [
            (4, 6), (4, 7), (4, 8),
            (5, 6), (5, 7), (5, 8), (5, 9),
            (6, 6), (6, 7), (6, 8),
        ];
        assert_eq!(cells, expected);
        // Clipped at the map's edge; nothing for a move of no length or a bad width.
        cells.clear();
        for_each_cell_near((0, 0), (0, 2), 2.0, 3, |c| cells.push(c));
        assert_eq!(cells, [(0, 1), (0, 2), (1, 1), (1, 2), (2, 1), (2, 2)]);
        for (to, w) in [((4, 4), 1.0), ((4, 6), f64::NAN), ((4, 6), -1.0)] {
            for_each_cell_near((4, 4), to, w, 10, |_| panic!("a cell for {to:?}, {w}"));
        }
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

        #[test]
        fn every_sampling_ends_at_the_target_in_order_near_the_segment(
            r0 in 0usize..100, c0 in 0usize..100, r1 in 0usize..100, c1 in 0usize..100
        ) {
            let length = ((r1 as f64 - r0 as f64).powi(2) + (c1 as f64 - c0 as f64).powi(2)).sqrt();
            for sampling in [Sampling::TrackLength, Sampling::CellsTouched, Sampling::LongerAxis] {
                let mut got = Vec::new();
                for_each_sample((r0, c0), (r1, c1), sampling, |cell, t| got.push((cell, t)));
                if (r0, c0) == (r1, c1) {
                    prop_assert!(got.is_empty());
                    continue;
                }
                prop_assert_eq!(got.last().map(|g| g.0), Some((r1, c1)));
                let mut t_prev = 0.0;
                for &((r, c), t) in &got {
                    prop_assert!(t > 0.0 && t <= 1.0 + 1e-12 && t >= t_prev - 1e-12);
                    // The cell read is within half a cell of the point at t on each axis
                    // (the projection of a touched cell's centre: within half a diagonal).
                    let (pr, pc) = (r0 as f64 + t * (r1 as f64 - r0 as f64), c0 as f64 + t * (c1 as f64 - c0 as f64));
                    prop_assert!((r as f64 - pr).abs() <= 0.75 && (c as f64 - pc).abs() <= 0.75);
                    t_prev = t;
                }
                let n = got.len() as f64;
                match sampling {
                    Sampling::TrackLength => prop_assert!((n - length).abs() <= 0.5 + 1e-9),
                    Sampling::LongerAxis => prop_assert_eq!(got.len(), r1.abs_diff(r0).max(c1.abs_diff(c0))),
                    Sampling::CellsTouched => prop_assert_eq!(
                        got.iter().map(|g| g.0).collect::<Vec<_>>(), cells_crossed((r0, c0), (r1, c1))
                    ),
                }
            }
        }

        #[test]
        fn a_swath_holds_the_cells_within_its_width_and_its_rounded_end(
            r0 in 0usize..30, c0 in 0usize..30, r1 in 0usize..30, c1 in 0usize..30,
            w in prop::sample::select(vec![1.0, 1.5, 2.0, 4.0])
        ) {
            let n = 30;
            let swath = |a: Cell, b: Cell| {
                let mut cells = Vec::new();
                for_each_cell_near(a, b, w, n, |c| cells.push(c));
                cells
            };
            let (a, b) = ((r0, c0), (r1, c1));
            let first = swath(a, b);
            // Every cell of the map within w of the segment and ahead of its start, once, in
            // row-major order (a float formulation of the same rule).
            let (ax, ay, bx, by) = (c0 as f64, r0 as f64, c1 as f64, r1 as f64);
            let len2 = (bx - ax).powi(2) + (by - ay).powi(2);
            let expected: Vec<Cell> = (0..n)
                .flat_map(|r| (0..n).map(move |c| (r, c)))
                .filter(|&(r, c)| {
                    let (px, py) = (c as f64, r as f64);
                    let t = ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / len2;
                    let t1 = t.min(1.0);
                    let d2 = (px - ax - t1 * (bx - ax)).powi(2) + (py - ay - t1 * (by - ay)).powi(2);
                    len2 > 0.0 && t > 1e-12 && d2 <= w * w + 1e-6
                })
                .collect();
            prop_assert_eq!(&first, &expected);
            // Every cell the move crosses is in it.
            for cell in cells_crossed(a, b) {
                prop_assert!(first.contains(&cell), "{:?} crossed but not in the swath", cell);
            }
            // No gap at the corner with the next move: every cell within w of the end that is
            // ahead of the start.
            for cell in (0..n).flat_map(|r| (0..n).map(move |c| (r, c))) {
                let d2 = (cell.0 as f64 - by).powi(2) + (cell.1 as f64 - bx).powi(2);
                let ahead = (cell.0 as f64 - ay) * (by - ay) + (cell.1 as f64 - ax) * (bx - ax) > 0.0;
                if d2 <= w * w - 1e-6 && ahead {
                    prop_assert!(first.contains(&cell), "{:?} near the end, not in the swath", cell);
                }
            }
        }
    }
}
