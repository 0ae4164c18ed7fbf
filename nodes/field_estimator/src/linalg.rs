//! Blocked dense Cholesky and triangular inverse for the GP, in safe Rust over nalgebra.
//!
//! nalgebra's own `cholesky`, `inverse` and `solve_lower_triangular` work one column at a time;
//! the blocked forms below put almost all of the arithmetic in matrix products, which nalgebra
//! runs through `matrixmultiply`'s packed kernels, on strided views of the operands in place.
//! Only the `NB`-wide diagonal blocks go through unblocked routines.

use nalgebra::storage::{Storage, StorageMut};
use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, DVector, Dyn, Matrix};

/// Columns per block of the factorisation: the diagonal blocks are factorised by nalgebra's
/// unblocked Cholesky and inverted by forward substitution, everything else is matrix products.
const NB: usize = 32;

/// The lower Cholesky factor `L` (`a = L L^T`, zeros above the diagonal) of the symmetric
/// positive-definite `a` (only its lower triangle is read) and its inverse `L^-1`; `None` if `a`
/// is not positive definite.
pub fn cholesky_and_inverse(a: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    let mut l = a.clone();
    let mut l_inv = DMatrix::zeros(n, n);
    factor_in_place(&mut l, &mut l_inv)?;
    Some((l, l_inv))
}

/// Magnitude below which the factorisation sets entries of `L` and `L^-1` to zero (and the GP
/// its cross-covariances). Far-apart inputs give such entries (covariances down to 1e-150, and
/// products of them); multiplying two of them gives subnormal numbers, on which the products run
/// several times slower (a GP likelihood at a short length-scale took 3.8 ms instead of 2.3 at
/// n = 297). With every stored entry 0 or above 1e-80, no product of two or three of them is
/// subnormal. The diagonal is at least the noise level (1e-5 of the normalised variance), so
/// what such entries would add to the likelihood, its gradient or the maps lies some 60 orders of
/// magnitude below those values' rounding error.
pub const TINY: f64 = 1e-80;

/// Sets the entries below [`TINY`] in magnitude to zero.
pub fn flush_tiny(values: &mut [f64]) {
    for v in values {
        // A select, not a branch: the loop vectorises.
        *v = if v.abs() < TINY { 0.0 } else { *v };
    }
}

/// `y = alpha a b + beta y` through nalgebra's `gemm` (matrixmultiply's kernels). nalgebra 0.33.3
/// multiplies matrices with a side of 5 or less by its own loop, which misreads views whose rows
/// are not contiguous, as the [`transposed`] views are (it corrupted memory in a test): such
/// products are done on owned copies instead.
fn gemm<SY, SA, SB>(
    y: &mut Matrix<f64, Dyn, Dyn, SY>,
    alpha: f64,
    a: &Matrix<f64, Dyn, Dyn, SA>,
    b: &Matrix<f64, Dyn, Dyn, SB>,
    beta: f64,
) where
    SY: StorageMut<f64, Dyn, Dyn>,
    SA: Storage<f64, Dyn, Dyn>,
    SB: Storage<f64, Dyn, Dyn>,
{
    if [y.nrows(), y.ncols(), a.nrows(), a.ncols()]
        .iter()
        .all(|&d| d > 5)
    {
        y.gemm(alpha, a, b, beta);
        return;
    }
    let product = a.clone_owned() * b.clone_owned();
    for j in 0..y.ncols() {
        for i in 0..y.nrows() {
            let kept = if beta == 0.0 { 0.0 } else { beta * y[(i, j)] };
            y[(i, j)] = alpha * product[(i, j)] + kept;
        }
    }
}

/// The inverse of a small lower-triangular `d` by forward substitution, column by column on
/// contiguous slices; `None` on a zero on the diagonal.
fn lower_inverse(d: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let w = d.nrows();
    let dv = d.as_slice();
    let mut inv = DMatrix::zeros(w, w);
    for (j, x) in inv.as_mut_slice().chunks_exact_mut(w).enumerate() {
        x[j] = 1.0;
        for k in j..w {
            let column = &dv[k * w..(k + 1) * w];
            if column[k] == 0.0 {
                return None;
            }
            let xk = x[k] / column[k];
            x[k] = xk;
            for (xi, di) in x[k + 1..].iter_mut().zip(&column[k + 1..]) {
                *xi -= di * xk;
            }
        }
    }
    Some(inv)
}

/// The transpose of the `rows x cols` block at `(r, c)` of a column-major matrix with `ld` rows,
/// as a strided view (no copy). The block must not be empty.
fn transposed(
    data: &[f64],
    ld: usize,
    (r, c): (usize, usize),
    (rows, cols): (usize, usize),
) -> DMatrixView<'_, f64, Dyn, Dyn> {
    DMatrixView::from_slice_with_strides(&data[r + c * ld..], cols, rows, ld, 1)
}

/// The `rows x cols` block at `(r, c)` of a column-major matrix with `ld` rows, as a view.
fn block(
    data: &[f64],
    ld: usize,
    (r, c): (usize, usize),
    (rows, cols): (usize, usize),
) -> DMatrixView<'_, f64, Dyn, Dyn> {
    DMatrixView::from_slice_with_strides(&data[r + c * ld..], rows, cols, 1, ld)
}

/// [`cholesky_and_inverse`] into the caller's buffers: `l` holds `a` on entry (its lower
/// triangle is read) and `L` on return; `l_inv` (n x n) gets `L^-1`. `None` (buffers then
/// unspecified) if `a` is not positive definite or the shapes differ.
///
/// Left-looking by blocks of `NB` columns: block column `j` is updated by the columns left of
/// it (`A[j.., j] -= L[j.., ..j] L[j, ..j]^T`), its diagonal block factorised (`L_jj`) and
/// inverted, and the rows below it multiplied by `L_jj^-T`. Then `L^-1` by block rows from the
/// top: `(L^-1)[i, ..i] = -L_ii^-1 L[i, ..i] (L^-1)[..i, ..i]`. Every product reads its operands
/// in place (strided views); the only copies are the diagonal blocks, one panel of the factor and
/// one block row of the inverse at a time.
pub fn factor_in_place(l: &mut DMatrix<f64>, l_inv: &mut DMatrix<f64>) -> Option<()> {
    let n = l.nrows();
    if l.ncols() != n || l_inv.shape() != (n, n) {
        return None;
    }
    l_inv.as_mut_slice().fill(0.0);
    let mut below = Vec::new();
    let data = l.as_mut_slice();
    let x = l_inv.as_mut_slice();
    let mut j0 = 0;
    while j0 < n {
        let j1 = (j0 + NB).min(n);
        let w = j1 - j0;
        let (done, rest) = data.split_at_mut(j0 * n);
        let panel = &mut rest[..w * n];
        if j0 > 0 {
            let left = block(done, n, (j0, 0), (n - j0, j0));
            let right = transposed(done, n, (j0, 0), (w, j0));
            let mut target =
                DMatrixViewMut::from_slice_with_strides_mut(&mut panel[j0..], n - j0, w, 1, n);
            gemm(&mut target, -1.0, &left, &right, 1.0);
            for c in 0..w {
                panel[c * n..c * n + j0].fill(0.0);
            }
        }
        let d = DMatrix::from_fn(
            w,
            w,
            |r, c| {
                if r >= c { panel[c * n + j0 + r] } else { 0.0 }
            },
        );
        let d = d.cholesky()?.unpack();
        let mut d_inv = lower_inverse(&d)?;
        flush_tiny(d_inv.as_mut_slice());
        for c in 0..w {
            for r in 0..w {
                panel[c * n + j0 + r] = d[(r, c)];
                x[(j0 + c) * n + j0 + r] = d_inv[(r, c)];
            }
        }
        if j1 < n {
            let m = n - j1;
            below.clear();
            for c in 0..w {
                below.extend_from_slice(&panel[c * n + j1..(c + 1) * n]);
            }
            let mut target =
                DMatrixViewMut::from_slice_with_strides_mut(&mut panel[j1..], m, w, 1, n);
            let below = DMatrixView::from_slice_with_strides(&below, m, w, 1, m);
            gemm(&mut target, 1.0, &below, &d_inv.transpose(), 0.0);
        }
        for c in 0..w {
            flush_tiny(&mut panel[c * n + j0..(c + 1) * n]);
        }
        j0 = j1;
    }
    let mut i0 = NB.min(n);
    while i0 < n {
        let i1 = (i0 + NB).min(n);
        let w = i1 - i0;
        // T = L[i, ..i] (L^-1)[..i, ..i]; column block [c0, c1) of the triangular right factor
        // is zero above row c0.
        let mut t = DMatrix::zeros(w, i0);
        let mut c0 = 0;
        while c0 < i0 {
            let c1 = (c0 + BLOCK).min(i0);
            gemm(
                &mut t.columns_mut(c0, c1 - c0),
                1.0,
                &block(data, n, (i0, c0), (w, i0 - c0)),
                &block(x, n, (c0, c0), (i0 - c0, c1 - c0)),
                0.0,
            );
            c0 = c1;
        }
        let d_inv = block(x, n, (i0, i0), (w, w)).clone_owned();
        let mut row = DMatrix::zeros(w, i0);
        gemm(&mut row, -1.0, &d_inv, &t, 0.0);
        flush_tiny(row.as_mut_slice());
        for c in 0..i0 {
            x[c * n + i0..c * n + i1].copy_from_slice(row.column(c).as_slice());
        }
        i0 = i1;
    }
    Some(())
}

/// Rows per block of the triangular products.
const BLOCK: usize = 64;

/// The lower triangle (and diagonal) of `l_inv^T l_inv` for a lower-triangular `l_inv`, which is
/// `K^-1` when `l_inv = L^-1`; entries above the diagonal blocks are left zero. Entry (i, j),
/// i >= j, is the sum over k >= i of `l_inv[k, i] l_inv[k, j]`: a sixth of the dense product.
pub fn lower_gram(l_inv: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l_inv.nrows();
    let mut out = DMatrix::zeros(n, n);
    lower_gram_into(l_inv, &mut out);
    out
}

/// [`lower_gram`] into `out` (n x n; entries above the diagonal blocks left as they are).
pub fn lower_gram_into(l_inv: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = l_inv.nrows();
    let mut i0 = 0;
    while i0 < n {
        let i1 = (i0 + BLOCK).min(n);
        // Rows [i0, i1) of the result, columns [0, i1): l_inv[i0.., i0..i1]^T l_inv[i0.., ..i1].
        // (nalgebra's gemm_tr does not go through matrixmultiply: a transposed strided view.)
        gemm(
            &mut out.view_mut((i0, 0), (i1 - i0, i1)),
            1.0,
            &transposed(l_inv.as_slice(), n, (i0, i0), (n - i0, i1 - i0)),
            &l_inv.view((i0, 0), (n - i0, i1)),
            0.0,
        );
        i0 = i1;
    }
}

/// Solves `L L^T x = y` by two triangular solves with the factor itself (more accurate than the
/// explicit inverse for a single right-hand side).
pub fn cholesky_solve(l: &DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    let z = l.solve_lower_triangular(y)?;
    l.tr_solve_lower_triangular(&z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize, seed: u64) -> DMatrix<f64> {
        let mut rng = asv_core::rng::SimRng::new(seed);
        let x = DMatrix::from_fn(n, n, |_, _| rng.uniform() - 0.5);
        &x * x.transpose() + DMatrix::identity(n, n) * 0.1
    }

    #[test]
    fn blocked_factor_and_inverse_match_the_unblocked_ones() {
        for n in [1, 5, 48, 49, 130, 301] {
            let a = spd(n, n as u64);
            let (l, l_inv) = cholesky_and_inverse(&a).unwrap();
            let reference = a.clone().cholesky().unwrap().unpack();
            let err = (&l - &reference).abs().max();
            assert!(err < 1e-10 * a.abs().max(), "n {n}: factor error {err}");
            assert!((0..n).all(|i| (i + 1..n).all(|j| l[(i, j)] == 0.0)));
            let eye = &l_inv * &l;
            let err = (&eye - DMatrix::<f64>::identity(n, n)).abs().max();
            assert!(err < 1e-9, "n {n}: inverse error {err}");
            let k_inv = l_inv.transpose() * &l_inv;
            let gram = lower_gram(&l_inv);
            let err = (0..n)
                .flat_map(|j| (j..n).map(move |i| (i, j)))
                .map(|(i, j)| (gram[(i, j)] - k_inv[(i, j)]).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-9 * k_inv.abs().max(), "n {n}: gram error {err}");
            let y = DVector::from_fn(n, |i, _| i as f64 * 0.1 - 1.0);
            let x = cholesky_solve(&l, &y).unwrap();
            assert!((&a * &x - &y).abs().max() < 1e-8);
        }
    }

    #[test]
    fn tiny_entries_are_flushed_without_changing_the_factor() {
        // Two chains of points, far apart, at a short length-scale: covariances from 1 down to
        // 1e-150 and products of them far below.
        let n = 140;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                if i % 2 == 0 {
                    i as f64
                } else {
                    1000.0 + i as f64
                }
            })
            .collect();
        let mut a = DMatrix::from_fn(n, n, |i, j| {
            let v = (-(x[i] - x[j]).powi(2) / 2.0).exp();
            if v < 1e-150 { 0.0 } else { v }
        });
        for i in 0..n {
            a[(i, i)] += 1e-3;
        }
        let (l, l_inv) = cholesky_and_inverse(&a).unwrap();
        let reference = a.clone().cholesky().unwrap().unpack();
        assert!((&l - &reference).abs().max() < 1e-12);
        let reference_inv = reference
            .solve_lower_triangular(&DMatrix::identity(n, n))
            .unwrap();
        let scale = reference_inv.abs().max();
        assert!((&l_inv - &reference_inv).abs().max() < 1e-12 * scale);
        for v in l.iter().chain(l_inv.iter()) {
            assert!(*v == 0.0 || v.abs() >= TINY, "{v:e} left in");
        }
        // Wrong shapes are refused, not a panic.
        let mut short = DMatrix::zeros(n, n - 1);
        assert!(factor_in_place(&mut a.clone(), &mut short).is_none());
    }

    #[test]
    fn an_indefinite_matrix_has_no_factor() {
        let mut a = spd(120, 3);
        a[(100, 100)] = -5.0;
        assert!(cholesky_and_inverse(&a).is_none());
    }
}
