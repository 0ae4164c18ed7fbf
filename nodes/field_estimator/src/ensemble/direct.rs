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
//! half a group and at most two vectors a pass: `fits_full_group`). The input is read from
//! planes with a zero border and rows padded to whole vectors: a [`Frame`], which the inference
//! path keeps its activations in ([`conv_frame`] writes its output into the next frame), or a
//! copy made by [`conv_direct`] of plain planes; a window narrower than 16 pixels is spread out
//! instead (its nine shifted copies per channel, all pixels in one row), so that the vectors
//! stay full.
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
/// group and two vectors (8 accumulators: three vectors' 12, with their inputs and the weight,
/// were all 16 registers and ran at half the rate), and each input vector is loaded twice. The
/// scalar fallback (1 lane) has 16 general registers on x86-64 as well.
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

impl Padded {
    fn view(&self) -> View<'_> {
        View {
            data: &self.data,
            origin: 0,
            plane: self.plane,
            row: self.row,
            shifts: self.shifts,
        }
    }
}

/// What the forward kernel reads, borrowed from a [`Padded`] copy or a [`Frame`]: output pixel
/// `c` of output row `r` takes, from channel `ch` and shift `s`,
/// `data[origin + ch * plane + r * row + shifts[s] + c]`.
struct View<'a> {
    data: &'a [f32],
    origin: usize,
    plane: usize,
    row: usize,
    shifts: [usize; 9],
}

/// Values past a [`Frame`]'s last plane: the kernel's last vectors of a row may read past the
/// row's end (into lanes it does not store), and so past the last plane when the window does
/// not start at the frame's first column.
const FRAME_TAIL: usize = 4 * MAX_LANES;

/// The channel planes of a square image laid out as the direct convolution reads its input, so
/// that activations go from one convolution to the next without a copy: each plane framed by a
/// one-pixel zero border, its rows padded to whole vectors of the widest lanes (the padding
/// zero too). A convolution ([`conv_frame`]) reads a window of a frame and writes its output
/// into the interior of some of another frame's channels; the border and the padding stay zero.
#[derive(Debug, Clone)]
pub struct Frame {
    data: Vec<f32>,
    channels: usize,
    side: usize,
    stride: usize,
    plane: usize,
}

impl Frame {
    /// `channels` planes of `side x side` zeros.
    pub fn zeros(channels: usize, side: usize) -> Self {
        let stride = side.div_ceil(MAX_LANES) * MAX_LANES + 2;
        let plane = (side + 2) * stride;
        Frame {
            data: vec![0.0; channels * plane + FRAME_TAIL],
            channels,
            side,
            stride,
            plane,
        }
    }

    /// A frame of `planes` (`channels` planes of `side x side`, row-major pixels); `None` if
    /// the length does not fit.
    pub fn from_planes(planes: &[f32], channels: usize, side: usize) -> Option<Self> {
        if planes.len() != channels * side * side {
            return None;
        }
        let mut frame = Frame::zeros(channels, side);
        if side > 0 {
            for (ch, plane) in planes.chunks_exact(side * side).enumerate() {
                for (r, row) in plane.chunks_exact(side).enumerate() {
                    frame.row_mut(ch, r).copy_from_slice(row);
                }
            }
        }
        Some(frame)
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    pub fn side(&self) -> usize {
        self.side
    }

    /// Row `r` of channel `ch`: `side` pixels.
    pub fn row(&self, ch: usize, r: usize) -> &[f32] {
        let at = ch * self.plane + (r + 1) * self.stride + 1;
        &self.data[at..at + self.side]
    }

    /// Row `r` of channel `ch`, to write.
    pub fn row_mut(&mut self, ch: usize, r: usize) -> &mut [f32] {
        let at = ch * self.plane + (r + 1) * self.stride + 1;
        &mut self.data[at..at + self.side]
    }

    /// The pixels of rows and columns `[o, o + s)` of channels `[first, first + count)`, each
    /// channel's `s x s` row-major, one channel after another.
    pub fn window_planes(
        &self,
        (first, count): (usize, usize),
        (o, s): (usize, usize),
    ) -> Vec<f32> {
        let mut out = Vec::with_capacity(count * s * s);
        for ch in first..first + count {
            for r in o..o + s {
                out.extend_from_slice(&self.row(ch, r)[o..o + s]);
            }
        }
        out
    }

    /// The kernel's view of this frame's channels from `first` on, for output pixels from
    /// image row `r0` and column `c0` on.
    fn view(&self, first: usize, (r0, c0): (usize, usize)) -> View<'_> {
        let stride = self.stride;
        View {
            data: &self.data,
            origin: first * self.plane + r0 * stride + c0,
            plane: self.plane,
            row: stride,
            shifts: std::array::from_fn(|s| (s / 3) * stride + s % 3),
        }
    }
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
    let pixels = (r1 - r0) * (c1 - c0);
    let len = pixels.div_ceil(MAX_LANES) * MAX_LANES;
    let mut data = vec![0.0; cin * 9 * len];
    for ch in 0..cin {
        let src = &planes[ch * h * w..(ch + 1) * h * w];
        for shift in 0..9 {
            let dst = &mut data[(ch * 9 + shift) * len..][..pixels];
            spread_shift(src, (h, w), ((r0, r1), (c0, c1)), shift, dst);
        }
    }
    Padded {
        data,
        plane: 9 * len,
        row: 0,
        shifts: std::array::from_fn(|s| s * len),
    }
}

/// One plane's window (rows `[r0, r1)`, columns `[c0, c1)` of an `h x w` image) under shift
/// `shift` (3 dr + dc: pixel (r, c) reads (r + dr - 1, c + dc - 1), zero outside the image), into
/// `dst` row-major in the window.
fn spread_shift(
    src: &[f32],
    (h, w): (usize, usize),
    ((r0, r1), (c0, c1)): ((usize, usize), (usize, usize)),
    shift: usize,
    dst: &mut [f32],
) {
    let (dr, dc, width) = (shift / 3, shift % 3, c1 - c0);
    // Column c reads column c + dc - 1: inside the image for c in [lo, hi).
    let (lo, hi) = (c0.max(1 - dc.min(1)), c1.min(w + 1 - dc));
    if hi <= lo {
        return;
    }
    for r in r0..r1 {
        let Some(sr) = (r + dr).checked_sub(1).filter(|&sr| sr < h) else {
            continue;
        };
        let at = (r - r0) * width;
        dst[at + lo - c0..at + hi - c0]
            .copy_from_slice(&src[sr * w + lo + dc - 1..sr * w + hi + dc - 1]);
    }
}

/// Output rows `[a, b)` (relative to the window) of every output channel: `out[o]` is channel
/// `o`'s `(b - a) width` pixels.
struct Rows<'a, 'b> {
    input: &'a View<'a>,
    weights: &'a DirectWeights,
    width: usize,
    /// Distance between two output rows in `out`'s slices.
    out_row: usize,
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
            out_row,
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
                width,
            };
            let planes = &mut out[g * GROUP..(g + 1) * GROUP];
            for r in a..b {
                let at = (r - a) * out_row;
                match (fits_full_group(lanes), weights.relu) {
                    (true, true) => group.row::<S, GROUP, true>(simd, r, 0, planes, at),
                    (true, false) => group.row::<S, GROUP, false>(simd, r, 0, planes, at),
                    (false, relu) => {
                        for o0 in [0, HALF] {
                            if relu {
                                group.row::<S, HALF, true>(simd, r, o0, planes, at);
                            } else {
                                group.row::<S, HALF, false>(simd, r, o0, planes, at);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// One group of `GROUP` output channels of a convolution.
struct Group<'a> {
    input: &'a View<'a>,
    /// `[channel][shift][output in the group]`.
    weights: &'a [[[f32; GROUP]; 9]],
    bias: &'a [f32],
    width: usize,
}

impl Group<'_> {
    /// Output row `r` of the group's channels `[o0, o0 + O)`: three vectors of pixels a pass
    /// while more than two are left, then two or one; with half a group a pass (AVX2), two
    /// vectors a pass, then one: 3 x 4 accumulators, the three input vectors and a weight are
    /// all of AVX2's 16 registers, and such passes ran at half the rate of two-vector ones.
    #[inline(always)]
    fn row<S: Simd, const O: usize, const RELU: bool>(
        &self,
        simd: S,
        r: usize,
        o0: usize,
        planes: &mut [&mut [f32]],
        at: usize,
    ) {
        let (lanes, width) = (S::F32_LANES, self.width);
        let mut c = 0;
        if O == GROUP {
            while c + 2 * lanes < width {
                self.pass::<S, 3, O, RELU>(simd, r, c, o0, planes, at);
                c += 3 * lanes;
            }
        } else {
            while c + 2 * lanes <= width {
                self.pass::<S, 2, O, RELU>(simd, r, c, o0, planes, at);
                c += 2 * lanes;
            }
        }
        if c + lanes < width {
            self.pass::<S, 2, O, RELU>(simd, r, c, o0, planes, at);
        } else if c < width {
            self.pass::<S, 1, O, RELU>(simd, r, c, o0, planes, at);
        }
    }

    /// Output row `r`, pixels `[c, c + K lanes)` (those inside the window), of the group's
    /// channels `[o0, o0 + O)` into `planes[o][at + c..]`: K x O accumulators.
    #[inline(always)]
    /// `RELU` is a parameter of the kernel, not a test in it: a run-time test in the store cost
    /// the inference path about 40 % (the compiler laid out the whole pass differently).
    fn pass<S: Simd, const K: usize, const O: usize, const RELU: bool>(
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
            let base = self.input.origin + ch * self.input.plane + r * self.input.row + c;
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
                let v = if RELU { simd.max_f32s(v, zero) } else { v };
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
    let lanes = simd_lanes();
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
    run_rows(
        &input.view(),
        (rows, BLOCK_ROWS),
        width,
        weights,
        (y.as_mut_slice(), Layout::planes(rows * width, width)),
        dispatch,
    );
    Some(y)
}

/// Where the kernel stores its output: channel `o`'s row `r` at `o * plane + first + r * row`.
#[derive(Debug, Clone, Copy)]
struct Layout {
    plane: usize,
    first: usize,
    row: usize,
}

impl Layout {
    /// Plain planes of `plane` values, rows `row` apart.
    fn planes(plane: usize, row: usize) -> Self {
        Layout {
            plane,
            first: 0,
            row,
        }
    }
}

/// Where [`conv_frame`] puts its output.
pub enum Dest<'a> {
    /// Into the interior of the frame's channels from the given one on (the window as the
    /// frame's image: its side equals the frame's).
    Frame(&'a mut Frame, usize),
    /// A (window pixels x cout) column-major matrix, as [`conv_direct`] returns.
    Planes(&'a mut DMatrix<f32>),
}

/// [`conv_direct`] from a [`Frame`]'s channels `[first, first + cin)`, output pixels in rows and
/// columns `[a, b)` of its image (zero outside it), into `dest`. `None` (nothing written) if the
/// window, the weights and the destination do not fit together.
pub fn conv_frame(
    input: &Frame,
    first: usize,
    window: (usize, usize),
    weights: &DirectWeights,
    dest: Dest<'_>,
) -> Option<()> {
    let arch = pulp::Arch::new();
    conv_frame_with(input, first, window, weights, dest, &|rows| {
        arch.dispatch(rows)
    })
}

/// [`conv_frame`] with the kernel run by `dispatch` (tests run it on each instruction set).
fn conv_frame_with(
    input: &Frame,
    first: usize,
    (a, b): (usize, usize),
    weights: &DirectWeights,
    dest: Dest<'_>,
    dispatch: &(dyn Fn(Rows<'_, '_>) + Sync),
) -> Option<()> {
    let (cin, cout, side) = (weights.cin, weights.cout, b.checked_sub(a)?);
    if side == 0 || b > input.side || first + cin > input.channels {
        return None;
    }
    let fits = match &dest {
        Dest::Planes(y) => y.nrows() == side * side && y.ncols() == cout,
        Dest::Frame(f, at) => f.side == side && at + cout <= f.channels,
    };
    if !fits {
        return None;
    }
    if side < SPREAD_BELOW {
        // The window's nine shifted copies per channel, all its pixels in one row (as
        // [`spread`]), read off the frame, whose border holds the zeros outside the image.
        let pixels = side * side;
        let len = pixels.div_ceil(MAX_LANES) * MAX_LANES;
        let mut data = vec![0.0; cin * 9 * len];
        for ch in 0..cin {
            let src = input.view(first + ch, (a, a));
            for shift in 0..9 {
                let dst = &mut data[(ch * 9 + shift) * len..][..pixels];
                let at = src.origin + src.shifts[shift];
                for (r, dst) in dst.chunks_exact_mut(side).enumerate() {
                    dst.copy_from_slice(&src.data[at + r * src.row..][..side]);
                }
            }
        }
        let spread = Padded {
            data,
            plane: 9 * len,
            row: 0,
            shifts: std::array::from_fn(|s| s * len),
        };
        match dest {
            Dest::Planes(y) => {
                let out = (y.as_mut_slice(), Layout::planes(pixels, pixels));
                run_rows(&spread.view(), (1, 1), pixels, weights, out, dispatch);
            }
            Dest::Frame(f, at) => {
                let mut y = vec![0.0; cout * pixels];
                let out = (y.as_mut_slice(), Layout::planes(pixels, pixels));
                run_rows(&spread.view(), (1, 1), pixels, weights, out, dispatch);
                for (o, plane) in y.chunks_exact(pixels).enumerate() {
                    for (r, row) in plane.chunks_exact(side).enumerate() {
                        f.row_mut(at + o, r).copy_from_slice(row);
                    }
                }
            }
        }
        return Some(());
    }
    let view = input.view(first, (a, a));
    match dest {
        Dest::Planes(y) => {
            let out = (y.as_mut_slice(), Layout::planes(side * side, side));
            run_rows(&view, (side, BLOCK_ROWS), side, weights, out, dispatch);
        }
        Dest::Frame(f, at) => {
            let layout = Layout {
                plane: f.plane,
                first: f.stride + 1,
                row: f.stride,
            };
            let out = (&mut f.data[at * f.plane..(at + cout) * f.plane], layout);
            run_rows(&view, (side, BLOCK_ROWS), side, weights, out, dispatch);
        }
    }
    Some(())
}

/// The kernel over `rows` output rows of `width` pixels of `input` into `out` (`cout` planes
/// laid out as its [`Layout`] says), in tasks of `block` rows (in parallel when there are
/// several).
fn run_rows(
    input: &View<'_>,
    (rows, block): (usize, usize),
    width: usize,
    weights: &DirectWeights,
    (out, layout): (&mut [f32], Layout),
    dispatch: &(dyn Fn(Rows<'_, '_>) + Sync),
) {
    let cout = weights.cout;
    // Each task writes its rows of every channel's plane, in place: the planes cut at the same
    // row boundaries, then regrouped per task.
    let mut tasks: Vec<(usize, Vec<&mut [f32]>)> = (0..rows)
        .step_by(block)
        .map(|a| (a, Vec::with_capacity(cout)))
        .collect();
    for plane in out.chunks_exact_mut(layout.plane).take(cout) {
        let rows_of = &mut plane[layout.first..];
        for (task, part) in tasks.iter_mut().zip(rows_of.chunks_mut(block * layout.row)) {
            task.1.push(part);
        }
    }
    let run = |(a, out): &mut (usize, Vec<&mut [f32]>)| {
        dispatch(Rows {
            input,
            weights,
            width,
            out_row: layout.row,
            rows: (*a, (*a + block).min(rows)),
            out,
        })
    };
    if tasks.len() == 1 {
        tasks.iter_mut().for_each(run);
    } else {
        tasks.par_iter_mut().for_each(run);
    }
}

/// Output channels one pass of [`weight_grad_direct`] accumulates: with 32 vector registers,
/// 8 outputs x 3 column shifts = 24 accumulators beside the three shifted input vectors and the
/// output gradient's; with AVX2's 16, half of them.
const fn grad_outputs(lanes: usize) -> usize {
    if fits_full_group(lanes) { GROUP } else { HALF }
}

/// Pixels per row of a spread-out batch in [`conv_direct_batch`]: three vectors of AVX-512, six
/// of AVX2 (a channel's nine shifts of a row of 128 channels: 221 KB, within L2).
const SPREAD_ROW: usize = 48;

/// Images narrower than this are spread out together for the weight gradient (rows of one to
/// two vectors cost more per row than they compute).
const GRAD_SPREAD_BELOW: usize = 32;

/// Pixels of the images one pass of [`weight_grad_direct`] takes together (about 4 KiB per
/// plane: a channel and 8 gradient planes of that many pixels are 150 KiB).
const GRAD_PASS_PIXELS: usize = 4096;

/// The spread layout of [`spread`] for a whole batch: for each channel and shift, the shifted
/// pixels of every image in one row, image after image (`batch h w` pixels, zero-padded to whole
/// vectors), so that small images still fill the vectors and a pass runs over the whole batch.
fn spread_batch(images: &[f32], batch: usize, cin: usize, (h, w): (usize, usize)) -> Padded {
    let hw = h * w;
    let len = (batch * hw).div_ceil(MAX_LANES) * MAX_LANES;
    let mut data = vec![0.0; cin * 9 * len];
    for b in 0..batch {
        for ch in 0..cin {
            let src = &images[(b * cin + ch) * hw..][..hw];
            for shift in 0..9 {
                let dst = &mut data[(ch * 9 + shift) * len + b * hw..][..hw];
                spread_shift(src, (h, w), ((0, h), (0, w)), shift, dst);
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

/// The convolution of every image of a batch (`batch` images of `weights.cin()` planes of
/// `h x w`, image after image) with `weights`: `batch` images of `cout` planes, as
/// [`conv_direct`] gives them one at a time (bias, and ReLU unless the weights are
/// [`DirectWeights::linear`]). Images narrower than 16 pixels are spread out together
/// (`spread_batch`) and computed in one row of all their pixels. `None` if the shapes do not
/// fit.
pub fn conv_direct_batch(
    images: &[f32],
    batch: usize,
    (h, w): (usize, usize),
    weights: &DirectWeights,
) -> Option<Vec<f32>> {
    let (cin, cout, hw) = (weights.cin, weights.cout, h * w);
    if batch == 0 || hw == 0 || images.len() != batch * cin * hw {
        return None;
    }
    if w >= SPREAD_BELOW {
        // Each image's planes straight into the batch's output.
        let arch = pulp::Arch::new();
        let dispatch = |rows: Rows<'_, '_>| arch.dispatch(rows);
        let mut out = vec![0.0; batch * cout * hw];
        images
            .par_chunks_exact(cin * hw)
            .zip(out.par_chunks_exact_mut(cout * hw))
            .for_each(|(image, y)| {
                let input = pad(image, cin, (h, w), (0, h), (0, w));
                let out = (y, Layout::planes(h * w, w));
                run_rows(&input.view(), (h, BLOCK_ROWS), w, weights, out, &dispatch);
            });
        return Some(out);
    }
    // The batch's pixels in rows of SPREAD_ROW, one task per row: every output group reuses a
    // row's inputs while they are in cache.
    let mut input = spread_batch(images, batch, cin, (h, w));
    let len = input.plane / 9;
    let rows = len.div_ceil(SPREAD_ROW);
    let padded = rows * SPREAD_ROW;
    if padded != len {
        let mut data = vec![0.0; cin * 9 * padded];
        for (dst, src) in data
            .chunks_exact_mut(padded)
            .zip(input.data.chunks_exact(len))
        {
            dst[..len].copy_from_slice(src);
        }
        input = Padded {
            data,
            plane: 9 * padded,
            row: SPREAD_ROW,
            shifts: std::array::from_fn(|s| s * padded),
        };
    } else {
        input.row = SPREAD_ROW;
    }
    let arch = pulp::Arch::new();
    let mut planes = vec![0.0; cout * padded];
    let out = (planes.as_mut_slice(), Layout::planes(padded, SPREAD_ROW));
    run_rows(&input.view(), (rows, 1), SPREAD_ROW, weights, out, &|r| {
        arch.dispatch(r)
    });
    // (cout, batch pixels) -> (batch, cout, pixels)
    let mut y = Vec::with_capacity(batch * cout * hw);
    for b in 0..batch {
        for o in 0..cout {
            y.extend_from_slice(&planes[o * padded + b * hw..][..hw]);
        }
    }
    Some(y)
}

/// The weight gradient of a 3x3 convolution (padding 1) over a batch: for output channel `o`,
/// input channel `ch` and shift `(dr, dc)`, `Σ_b Σ_p g[b][o][p] x[b][ch][p + (dr - 1, dc - 1)]`
/// over every image's pixels, added to `grad[((o * cin + ch) * 3 + dr) * 3 + dc]` (candle's
/// (cout, cin, 3, 3) layout). `images` holds `batch` inputs of `cin` planes of `h x w`, `g` the
/// output gradients (`cout` planes each). Each pass takes one input channel, one row shift and a
/// group of output channels and runs over every pixel of the batch a vector at a time: images
/// of 32 pixels or more padded one by one, smaller ones spread out together (`spread_batch`). The same sums as the im2col product ([`super::conv`]) up to their order.
/// `None` (nothing added) unless `cout` is a multiple of 8 and the shapes fit.
pub fn weight_grad_direct(
    images: &[f32],
    batch: usize,
    cin: usize,
    (h, w): (usize, usize),
    g: &[f32],
    cout: usize,
    grad: &mut [f32],
) -> Option<()> {
    let hw = h * w;
    if cout == 0
        || !cout.is_multiple_of(GROUP)
        || batch == 0
        || hw == 0
        || images.len() != batch * cin * hw
        || g.len() != batch * cout * hw
        || grad.len() != 9 * cin * cout
    {
        return None;
    }
    let arch = pulp::Arch::new();
    if w >= GRAD_SPREAD_BELOW && w.is_multiple_of(simd_lanes()) {
        // Images a pass takes together: enough pixels to outweigh the pass's reductions, few
        // enough that the pass's reads (a channel and a group's gradients) stay in L2.
        let together = (GRAD_PASS_PIXELS / hw).clamp(1, batch);
        let images: Vec<&[f32]> = images.chunks_exact(cin * hw).collect();
        let grads: Vec<&[f32]> = g.chunks_exact(cout * hw).collect();
        // Groups in parallel, each into its own sums, added in the groups' order.
        let parts: Vec<Vec<f32>> = images
            .par_chunks(together)
            .zip(grads.par_chunks(together))
            .map(|(images, grads)| {
                let inputs: Vec<Padded> = images
                    .iter()
                    .map(|image| pad(image, cin, (h, w), (0, h), (0, w)))
                    .collect();
                let mut part = vec![0.0; grad.len()];
                arch.dispatch(WeightGrad {
                    inputs: &inputs,
                    grads,
                    g_plane: hw,
                    rows: h,
                    width: w,
                    cin,
                    cout,
                    grad: &mut part,
                });
                part
            })
            .collect();
        for part in parts {
            grad.iter_mut().zip(part).for_each(|(g, p)| *g += p);
        }
    } else {
        // One row of all the batch's pixels per channel: the gradient regrouped the same way,
        // (cout, batch pixels), zero past them.
        let input = spread_batch(images, batch, cin, (h, w));
        let len = input.plane / 9;
        let mut gathered = vec![0.0; cout * len];
        for b in 0..batch {
            for o in 0..cout {
                gathered[o * len + b * hw..][..hw].copy_from_slice(&g[(b * cout + o) * hw..][..hw]);
            }
        }
        arch.dispatch(WeightGrad {
            inputs: std::slice::from_ref(&input),
            grads: &[&gathered],
            g_plane: len,
            rows: 1,
            width: len,
            cin,
            cout,
            grad,
        });
    }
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

/// The weight gradient's passes over images laid out as the forward kernel reads them
/// ([`Padded`]: pixel `c` of row `r` with shift `s` at `ch * plane + r * row + shifts[s] + c`),
/// each with its output gradient (`cout` planes of `g_plane` values, row `r` at `r * width`).
/// `width` is a whole number of vectors.
struct WeightGrad<'a> {
    inputs: &'a [Padded],
    grads: &'a [&'a [f32]],
    g_plane: usize,
    rows: usize,
    width: usize,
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
            inputs,
            grads,
            g_plane,
            rows,
            width,
            cin,
            cout,
            grad,
        } = self;
        let lanes = S::F32_LANES;
        let zero = simd.splat_f32s(0.0);
        for o0 in (0..cout).step_by(O) {
            for ch in 0..cin {
                for dr in 0..3 {
                    let mut acc = [[zero; 3]; O];
                    for (input, g) in inputs.iter().zip(grads) {
                        let shifts = &input.shifts[3 * dr..3 * dr + 3];
                        for r in 0..rows {
                            // The row's vectors, each stream as a slice of whole vectors, read
                            // by index.
                            let xrow = ch * input.plane + r * input.row;
                            let x: [&[S::f32s]; 3] = std::array::from_fn(|dc| {
                                let at = xrow + shifts[dc];
                                S::as_simd_f32s(&input.data[at..at + width]).0
                            });
                            let gs: [&[S::f32s]; O] = std::array::from_fn(|o| {
                                let at = (o0 + o) * g_plane + r * width;
                                S::as_simd_f32s(&g[at..at + width]).0
                            });
                            for k in 0..width / lanes {
                                let xk = [x[0][k], x[1][k], x[2][k]];
                                for (acc, go) in acc.iter_mut().zip(&gs) {
                                    let gv = go[k];
                                    for dc in 0..3 {
                                        acc[dc] = simd.mul_add_f32s(gv, xk[dc], acc[dc]);
                                    }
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

    /// `cin` random planes of `side x side`, and a layer's random (9 cin x cout) weights and bias.
    fn random_layer(
        rng: &mut asv_core::rng::SimRng,
        side: usize,
        cin: usize,
        cout: usize,
    ) -> (Vec<f32>, DMatrix<f32>, Vec<f32>) {
        let planes = (0..side * side * cin)
            .map(|_| rng.uniform() as f32 - 0.5)
            .collect();
        let weights = DMatrix::from_fn(9 * cin, cout, |_, _| rng.uniform() as f32 - 0.5);
        let bias = (0..cout).map(|_| rng.uniform() as f32 - 0.5).collect();
        (planes, weights, bias)
    }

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
            let (planes, weights, bias) = random_layer(&mut rng, side, cin, cout);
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

    /// The kernel on every instruction set this machine has, by name.
    type Dispatch = Box<dyn Fn(Rows<'_, '_>) + Sync>;

    fn instruction_sets() -> Vec<(&'static str, Dispatch)> {
        let scalar: Dispatch = Box::new(|rows: Rows<'_, '_>| rows.with_simd(pulp::Scalar::new()));
        let mut sets = vec![("scalar", scalar)];
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(v3) = pulp::x86::V3::try_new() {
                let v3: Dispatch = Box::new(move |rows: Rows<'_, '_>| rows.with_simd(v3));
                sets.push(("x86-v3", v3));
            }
            if let Some(v4) = pulp::x86::V4::try_new() {
                let v4: Dispatch = Box::new(move |rows: Rows<'_, '_>| rows.with_simd(v4));
                sets.push(("x86-v4", v4));
            }
        }
        sets
    }

    #[test]
    fn a_frame_is_convolved_as_its_planes_are_to_the_bit() {
        let mut rng = asv_core::rng::SimRng::new(5);
        // (side, cin, cout, window offset, window size): several tasks of rows, windows inside
        // the image and touching its border, widths that are and are not whole vectors, and
        // small windows (spread out).
        let cases = [
            (40, 3, 16, 0, 40),
            (37, 8, 8, 3, 30),
            (34, 5, 24, 1, 33),
            (20, 2, 8, 0, 20),
            (8, 64, 16, 0, 8),
            (6, 20, 8, 1, 4),
            (4, 9, 32, 0, 4),
        ];
        for (side, cin, cout, o, s) in cases {
            let (planes, weights, bias) = random_layer(&mut rng, side, cin, cout);
            let dw = DirectWeights::new(&weights, &bias).unwrap();
            let window = ((o, o + s), (o, o + s));
            // Two channels of another layer before the input's, as in a concatenation.
            let mut input = Frame::zeros(cin + 2, side);
            for ch in 0..cin {
                for r in 0..side {
                    input
                        .row_mut(ch + 2, r)
                        .copy_from_slice(&planes[(ch * side + r) * side..][..side]);
                }
            }
            for (isa, dispatch) in instruction_sets() {
                let want = conv_with(&planes, (side, side), window, &dw, &*dispatch).unwrap();
                let at = format!("{isa}: side {side} window {window:?}");
                let mut planes_out = DMatrix::zeros(s * s, cout);
                let dest = Dest::Planes(&mut planes_out);
                conv_frame_with(&input, 2, (o, o + s), &dw, dest, &*dispatch).unwrap();
                assert_eq!(planes_out, want, "{at}, into planes");
                // Into the channels after the first three of a frame of the window's side: the
                // other channels, the border and the rows' padding stay zero.
                let mut out = Frame::zeros(cout + 4, s);
                let dest = Dest::Frame(&mut out, 3);
                conv_frame_with(&input, 2, (o, o + s), &dw, dest, &*dispatch).unwrap();
                let mut expected = Frame::zeros(cout + 4, s);
                for (k, plane) in want.column_iter().enumerate() {
                    for r in 0..s {
                        expected
                            .row_mut(3 + k, r)
                            .copy_from_slice(&plane.as_slice()[r * s..][..s]);
                    }
                }
                assert_eq!(out.data, expected.data, "{at}, into a frame");
            }
        }
        // What does not fit is refused, with nothing written.
        let dw = DirectWeights::new(&DMatrix::from_element(9 * 2, 8, 1.0), &[0.0; 8]).unwrap();
        let input = Frame::zeros(2, 20);
        let mut out = Frame::zeros(8, 20);
        assert!(conv_frame(&input, 1, (0, 20), &dw, Dest::Frame(&mut out, 0)).is_none());
        assert!(conv_frame(&input, 0, (0, 21), &dw, Dest::Frame(&mut out, 0)).is_none());
        assert!(conv_frame(&input, 0, (0, 19), &dw, Dest::Frame(&mut out, 0)).is_none());
        assert!(conv_frame(&input, 0, (0, 20), &dw, Dest::Frame(&mut out, 1)).is_none());
        assert!(out.data.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn every_instruction_set_gives_the_same_values() {
        let mut rng = asv_core::rng::SimRng::new(11);
        let (side, cin, cout) = (21, 3, 16);
        let (planes, weights, bias) = random_layer(&mut rng, side, cin, cout);
        let dw = DirectWeights::new(&weights, &bias).unwrap();
        // A wide window (rows of vectors, the last one partly), one of exactly two AVX2 vectors
        // (and one AVX-512 vector), and a narrow one (its pixels spread in one row).
        for window in [((0, 21), (0, 21)), ((0, 21), (2, 18)), ((2, 9), (3, 10))] {
            let want = conv_window(&planes, cin, (side, side), window, &weights, Some(&bias));
            for (isa, dispatch) in instruction_sets() {
                let y = conv_with(&planes, (side, side), window, &dw, &*dispatch).unwrap();
                assert!((&y - &want).abs().max() < 1e-5, "{isa}: window {window:?}");
            }
        }
    }

    #[test]
    fn the_weight_gradient_is_the_im2col_product() {
        let mut rng = asv_core::rng::SimRng::new(13);
        // (batch, side, cin, cout): rows of one, two and eight 16-lane vectors, and small images
        // spread out together (a batch whose pixels do not fill the last vector too).
        for (batch, side, cin, cout) in [
            (2, 16, 3, 8),
            (1, 32, 8, 16),
            (1, 128, 2, 8),
            (3, 8, 5, 16),
            (3, 3, 2, 8),
        ] {
            let planes: Vec<f32> = (0..batch * side * side * cin)
                .map(|_| rng.uniform() as f32 - 0.5)
                .collect();
            let g: Vec<f32> = (0..batch * side * side * cout)
                .map(|_| rng.uniform() as f32 - 0.5)
                .collect();
            let (image, out) = (cin * side * side, cout * side * side);
            let want = (0..batch)
                .map(|b| {
                    super::super::conv::weight_grad_planes(
                        &planes[b * image..(b + 1) * image],
                        cin,
                        (side, side),
                        &g[b * out..(b + 1) * out],
                        cout,
                    )
                })
                .fold(DMatrix::zeros(9 * cin, cout), |a, m| a + m);
            let mut got = vec![1.0; 9 * cin * cout];
            weight_grad_direct(&planes, batch, cin, (side, side), &g, cout, &mut got).unwrap();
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
        // Output channels not a multiple of 8, or a batch the buffers do not hold: refused.
        for (batch, cout) in [(1, 6), (2, 8)] {
            let mut grad = vec![0.0; 9 * 2 * cout];
            let (x, g) = (vec![0.0; 2 * 256], vec![0.0; cout * 256]);
            let refused = weight_grad_direct(&x, batch, 2, (16, 16), &g, cout, &mut grad);
            assert!(refused.is_none(), "batch {batch}, {cout} outputs");
        }
    }

    #[test]
    fn a_batch_is_convolved_as_its_images_are() {
        let mut rng = asv_core::rng::SimRng::new(17);
        for (batch, side, cin, cout) in [(3, 16, 4, 8), (3, 8, 5, 16), (2, 4, 16, 8), (1, 3, 2, 8)]
        {
            let images: Vec<f32> = (0..batch * side * side * cin)
                .map(|_| rng.uniform() as f32 - 0.5)
                .collect();
            let weights = DMatrix::from_fn(9 * cin, cout, |_, _| rng.uniform() as f32 - 0.5);
            let bias: Vec<f32> = (0..cout).map(|_| rng.uniform() as f32 - 0.5).collect();
            for dw in [
                DirectWeights::new(&weights, &bias).unwrap(),
                DirectWeights::linear(&weights, &bias).unwrap(),
            ] {
                let got = conv_direct_batch(&images, batch, (side, side), &dw).unwrap();
                let image = cin * side * side;
                for b in 0..batch {
                    let mut want = conv_window(
                        &images[b * image..(b + 1) * image],
                        cin,
                        (side, side),
                        ((0, side), (0, side)),
                        &weights,
                        None,
                    );
                    for (mut column, &bo) in want.column_iter_mut().zip(&bias) {
                        column.apply(|v| *v = if dw.relu { (*v + bo).max(0.0) } else { *v + bo });
                    }
                    let out = &got[b * cout * side * side..(b + 1) * cout * side * side];
                    let err = want
                        .iter()
                        .zip(out)
                        .fold(0f32, |m, (p, q)| m.max((p - q).abs()));
                    assert!(
                        err < 1e-5,
                        "batch {batch} side {side} relu {}: {err}",
                        dw.relu
                    );
                }
            }
        }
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
