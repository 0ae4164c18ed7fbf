//! From particle counts to a ground-truth field: Gaussian filter, land zeroed, min-max to [0, 1].

use crate::field::{Field, LandMask};

/// Smooths `counts` (row-major, the mask's size) with a Gaussian of `sigma_cells`, zeroes land and
/// rescales to [0, 1]. A field with no oil left stays all zeros.
pub fn rasterise(counts: &[f32], land: &LandMask, sigma_cells: f64) -> Field {
    let n = land.size;
    let mut data = gaussian_filter(counts, n, sigma_cells);
    for (v, &water) in data.iter_mut().zip(&land.water) {
        if !water {
            *v = 0.0;
        }
    }
    let (lo, hi) = data
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if hi > lo {
        let scale = 1.0 / (hi - lo);
        data.iter_mut()
            .for_each(|v| *v = ((*v - lo) * scale).clamp(0.0, 1.0));
    } else {
        data.iter_mut().for_each(|v| *v = 0.0);
    }
    Field { size: n, data }
}

/// Separable Gaussian filter of an `n x n` row-major image, truncated at 4 sigma, edges reflected
/// (`d c b a | a b c d`), as scipy.ndimage.gaussian_filter does by default.
pub fn gaussian_filter(image: &[f32], n: usize, sigma: f64) -> Vec<f32> {
    let kernel = gaussian_kernel(sigma);
    let radius = kernel.len() / 2;
    if radius == 0 {
        return image.to_vec();
    }
    let reflect = |i: isize| -> usize {
        let period = 2 * n as isize;
        let m = i.rem_euclid(period);
        (if m < n as isize { m } else { period - 1 - m }) as usize
    };
    // Each line (a row, then a column of the rows' result) copied once with its reflected
    // margins, so every tap reads straight along it; the sums' order is the taps' order.
    let source: Vec<usize> = (0..n + 2 * radius)
        .map(|i| reflect(i as isize - radius as isize))
        .collect();
    let mut padded = vec![0.0f64; n + 2 * radius];
    let mut filter_line = |line: &mut dyn FnMut(usize) -> f32, out: &mut dyn FnMut(usize, f32)| {
        for (p, &i) in padded.iter_mut().zip(&source) {
            *p = f64::from(line(i));
        }
        for (c, window) in padded.windows(kernel.len()).enumerate() {
            let mut acc = 0.0f64;
            for (w, v) in kernel.iter().zip(window) {
                acc += w * v;
            }
            out(c, acc as f32);
        }
    };
    let mut rows = vec![0.0f32; n * n];
    for r in 0..n {
        let (line, row) = (&image[r * n..(r + 1) * n], &mut rows[r * n..(r + 1) * n]);
        filter_line(&mut |i| line[i], &mut |c, v| row[c] = v);
    }
    let mut out = vec![0.0f32; n * n];
    for c in 0..n {
        filter_line(&mut |i| rows[i * n + c], &mut |r, v| out[r * n + c] = v);
    }
    out
}

/// Normalised Gaussian weights of radius `round(4 sigma)`.
fn gaussian_kernel(sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let radius = (4.0 * sigma + 0.5) as usize;
    let mut w: Vec<f64> = (0..=2 * radius)
        .map(|i| {
            let x = i as f64 - radius as f64;
            libm::exp(-0.5 * x * x / (sigma * sigma))
        })
        .collect();
    let sum: f64 = w.iter().sum();
    w.iter_mut().for_each(|v| *v /= sum);
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_preserves_mass_away_from_edges_and_spreads_by_sigma() {
        let n = 41;
        let mut img = vec![0.0f32; n * n];
        img[20 * n + 20] = 1.0;
        let out = gaussian_filter(&img, n, 1.5);
        let mass: f32 = out.iter().sum();
        assert!((mass - 1.0).abs() < 1e-5);
        // Second moment along a row of the separable kernel: sigma^2 (truncation costs < 0.1 %).
        let var: f64 = (0..n)
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .map(|(r, c)| f64::from(out[r * n + c]) * (c as f64 - 20.0).powi(2))
            .sum();
        assert!((var - 2.25).abs() < 0.01, "{var}");
    }

    #[test]
    fn reflect_mode_keeps_mass_at_the_edge() {
        let n = 10;
        let mut img = vec![0.0f32; n * n];
        img[0] = 1.0;
        let mass: f32 = gaussian_filter(&img, n, 1.5).iter().sum();
        assert!((mass - 1.0).abs() < 1e-5);
    }

    #[test]
    fn rasterised_field_is_in_unit_range_and_zero_on_land() {
        let n = 20;
        let mut land = LandMask {
            size: n,
            water: vec![true; n * n],
        };
        land.water[..n].iter_mut().for_each(|w| *w = false);
        let mut counts = vec![0.0f32; n * n];
        counts[3 * n + 4] = 10.0;
        counts[n + 1] = 5.0;
        let f = rasterise(&counts, &land, 1.5);
        assert!(f.data.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(f.data.iter().cloned().fold(0.0, f32::max), 1.0);
        assert!(f.data[..n].iter().all(|&v| v == 0.0));
        let empty = rasterise(&vec![0.0; n * n], &land, 1.5);
        assert!(empty.data.iter().all(|&v| v == 0.0));
    }
}
