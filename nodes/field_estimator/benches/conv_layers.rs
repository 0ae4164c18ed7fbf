//! Each 3x3 convolution of the shipped U-Net (base 8, depth 5, 128x128 input; the last level on
//! the grid's window), computed by the inference path's direct convolution and by the im2col
//! product it replaced, in the same run: time per call (best of 7 batches of 30 calls), GFLOP/s
//! and the ratio. Run with `RAYON_NUM_THREADS=1` for one core, as each episode of `asv eval` has.

use field_estimator::ensemble::conv::conv_window;
use field_estimator::ensemble::direct::{DirectWeights, conv_direct};
use nalgebra::DMatrix;
use std::time::Instant;

fn best_ms<F: FnMut() -> f32>(mut f: F) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..7 {
        let t = Instant::now();
        for _ in 0..30 {
            std::hint::black_box(f());
        }
        best = best.min(t.elapsed().as_secs_f64() / 30.0 * 1e3);
    }
    best
}

fn main() {
    // (input side, in channels, out channels, output window side), encoder to decoder.
    let layers = [
        (128, 2, 8, 128),
        (128, 8, 8, 128),
        (64, 8, 16, 64),
        (64, 16, 16, 64),
        (32, 16, 32, 32),
        (32, 32, 32, 32),
        (16, 32, 64, 16),
        (16, 64, 64, 16),
        (8, 64, 128, 8),
        (8, 128, 128, 8),
        (4, 128, 256, 4),
        (4, 256, 256, 4),
        (8, 256, 128, 8),
        (8, 128, 128, 8),
        (16, 128, 64, 16),
        (16, 64, 64, 16),
        (32, 64, 32, 32),
        (32, 32, 32, 32),
        (64, 32, 16, 64),
        (64, 16, 16, 64),
        (128, 16, 8, 102),
        (102, 8, 8, 100),
    ];
    println!(
        "3x3 convolutions of one member, {} rayon thread(s):",
        rayon::current_num_threads()
    );
    println!("| input | in -> out | window | im2col product | direct | / im2col |");
    println!("|---|---|---|---|---|---|");
    let (mut total_im2col, mut total_direct) = (0.0, 0.0);
    for (side, cin, cout, win) in layers {
        let x: Vec<f32> = (0..side * side * cin)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
            .collect();
        let w = DMatrix::from_fn(9 * cin, cout, |i, j| {
            ((i * 31 + j * 17) % 100) as f32 / 100.0 - 0.5
        });
        let b = vec![0.1f32; cout];
        let o = (side - win) / 2;
        let window = ((o, o + win), (o, o + win));
        let direct = DirectWeights::new(&w, &b).expect("8 | cout");
        let reference = conv_window(&x, cin, (side, side), window, &w, Some(&b));
        let ours = conv_direct(&x, (side, side), window, &direct).expect("shapes");
        let err = (&ours - &reference).abs().max() / reference.abs().max();
        assert!(
            err < 1e-5,
            "layer {side} {cin}->{cout}: relative error {err}"
        );
        let a = best_ms(|| conv_window(&x, cin, (side, side), window, &w, Some(&b))[0]);
        let d = best_ms(|| conv_direct(&x, (side, side), window, &direct).expect("shapes")[0]);
        total_im2col += a;
        total_direct += d;
        let gflop = 2.0 * (win * win * 9 * cin * cout) as f64 / 1e9;
        println!(
            "| {side}x{side} | {cin} -> {cout} | {win}x{win} | {a:.3} ms ({:.0} GFLOP/s) | {d:.3} ms ({:.0} GFLOP/s) | {:.2}x |",
            gflop / a * 1e3,
            gflop / d * 1e3,
            d / a
        );
    }
    println!(
        "| all | | | {total_im2col:.2} ms | {total_direct:.2} ms | {:.2}x |",
        total_direct / total_im2col
    );
}
