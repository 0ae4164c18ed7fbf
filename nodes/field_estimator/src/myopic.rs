//! The myopic baseline: inverse-distance weighting of the k = 10 nearest observations (power 2),
//! with uncertainty = distance to the nearest observation over its maximum on the grid, and no
//! aleatoric part. Several readings of one cell are averaged first.

use crate::{FieldMaps, FieldModel, ModelError, Sample, usable};
use asv_core::params::{InvalidParam, positive};
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use serde::{Deserialize, Serialize};
use std::num::NonZero;

/// Parameters of the kNN + IDW baseline.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct MyopicParams {
    /// Nearest observations weighted per cell.
    pub neighbours: u32,
    /// Power of the inverse distance.
    pub power: f64,
}

impl Default for MyopicParams {
    fn default() -> Self {
        MyopicParams {
            neighbours: 10,
            power: 2.0,
        }
    }
}

impl MyopicParams {
    pub fn validate(&self) -> Result<(), InvalidParam> {
        if self.neighbours == 0 {
            return Err(InvalidParam::new("myopic.neighbours", "must be >= 1"));
        }
        positive("myopic.power", self.power)
    }
}

pub struct Myopic {
    p: MyopicParams,
}

impl Myopic {
    pub fn new(p: MyopicParams) -> Self {
        Myopic { p }
    }
}

impl FieldModel for Myopic {
    fn name(&self) -> &'static str {
        "myopic"
    }

    fn estimate(&mut self, samples: &[Sample], size: usize) -> Result<FieldMaps, ModelError> {
        if size == 0 {
            return Err(ModelError::EmptyGrid(size));
        }
        let (good, rejected) = usable(samples, size);
        let cells = size * size;
        let points = good;
        if points.is_empty() {
            return Ok(FieldMaps {
                size,
                mean: vec![0.0; cells],
                epistemic: vec![1.0; cells],
                aleatoric: vec![0.0; cells],
                rejected,
            });
        }
        let coords: Vec<[f64; 2]> = points
            .iter()
            .map(|s| [s.cell.0 as f64, s.cell.1 as f64])
            .collect();
        let tree: ImmutableKdTree<f64, u32, 2, 32> = ImmutableKdTree::new_from_slice(&coords);
        let k = NonZero::new((self.p.neighbours as usize).min(points.len()))
            .unwrap_or(NonZero::<usize>::MIN);
        let mut mean = vec![0.0f32; cells];
        let mut nearest = vec![0.0f64; cells];
        for i in 0..cells {
            let q = [(i / size) as f64, (i % size) as f64];
            let found = tree.nearest_n::<SquaredEuclidean>(&q, k);
            nearest[i] = found.first().map_or(0.0, |n| n.distance.sqrt());
            if let Some(hit) = found.iter().find(|n| n.distance == 0.0) {
                mean[i] = points[hit.item as usize].value;
                continue;
            }
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for n in &found {
                let w = 1.0 / n.distance.sqrt().powf(self.p.power);
                num += w * f64::from(points[n.item as usize].value);
                den += w;
            }
            mean[i] = if den > 0.0 { (num / den) as f32 } else { 0.0 };
        }
        let max = nearest.iter().cloned().fold(0.0, f64::max);
        let epistemic = nearest
            .iter()
            .map(|&d| if max > 0.0 { (d / max) as f32 } else { 0.0 })
            .collect();
        Ok(FieldMaps {
            size,
            mean,
            epistemic,
            aleatoric: vec![0.0; cells],
            rejected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Myopic {
        Myopic::new(MyopicParams::default())
    }

    #[test]
    fn interpolates_exactly_at_observations_and_between_them() {
        let s = [
            Sample {
                cell: (10, 10),
                value: 1.0,
            },
            Sample {
                cell: (10, 20),
                value: 0.0,
            },
        ];
        let m = model().estimate(&s, 50).unwrap();
        assert_eq!(m.mean[10 * 50 + 10], 1.0);
        assert_eq!(m.mean[10 * 50 + 20], 0.0);
        assert!((m.mean[10 * 50 + 15] - 0.5).abs() < 1e-6);
        assert_eq!(m.epistemic[10 * 50 + 10], 0.0);
        let max = m.epistemic.iter().cloned().fold(0.0, f32::max);
        assert_eq!(max, 1.0);
        assert!(m.aleatoric.iter().all(|&a| a == 0.0));
    }

    #[test]
    fn lines_duplicates_and_bad_samples_never_panic_or_make_nan() {
        // A straight leg of 100 cells on one row (many equal coordinates) read twice, plus junk.
        let mut s: Vec<Sample> = (0..100)
            .flat_map(|c| {
                [
                    Sample {
                        cell: (40, c),
                        value: 0.2,
                    },
                    Sample {
                        cell: (40, c),
                        value: 0.4,
                    },
                ]
            })
            .collect();
        s.push(Sample {
            cell: (3, 500),
            value: 0.1,
        });
        s.push(Sample {
            cell: (3, 5),
            value: f32::NAN,
        });
        let m = model().estimate(&s, 100).unwrap();
        assert_eq!(m.rejected, 2);
        assert!(m.mean.iter().chain(&m.epistemic).all(|v| v.is_finite()));
        assert!((m.mean[40 * 100 + 7] - 0.3).abs() < 1e-6);
        let empty = model().estimate(&[], 100).unwrap();
        assert!(empty.mean.iter().all(|&v| v == 0.0) && empty.epistemic.iter().all(|&v| v == 1.0));
        assert!(model().estimate(&[], 0).is_err());
    }
}
