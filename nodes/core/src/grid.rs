//! The map frame and the grid_map encoding of the stack's row-major cell layers.
//!
//! Frame `map`: x east along columns, y north along rows, origin at the outer corner of cell
//! (0, 0); cell (r, c) has its centre at ((c + 0.5) res, (r + 0.5) res). grid_map stores a layer
//! column-major with index (0, 0) at the (+x, +y) corner, so its flat data is the row-major layer
//! reversed; the layout's dimensions say so (`column_index`, `row_index`), as grid_map_ros writes.
//! The same layers also go out as a foxglove_msgs/Grid (the form Foxglove draws): row-major as
//! ours, its corner at the map origin, each cell the layers' float32 values side by side.

use asv_msgs::builtin_interfaces::Time;
use asv_msgs::foxglove_msgs::{Grid, PackedElementField, Vector2};
use asv_msgs::geometry_msgs::{Point, Pose, Quaternion};
use asv_msgs::grid_map_msgs::{GridMap, GridMapInfo};
use asv_msgs::std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout};

/// The frame id of every map, pose and observation.
pub const FRAME: &str = "map";
/// The frame of the vessel's odometry (REP-105); here it coincides with [`FRAME`], which the
/// static transform map -> odom on `/tf_static` says.
pub const ODOM_FRAME: &str = "odom";
/// The vessel's body frame: x forward, y to port, z up.
pub const BASE_FRAME: &str = "base_link";

/// Why a GridMap could not be read as the stack's square grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("the grid map has no layer `{0}` (it has: {1})")]
    MissingLayer(String, String),
    #[error("layer `{layer}` has {got} values, expected {expected}")]
    WrongLength {
        layer: String,
        got: usize,
        expected: usize,
    },
    #[error("the grid map is not a square grid of positive resolution ({0})")]
    Geometry(String),
    #[error("the grid map names {layers} layers but holds {arrays} data arrays")]
    LayerCount { layers: usize, arrays: usize },
    #[error("the grid map is on another grid ({size} cells of {resolution} m) than this run's")]
    OtherGrid { size: usize, resolution: f64 },
    #[error("layer `{layer}` holds {value} at cell {cell:?}; a mask holds only 0 and 1")]
    NotAMask {
        layer: String,
        cell: (usize, usize),
        value: f32,
    },
}

/// A square grid of `size` x `size` cells of `resolution` metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridFrame {
    pub size: usize,
    pub resolution: f64,
}

impl GridFrame {
    /// The centre of `cell` = (row, col) in the map frame \[m\].
    pub fn centre(&self, cell: (usize, usize)) -> (f64, f64) {
        (
            (cell.1 as f64 + 0.5) * self.resolution,
            (cell.0 as f64 + 0.5) * self.resolution,
        )
    }

    /// The cell that contains (x, y), or `None` outside the grid or for non-finite input.
    pub fn cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        if !x.is_finite() || !y.is_finite() || x < 0.0 || y < 0.0 {
            return None;
        }
        let (c, r) = ((x / self.resolution).floor(), (y / self.resolution).floor());
        let n = self.size as f64;
        (c < n && r < n).then_some((r as usize, c as usize))
    }

    /// A GridMap of the named row-major layers.
    pub fn to_grid_map(&self, stamp: Time, layers: &[(&str, &[f32])]) -> GridMap {
        let n = self.size as u32;
        let length = self.size as f64 * self.resolution;
        let layout = MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "column_index".into(),
                    size: n,
                    stride: n * n,
                },
                MultiArrayDimension {
                    label: "row_index".into(),
                    size: n,
                    stride: n,
                },
            ],
            data_offset: 0,
        };
        GridMap {
            header: Header {
                stamp,
                frame_id: FRAME.into(),
            },
            info: GridMapInfo {
                resolution: self.resolution,
                length_x: length,
                length_y: length,
                pose: Pose {
                    position: Point {
                        x: length / 2.0,
                        y: length / 2.0,
                        z: 0.0,
                    },
                    orientation: Quaternion::from_yaw(0.0),
                },
            },
            layers: layers.iter().map(|(name, _)| (*name).to_owned()).collect(),
            basic_layers: Vec::new(),
            data: layers
                .iter()
                .map(|(_, values)| Float32MultiArray {
                    layout: layout.clone(),
                    data: values.iter().rev().copied().collect(),
                })
                .collect(),
            outer_start_index: 0,
            inner_start_index: 0,
        }
    }

    /// A foxglove_msgs/Grid of the named row-major layers: one little-endian float32 field per
    /// layer in each cell, in the order given.
    pub fn to_foxglove_grid(&self, stamp: Time, layers: &[(&str, &[f32])]) -> Grid {
        let cell_stride = 4 * layers.len();
        let cells = self.size * self.size;
        let mut data = Vec::with_capacity(cells * cell_stride);
        for i in 0..cells {
            for (_, values) in layers {
                data.extend_from_slice(&values.get(i).copied().unwrap_or(f32::NAN).to_le_bytes());
            }
        }
        Grid {
            timestamp: stamp,
            frame_id: FRAME.into(),
            pose: Pose::default(),
            column_count: self.size as u32,
            cell_size: Vector2 {
                x: self.resolution,
                y: self.resolution,
            },
            row_stride: (self.size * cell_stride) as u32,
            cell_stride: cell_stride as u32,
            fields: layers
                .iter()
                .enumerate()
                .map(|(k, (name, _))| PackedElementField {
                    name: (*name).to_owned(),
                    offset: 4 * k as u32,
                    kind: PackedElementField::FLOAT32,
                })
                .collect(),
            data,
        }
    }

    /// The frame of a received GridMap, which must hold one data array per layer name.
    pub fn of(map: &GridMap) -> Result<GridFrame, GridError> {
        if map.layers.len() != map.data.len() {
            return Err(GridError::LayerCount {
                layers: map.layers.len(),
                arrays: map.data.len(),
            });
        }
        let res = map.info.resolution;
        let cells = map.info.length_x / res;
        let size = cells.round();
        if !(res.is_finite() && res > 0.0)
            || (cells - size).abs() > 1e-6
            || !(1.0..=65_535.0).contains(&size)
            || (map.info.length_y - map.info.length_x).abs() > 1e-9 * map.info.length_x.abs()
        {
            return Err(GridError::Geometry(format!(
                "resolution {res}, length {} x {}",
                map.info.length_x, map.info.length_y
            )));
        }
        Ok(GridFrame {
            size: size as usize,
            resolution: res,
        })
    }

    /// Layer `name` of `map`, row-major.
    pub fn layer(&self, map: &GridMap, name: &str) -> Result<Vec<f32>, GridError> {
        let i = map
            .layers
            .iter()
            .position(|l| l == name)
            .ok_or_else(|| GridError::MissingLayer(name.to_owned(), map.layers.join(", ")))?;
        let data = &map
            .data
            .get(i)
            .ok_or_else(|| GridError::MissingLayer(name.to_owned(), map.layers.join(", ")))?
            .data;
        let expected = self.size * self.size;
        if data.len() != expected {
            return Err(GridError::WrongLength {
                layer: name.to_owned(),
                got: data.len(),
                expected,
            });
        }
        Ok(data.iter().rev().copied().collect())
    }

    /// Readings a field estimator's map was made from: the sums of its `observations` layer
    /// (usable readings per cell) and of its `rejected` layer (readings it could not use, a NaN
    /// value; absent in maps recorded before 2026-12-18).
    pub fn readings(&self, map: &GridMap) -> Result<u64, GridError> {
        let sum = |v: Vec<f32>| v.iter().map(|c| f64::from(*c)).sum::<f64>();
        let used = sum(self.layer(map, OBSERVATIONS)?);
        let rejected = match self.layer(map, REJECTED) {
            Ok(v) => sum(v),
            Err(GridError::MissingLayer(..)) => 0.0,
            Err(e) => return Err(e),
        };
        Ok((used + rejected).round() as u64)
    }

    /// The navigable cells of a navigation map (its [`WATER`] layer), row-major: `true` for
    /// water. Any value but 0 or 1 is an error that names the cell.
    pub fn water(&self, map: &GridMap) -> Result<Vec<bool>, GridError> {
        let layer = self.layer(map, WATER)?;
        layer
            .iter()
            .enumerate()
            .map(|(i, &value)| {
                if value == 1.0 || value == 0.0 {
                    Ok(value == 1.0)
                } else {
                    Err(GridError::NotAMask {
                        layer: WATER.to_owned(),
                        cell: (i / self.size, i % self.size),
                        value,
                    })
                }
            })
            .collect()
    }

    /// A navigation map of `water` (row-major, `true` for water) in this frame.
    pub fn navigation_map(&self, water: &[bool]) -> GridMap {
        let layer: Vec<f32> = water.iter().map(|&w| f32::from(u8::from(w))).collect();
        self.to_grid_map(Time::default(), &[(WATER, &layer)])
    }
}

/// The layer of a navigation map: 1 for water, 0 for land.
pub const WATER: &str = "water";
/// The layer of a field estimator's map that counts the usable readings per cell.
pub const OBSERVATIONS: &str = "observations";
/// The layer that counts, per cell, the readings the estimator could not use (not finite, or
/// outside [0, 1]).
pub const REJECTED: &str = "rejected";

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_navigation_map_round_trips_and_a_bad_mask_is_named() {
        let f = GridFrame {
            size: 3,
            resolution: 25.0,
        };
        let water = [true, true, false, true, false, true, true, true, true];
        let m = f.navigation_map(&water);
        assert_eq!(f.water(&m).unwrap(), water);
        let mut bad = m.clone();
        bad.data[0].data[4] = 0.5;
        let err = f.water(&bad).unwrap_err().to_string();
        assert!(err.contains("water") && err.contains("0.5"), "{err}");
        let err = f.water(&f.to_grid_map(Time::default(), &[("mean", &[0.0; 9])]));
        assert!(matches!(err, Err(GridError::MissingLayer(..))));
    }

    #[test]
    fn a_foxglove_grid_holds_each_layer_at_its_cell_and_place() {
        let f = GridFrame {
            size: 3,
            resolution: 25.0,
        };
        let mean: Vec<f32> = (0..9).map(|i| i as f32 / 10.0).collect();
        let epistemic: Vec<f32> = (0..9).map(|i| 100.0 + i as f32).collect();
        let g = f.to_foxglove_grid(
            Time { sec: 7, nanosec: 5 },
            &[("mean", &mean), ("epistemic", &epistemic)],
        );
        assert_eq!((g.column_count, g.cell_stride, g.row_stride), (3, 8, 24));
        assert_eq!(g.data.len(), 9 * 8);
        assert_eq!((g.cell_size.x, g.cell_size.y), (25.0, 25.0));
        assert_eq!(g.pose, Pose::default());
        assert_eq!((g.frame_id.as_str(), g.timestamp.sec), ("map", 7));
        let names: Vec<_> = g
            .fields
            .iter()
            .map(|x| (x.name.as_str(), x.offset))
            .collect();
        assert_eq!(names, [("mean", 0), ("epistemic", 4)]);
        // Cell (row 2, column 1): its centre is at x 37.5, y 62.5 in both encodings.
        let (r, c) = (2, 1);
        assert_eq!(f.centre((r, c)), (37.5, 62.5));
        let at = |field: usize| {
            let o = r * g.row_stride as usize + c * g.cell_stride as usize + 4 * field;
            f32::from_le_bytes(g.data[o..o + 4].try_into().unwrap())
        };
        assert_eq!((at(0), at(1)), (mean[7], epistemic[7]));
        let m = f.to_grid_map(Time::default(), &[("mean", &mean)]);
        assert_eq!(f.layer(&m, "mean").unwrap()[r * 3 + c], at(0));
    }

    #[test]
    fn cells_and_layers_round_trip() {
        let f = GridFrame {
            size: 4,
            resolution: 25.0,
        };
        assert_eq!(f.centre((1, 2)), (62.5, 37.5));
        assert_eq!(f.cell(62.5, 37.5), Some((1, 2)));
        assert_eq!(f.cell(100.0, 1.0), None);
        assert_eq!(f.cell(f64::NAN, 1.0), None);
        let layer: Vec<f32> = (0..16).map(|i| i as f32).collect();
        let m = f.to_grid_map(Time::default(), &[("mean", &layer)]);
        // grid_map's index (0, 0) is the (+x, +y) corner: the last row-major cell.
        assert_eq!(m.data[0].data[0], 15.0);
        assert_eq!(GridFrame::of(&m).unwrap(), f);
        assert_eq!(f.layer(&m, "mean").unwrap(), layer);
        assert!(matches!(
            f.layer(&m, "epistemic"),
            Err(GridError::MissingLayer(..))
        ));
    }

    #[test]
    fn a_grid_map_whose_layers_do_not_fit_its_grid_is_refused_by_layer() {
        // What a hostile or broken peer could send: layers of mismatched sizes, a layer name
        // without data, a geometry that is no square grid.
        let f = GridFrame {
            size: 4,
            resolution: 25.0,
        };
        let full: Vec<f32> = vec![0.5; 16];
        let mut m = f.to_grid_map(Time::default(), &[("mean", &full), ("epistemic", &full)]);
        m.data[1].data.truncate(15);
        assert_eq!(f.layer(&m, "mean").unwrap(), full);
        let err = f.layer(&m, "epistemic").unwrap_err();
        assert_eq!(
            err,
            GridError::WrongLength {
                layer: "epistemic".into(),
                got: 15,
                expected: 16
            }
        );
        assert!(
            err.to_string()
                .contains("`epistemic` has 15 values, expected 16")
        );
        m.data.pop();
        assert!(matches!(
            f.layer(&m, "epistemic"),
            Err(GridError::MissingLayer(..))
        ));
        // Two layer names, one array: not a grid map at all, whichever layer is asked for.
        let err = GridFrame::of(&m).unwrap_err();
        assert_eq!(
            err,
            GridError::LayerCount {
                layers: 2,
                arrays: 1
            }
        );
        assert!(
            err.to_string()
                .contains("names 2 layers but holds 1 data arrays")
        );
        m.layers.pop();
        assert_eq!(GridFrame::of(&m).unwrap(), f);
        let mut skewed = m.clone();
        skewed.info.length_y *= 2.0;
        assert!(matches!(
            GridFrame::of(&skewed),
            Err(GridError::Geometry(..))
        ));
        let mut zero = m;
        zero.info.resolution = 0.0;
        assert!(matches!(GridFrame::of(&zero), Err(GridError::Geometry(..))));
    }
}
