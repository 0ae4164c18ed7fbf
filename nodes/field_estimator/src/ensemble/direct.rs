//! A direct 3x3 convolution (padding 1, stride 1) with bias and ReLU: the inference path's
//! convolutions (whenever the output channels are a multiple of 8).
//!
//! [`super::conv::conv_window`] copies each input pixel nine times into an im2col matrix and
//! hands it to `matrixmultiply`, which copies both operands again into packed panels: at full
//! resolution (8 output channels) building and packing the im2col matrix cost about as much as
//! multiplying it, and at the 8x8 and 4x4 levels the weights (up to 2.4 MB) were packed again
//! for a product over 16-64 pixels. Here the weights are laid out once, when the network is
//! loaded, and each output row is computed one to three vectors of pixels at a time: 8
//! accumulators per vector (one per output channel of a group) take, for every input channel
//! and each of the nine shifts, one load of the shifted input row per vector and, per output
//! channel, one broadcast weight and a fused multiply-add per vector (with AVX2's 16 registers,
//! half a group a pass: 3 x 8 accumulators do not fit, [`fits_full_group`]). The input is copied once,
//! into planes with a zero border and rows padded to whole vectors; a window narrower than 16
//! pixels is spread out instead (its nine shifted copies per channel, all pixels in one row), so
//! that the vectors stay full.
//!
//! The vectors are whatever the CPU has, picked at run time by `pulp` (AVX-512, AVX2 + FMA, NEON,
//! or scalar): the same binary runs on any target, with no `unsafe` here. Measured against the
//! im2col path in BENCHMARKS.md; equal to it up to the order of the sums (tests, on every
//! instruction set the machine has).

use nalgebra::DMatrix;
use pulp::{Simd, WithSimd};
use rayon::prelude::*;

/// Output channels whose weights are laid out together (accumulator registers per vector of
/// pixels, where the registers allow: [`fits_full_group`]).
const GROUP: usize = 8;

/// Output channels per pass where a whole group's accumulators do not fit in the registers.
const HALF: usize = GROUP / 2;

/// Whether a pass of three vectors of pixels can hold a whole group's 3 x 8 = 24 accumulators,
/// plus the three input vectors and a weight, in registers: yes with 32 vector registers
/// (AVX-512: 16 lanes; NEON: 4), no with AVX2's 16 (8 lanes), where the compiler spilled
/// accumulators to the stack in every multiply-add of the inner loop; there a pass takes half a
/// group (12 accumulators), and each input vector is loaded twice instead. The scalar fallback
/// (1 lane) has 16 general registers on x86-64 as well.
const fn fits_full_group(lanes: usize) -> bool {
    lanes != 8 && lanes != 1
}

/// Windows narrower than this are computed as one row of all their pixels ([`spread`]), so
/// that the vectors are full.
const SPREAD_BELOW: usize = 16;

/// Output rows per parallel task.
const BLOCK_ROWS: usize = 16;

/// Widest vector of f32 lanes any dispatch target has (AVX-512): padded rows are a multiple of it.
const MAX_LANES: usize = 16;

/// The folded weights of one convolution laid out for [`conv_direct`].
#[derive(Debug, Clone)]
pub struct DirectWeights {
    cin: usize,
    cout: usize,
    /// Index `group * cin + channel`, then `[shift][output in the group]`: the `GROUP` outputs'
    /// weights of one input channel and shift side by side.
    w: Vec<[[f32; GROUP]; 9]>,
    bias: Vec<f32>,
    /// `max(0, y + bias)` ([`DirectWeights::new`]) or `y + bias` ([`DirectWeights::linear`]).
    relu: bool,
}

impl DirectWeights {
    /// From the (9 cin x cout) weights (row `shift * cin + channel`, shift = 3 dr + dc) and the
    /// bias; `None` unless `cout` is a positive multiple of 8 and the shapes agree.
    pub fn new(weights: &DMatrix<f32>, bias: &[f32]) -> Option<Self> {
        let cout = weights.ncols();
        if cout == 0 || !cout.is_multiple_of(GROUP) || bias.len() != cout {
            return None;
        }
        if weights.nrows() == 0 || !weights.nrows().is_multiple_of(9) {
            return None;
        }
        let cin = weights.nrows() / 9;
        let w = (0..cout / GROUP)
            .flat_map(|g| (0..cin).map(move |ch| (g, ch)))
            .map(|(g, ch)| {
                std::array::from_fn(|shift| {
                    std::array::from_fn(|o| weights[(shift * cin + ch, g * GROUP + o)])
                })
            })
            .collect();
        Some(DirectWeights {
            cin,
            cout,
            w,
            bias: bias.to_vec(),
            relu: true,
        })
    }

    /// As [`DirectWeights::new`], for a convolution without the ReLU: `y + bias` (training,
    /// where BatchNorm comes between the two).
    pub fn linear(weights: &DMatrix<f32>, bias: &[f32]) -> Option<Self> {
        Self::new(weights, bias).map(|w| DirectWeights { relu: false, ..w })
    }

    pub fn cin(&self) -> usize {
        self.cin
    }
}

/// The input as the kernel reads it: output pixel `c` of output row `r` takes, from channel
/// `ch` and shift `s`, `data[ch * plane + r * row + shifts[s] + c]`.
struct Padded {
    data: Vec<f32>,
    plane: usize,
    row: usize,
    shifts: [usize; 9],
}

/// The input window grown by the convolution's one-pixel reach, zero outside the image, each
/// channel a plane of `rows + 2` rows of `stride` values.
fn pad(
    planes: &[f32],
    cin: usize,
    (h, w): (usize, usize),
    (r0, r1): (usize, usize),
    (c0, c1): (usize, usize),
) -> Padded {
    let stride = (c1 - c0).div_ceil(MAX_LANES) * MAX_LANES + 2;
    let rows = r1 - r0 + 2;
    let plane = rows * stride;
    let mut data = vec![0.0; cin * plane];
    // Padded column p is image column c0 + p - 1; image columns [lo, hi) exist.
    let (lo, hi) = (c0.saturating_sub(1), (c1 + 1).min(w));
    let at = lo + 1 - c0;
    for ch in 0..cin {
        let src = &planes[ch * h * w..(ch + 1) * h * w];
        let dst = &mut data[ch * plane..(ch + 1) * plane];
        for p in 0..rows {
            if let Some(r) = (r0 + p).checked_sub(1).filter(|&r| r < h) {
                dst[p * stride + at..p * stride + at + (hi - lo)]
                    .copy_from_slice(&src[r * w + lo..r * w + hi]);
            }
        }
    }
    Padded {
        data,
        plane,
        row: stride,
        shifts: std::array::from_fn(|s| (s / 3) * stride + s % 3),
    }
}

/// For small windows: the nine shifted copies of each channel's window (zero outside the image),
/// the window's pixels in one row (an im2col matrix, transposed: pixels along the vectors).
fn spread(
    planes: &[f32],
    cin: usize,
    (h, w): (usize, usize),
    (r0, r1): (usize, usize),
    (c0, c1): (usize, usize),
) -> Padded {
    let width = c1 - c0;
    let len = ((r1 - r0) * width).div_ceil(MAX_LANES) * MAX_LANES;
    let mut data = vec![0.0; cin * 9 * len];
    for ch in 0..cin {
        let src = &planes[ch * h * w..(ch + 1) * h * w];
        for shift in 0..9 {
            let dst = &mut data[(ch * 9 + shift) * len..][..len];
            for r in r0..r1 {
                let Some(sr) = (r + shift / 3).checked_sub(1).filter(|&sr| sr < h) else {
                    continue;
                };
                for c in c0..c1 {
                    if let Some(sc) = (c + shift % 3).checked_sub(1).filter(|&sc| sc < w) {
                        dst[(r - r0) * width + c - c0] = src[sr * w + sc];
                    }
                }
            }
        }
    }
    Padded {
        data,
        plane: 9 * len,
        row: 0,
        shifts: std::array::from_fn(|s| s * len),
    }
}

/// Output rows `[a, b)` (relative to the window) of every output channel: `out[o]` is channel
/// `o`'s `(b - a) width` pixels.
struct Rows<'a, 'b> {
    input: &'a Padded,
    weights: &'a DirectWeights,
    width: usize,
    rows: (usize, usize),
    out: &'a mut [&'b mut [f32]],
}

impl WithSimd for Rows<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Rows {
            input,
            weights,
            width,
            rows: (a, b),
            out,
        } = self;
        let lanes = S::F32_LANES;
        let cin = weights.cin;
        for g in 0..weights.cout / GROUP {
            let group = Group {
                input,
                weights: &weights.w[g * cin..(g + 1) * cin],
                bias: &weights.bias[g * GROUP..(g + 1) * GROUP],
                relu: weights.relu,
                width,
            };
            let planes = &mut out[g * GROUP..(g + 1) * GROUP];
            for r in a..b {
                let at = (r - a) * width;
                if fits_full_group(lanes) {
                    group.row::<S, GROUP>(simd, r, 0, planes, at);
                } else {
                    group.row::<S, HALF>(simd, r, 0, planes, at);
                    group.row::<S, HALF>(simd, r, HALF, planes, at);
                }
            }
        }
    }
}

/// One group of `GROUP` output channels of a convolution.
struct Group<'a> {
    input: &'a Padded,
    /// `[channel][shift][output in the group]`.
    weights: &'a [[[f32; GROUP]; 9]],
    bias: &'a [f32],
    relu: bool,
    width: usize,
}

impl Group<'_> {
    /// Output row `r` of the group's channels `[o0, o0 + O)`: three vectors of pixels a pass
    /// while more than two are left, then two or one.
    #[inline(always)]
    fn row<S: Simd, const O: usize>(
        &self,
        simd: S,
        r: usize,
        o0: usize,
        planes: &mut [&mut [f32]],
        at: usize,
    ) {
        let (lanes, width) = (S::F32_LANES, self.width);
        let mut c = 0;
        while c + 2 * lanes < width {
            self.pass::<S, 3, O>(simd, r, c, o0, planes, at);
            c += 3 * lanes;
        }
        if c + lanes < width {
            self.pass::<S, 2, O>(simd, r, c, o0, planes, at);
        } else if c < width {
            self.pass::<S, 1, O>(simd, r, c, o0, planes, at);
        }
    }

    /// Output row `r`, pixels `[c, c + K lanes)` (those inside the window), of the group's
    /// channels `[o0, o0 + O)` into `planes[o][at + c..]`: K x O accumulators.
    #[inline(always)]
    fn pass<S: Simd, const K: usize, const O: usize>(
        &self,
        simd: S,
        r: usize,
        c: usize,
        o0: usize,
        planes: &mut [&mut [f32]],
        at: usize,
    ) {
        let (lanes, shifts) = (S::F32_LANES, &self.input.shifts);
        let zero = simd.splat_f32s(0.0);
        // What the pass reads of a channel's plane, from its first value.
        let span = shifts[8] + K * lanes;
        let mut acc = [[zero; O]; K];
        for (ch, wc) in self.weights.iter().enumerate() {
            let base = ch * self.input.plane + r * self.input.row + c;
            let src = &self.input.data[base..base + span];
            for (shift, wk) in wc.iter().enumerate() {
                let at = shifts[shift];
                let x: [S::f32s; K] = std::array::from_fn(|k| {
                    let at = at + k * lanes;
                    S::as_simd_f32s(&src[at..at + lanes]).0[0]
                });
                for (o, &wo) in wk[o0..o0 + O].iter().enumerate() {
                    let wo = simd.splat_f32s(wo);
                    for k in 0..K {
                        acc[k][o] = simd.mul_add_f32s(wo, x[k], acc[k][o]);
                    }
                }
            }
        }
        let (bias, planes) = (&self.bias[o0..o0 + O], &mut planes[o0..o0 + O]);
        for (k, acc) in acc.iter().enumerate() {
            let c = c + k * lanes;
            let n = lanes.min(self.width - c);
            for ((acc, &bo), plane) in acc.iter().zip(bias).zip(planes.iter_mut()) {
                let v = simd.add_f32s(*acc, simd.splat_f32s(bo));
                let v = if self.relu { simd.max_f32s(v, zero) } else { v };
                let dst = &mut plane[at + c..at + c + n];
                if n == lanes {
                    S::as_mut_simd_f32s(dst).0[0] = v;
                } else {
                    simd.partial_store_f32s(dst, v);
                }
            }
        }
    }
}

/// The instruction set the direct convolution dispatches to on this CPU and how it groups its
/// outputs (for benchmarks, which print it beside every figure).
pub fn simd_level() -> String {
    struct Lanes;
    impl WithSimd for Lanes {
        type Output = usize;
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) -> usize {
            S::F32_LANES
        }
    }
    let lanes = pulp::Arch::new().dispatch(Lanes);
    let name = match lanes {
        16 => "x86-v4 (AVX-512)",
        8 => "x86-v3 (AVX2)",
        4 => "128-bit (SSE/NEON)",
        _ => "scalar",
    };
    let outputs = if fits_full_group(lanes) { GROUP } else { HALF };
    format!("{name}, {lanes} f32 lanes, {outputs} outputs per pass")
}

/// The convolution of one image (`cin` planes of `h x w`, row-major pixels) with `weights`, then
/// `max(0, y + bias)`, for the output pixels in rows `[r0, r1)` and columns `[c0, c1)` only (the
/// image zero-padded at its own border): ((r1 - r0)(c1 - c0) x cout), pixels row-major in the
/// window. The same values as [`super::conv::conv_window`] up to the order of the sums. `None`
/// if the planes, the window and the weights do not fit together.
pub fn conv_direct(
    planes: &[f32],
    hw: (usize, usize),
    window: ((usize, usize), (usize, usize)),
    weights: &DirectWeights,
) -> Option<DMatrix<f32>> {
    let arch = pulp::Arch::new();
    conv_with(planes, hw, window, weights, &|rows| arch.dispatch(rows))
}

/// [`conv_direct`] with the kernel run by `dispatch` (tests run it on each instruction set).
fn conv_with(
    planes: &[f32],
    (h, w): (usize, usize),
    ((r0, r1), (c0, c1)): ((usize, usize), (usize, usize)),
    weights: &DirectWeights,
    dispatch: &(dyn Fn(Rows<'_, '_>) + Sync),
) -> Option<DMatrix<f32>> {
    let cin = weights.cin;
    if planes.len() != cin * h * w || r0 >= r1 || c0 >= c1 || r1 > h || c1 > w {
        return None;
    }
    let (input, rows, width) = if c1 - c0 >= SPREAD_BELOW {
        (
            pad(planes, cin, (h, w), (r0, r1), (c0, c1)),
            r1 - r0,
            c1 - c0,
        )
    } else {
        let input = spread(planes, cin, (h, w), (r0, r1), (c0, c1));
        (input, 1, (r1 - r0) * (c1 - c0))
    };
    let cout = weights.cout;
    let mut y = DMatrix::zeros(rows * width, cout);
    // Each task writes its rows of every channel's plane, in place: the planes cut at the same
    // row boundaries, then regrouped per task.
    let mut tasks: Vec<(usize, Vec<&mut [f32]>)> = (0..rows)
        .step_by(BLOCK_ROWS)
        .map(|a| (a, Vec::with_capacity(cout)))
        .collect();
    for plane in y.as_mut_slice().chunks_exact_mut(rows * width) {
        for (task, part) in tasks.iter_mut().zip(plane.chunks_mut(BLOCK_ROWS * width)) {
            task.1.push(part);
        }
    }
    let run = |(a, out): &mut (usize, Vec<&mut [f32]>)| {
        dispatch(Rows {
            input: &input,
            weights,
            width,
            rows: (*a, (*a + BLOCK_ROWS).min(rows)),
            out,
        })
    };
    if tasks.len() == 1 {
        tasks.iter_mut().for_each(run);
    } else {
        tasks.par_iter_mut().for_each(run);
    }
    Some(y)
}

/// Output channels one pass of [`weight_grad_direct`] accumulates: with 32 vector registers,
/// 8 outputs x 3 column shifts = 24 accumulators beside the three shifted input vectors and the
/// output gradient's; with AVX2's 16, half of them.
const fn grad_outputs(lanes: usize) -> usize {
    if fits_full_group(lanes) { GROUP } else { HALF }
}

/// The weight gradient of one image's 3x3 convolution (padding 1): for output channel `o`, input
/// channel `ch` and shift `(dr, dc)`, `Σ_p g[o][p] x[ch][p + (dr - 1, dc - 1)]` over the image's
/// pixels, added to `grad[((o * cin + ch) * 3 + dr) * 3 + dc]` (candle's (cout, cin, 3, 3)
/// layout). `planes` is the input (`cin` planes of `h x w`), `g` the output gradient (`cout`
/// planes). Each pass takes one input channel, one row shift and a group of output channels, and
/// runs over the whole image a vector of pixels at a time. The same sums as the im2col product
/// ([`super::conv`]) up to their order. `None` (nothing added) unless `cout` is a multiple of 8,
/// the rows are whole vectors and the shapes fit.
pub fn weight_grad_direct(
    planes: &[f32],
    cin: usize,
    (h, w): (usize, usize),
    g: &[f32],
    cout: usize,
    grad: &mut [f32],
) -> Option<()> {
    let arch = pulp::Arch::new();
    let lanes = simd_lanes();
    if cout == 0
        || !cout.is_multiple_of(GROUP)
        || w < lanes
        || !w.is_multiple_of(lanes)
        || planes.len() != cin * h * w
        || g.len() != cout * h * w
        || grad.len() != 9 * cin * cout
    {
        return None;
    }
    let input = pad(planes, cin, (h, w), (0, h), (0, w));
    arch.dispatch(WeightGrad {
        input: &input,
        g,
        hw: (h, w),
        cin,
        cout,
        grad,
    });
    Some(())
}

/// f32 lanes of the vectors `pulp` dispatches to on this CPU.
fn simd_lanes() -> usize {
    struct Lanes;
    impl WithSimd for Lanes {
        type Output = usize;
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) -> usize {
            S::F32_LANES
        }
    }
    pulp::Arch::new().dispatch(Lanes)
}

struct WeightGrad<'a> {
    input: &'a Padded,
    g: &'a [f32],
    hw: (usize, usize),
    cin: usize,
    cout: usize,
    grad: &'a mut [f32],
}

impl WithSimd for WeightGrad<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        if grad_outputs(S::F32_LANES) == GROUP {
            self.run::<S, GROUP>(simd);
        } else {
            self.run::<S, HALF>(simd);
        }
    }
}

impl WeightGrad<'_> {
    #[inline(always)]
    fn run<S: Simd, const O: usize>(self, simd: S) {
        let WeightGrad {
            input,
            g,
            hw: (h, w),
            cin,
            cout,
            grad,
        } = self;
        let lanes = S::F32_LANES;
        let zero = simd.splat_f32s(0.0);
        let plane = h * w;
        for o0 in (0..cout).step_by(O) {
            for ch in 0..cin {
                for dr in 0..3 {
                    let mut acc = [[zero; 3]; O];
                    for r in 0..h {
                        let xrow = ch * input.plane + (r + dr) * input.row;
                        for c in (0..w).step_by(lanes) {
                            let x: [S::f32s; 3] = std::array::from_fn(|dc| {
                                let at = xrow + c + dc;
                                S::as_simd_f32s(&input.data[at..at + lanes]).0[0]
                            });
                            for (o, acc) in acc.iter_mut().enumerate() {
                                let at = (o0 + o) * plane + r * w + c;
                                let gv = S::as_simd_f32s(&g[at..at + lanes]).0[0];
                                for dc in 0..3 {
                                    acc[dc] = simd.mul_add_f32s(gv, x[dc], acc[dc]);
                                }
                            }
                        }
                    }
                    for (o, acc) in acc.iter().enumerate() {
                        for (dc, &v) in acc.iter().enumerate() {
                            grad[(((o0 + o) * cin + ch) * 3 + dr) * 3 + dc] +=
                                simd.reduce_sum_f32s(v);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::conv::conv_window;
    use super::*;

    #[test]
    fn equals_the_im2col_convolution_on_windows_of_any_width() {
        let mut rng = asv_core::rng::SimRng::new(7);
        // (side, cin, cout, window offset, window size): whole images, windows touching the
        // border and inside it, widths that are and are not whole vectors.
        let cases = [
            (20, 2, 8, 0, 20),
            (16, 3, 16, 0, 16),
            (37, 8, 8, 3, 30),
            (40, 16, 8, 0, 17),
            (34, 5, 24, 1, 33),
            (9, 1, 8, 8, 1),
            (8, 64, 16, 0, 8),
            (6, 20, 8, 1, 4),
            (4, 9, 32, 0, 4),
        ];
        for (side, cin, cout, o, s) in cases {
            let planes: Vec<f32> = (0..side * side * cin)
                .map(|_| rng.uniform() as f32 - 0.5)
                .collect();
            let weights = DMatrix::from_fn(9 * cin, cout, |_, _| rng.uniform() as f32 - 0.5);
            let bias: Vec<f32> = (0..cout).map(|_| rng.uniform() as f32 - 0.5).collect();
            let window = ((o, o + s), (o, o + s));
            let want = conv_window(&planes, cin, (side, side), window, &weights, Some(&bias));
            let dw = DirectWeights::new(&weights, &bias).unwrap();
            let got = conv_direct(&planes, (side, side), window, &dw).unwrap();
            assert_eq!(got.shape(), want.shape());
            let err = (&got - &want).abs().max();
            assert!(
                err < 1e-5,
                "side {side} cin {cin} cout {cout} window {window:?}: {err}"
            );
            // Some outputs are cut by the ReLU, some are not: the test sees both.
            assert!(want.iter().any(|&v| v == 0.0) && want.iter().any(|&v| v > 0.0));
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_values() {
        let mut rng = asv_core::rng::SimRng::new(11);
        let (side, cin, cout) = (21, 3, 16);
        let planes: Vec<f32> = (0..side * side * cin)
            .map(|_| rng.uniform() as f32 - 0.5)
            .collect();
        let weights = DMatrix::from_fn(9 * cin, cout, |_, _| rng.uniform() as f32 - 0.5);
        let bias: Vec<f32> = (0..cout).map(|_| rng.uniform() as f32 - 0.5).collect();
        let dw = DirectWeights::new(&weights, &bias).unwrap();
        // A wide window (rows of vectors) and a narrow one (its pixels spread in one row).
        for window in [((0, 21), (0, 21)), ((2, 9), (3, 10))] {
            let want = conv_window(&planes, cin, (side, side), window, &weights, Some(&bias));
            let scalar = |rows: Rows<'_, '_>| rows.with_simd(pulp::Scalar::new());
            let mut got = vec![conv_with(&planes, (side, side), window, &dw, &scalar).unwrap()];
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(v3) = pulp::x86::V3::try_new() {
                    let v3 = move |rows: Rows<'_, '_>| rows.with_simd(v3);
                    got.push(conv_with(&planes, (side, side), window, &dw, &v3).unwrap());
                }
                if let Some(v4) = pulp::x86::V4::try_new() {
                    let v4 = move |rows: Rows<'_, '_>| rows.with_simd(v4);
                    got.push(conv_with(&planes, (side, side), window, &dw, &v4).unwrap());
                }
            }
            for y in got {
                assert!((&y - &want).abs().max() < 1e-5, "window {window:?}");
            }
        }
    }

    #[test]
    fn the_weight_gradient_is_the_im2col_product() {
        let mut rng = asv_core::rng::SimRng::new(13);
        // (side, cin, cout): rows of one, two and eight 16-lane vectors.
        for (side, cin, cout) in [(16, 3, 8), (32, 8, 16), (128, 2, 8)] {
            let planes: Vec<f32> = (0..side * side * cin)
                .map(|_| rng.uniform() as f32 - 0.5)
                .collect();
            let g: Vec<f32> = (0..side * side * cout)
                .map(|_| rng.uniform() as f32 - 0.5)
                .collect();
            let want = super::super::conv::weight_grad_planes(&planes, cin, (side, side), &g, cout);
            let mut got = vec![1.0; 9 * cin * cout];
            weight_grad_direct(&planes, cin, (side, side), &g, cout, &mut got).unwrap();
            let scale = want.abs().max();
            for o in 0..cout {
                for ch in 0..cin {
                    for shift in 0..9 {
                        let a = got[(o * cin + ch) * 9 + shift] - 1.0;
                        let b = want[(shift * cin + ch, o)];
                        assert!((a - b).abs() < 1e-5 * scale, "side {side}: {a} vs {b}");
                    }
                }
            }
        }
        // Rows that are not whole vectors, and output channels not a multiple of 8: refused.
        let mut grad = vec![0.0; 9 * 2 * 8];
        assert!(
            weight_grad_direct(&[0.0; 2 * 100], 2, (10, 10), &[0.0; 8 * 100], 8, &mut grad)
                .is_none()
        );
        let mut grad = vec![0.0; 9 * 2 * 6];
        assert!(
            weight_grad_direct(&[0.0; 2 * 256], 2, (16, 16), &[0.0; 6 * 256], 6, &mut grad)
                .is_none()
        );
    }

    #[test]
    fn shapes_that_do_not_fit_are_refused() {
        let weights = DMatrix::from_element(18, 8, 0.5f32);
        let bias = vec![0.0; 8];
        assert!(DirectWeights::new(&weights, &bias[..7]).is_none());
        assert!(DirectWeights::new(&DMatrix::from_element(18, 6, 0.5f32), &bias[..6]).is_none());
        assert!(DirectWeights::new(&DMatrix::from_element(17, 8, 0.5f32), &bias).is_none());
        let dw = DirectWeights::new(&weights, &bias).unwrap();
        assert_eq!(dw.cin(), 2);
        let planes = vec![1.0; 2 * 10 * 10];
        assert!(conv_direct(&planes, (10, 10), ((0, 10), (0, 10)), &dw).is_some());
        assert!(conv_direct(&planes[1..], (10, 10), ((0, 10), (0, 10)), &dw).is_none());
        assert!(conv_direct(&planes, (10, 10), ((0, 11), (0, 10)), &dw).is_none());
        assert!(conv_direct(&planes, (10, 10), ((3, 3), (0, 10)), &dw).is_none());
    }
}
