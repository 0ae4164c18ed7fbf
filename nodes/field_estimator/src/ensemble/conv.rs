//! The 3x3 convolution (padding 1, stride 1) of the U-Net on channel planes as im2col products:
//! the training path's (candle custom ops with their backward pass, [`conv3x3_op`]) and the
//! inference path's ([`super::fast`]) for layers that [`super::direct`] does not take.
//!
//! An image is `cin` contiguous planes of `h x w` pixels, i.e. a column-major (pixels x cin)
//! matrix. The convolution runs in chunks of image rows: per chunk, the im2col matrix (chunk
//! pixels x 9 cin, column `(shift, channel)` = the channel's plane shifted by `(dr - 1, dc - 1)`,
//! zero outside the image; shift = 3 dr + dc) is built by copying row runs and is small enough to
//! stay in a core's cache, then multiplied by the (9 cin x cout) weights. The products go through
//! nalgebra to `matrixmultiply`'s packed kernels (AVX-512 where the CPU has it, a default
//! feature of matrixmultiply 0.3.11); chunks and images run in parallel (rayon).
//!
//! Backward: the input gradient is the same convolution of the output gradient with the weights'
//! channels swapped and the kernel turned by 180 degrees; the weight gradient is the im2col
//! matrix, transposed, times the output gradient, summed over chunks and images.

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, CustomOp2, DType, Error, Layout, Result, Shape, Tensor};
use nalgebra::{DMatrix, DMatrixView, RealField};
use rayon::prelude::*;

/// The element types the ops run on: f32 (training, inference) and f64 (gradient checks).
pub trait Element: RealField + Copy + Send + Sync {
    fn values(s: &CpuStorage) -> Option<&[Self]>;
    fn storage(v: Vec<Self>) -> CpuStorage;
}

impl Element for f32 {
    fn values(s: &CpuStorage) -> Option<&[f32]> {
        match s {
            CpuStorage::F32(v) => Some(v),
            _ => None,
        }
    }
    fn storage(v: Vec<f32>) -> CpuStorage {
        CpuStorage::F32(v)
    }
}

impl Element for f64 {
    fn values(s: &CpuStorage) -> Option<&[f64]> {
        match s {
            CpuStorage::F64(v) => Some(v),
            _ => None,
        }
    }
    fn storage(v: Vec<f64>) -> CpuStorage {
        CpuStorage::F64(v)
    }
}

/// The most values of one chunk's im2col matrix (1 MiB of f32: it and its packed copy stay in a
/// core's L2 cache).
const CHUNK_VALUES: usize = 1 << 18;

/// The chunks `[a, b)` of the output rows `[r0, r1)` of a window `width` pixels wide over `cin`
/// channels.
fn chunks((r0, r1): (usize, usize), width: usize, cin: usize) -> Vec<(usize, usize)> {
    let per_chunk = (CHUNK_VALUES / (width * 9 * cin).max(1)).clamp(1, (r1 - r0).max(1));
    (r0..r1)
        .step_by(per_chunk)
        .map(|a| (a, (a + per_chunk).min(r1)))
        .collect()
}

/// The im2col matrix of the output pixels in rows `[r0, r1)` and columns `[c0, c1)` of an
/// `h x w` image: column-major ((r1 - r0)(c1 - c0) x 9 cin), pixels row-major in the window.
fn im2col<T: Element>(
    planes: &[T],
    cin: usize,
    (h, w): (usize, usize),
    (r0, r1): (usize, usize),
    (c0, c1): (usize, usize),
) -> Vec<T> {
    let pixels = h * w;
    let width = c1 - c0;
    // Written in order, every value once (zeros only where the shift leaves the image): no
    // zero-filled buffer first, which cost as much as the copies.
    let mut cols = Vec::with_capacity((r1 - r0) * width * 9 * cin);
    let zeros = |cols: &mut Vec<T>, n: usize| cols.extend(std::iter::repeat_n(T::zero(), n));
    for shift in 0..9 {
        let (dr, dc) = (shift / 3, shift % 3);
        // Output column c reads input column c + dc - 1, inside the image for c in [lo, hi).
        let lo = if dc == 0 { c0.max(1) } else { c0 };
        let hi = c1.min(w + 1 - dc);
        for ch in 0..cin {
            let plane = &planes[ch * pixels..(ch + 1) * pixels];
            for r in r0..r1 {
                match (r + dr).checked_sub(1).filter(|&s| s < h) {
                    Some(src_r) if hi > lo => {
                        let src = src_r * w + lo + dc - 1;
                        zeros(&mut cols, lo - c0);
                        cols.extend_from_slice(&plane[src..src + (hi - lo)]);
                        zeros(&mut cols, c1 - hi);
                    }
                    _ => zeros(&mut cols, width),
                }
            }
        }
    }
    cols
}

/// The convolution of one image (`cin` planes of `h x w`) with `weights` (9 cin x cout, row
/// `shift * cin + channel`): `cout` planes, as a column-major (pixels x cout) matrix.
pub fn conv_planes<T: Element>(
    planes: &[T],
    cin: usize,
    hw: (usize, usize),
    weights: &DMatrix<T>,
) -> DMatrix<T> {
    conv_window(planes, cin, hw, ((0, hw.0), (0, hw.1)), weights, None)
}

/// As [`conv_planes`], for the output pixels in rows `[r0, r1)` and columns `[c0, c1)` only (the
/// image still zero-padded at its own border): ((r1 - r0)(c1 - c0) x cout), pixels row-major in
/// the window. The window must lie inside the image. With `bias_relu`, each output channel `o`
/// gets `max(0, y + bias_relu[o])`, applied to each chunk while it is still in cache.
pub fn conv_window<T: Element>(
    planes: &[T],
    cin: usize,
    hw: (usize, usize),
    (rows, cols): ((usize, usize), (usize, usize)),
    weights: &DMatrix<T>,
    bias_relu: Option<&[T]>,
) -> DMatrix<T> {
    let width = cols.1 - cols.0;
    let cout = weights.ncols();
    let mut parts: Vec<DMatrix<T>> = chunks(rows, width, cin)
        .par_iter()
        .map(|&chunk| {
            let data = im2col(planes, cin, hw, chunk, cols);
            let len = (chunk.1 - chunk.0) * width;
            let data = DMatrixView::from_slice(&data, len, 9 * cin);
            let mut y = DMatrix::zeros(len, cout);
            y.gemm(T::one(), &data, weights, T::zero());
            if let Some(bias) = bias_relu {
                for (mut column, &b) in y.column_iter_mut().zip(bias) {
                    column.apply(|v| *v = (*v + b).max(T::zero()));
                }
            }
            y
        })
        .collect();
    if parts.len() == 1
        && let Some(y) = parts.pop()
    {
        return y;
    }
    let mut y = DMatrix::zeros((rows.1 - rows.0) * width, cout);
    for (o, mut column) in y.column_iter_mut().enumerate() {
        let mut at = 0;
        for part in &parts {
            let src = part.column(o);
            column.rows_mut(at, src.len()).copy_from(&src);
            at += src.len();
        }
    }
    y
}

/// Σ over the chunks of one image of im2colᵀ x the output gradient: (9 cin x cout).
pub(super) fn weight_grad_planes<T: Element>(
    planes: &[T],
    cin: usize,
    hw: (usize, usize),
    grad: &[T],
    cout: usize,
) -> DMatrix<T> {
    let (h, w) = hw;
    chunks((0, h), w, cin)
        .par_iter()
        .map(|&rows| {
            let data = im2col(planes, cin, hw, rows, (0, w));
            let len = (rows.1 - rows.0) * w;
            let cols = DMatrixView::from_slice(&data, len, 9 * cin);
            // The chunk's rows of every output-gradient plane, as a strided view (no copy).
            let g = DMatrixView::from_slice_with_strides(&grad[rows.0 * w..], len, cout, 1, h * w);
            if len > 5 && cout > 5 && 9 * cin > 5 {
                // Through matrixmultiply, with the im2col matrix transposed as a view.
                let cols_t = DMatrixView::from_slice_with_strides(&data, 9 * cin, len, len, 1);
                let mut gw = DMatrix::zeros(9 * cin, cout);
                gw.gemm(T::one(), &cols_t, &g, T::zero());
                gw
            } else {
                // nalgebra 0.33.3 multiplies matrices with a side of 5 or less by its own loop,
                // which misreads columns whose rows are not contiguous (as in the view above).
                cols.tr_mul(&g)
            }
        })
        .reduce(|| DMatrix::zeros(9 * cin, cout), |a, b| a + b)
}

/// Candle's (cout, cin, 3, 3) weights as the (9 cin x cout) matrix, row `shift * cin + channel`.
pub fn weight_matrix<T: Element>(w: &[T], cout: usize, cin: usize) -> DMatrix<T> {
    DMatrix::from_fn(9 * cin, cout, |row, o| {
        let (shift, ch) = (row / cin, row % cin);
        w[((o * cin + ch) * 3 + shift / 3) * 3 + shift % 3]
    })
}

/// The values of a contiguous tensor's storage, for the custom op `op` (errors name both).
pub(super) fn storage_values<'a, T: Element>(
    s: &'a CpuStorage,
    l: &Layout,
    op: &str,
    what: &str,
) -> Result<&'a [T]> {
    let v = T::values(s).ok_or_else(|| {
        Error::Msg(format!(
            "{op}: the {what} is {:?}, unlike the other operands",
            s.dtype()
        ))
    })?;
    let (start, end) = l
        .contiguous_offsets()
        .ok_or_else(|| Error::Msg(format!("{op}: the {what} must be contiguous")))?;
    Ok(&v[start..end])
}

fn values<'a, T: Element>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [T]> {
    storage_values(s, l, "conv3x3", what)
}

/// [B, C, H, W] of the input and O of the weights, checked against each other.
fn dims(x: &Layout, w: &Layout) -> Result<[usize; 5]> {
    let (b, c, h, wd) = x.shape().dims4()?;
    let (o, wc, kh, kw) = w.shape().dims4()?;
    if wc != c || kh != 3 || kw != 3 {
        return Err(Error::Msg(format!(
            "conv3x3: weights {:?} do not fit an input of {c} channels",
            w.shape().dims()
        )));
    }
    Ok([b, c, h, wd, o])
}

/// The error of the custom op `op` for an element type it does not run on.
pub(super) fn unsupported(op: &str, dtype: DType) -> Error {
    Error::Msg(format!("{op}: f32 or f64 only, not {dtype:?}"))
}

/// Runs `f::<T>(args)` for the element type of the storage `s`, or fails as `op`.
macro_rules! by_dtype {
    ($op:expr, $s:expr, $f:ident ( $($arg:expr),* )) => {
        match $s.dtype() {
            candle_core::DType::F32 => $f::<f32>($($arg),*),
            candle_core::DType::F64 => $f::<f64>($($arg),*),
            other => Err($crate::ensemble::conv::unsupported($op, other)),
        }
    };
}
pub(super) use by_dtype;

/// The forward pass over a batch of images, in parallel.
fn conv_images<T: Element>(
    xs: &CpuStorage,
    xl: &Layout,
    ws: &CpuStorage,
    wl: &Layout,
) -> Result<(CpuStorage, Shape)> {
    let [b, c, h, w, o] = dims(xl, wl)?;
    let (x, wv) = (
        values::<T>(xs, xl, "input")?,
        values::<T>(ws, wl, "weights")?,
    );
    let y = conv_batch(x, b, c, (h, w), &weight_matrix(wv, o, c));
    Ok((T::storage(y), Shape::from((b, o, h, w))))
}

/// The convolution of each of `batch` images (`cin` planes of `h x w`, image after image) with
/// `weights` (9 cin x cout): `batch` images of `cout` planes, images in parallel.
pub fn conv_batch<T: Element>(
    x: &[T],
    batch: usize,
    cin: usize,
    hw: (usize, usize),
    weights: &DMatrix<T>,
) -> Vec<T> {
    let image = cin * hw.0 * hw.1;
    let outputs: Vec<DMatrix<T>> = (0..batch)
        .into_par_iter()
        .map(|i| conv_planes(&x[i * image..(i + 1) * image], cin, hw, weights))
        .collect();
    let mut y = Vec::with_capacity(batch * weights.ncols() * hw.0 * hw.1);
    for out in &outputs {
        y.extend_from_slice(out.as_slice());
    }
    y
}

/// The forward op: input (B, C, H, W), weights (O, C, 3, 3) -> (B, O, H, W).
struct Conv3x3;

impl CustomOp2 for Conv3x3 {
    fn name(&self) -> &'static str {
        "conv3x3"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        ws: &CpuStorage,
        wl: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        by_dtype!("conv3x3", xs, conv_images(xs, xl, ws, wl))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        // Channels swapped, kernel turned by 180 degrees: (C, O, 3, 3).
        let flip = Tensor::new(&[2u32, 1, 0], w.device())?;
        let turned = w
            .permute((1, 0, 2, 3))?
            .contiguous()?
            .index_select(&flip, 2)?
            .index_select(&flip, 3)?
            .contiguous()?;
        let grad_x = grad.apply_op2_no_bwd(&turned, &Conv3x3)?;
        let grad_w = x.apply_op2_no_bwd(&grad, &WeightGrad { cout: w.dim(0)? })?;
        Ok((Some(grad_x), Some(grad_w)))
    }
}

/// The weight gradient: input (B, C, H, W), output gradient (B, O, H, W) -> (O, C, 3, 3).
struct WeightGrad {
    cout: usize,
}

impl CustomOp2 for WeightGrad {
    fn name(&self) -> &'static str {
        "conv3x3-weight-grad"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        gs: &CpuStorage,
        gl: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        by_dtype!("conv3x3", xs, weight_grad_images(self.cout, xs, xl, gs, gl))
    }
}

/// The weight gradient over a batch of images, in parallel.
fn weight_grad_images<T: Element>(
    o: usize,
    xs: &CpuStorage,
    xl: &Layout,
    gs: &CpuStorage,
    gl: &Layout,
) -> Result<(CpuStorage, Shape)> {
    let (b, c, h, w) = xl.shape().dims4()?;
    if gl.shape().dims4()? != (b, o, h, w) {
        return Err(Error::Msg(format!(
            "conv3x3: output gradient {:?} for an input {:?} and {o} outputs",
            gl.shape().dims(),
            xl.shape().dims()
        )));
    }
    let x = values::<T>(xs, xl, "input")?;
    let g = values::<T>(gs, gl, "output gradient")?;
    let grad = weight_grad_batch(x, b, c, (h, w), g, o);
    Ok((T::storage(grad), Shape::from((o, c, 3, 3))))
}

/// The weight gradient over `batch` images (inputs of `cin` planes of `h x w`, output gradients
/// of `cout` planes, image after image), in candle's (cout, cin, 3, 3) layout: Σ over the images
/// of im2colᵀ x the output gradient, images in parallel.
pub fn weight_grad_batch<T: Element>(
    x: &[T],
    batch: usize,
    cin: usize,
    (h, w): (usize, usize),
    g: &[T],
    cout: usize,
) -> Vec<T> {
    let (image, out) = (cin * h * w, cout * h * w);
    let gw = (0..batch)
        .into_par_iter()
        .map(|i| {
            weight_grad_planes(
                &x[i * image..(i + 1) * image],
                cin,
                (h, w),
                &g[i * out..(i + 1) * out],
                cout,
            )
        })
        .reduce(|| DMatrix::zeros(9 * cin, cout), |a, b| a + b);
    let mut grad = vec![T::zero(); cout * cin * 9];
    for o in 0..cout {
        for ch in 0..cin {
            for shift in 0..9 {
                grad[(o * cin + ch) * 9 + shift] = gw[(shift * cin + ch, o)];
            }
        }
    }
    grad
}

/// The 3x3 convolution (padding 1, stride 1, no bias) of `x` (B, C, H, W) with `weight`
/// (O, C, 3, 3), differentiable in both (f32 or f64, both the same, on the CPU).
pub fn conv3x3_op(x: &Tensor, weight: &Tensor) -> Result<Tensor> {
    if x.dtype() != weight.dtype() {
        return Err(Error::Msg(format!(
            "conv3x3: input {:?} and weights {:?} differ in type",
            x.dtype(),
            weight.dtype()
        )));
    }
    x.contiguous()?.apply_op2(&weight.contiguous()?, Conv3x3)
}
