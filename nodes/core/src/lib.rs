//! `asv_core`: what every node of the stack shares, and nothing that talks to the network.
//!
//! - [`Cell`] and the map frame with its grid_map encoding ([`grid`]);
//! - where a straight move goes: the cells it crosses and the cells a sensor reads ([`track`]);
//! - the seeded, portable random source ([`rng`]) and the seed partitions ([`split`]);
//! - the paper's map metrics against a ground truth ([`metrics`]);
//! - the params trait of every node and its range checks ([`params`]);
//! - what a reader refused of its input, per topic ([`refused`]).
//!
//! Pure: no I/O, no wall clock, no DDS. The node libraries import this crate and `asv_msgs` only;
//! their executables add `asv_runtime` (DDS, parameter files and services, recording).

pub mod geo;
pub mod grid;
pub mod metrics;
pub mod params;
pub mod refused;
pub mod rng;
pub mod split;
pub mod track;

/// A grid cell as (row, column); row 0 is the south edge, column 0 the west edge (see [`grid`]).
pub type Cell = (usize, usize);

pub use grid::GridFrame;
pub use params::{InvalidParam, NodeParams};
pub use rng::SimRng;
pub use split::Split;
pub use track::{
    Sampling, cells_crossed, for_each_cell_crossed, for_each_cell_near, for_each_sample,
};
