//! `sensor_sim`: the oil-spill scenario generator (ground truth) and the vessel's point sensor.
//!
//! A pure core: no I/O, no wall clock; every random draw comes from the seed passed in.

pub mod dataset;
pub mod field;
pub mod land;
mod lanes;
pub mod params;
pub mod raster;
pub mod sensor;
pub mod spill;
pub mod survey;
pub mod tide;

pub use field::{Field, LandMask};
pub use lanes::simd_level;
pub use params::{
    LandMaskKind, OriginKind, ScenarioParams, SensorParams, SensorSimParams, TideDraw,
    WindDirection,
};
pub use sensor::{Sensor, SensorError};
pub use spill::{Scenario, ScenarioError, Simulation, generate};
