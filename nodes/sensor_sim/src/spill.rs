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
use crate::lanes::{MAX_LANES, floor_lanes, low_u32s, vectors, whole_bits};
use crate::params::{OriginKind, ScenarioParams, TideDraw, WindDirection};
use crate::raster::rasterise;
use crate::tide::{TideField, modulation};
use asv_core::InvalidParam;
use asv_core::rng::SimRng;
use pulp::{Simd, WithSimd};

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
    /// Phase of the tidal modulation at t = 0 \[rad\].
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
    /// The particles afloat.
    cloud: Cloud,
    /// Cell index of each particle, parallel to `cloud`.
    cells: Vec<u32>,
    /// Scratch of `step`: each particle's position before the land and cap checks, its cell
    /// there (`OFF_MAP` if it left the map), its random walk's 64-bit draw and displacement.
    proposed: Cloud,
    targets: Vec<u32>,
    draws: Vec<u64>,
    walks: Cloud,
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
            cloud: Cloud::default(),
            cells: Vec::new(),
            proposed: Cloud::default(),
            targets: Vec::new(),
            draws: Vec::new(),
            walks: Cloud::default(),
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
    pub fn particles(&self) -> Vec<Particle> {
        let Cloud { x, y } = &self.cloud;
        x.iter().zip(y).map(|(&x, &y)| Particle { x, y }).collect()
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

    /// Simulated time \[s\].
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
        cell_in(self.params.grid_cells as usize, x, y)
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
                self.cloud.x.push(x);
                self.cloud.y.push(y);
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

        // Two passes: every particle's proposed position and cell first (no particle depends on
        // another, so the tide's lookups of many particles overlap; the random draws are made
        // beforehand, in their order), then the moves, one after another (the per-cell cap makes
        // them sequential).
        let count = self.cloud.len();
        let (mut proposed, mut targets, mut draws, mut walks) = (
            std::mem::take(&mut self.proposed),
            std::mem::take(&mut self.targets),
            std::mem::take(&mut self.draws),
            std::mem::take(&mut self.walks),
        );
        let walked = walk > 0.0;
        draws.resize(if walked { count } else { 0 }, 0);
        self.rng.fill_draws(&mut draws);
        walks.resize(draws.len());
        proposed.resize(count);
        targets.resize(count, 0);
        pulp::Arch::new().dispatch(Propose {
            step: Step {
                n: p.grid_cells as usize,
                tide: &self.tide,
                drift: (drift_x, drift_y),
                tide_scale,
            },
            walk,
            cloud: &self.cloud,
            draws: &draws,
            walks: &mut walks,
            proposed: &mut proposed,
            targets: &mut targets,
        });
        self.left_map += settle(
            &mut self.cloud,
            &mut self.cells,
            &proposed,
            &targets,
            &mut self.per_cell,
            &self.land.water,
            cap,
        );
        (self.proposed, self.targets, self.draws, self.walks) = (proposed, targets, draws, walks);
        self.step += 1;

        if (self.cloud.len() as u64) < u64::from(self.params.max_particles) {
            let room = u64::from(self.params.max_particles) - self.cloud.len() as u64;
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

/// Particle positions as two columns (x, y), so that vectors of them load and store whole.
#[derive(Debug, Clone, Default)]
struct Cloud {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Cloud {
    fn len(&self) -> usize {
        self.x.len()
    }

    /// `len` positions (new ones at the origin).
    fn resize(&mut self, len: usize) {
        self.x.resize(len, 0.0);
        self.y.resize(len, 0.0);
    }

    fn truncate(&mut self, len: usize) {
        self.x.truncate(len);
        self.y.truncate(len);
    }
}

/// The first pass of a step: every particle's proposed position and its cell there, run with the
/// CPU's vector instructions enabled (the same operations in the same order as without them).
struct Propose<'a> {
    step: Step<'a>,
    walk: f64,
    cloud: &'a Cloud,
    /// One 64-bit draw per particle, or none without a random walk.
    draws: &'a [u64],
    /// Scratch: each draw's displacement, as long as `draws`.
    walks: &'a mut Cloud,
    proposed: &'a mut Cloud,
    targets: &'a mut [u32],
}

impl WithSimd for Propose<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Propose {
            step,
            walk,
            cloud,
            draws,
            walks,
            proposed,
            targets,
        } = self;
        for ((&bits, wx), wy) in draws.iter().zip(&mut walks.x).zip(&mut walks.y) {
            let (ux, uy) = SimRng::symmetric_pair_of(bits);
            (*wx, *wy) = (walk * ux, walk * uy);
        }
        let walked = !draws.is_empty();
        let count = cloud.len();
        // Whole vectors of particles, then the rest one by one.
        let lanes = S::F64_LANES;
        let whole = if (2..=MAX_LANES).contains(&lanes) {
            count / lanes * lanes
        } else {
            0
        };
        let (x, y) = (vectors::<S>(&cloud.x, whole), vectors::<S>(&cloud.y, whole));
        let (wx, wy) = (vectors::<S>(&walks.x, whole), vectors::<S>(&walks.y, whole));
        let (px, py) = (
            S::as_mut_simd_f64s(&mut proposed.x[..whole]).0,
            S::as_mut_simd_f64s(&mut proposed.y[..whole]).0,
        );
        for (v, ((px, py), t)) in px
            .iter_mut()
            .zip(py.iter_mut())
            .zip(targets.chunks_exact_mut(lanes))
            .enumerate()
        {
            let walks = walked.then(|| (wx[v], wy[v]));
            let (nx, ny, cells) = step.propose_lanes(simd, x[v], y[v], walks);
            (*px, *py) = (nx, ny);
            t.copy_from_slice(&cells[..lanes]);
        }
        for (i, target) in targets.iter_mut().enumerate().skip(whole) {
            let walks = walked.then(|| (walks.x[i], walks.y[i]));
            (proposed.x[i], proposed.y[i], *target) = step.propose(cloud.x[i], cloud.y[i], walks);
        }
    }
}

/// What moves every particle alike in one step: the wind's drift and the tide of the moment.
struct Step<'a> {
    n: usize,
    tide: &'a TideField,
    drift: (f64, f64),
    tide_scale: f64,
}

impl Step<'_> {
    /// A particle's proposed position, given its random walk's displacement, and its cell there.
    #[inline(always)]
    fn propose(&self, x: f64, y: f64, walked: Option<(f64, f64)>) -> (f64, f64, u32) {
        let (tu, tv) = self.tide.velocity(x, y);
        let mut nx = x + self.drift.0 + self.tide_scale * tu;
        let mut ny = y + self.drift.1 + self.tide_scale * tv;
        if let Some((wx, wy)) = walked {
            (nx, ny) = (nx + wx, ny + wy);
        }
        let cell = cell_in(self.n, nx, ny).map_or(OFF_MAP, |c| c as u32);
        (nx, ny, cell)
    }

    /// [`Step::propose`] on every lane, the same operations in the same order: the proposed
    /// positions and their cells.
    #[inline(always)]
    fn propose_lanes<S: Simd>(
        &self,
        simd: S,
        x: S::f64s,
        y: S::f64s,
        walked: Option<(S::f64s, S::f64s)>,
    ) -> (S::f64s, S::f64s, [u32; MAX_LANES]) {
        let (tu, tv) = self.tide.velocity_lanes(simd, x, y);
        let scale = simd.splat_f64s(self.tide_scale);
        let mut nx = simd.add_f64s(
            simd.add_f64s(x, simd.splat_f64s(self.drift.0)),
            simd.mul_f64s(scale, tu),
        );
        let mut ny = simd.add_f64s(
            simd.add_f64s(y, simd.splat_f64s(self.drift.1)),
            simd.mul_f64s(scale, tv),
        );
        if let Some((wx, wy)) = walked {
            (nx, ny) = (simd.add_f64s(nx, wx), simd.add_f64s(ny, wy));
        }
        let (zero, edge) = (simd.splat_f64s(0.0), simd.splat_f64s(self.n as f64));
        let inside = simd.and_m64s(
            simd.and_m64s(
                simd.greater_than_or_equal_f64s(nx, zero),
                simd.greater_than_or_equal_f64s(ny, zero),
            ),
            simd.and_m64s(simd.less_than_f64s(nx, edge), simd.less_than_f64s(ny, edge)),
        );
        let cell = simd.add_f64s(
            simd.mul_f64s(floor_lanes(simd, ny), edge),
            floor_lanes(simd, nx),
        );
        let bits = simd.select_u64s(
            inside,
            whole_bits(simd, cell),
            simd.splat_u64s(u64::from(OFF_MAP)),
        );
        let index = low_u32s::<S>(bits);
        (nx, ny, index)
    }
}

/// The second pass of a step: the moves, one after another in the particles' order, each to its
/// proposed position and cell unless that cell is land or holds `cap` already. Particles that
/// left the map are dropped; returns how many.
fn settle(
    cloud: &mut Cloud,
    cells: &mut Vec<u32>,
    proposed: &Cloud,
    targets: &[u32],
    per_cell: &mut [u16],
    water: &[bool],
    cap: u16,
) -> u64 {
    let (mut kept, mut left) = (0, 0);
    for (i, &to) in targets.iter().enumerate() {
        let from = cells[i];
        if to == OFF_MAP {
            per_cell[from as usize] -= 1;
            left += 1;
            continue;
        }
        let goes = to == from || {
            let room = water[to as usize] && per_cell[to as usize] < cap;
            if room {
                per_cell[from as usize] -= 1;
                per_cell[to as usize] += 1;
            }
            room
        };
        let (source, cell) = if goes {
            (proposed, to)
        } else {
            (&*cloud, from)
        };
        let (x, y) = (source.x[i], source.y[i]);
        (cloud.x[kept], cloud.y[kept], cells[kept]) = (x, y, cell);
        kept += 1;
    }
    cloud.truncate(kept);
    cells.truncate(kept);
    left
}

/// The `targets` entry of a particle that left the map.
const OFF_MAP: u32 = u32::MAX;

/// The row-major cell of an `n x n` map that holds (x, y), if any.
#[inline(always)]
fn cell_in(n: usize, x: f64, y: f64) -> Option<usize> {
    if x >= 0.0 && y >= 0.0 && x < n as f64 && y < n as f64 {
        Some(y as u32 as usize * n + x as u32 as usize)
    } else {
        None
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
        particles: sim.cloud.len(),
        land: sim.land,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first pass on `simd` for `particles`, with and without a random walk.
    fn propose_on<S: Simd>(
        simd: S,
        sim: &Simulation,
        particles: &[Particle],
        draws: &[u64],
    ) -> Vec<(u64, u64, u32)> {
        let cloud = Cloud {
            x: particles.iter().map(|p| p.x).collect(),
            y: particles.iter().map(|p| p.y).collect(),
        };
        let (mut proposed, mut walks) = (Cloud::default(), Cloud::default());
        proposed.resize(particles.len());
        walks.resize(draws.len());
        let mut targets = vec![0; particles.len()];
        simd.vectorize(Propose {
            step: Step {
                n: sim.params.grid_cells as usize,
                tide: &sim.tide,
                drift: (0.031, -0.47),
                tide_scale: 37.5,
            },
            walk: 0.93,
            cloud: &cloud,
            draws,
            walks: &mut walks,
            proposed: &mut proposed,
            targets: &mut targets,
        });
        (0..particles.len())
            .map(|i| (proposed.x[i].to_bits(), proposed.y[i].to_bits(), targets[i]))
            .collect()
    }

    #[test]
    fn every_instruction_set_proposes_the_scalar_code_s_moves_bit_for_bit() {
        let params = ScenarioParams::default();
        let sim = Simulation::new(&params, 11).expect("default parameters are valid");
        let n = f64::from(params.grid_cells);
        let mut rng = SimRng::new(2);
        // Anywhere on the map and a little beyond it, whole and half cells, the edges.
        let mut particles: Vec<Particle> = (0..997)
            .map(|_| Particle {
                x: rng.uniform_in(-2.0, n + 2.0),
                y: rng.uniform_in(-2.0, n + 2.0),
            })
            .collect();
        for v in [0.0, 0.5, 1.0, 49.5, 50.0, n - 1.0, n - 0.5, n, -0.0, -1e-12] {
            particles.push(Particle { x: v, y: 50.0 });
            particles.push(Particle { x: 50.0, y: v });
            particles.push(Particle { x: v, y: v });
        }
        let mut draws = vec![0; particles.len()];
        rng.fill_draws(&mut draws);
        for draws in [&draws[..], &[]] {
            let scalar = propose_on(pulp::Scalar::new(), &sim, &particles, draws);
            assert!(scalar.iter().any(|m| m.2 == OFF_MAP));
            assert!(scalar.iter().filter(|m| m.2 != OFF_MAP).count() > 900);
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(v3) = pulp::x86::V3::try_new() {
                    assert_eq!(propose_on(v3, &sim, &particles, draws), scalar, "AVX2");
                }
                if let Some(v4) = pulp::x86::V4::try_new() {
                    assert_eq!(propose_on(v4, &sim, &particles, draws), scalar, "AVX-512");
                }
            }
        }
    }
}
