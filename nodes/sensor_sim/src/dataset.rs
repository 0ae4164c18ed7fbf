//! Training data: observation masks over a scenario (vessel-like paths and scattered samples) and
//! the `.npy` format that numpy and the training code read.

use crate::field::LandMask;
use asv_core::cells_crossed;
use asv_core::rng::SimRng;

/// How a training mask is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskKind {
    /// Straight legs between random waypoints within `leg_radius_cells`, as a vessel samples.
    Path,
    /// Independent random cells.
    Scatter,
}

/// Draws a mask (row-major, 1 = observed) covering about `coverage` of the water cells.
pub fn random_mask(
    land: &LandMask,
    kind: MaskKind,
    coverage: f64,
    leg_radius_cells: f64,
    rng: &mut SimRng,
) -> Vec<u8> {
    let n = land.size;
    let mut mask = vec![0u8; n * n];
    let water: Vec<usize> = (0..n * n).filter(|&i| land.water[i]).collect();
    if water.is_empty() {
        return mask;
    }
    let target = ((coverage.clamp(0.0, 1.0) * water.len() as f64).round() as usize).max(1);
    let pick = |rng: &mut SimRng| {
        water[((rng.uniform() * water.len() as f64) as usize).min(water.len() - 1)]
    };
    let mut covered = 0;
    // Marks cell `i` observed; 1 if it was new.
    let mark = |mask: &mut [u8], i: usize| -> usize {
        let new = usize::from(mask[i] == 0);
        mask[i] = 1;
        new
    };
    // Bounded so that a pathological mask (a tiny pond) cannot loop forever.
    let max_tries = 100 * target + 1000;
    match kind {
        MaskKind::Scatter => {
            for _ in 0..max_tries {
                if covered >= target {
                    break;
                }
                let i = pick(rng);
                covered += mark(&mut mask, i);
            }
        }
        MaskKind::Path => {
            let start = pick(rng);
            let mut at = (start / n, start % n);
            covered += mark(&mut mask, start);
            for _ in 0..max_tries {
                if covered >= target {
                    break;
                }
                let angle = rng.uniform_in(0.0, 2.0 * std::f64::consts::PI);
                let length = rng.uniform_in(1.0, leg_radius_cells.max(1.0));
                // From the cell centre, so that flooring the end point is not biased to (0, 0).
                let r = at.0 as f64 + 0.5 + length * libm::sin(angle);
                let c = at.1 as f64 + 0.5 + length * libm::cos(angle);
                if r < 0.0 || c < 0.0 || r >= n as f64 || c >= n as f64 {
                    continue;
                }
                let to = (r as usize, c as usize);
                let leg = cells_crossed(at, to);
                if leg.iter().any(|&(r, c)| !land.is_water(r, c)) {
                    continue;
                }
                for &(r, c) in &leg {
                    if covered >= target {
                        break;
                    }
                    covered += mark(&mut mask, r * n + c);
                }
                at = to;
            }
        }
    }
    mask
}

/// An element type that `.npy` files can hold.
pub trait NpyElement: Copy {
    /// numpy's dtype string (little-endian).
    const DESCR: &'static str;
    fn write_le(&self, out: &mut Vec<u8>);
}

impl NpyElement for f32 {
    const DESCR: &'static str = "<f4";
    fn write_le(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl NpyElement for u8 {
    const DESCR: &'static str = "|u1";
    fn write_le(&self, out: &mut Vec<u8>) {
        out.push(*self);
    }
}
impl NpyElement for u64 {
    const DESCR: &'static str = "<u8";
    fn write_le(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Encodes a C-order array as an `.npy` (format 1.0) file.
pub fn npy_bytes<T: NpyElement>(shape: &[usize], data: &[T]) -> Vec<u8> {
    debug_assert_eq!(shape.iter().product::<usize>(), data.len());
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        T::DESCR,
        shape_text
    );
    // Magic (6) + version (2) + length (2) + header + '\n', padded to a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        v.write_le(&mut out);
    }
    out
}

/// Why an `.npy` file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NpyError {
    #[error("not an .npy file (bad magic or version)")]
    Magic,
    #[error("unreadable .npy header: {0}")]
    Header(String),
    #[error(".npy holds dtype {found}, expected {expected}")]
    Dtype {
        found: String,
        expected: &'static str,
    },
    #[error(".npy data truncated: shape needs {needed} bytes, file has {available}")]
    Truncated { needed: usize, available: usize },
}

/// Decodes a C-order little-endian float32 `.npy` file into (shape, data).
pub fn read_npy_f32(bytes: &[u8]) -> Result<(Vec<usize>, Vec<f32>), NpyError> {
    let (shape, body) = parse_npy(bytes, "<f4")?;
    let needed = shape
        .iter()
        .try_fold(4usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| NpyError::Header(format!("shape {shape:?} is too large")))?;
    if body.len() < needed {
        return Err(NpyError::Truncated {
            needed,
            available: body.len(),
        });
    }
    let data = body[..needed]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    Ok((shape, data))
}

/// Decodes a C-order uint8 `.npy` file into (shape, data).
pub fn read_npy_u8(bytes: &[u8]) -> Result<(Vec<usize>, Vec<u8>), NpyError> {
    let (shape, body) = parse_npy(bytes, "|u1")?;
    let needed = shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| NpyError::Header(format!("shape {shape:?} is too large")))?;
    if body.len() < needed {
        return Err(NpyError::Truncated {
            needed,
            available: body.len(),
        });
    }
    Ok((shape, body[..needed].to_vec()))
}

fn parse_npy<'a>(
    bytes: &'a [u8],
    expected: &'static str,
) -> Result<(Vec<usize>, &'a [u8]), NpyError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" || bytes[6] != 1 {
        return Err(NpyError::Magic);
    }
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = bytes
        .get(10..10 + len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| NpyError::Header("header truncated or not text".into()))?;
    let field = |key: &str| -> Result<&str, NpyError> {
        let at = header
            .find(&format!("'{key}':"))
            .ok_or_else(|| NpyError::Header(format!("no `{key}`")))?;
        Ok(header[at + key.len() + 3..].trim_start())
    };
    let descr = field("descr")?;
    let descr = descr
        .trim_start_matches('\'')
        .split('\'')
        .next()
        .unwrap_or("");
    if descr != expected {
        return Err(NpyError::Dtype {
            found: descr.to_owned(),
            expected,
        });
    }
    if field("fortran_order")?.starts_with("True") {
        return Err(NpyError::Header(
            "Fortran-order arrays are not supported".into(),
        ));
    }
    let shape_text = field("shape")?;
    let inner = shape_text
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| NpyError::Header("bad shape".into()))?;
    let shape = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| NpyError::Header(format!("bad dimension `{s}`")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((shape, &bytes[10 + len..]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::land::land_mask;
    use crate::params::{LandMaskKind, ScenarioParams};

    #[test]
    fn masks_reach_their_coverage_on_water_only() {
        let land = land_mask(&ScenarioParams {
            land_mask: LandMaskKind::Port,
            ..ScenarioParams::default()
        });
        let mut rng = SimRng::new(5);
        for kind in [MaskKind::Path, MaskKind::Scatter] {
            for coverage in [0.02, 0.3] {
                let m = random_mask(&land, kind, coverage, 30.0, &mut rng);
                let observed = m.iter().filter(|&&v| v == 1).count();
                let want = (coverage * land.water_cells() as f64).round() as usize;
                assert_eq!(observed, want, "{kind:?} {coverage}");
                assert!(m.iter().zip(&land.water).all(|(&v, &w)| v == 0 || w));
            }
        }
    }

    #[test]
    fn npy_round_trips_and_rejects_garbage() {
        let data: Vec<f32> = (0..24).map(|i| i as f32 * 0.5).collect();
        let bytes = npy_bytes(&[2, 3, 4], &data);
        assert_eq!((bytes.len() - data.len() * 4) % 64, 0);
        assert_eq!(read_npy_f32(&bytes).unwrap(), (vec![2, 3, 4], data));
        assert_eq!(
            read_npy_f32(&bytes[..bytes.len() - 1]).unwrap_err(),
            NpyError::Truncated {
                needed: 96,
                available: 95
            }
        );
        assert_eq!(read_npy_f32(b"garbage!!!!!").unwrap_err(), NpyError::Magic);
        let mut huge = npy_bytes(&[4], &[1.0f32; 4]);
        let text = String::from_utf8_lossy(&huge[10..]).replace("(4,)", "(4611686018427387904,)");
        huge.truncate(10);
        huge.extend_from_slice(text.as_bytes());
        assert!(matches!(
            read_npy_f32(&huge),
            Err(NpyError::Header(_) | NpyError::Truncated { .. })
        ));
        let u = npy_bytes(&[3], &[1u8, 2, 3]);
        assert!(matches!(read_npy_f32(&u), Err(NpyError::Dtype { .. })));
        assert_eq!(read_npy_u8(&u).unwrap(), (vec![3], vec![1, 2, 3]));
    }
}
