//! `asv_mission`: one mission in process, the same way for every command that runs one.
//!
//! - [`MissionSetup`]: the parameters of a mission (the simulator's scenario and sensor, the
//!   field estimator's model, the planner's) and what they make for a scenario seed: the
//!   scenario, the sensor's noise stream, the planner with its seed, the start cell;
//! - [`calibration`]: how well a model's uncertainty matches its errors (`asv calibrate`);
//! - [`episode`]: the receding-horizon loop (simulator -> sensor -> model -> planner -> vessel)
//!   with the paper's metrics at every decision;
//! - [`stats`]: the statistics of many episodes (means, medians, paired claims with bootstrap
//!   errors, curves over distance);
//! - [`summary`]: what a mission through the node set reports (`asv launch`'s summary.json).
//!
//! Pure like the node cores it drives: no I/O, no DDS; every draw comes from a seed (timings are
//! the only wall-clock readings, reported and never used to decide). The node libraries never
//! import it; the CLI and the tests do.

pub mod calibration;
pub mod episode;
pub mod export;
pub mod setup;
pub mod stats;
pub mod summary;

pub use episode::{Episode, EpisodeError, Estimate, StepRecord};
pub use setup::{MissionSetup, SetupError};
