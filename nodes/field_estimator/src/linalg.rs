//! Blocked dense Cholesky and triangular inverse for the GP, in safe Rust over nalgebra.
//!
//! nalgebra's own `cholesky`, `inverse` and `solve_lower_triangular` work one column at a time;
//! the recursive forms below put almost all of the arithmetic in matrix products, which nalgebra
//! runs through `matrixmultiply`'s packed kernels. Below [`LEAF`] rows they fall back to the
//! unblocked routines.

use nalgebra::{DMatrix, DVector};

/// Size at which the recursion stops.
const LEAF: usize = 64;

/// The lower Cholesky factor `L` (`a = L L^T`, zeros above the diagonal) of the symmetric
/// positive-definite `a` (only its lower triangle is read) and its inverse `L^-1`; `None` if `a`
/// is not positive definite. With `a = [A11 .; A21 A22]`: `L11 = chol(A11)`,
/// `L21 = A21 L11^-T`, `L22 = chol(A22 - L21 L21^T)`, `(L^-1)21 = -L22^-1 L21 L11^-1`.
pub fn cholesky_and_inverse(a: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    if n <= LEAF {
        let l = a.clone().cholesky()?.unpack();
        let l_inv = l.solve_lower_triangular(&DMatrix::identity(n, n))?;
        return Some((l, l_inv));
    }
    let h = n / 2;
    let m = n - h;
    let (l11, i11) = cholesky_and_inverse(&a.view((0, 0), (h, h)).into_owned())?;
    let l21 = times_upper(&a.view((h, 0), (m, h)).into_owned(), &i11.transpose());
    let mut s = a.view((h, h), (m, m)).into_owned();
    subtract_lower_aat(&mut s, &l21);
    let (l22, i22) = cholesky_and_inverse(&s)?;
    let i21 = -lower_times(&i22, &times_lower(&l21, &i11));
    let assemble = |d1: &DMatrix<f64>, off: &DMatrix<f64>, d2: &DMatrix<f64>| {
        let mut out = DMatrix::zeros(n, n);
        out.view_mut((0, 0), (h, h)).copy_from(d1);
        out.view_mut((h, 0), (m, h)).copy_from(off);
        out.view_mut((h, h), (m, m)).copy_from(d2);
        out
    };
    Some((assemble(&l11, &l21, &l22), assemble(&i11, &i21, &i22)))
}

/// Rows per block of the triangular products.
const BLOCK: usize = 64;

/// The lower triangle (and diagonal) of `l_inv^T l_inv` for a lower-triangular `l_inv`, which is
/// `K^-1` when `l_inv = L^-1`; entries above the diagonal blocks are left zero. Entry (i, j),
/// i >= j, is the sum over k >= i of `l_inv[k, i] l_inv[k, j]`: a sixth of the dense product.
pub fn lower_gram(l_inv: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l_inv.nrows();
    let mut out = DMatrix::zeros(n, n);
    let mut i0 = 0;
    while i0 < n {
        let i1 = (i0 + BLOCK).min(n);
        // Rows [i0, i1) of the result, columns [0, i1): l_inv[i0.., i0..i1]^T l_inv[i0.., ..i1].
        let mut block = out.view_mut((i0, 0), (i1 - i0, i1));
        // (nalgebra's gemm_tr does not go through matrixmultiply: transpose explicitly.)
        block.gemm(
            1.0,
            &l_inv.view((i0, i0), (n - i0, i1 - i0)).transpose(),
            &l_inv.view((i0, 0), (n - i0, i1)),
            0.0,
        );
        i0 = i1;
    }
    out
}

/// `l_inv * b` for a lower-triangular `l_inv` (n x n) and a wide `b` (n x k), skipping the zero
/// upper blocks: row block `[r0, r1)` of the product only needs columns `[0, r1)` of `l_inv`.
pub fn lower_times(l_inv: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l_inv.nrows();
    let k = b.ncols();
    let mut out = DMatrix::zeros(n, k);
    let mut r0 = 0;
    while r0 < n {
        let r1 = (r0 + BLOCK).min(n);
        let mut block = out.view_mut((r0, 0), (r1 - r0, k));
        block.gemm(
            1.0,
            &l_inv.view((r0, 0), (r1 - r0, r1)),
            &b.view((0, 0), (r1, k)),
            0.0,
        );
        r0 = r1;
    }
    out
}

/// `b * t` for a triangular `t` (k x k), by column blocks `[c0, c1)`: `rows(c0, c1)` is the row
/// range of `t` that can be non-zero in those columns, the only part of the product computed.
fn times_triangular(
    b: &DMatrix<f64>,
    t: &DMatrix<f64>,
    rows: impl Fn(usize, usize) -> (usize, usize),
) -> DMatrix<f64> {
    let (m, k) = (b.nrows(), t.ncols());
    let mut out = DMatrix::zeros(m, k);
    let mut c0 = 0;
    while c0 < k {
        let c1 = (c0 + BLOCK).min(k);
        let (r0, r1) = rows(c0, c1);
        out.view_mut((0, c0), (m, c1 - c0)).gemm(
            1.0,
            &b.view((0, r0), (m, r1 - r0)),
            &t.view((r0, c0), (r1 - r0, c1 - c0)),
            0.0,
        );
        c0 = c1;
    }
    out
}

/// `b * u` for an upper-triangular `u` (k x k): columns `[c0, c1)` only need rows `[0, c1)`.
pub fn times_upper(b: &DMatrix<f64>, u: &DMatrix<f64>) -> DMatrix<f64> {
    times_triangular(b, u, |_, c1| (0, c1))
}

/// `b * l` for a lower-triangular `l` (k x k): columns `[c0, c1)` only need rows `[c0, k)`.
pub fn times_lower(b: &DMatrix<f64>, l: &DMatrix<f64>) -> DMatrix<f64> {
    let k = l.nrows();
    times_triangular(b, l, move |c0, _| (c0, k))
}

/// `s -= a a^T` on the lower triangle of `s` (whole diagonal blocks; above them `s` is left as
/// it was, which the Cholesky factorisation never reads).
fn subtract_lower_aat(s: &mut DMatrix<f64>, a: &DMatrix<f64>) {
    let n = s.nrows();
    let at = a.transpose();
    let mut r0 = 0;
    while r0 < n {
        let r1 = (r0 + BLOCK).min(n);
        s.view_mut((r0, 0), (r1 - r0, r1)).gemm(
            -1.0,
            &a.view((r0, 0), (r1 - r0, a.ncols())),
            &at.view((0, 0), (a.ncols(), r1)),
            1.0,
        );
        r0 = r1;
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
        let mut rng = sensor_sim::rng::SimRng::new(seed);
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
            let b = DMatrix::from_fn(n, 70, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let err = (lower_times(&l_inv, &b) - &l_inv * &b).abs().max();
            assert!(err < 1e-9, "n {n}: product error {err}");
            let bt = b.transpose();
            let err = (times_lower(&bt, &l_inv) - &bt * &l_inv).abs().max();
            assert!(err < 1e-9, "n {n}: product error {err}");
            let u = l_inv.transpose();
            let err = (times_upper(&bt, &u) - &bt * &u).abs().max();
            assert!(err < 1e-9, "n {n}: product error {err}");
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
    fn an_indefinite_matrix_has_no_factor() {
        let mut a = spd(120, 3);
        a[(100, 100)] = -5.0;
        assert!(cholesky_and_inverse(&a).is_none());
    }
}
