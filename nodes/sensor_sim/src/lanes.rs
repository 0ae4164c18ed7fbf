//! The few vector operations the particle step needs beyond `pulp`'s: the floor, the clamp and
//! whole numbers as indices, on every lane exactly as the scalar code computes them, so that a
//! step gives the same bits whichever instruction set runs it.

use pulp::Simd;

/// The instruction set a particle step dispatches to on this CPU (for benchmarks, which print it
/// beside every figure).
pub fn simd_level() -> String {
    struct Lanes;
    impl pulp::WithSimd for Lanes {
        type Output = usize;
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) -> usize {
            S::F64_LANES
        }
    }
    let lanes = pulp::Arch::new().dispatch(Lanes);
    let name = match lanes {
        8 => "x86-v4 (AVX-512)",
        4 => "x86-v3 (AVX2)",
        2 => "128-bit (SSE/NEON)",
        _ => "scalar",
    };
    format!("{name}, {lanes} f64 lanes per vector of particles")
}

/// The widest vector of f64 lanes any dispatch target has (AVX-512).
pub(crate) const MAX_LANES: usize = 8;

/// 2^52: added to a whole number in [0, 2^32), the number is the low bits of the sum's mantissa;
/// added to and taken from any x in [0, 2^51), x rounded to the nearest whole number.
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// `x` clamped to [0, hi] as one comparison each way (`maxsd`, `minsd`): `x.clamp(0.0, hi)` checks
/// its bounds' order and keeps NaN and a negative zero, which these callers need not (a NaN
/// position comes out of the interpolation as NaN all the same; -0.0 clamps to 0.0).
#[inline(always)]
pub(crate) fn clamp(x: f64, hi: f64) -> f64 {
    at_most(if x > 0.0 { x } else { 0.0 }, hi)
}

/// `min(x, hi)` as `minsd` computes it.
#[inline(always)]
fn at_most(x: f64, hi: f64) -> f64 {
    if x < hi { x } else { hi }
}

/// [`clamp`] on every lane (`maxpd` and `minpd` pick as `maxsd` and `minsd` do).
#[inline(always)]
pub(crate) fn clamp_lanes<S: Simd>(simd: S, x: S::f64s, hi: f64) -> S::f64s {
    simd.min_f64s(simd.max_f64s(x, simd.splat_f64s(0.0)), simd.splat_f64s(hi))
}

/// The floor of every lane in [0, 2^51) (as `f64::floor`; other lanes' values are unspecified):
/// rounded to nearest through 2^52, then one less where that rounded up.
#[inline(always)]
pub(crate) fn floor_lanes<S: Simd>(simd: S, x: S::f64s) -> S::f64s {
    let big = simd.splat_f64s(TWO_52);
    let nearest = simd.sub_f64s(simd.add_f64s(x, big), big);
    let up = simd.greater_than_f64s(nearest, x);
    simd.select_f64s(up, simd.sub_f64s(nearest, simd.splat_f64s(1.0)), nearest)
}

/// The lanes' whole numbers in [0, 2^32) in the low 32 bits of each lane (the conversion without
/// its checks for NaN and range).
#[inline(always)]
pub(crate) fn whole_bits<S: Simd>(simd: S, whole: S::f64s) -> S::u64s {
    simd.transmute_u64s_f64s(simd.add_f64s(whole, simd.splat_f64s(TWO_52)))
}

/// The low 32 bits of every lane.
#[inline(always)]
pub(crate) fn low_u32s<S: Simd>(bits: S::u64s) -> [u32; MAX_LANES] {
    let mut lanes = [0u64; MAX_LANES];
    S::as_mut_simd_u64s(&mut lanes[..S::U64_LANES]).0[0] = bits;
    let mut out = [0u32; MAX_LANES];
    for (o, l) in out.iter_mut().zip(lanes) {
        *o = l as u32;
    }
    out
}

/// The first lanes of `values` as a vector (a plain load: `partial_load` is a call).
#[inline(always)]
pub(crate) fn load<S: Simd>(values: &[f64; MAX_LANES]) -> S::f64s {
    S::as_simd_f64s(&values[..S::F64_LANES]).0[0]
}

/// The first `len` values (at most) as whole vectors.
#[inline(always)]
pub(crate) fn vectors<S: Simd>(values: &[f64], len: usize) -> &[S::f64s] {
    S::as_simd_f64s(&values[..len.min(values.len())]).0
}

/// A vector into the first lanes of `values`.
#[cfg(test)]
pub(crate) fn store<S: Simd>(values: &mut [f64; MAX_LANES], v: S::f64s) {
    S::as_mut_simd_f64s(&mut values[..S::F64_LANES]).0[0] = v;
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Check;

    impl pulp::WithSimd for Check {
        type Output = ();

        fn with_simd<S: Simd>(self, simd: S) {
            let lanes = S::F64_LANES;
            let values = [
                0.0,
                0.25,
                0.5,
                0.75,
                1.0,
                1.5,
                2.5,
                3.0,
                98.999_999_999_999_99,
                99.0,
                99.5,
                100.0,
                0.499_999_999_999_999_94,
                7.0 - f64::EPSILON * 4.0,
                1e-300,
                12_345.5,
            ];
            for chunk in values.chunks(lanes).filter(|c| c.len() == lanes) {
                let mut values = [0.0; MAX_LANES];
                values[..lanes].copy_from_slice(chunk);
                let x = load::<S>(&values);
                let mut floors = [0.0; MAX_LANES];
                store::<S>(&mut floors, floor_lanes(simd, x));
                let index = low_u32s::<S>(whole_bits(simd, floor_lanes(simd, x)));
                for (j, &v) in chunk.iter().enumerate() {
                    assert_eq!(floors[j].to_bits(), v.floor().to_bits(), "floor of {v}");
                    assert_eq!(index[j] as usize, v.floor() as usize, "index of {v}");
                }
                let mut clamped = [0.0; MAX_LANES];
                store::<S>(&mut clamped, clamp_lanes(simd, x, 99.0));
                for (j, &v) in chunk.iter().enumerate() {
                    assert_eq!(clamped[j].to_bits(), clamp(v, 99.0).to_bits());
                    assert_eq!(clamped[j], v.clamp(0.0, 99.0));
                }
            }
        }
    }

    #[test]
    fn every_instruction_set_floors_clamps_and_indexes_as_the_scalar_code() {
        Simd::vectorize(pulp::Scalar::new(), Check);
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(v3) = pulp::x86::V3::try_new() {
                Simd::vectorize(v3, Check);
            }
            if let Some(v4) = pulp::x86::V4::try_new() {
                Simd::vectorize(v4, Check);
            }
        }
    }
}
