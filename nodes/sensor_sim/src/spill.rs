//! The Lagrangian oil-spill model: particles released at a source drift with the wind, ride the
//! tidal current and spread by a random walk; the last frame, rasterised, is the ground truth.
//!
//! Per step of dt seconds each particle moves by
//! `wind_drift_factor * wind * dt + tide(p) * cos(2 pi t / T + phase) * dt + sqrt(6 D dt) * U(-1, 1)^2`,
//! PyGNOME's random walk: a uniform step per axis of variance 2 D dt, so the cloud's variance
//! grows by 2 D t per axis (and, summed over steps, the spread is Gaussian). It costs a fraction
//! of a Gaussian draw, which matters at 10^5-10^6 particle steps per scenario. A move onto land or into a cell that already
//! holds `max_particles_per_cell` is undone; a particle that leaves the map is gone.

use crate::field::{Field, LandMask};
use crate::land::land_mask;
use crate::params::{OriginKind, ScenarioParams, TideDraw, WindDirection};
use crate::raster::rasterise;
use crate::tide::{TideField, modulation};
use asv_core::InvalidParam;
use asv_core::rng::SimRng;

/// One oil parcel, at (x, y) in cells (x along columns, y along rows).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle {
    pub x: f64,
    pub y: f64,
}

/// Why a scenario could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error(transparent)]
    Invalid(#[from] InvalidParam),
    #[error("no water cell at least {margin} cells from the edge to place the spill")]
    NoWater { margin: u32 },
}

/// The random draws that make one scenario differ from another.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioDraw {
    /// Spill source (row, col).
    pub origin_cell: (usize, usize),
    /// Wind vector (east, north) [m/s].
    pub wind_mps: (f64, f64),
    /// Peak tidal speed [m/s].
    pub tide_speed_mps: f64,
    /// Phase of the tidal modulation at t = 0 [rad].
    pub tide_phase_rad: f64,
    /// Which of the 8 orientations of the stream function.
    pub tide_orientation: u8,
    /// Steps simulated before the snapshot.
    pub steps: u32,
}

/// A particle simulation in progress.
#[derive(Debug, Clone)]
pub struct Simulation {
    params: ScenarioParams,
    land: LandMask,
    tide: TideField,
    draw: ScenarioDraw,
    rng: SimRng,
    particles: Vec<Particle>,
    /// Cell index of each particle, parallel to `particles`.
    cells: Vec<u32>,
    /// Scratch of `step`: each particle's position before the land and cap checks.
    proposed: Vec<(f64, f64)>,
    per_cell: Vec<u16>,
    step: u32,
    /// Particles placed by the source (initial release included).
    emitted: u64,
    /// Particles that left the map.
    left_map: u64,
}

impl Simulation {
    /// Draws the scenario of `seed` and releases the initial burst.
    pub fn new(params: &ScenarioParams, seed: u64) -> Result<Self, ScenarioError> {
        params.validate()?;
        let n = params.grid_cells as usize;
        let land = land_mask(params);
        let mut rng = SimRng::new(seed);

        let margin = params.spill_margin_cells as usize;
        let candidates: Vec<(usize, usize)> = (margin..n - margin)
            .flat_map(|r| (margin..n - margin).map(move |c| (r, c)))
            .filter(|&(r, c)| land.is_water(r, c))
            .filter(|&(r, c)| params.origin == OriginKind::Anywhere || r == c)
            .collect();
        if candidates.is_empty() {
            return Err(ScenarioError::NoWater {
                margin: params.spill_margin_cells,
            });
        }
        let origin_cell = candidates
            [((rng.uniform() * candidates.len() as f64) as usize).min(candidates.len() - 1)];
        let wind_speed = rng.uniform_in(params.wind_speed_min_mps, params.wind_speed_max_mps);
        // Every draw is made whatever the options, in the same order, so an option does not move
        // a scenario's other draws.
        let wind_drawn = rng.uniform_in(0.0, 2.0 * std::f64::consts::PI);
        let wind_dir = match params.wind_direction {
            WindDirection::Uniform => wind_drawn,
            WindDirection::Fixed => params.wind_direction_deg.to_radians(),
        };
        let tide_speed_mps = rng.uniform_in(params.tide_speed_min_mps, params.tide_speed_max_mps);
        let phase_drawn = rng.uniform_in(0.0, 2.0 * std::f64::consts::PI);
        let orientation_drawn = (rng.uniform() * 8.0) as u8;
        let (tide_phase_rad, tide_orientation) = match params.tide {
            TideDraw::PerScenario => (phase_drawn, orientation_drawn),
            TideDraw::Fixed => (0.0, 0),
        };
        let draw = ScenarioDraw {
            origin_cell,
            wind_mps: (
                wind_speed * libm::cos(wind_dir),
                wind_speed * libm::sin(wind_dir),
            ),
            tide_speed_mps,
            tide_phase_rad,
            tide_orientation,
            steps: rng.int_in(params.steps_min, params.steps_max),
        };
        let tide = TideField::rosenbrock(
            n,
            draw.tide_orientation,
            draw.tide_speed_mps / params.cell_size_m,
        );
        let mut sim = Simulation {
            params: params.clone(),
            land,
            tide,
            draw,
            rng,
            particles: Vec::with_capacity(params.initial_particles as usize * 2),
            cells: Vec::with_capacity(params.initial_particles as usize * 2),
            proposed: Vec::new(),
            per_cell: vec![0; n * n],
            step: 0,
            emitted: 0,
            left_map: 0,
        };
        sim.release(params.initial_particles, params.spill_radius_cells);
        Ok(sim)
    }

    /// The scenario's random draws.
    pub fn draw(&self) -> &ScenarioDraw {
        &self.draw
    }

    /// The particles afloat.
    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    /// Particles placed by the source so far, initial release included.
    pub fn emitted(&self) -> u64 {
        self.emitted
    }

    /// Particles that have left the map so far.
    pub fn left_map(&self) -> u64 {
        self.left_map
    }

    /// Steps simulated so far.
    pub fn steps_done(&self) -> u32 {
        self.step
    }

    /// Simulated time [s].
    pub fn time_s(&self) -> f64 {
        f64::from(self.step) * self.params.time_step_s
    }

    /// The land mask.
    pub fn land(&self) -> &LandMask {
        &self.land
    }

    /// The tidal current at peak tide.
    pub fn tide(&self) -> &TideField {
        &self.tide
    }

    fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let n = self.params.grid_cells as usize;
        if x >= 0.0 && y >= 0.0 && x < n as f64 && y < n as f64 {
            Some(y as usize * n + x as usize)
        } else {
            None
        }
    }

    /// Places up to `count` particles around the origin with spread `sigma_cells`; a particle
    /// drawn outside the map, on land or in a full cell is not released.
    fn release(&mut self, count: u32, sigma_cells: f64) {
        let (r, c) = self.draw.origin_cell;
        let (cx, cy) = (c as f64 + 0.5, r as f64 + 0.5);
        let cap = self.params.max_particles_per_cell as u16;
        for _ in 0..count {
            let x = cx + sigma_cells * self.rng.normal();
            let y = cy + sigma_cells * self.rng.normal();
            if let Some(cell) = self.cell_of(x, y)
                && self.land.water[cell]
                && self.per_cell[cell] < cap
            {
                self.per_cell[cell] += 1;
                self.particles.push(Particle { x, y });
                self.cells.push(cell as u32);
                self.emitted += 1;
            }
        }
    }

    /// Advances the model by one time step.
    pub fn step(&mut self) {
        let p = &self.params;
        let dt = p.time_step_s;
        let to_cells = dt / p.cell_size_m;
        let drift_x = p.wind_drift_factor * self.draw.wind_mps.0 * to_cells;
        let drift_y = p.wind_drift_factor * self.draw.wind_mps.1 * to_cells;
        let walk = (6.0 * p.diffusivity_m2_per_s * dt).sqrt() / p.cell_size_m;
        let tide_scale = modulation(self.time_s(), p.tide_period_s, self.draw.tide_phase_rad) * dt;
        let cap = p.max_particles_per_cell as u16;

        // Two passes: every particle's proposed position first (no particle depends on another,
        // so the tide's lookups of many particles overlap), then the moves, one after another
        // (the per-cell cap makes them sequential). The random draws keep their order.
        let mut proposed = std::mem::take(&mut self.proposed);
        proposed.clear();
        proposed.extend(self.particles.iter().map(|&Particle { x, y }| {
            let (tu, tv) = self.tide.velocity(x, y);
            let mut nx = x + drift_x + tide_scale * tu;
            let mut ny = y + drift_y + tide_scale * tv;
            if walk > 0.0 {
                let (ux, uy) = self.rng.symmetric_pair();
                nx += walk * ux;
                ny += walk * uy;
            }
            (nx, ny)
        }));
        let mut kept = 0;
        for (i, &(nx, ny)) in proposed.iter().enumerate() {
            let Particle { x, y } = self.particles[i];
            let from = self.cells[i] as usize;
            let (moved, cell) = match self.cell_of(nx, ny) {
                None => {
                    self.per_cell[from] -= 1;
                    self.left_map += 1;
                    continue;
                }
                Some(to) if to == from => (Particle { x: nx, y: ny }, from),
                Some(to) if self.land.water[to] && self.per_cell[to] < cap => {
                    self.per_cell[from] -= 1;
                    self.per_cell[to] += 1;
                    (Particle { x: nx, y: ny }, to)
                }
                Some(_) => (Particle { x, y }, from),
            };
            self.particles[kept] = moved;
            self.cells[kept] = cell as u32;
            kept += 1;
        }
        self.proposed = proposed;
        self.particles.truncate(kept);
        self.cells.truncate(kept);
        self.step += 1;

        if (self.particles.len() as u64) < u64::from(self.params.max_particles) {
            let room = u64::from(self.params.max_particles) - self.particles.len() as u64;
            let count = u64::from(self.params.emission_per_step).min(room) as u32;
            let spread = self.params.emission_spread_cells;
            self.release(count, spread);
        }
    }

    /// Particle counts per cell, row-major.
    pub fn counts(&self) -> Vec<f32> {
        self.per_cell.iter().map(|&c| f32::from(c)).collect()
    }

    /// The current frame as a field in [0, 1]: counts, Gaussian filter, land zeroed, min-max.
    pub fn field(&self) -> Field {
        rasterise(&self.counts(), &self.land, self.params.raster_sigma_cells)
    }
}

/// One generated scenario: the ground-truth field and what produced it.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub seed: u64,
    pub field: Field,
    pub land: LandMask,
    pub draw: ScenarioDraw,
    /// Particles afloat in the last frame.
    pub particles: usize,
}

/// Generates the scenario of `seed`: draws it, runs its steps, rasterises the last frame.
pub fn generate(params: &ScenarioParams, seed: u64) -> Result<Scenario, ScenarioError> {
    let mut sim = Simulation::new(params, seed)?;
    for _ in 0..sim.draw.steps {
        sim.step();
    }
    Ok(Scenario {
        seed,
        field: sim.field(),
        draw: sim.draw.clone(),
        particles: sim.particles.len(),
        land: sim.land,
    })
}
