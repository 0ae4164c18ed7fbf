//! Parameters of the oil-spill simulator and the point sensor (`params/scenario.yaml`).

use asv_core::params::{InvalidParam, NodeParams, in_range, non_negative, positive};
use serde::{Deserialize, Serialize};

/// Which cells are land (particles cannot enter them; the field is 0 there).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum LandMaskKind {
    /// Open water everywhere (the paper's experiments).
    #[default]
    Open,
    /// A land strip `land_border_cells` wide around the map (the authors' code).
    Border,
    /// A harbour: a coast along the south with two piers and an island off it.
    Port,
}

/// Where a scenario's spill source is drawn.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum OriginKind {
    /// Any water cell at least `spill_margin_cells` from the edge.
    #[default]
    Anywhere,
    /// The cells of the main diagonal (row = column) within that margin, as the authors'
    /// generator drew its origins.
    Diagonal,
}

/// How a scenario's wind direction is chosen.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum WindDirection {
    /// Drawn uniformly per scenario.
    #[default]
    Uniform,
    /// `wind_direction_deg` for every scenario (the authors' generator: one angle per dataset).
    Fixed,
}

/// How a scenario's tide is chosen.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum TideDraw {
    /// Orientation of the stream function and phase drawn per scenario.
    #[default]
    PerScenario,
    /// Orientation 0 and phase 0 for every scenario (the authors' generator: one tide); the
    /// speed is still drawn in [tide_speed_min_mps, tide_speed_max_mps] (equal bounds fix it).
    Fixed,
}

/// The oil-spill scenario generator: a Lagrangian particle model after the authors' generator,
/// in physical units. One scenario = one seed; only the last frame is the ground truth.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioParams {
    /// Cells per side of the square grid (the paper: 100).
    pub grid_cells: u32,
    /// Side of one cell \[m\].
    pub cell_size_m: f64,
    /// Particle time step \[s\].
    pub time_step_s: f64,
    /// Fewest simulated steps of a scenario (drawn uniformly in [steps_min, steps_max]).
    pub steps_min: u32,
    /// Most simulated steps of a scenario.
    pub steps_max: u32,
    /// Horizontal eddy diffusivity of the random walk [m^2/s]: variance grows 2 D t per axis.
    pub diffusivity_m2_per_s: f64,
    /// Slowest wind of a scenario [m/s] (speed drawn uniformly per scenario, direction uniform).
    pub wind_speed_min_mps: f64,
    /// Fastest wind of a scenario [m/s].
    pub wind_speed_max_mps: f64,
    /// Fraction of the wind speed at which oil drifts (OpenOil: 0.035).
    pub wind_drift_factor: f64,
    /// Slowest peak tidal current of a scenario [m/s].
    pub tide_speed_min_mps: f64,
    /// Fastest peak tidal current of a scenario [m/s].
    pub tide_speed_max_mps: f64,
    /// Period of the tidal modulation \[s\] (M2: 12.42 h).
    pub tide_period_s: f64,
    /// Particles released at once at the spill's start.
    pub initial_particles: u32,
    /// Standard deviation of the initial release around the origin \[cells\].
    pub spill_radius_cells: f64,
    /// Particles released at the origin every step while the source is active.
    pub emission_per_step: u32,
    /// Standard deviation of each step's emission around the origin \[cells\].
    pub emission_spread_cells: f64,
    /// The source stops emitting once this many particles are afloat.
    pub max_particles: u32,
    /// Most particles one cell holds; a move into a full cell is undone.
    pub max_particles_per_cell: u32,
    /// The origin is drawn among water cells at least this far from the map edge \[cells\].
    pub spill_margin_cells: u32,
    /// Land mask of the map.
    pub land_mask: LandMaskKind,
    /// Width of the land strip of the `border` mask \[cells\].
    pub land_border_cells: u32,
    /// Standard deviation of the Gaussian filter applied to the particle counts \[cells\].
    pub raster_sigma_cells: f64,
    /// Where the source is drawn: anywhere (within the margin) or on the main diagonal.
    pub origin: OriginKind,
    /// Wind direction: uniform per scenario or fixed.
    pub wind_direction: WindDirection,
    /// The fixed wind direction [deg, counterclockwise from east, the way the wind blows to].
    pub wind_direction_deg: f64,
    /// Tide: drawn per scenario or fixed.
    pub tide: TideDraw,
}

impl Default for ScenarioParams {
    fn default() -> Self {
        ScenarioParams {
            grid_cells: 100,
            cell_size_m: 25.0,
            time_step_s: 60.0,
            steps_min: 50,
            steps_max: 200,
            diffusivity_m2_per_s: 7.5,
            wind_speed_min_mps: 0.5,
            wind_speed_max_mps: 3.0,
            wind_drift_factor: 0.035,
            tide_speed_min_mps: 0.05,
            tide_speed_max_mps: 0.15,
            tide_period_s: 44_712.0,
            initial_particles: 2000,
            spill_radius_cells: 3.0,
            emission_per_step: 20,
            emission_spread_cells: 0.5,
            max_particles: 50_000,
            max_particles_per_cell: 50,
            spill_margin_cells: 10,
            land_mask: LandMaskKind::Open,
            land_border_cells: 8,
            raster_sigma_cells: 1.5,
            origin: OriginKind::Anywhere,
            wind_direction: WindDirection::Uniform,
            wind_direction_deg: 45.0,
            tide: TideDraw::PerScenario,
        }
    }
}

impl ScenarioParams {
    /// Checks every range; the error names the offending key.
    pub fn validate(&self) -> Result<(), InvalidParam> {
        if !(8..=2048).contains(&self.grid_cells) {
            return Err(InvalidParam::new(
                "scenario.grid_cells",
                format!("must be in [8, 2048], got {}", self.grid_cells),
            ));
        }
        positive("scenario.cell_size_m", self.cell_size_m)?;
        positive("scenario.time_step_s", self.time_step_s)?;
        if self.steps_min > self.steps_max {
            return Err(InvalidParam::new(
                "scenario.steps_min",
                format!(
                    "must be <= steps_max ({}), got {}",
                    self.steps_max, self.steps_min
                ),
            ));
        }
        non_negative("scenario.diffusivity_m2_per_s", self.diffusivity_m2_per_s)?;
        non_negative("scenario.wind_speed_min_mps", self.wind_speed_min_mps)?;
        in_range(
            "scenario.wind_speed_max_mps",
            self.wind_speed_max_mps,
            self.wind_speed_min_mps,
            100.0,
        )?;
        in_range(
            "scenario.wind_drift_factor",
            self.wind_drift_factor,
            0.0,
            1.0,
        )?;
        non_negative("scenario.tide_speed_min_mps", self.tide_speed_min_mps)?;
        in_range(
            "scenario.tide_speed_max_mps",
            self.tide_speed_max_mps,
            self.tide_speed_min_mps,
            20.0,
        )?;
        positive("scenario.tide_period_s", self.tide_period_s)?;
        non_negative("scenario.spill_radius_cells", self.spill_radius_cells)?;
        non_negative("scenario.emission_spread_cells", self.emission_spread_cells)?;
        if self.max_particles == 0 || self.max_particles > 10_000_000 {
            return Err(InvalidParam::new(
                "scenario.max_particles",
                format!("must be in [1, 10000000], got {}", self.max_particles),
            ));
        }
        if self.max_particles_per_cell == 0 || self.max_particles_per_cell > u32::from(u16::MAX) {
            return Err(InvalidParam::new(
                "scenario.max_particles_per_cell",
                format!("must be in [1, 65535], got {}", self.max_particles_per_cell),
            ));
        }
        if 2 * self.spill_margin_cells >= self.grid_cells {
            return Err(InvalidParam::new(
                "scenario.spill_margin_cells",
                format!(
                    "must be < grid_cells / 2 ({}), got {}",
                    self.grid_cells / 2,
                    self.spill_margin_cells
                ),
            ));
        }
        if self.land_mask == LandMaskKind::Border && 2 * self.land_border_cells >= self.grid_cells {
            return Err(InvalidParam::new(
                "scenario.land_border_cells",
                format!("must be < grid_cells / 2, got {}", self.land_border_cells),
            ));
        }
        in_range(
            "scenario.raster_sigma_cells",
            self.raster_sigma_cells,
            0.0,
            50.0,
        )?;
        in_range(
            "scenario.wind_direction_deg",
            self.wind_direction_deg,
            -360.0,
            360.0,
        )?;
        Ok(())
    }
}

/// The point sensor: reading = field + N(0, noise_std^2), clipped to [0, 1].
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Noise standard deviation [normalised concentration] (paper 0.1; authors' code 0.01).
    pub noise_std: f64,
    /// Where a straight move is read: `track_length` (one reading per cell length of track, a
    /// sensor at a fixed rate), `cells_touched` (every cell the segment touches) or `longer_axis`
    /// (max(|dr|, |dc|) cells, the authors' code). The planner's `sensor_sampling` must agree.
    pub sampling: asv_core::Sampling,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams {
            noise_std: 0.1,
            sampling: asv_core::Sampling::TrackLength,
        }
    }
}

/// All parameters of the `sensor_sim` node.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SensorSimParams {
    /// The spill scenario.
    pub scenario: ScenarioParams,
    /// The point sensor.
    pub sensor: SensorParams,
    /// Scenario seed of the node's mission (default: the first held-out test scenario).
    pub seed: u64,
    /// Sim seconds per wall second of `/clock`.
    pub time_scale: f64,
    /// `/clock` ticks per wall second.
    pub clock_rate_hz: f64,
    /// Where the node checkpoints its mission (the next sequence number, sim time, the segment
    /// under way), so that a restarted sensor_sim goes on where it stopped; empty: none.
    pub state_file: String,
}

impl Default for SensorSimParams {
    fn default() -> Self {
        SensorSimParams {
            scenario: ScenarioParams::default(),
            sensor: SensorParams::default(),
            seed: asv_core::Split::Test.base(),
            time_scale: 100.0,
            clock_rate_hz: 50.0,
            state_file: String::new(),
        }
    }
}

impl NodeParams for SensorSimParams {
    const NODE: &'static str = "sensor_sim";

    fn validate(&self) -> Result<(), InvalidParam> {
        self.scenario.validate()?;
        in_range("sensor.noise_std", self.sensor.noise_std, 0.0, 1.0)?;
        in_range("time_scale", self.time_scale, 1e-3, 1e5)?;
        in_range("clock_rate_hz", self.clock_rate_hz, 0.1, 1000.0)
    }
}
