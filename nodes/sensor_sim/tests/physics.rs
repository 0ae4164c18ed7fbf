//! Physical checks of the spill model: diffusion spreads as 2 D t, wind drifts the centroid at
//! drift_factor x wind, particles are conserved, land and cell caps hold, seeds are reproducible.
#![allow(clippy::unwrap_used)]

use sensor_sim::{LandMaskKind, ScenarioParams, Simulation, generate};

/// A large, empty sea with one instantaneous point release: nothing but the process under test.
fn point_release(n_particles: u32) -> ScenarioParams {
    ScenarioParams {
        grid_cells: 400,
        spill_margin_cells: 190,
        initial_particles: n_particles,
        spill_radius_cells: 0.0,
        emission_per_step: 0,
        max_particles_per_cell: 65_535,
        wind_speed_min_mps: 0.0,
        wind_speed_max_mps: 0.0,
        tide_speed_min_mps: 0.0,
        tide_speed_max_mps: 0.0,
        ..ScenarioParams::default()
    }
}

/// Mean and variance per axis of the particle cloud [m, m^2].
fn moments(sim: &Simulation, cell_m: f64) -> ((f64, f64), (f64, f64)) {
    let ps = sim.particles();
    let n = ps.len() as f64;
    let (mx, my) = ps
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.x * cell_m, y + p.y * cell_m));
    let (mx, my) = (mx / n, my / n);
    let (vx, vy) = ps.iter().fold((0.0, 0.0), |(x, y), p| {
        (
            x + (p.x * cell_m - mx).powi(2),
            y + (p.y * cell_m - my).powi(2),
        )
    });
    ((mx, my), (vx / (n - 1.0), vy / (n - 1.0)))
}

#[test]
fn diffusion_alone_grows_the_variance_by_2_d_t_per_axis() {
    let n = 20_000;
    let p = point_release(n);
    let mut sim = Simulation::new(&p, 11).unwrap();
    assert_eq!(sim.particles().len(), n as usize);
    for checkpoint in [25, 50, 100] {
        while sim.steps_done() < checkpoint {
            sim.step();
        }
        let (_, (vx, vy)) = moments(&sim, p.cell_size_m);
        let expected = 2.0 * p.diffusivity_m2_per_s * sim.time_s();
        // Relative standard error of a sample variance: sqrt(2 / n) = 1 %; allow 5 of them.
        for v in [vx, vy] {
            assert!(
                (v / expected - 1.0).abs() < 0.05,
                "after {checkpoint} steps: variance {v:.0} m^2, 2 D t = {expected:.0} m^2"
            );
        }
        assert_eq!(sim.left_map(), 0);
    }
}

#[test]
fn wind_alone_drifts_the_centroid_at_drift_factor_times_wind() {
    let mut p = point_release(2_000);
    p.wind_speed_min_mps = 2.0;
    p.wind_speed_max_mps = 2.0;
    p.diffusivity_m2_per_s = 0.0;
    let mut sim = Simulation::new(&p, 5).unwrap();
    let (start, _) = moments(&sim, p.cell_size_m);
    for _ in 0..100 {
        sim.step();
    }
    let (end, (vx, vy)) = moments(&sim, p.cell_size_m);
    let (wx, wy) = sim.draw().wind_mps;
    assert!((wx.hypot(wy) - 2.0).abs() < 1e-12);
    let t = sim.time_s();
    let expected = (p.wind_drift_factor * wx * t, p.wind_drift_factor * wy * t);
    // No randomness in the motion: the cloud moves as one, to rounding.
    assert!(
        (end.0 - start.0 - expected.0).abs() < 1e-6,
        "{end:?} {start:?} {expected:?}"
    );
    assert!((end.1 - start.1 - expected.1).abs() < 1e-6);
    assert!(vx < 1e-12 && vy < 1e-12);

    // With diffusion on top, the centroid still drifts with the wind (standard error
    // sqrt(2 D t / n) = 2.1 m here; allow 5 of them).
    p.diffusivity_m2_per_s = 7.5;
    p.initial_particles = 20_000;
    let mut sim = Simulation::new(&p, 5).unwrap();
    let (start, _) = moments(&sim, p.cell_size_m);
    for _ in 0..100 {
        sim.step();
    }
    let (end, _) = moments(&sim, p.cell_size_m);
    let t = sim.time_s();
    let (wx, wy) = sim.draw().wind_mps;
    let se = (2.0 * p.diffusivity_m2_per_s * t / 20_000.0).sqrt();
    assert!((end.0 - start.0 - p.wind_drift_factor * wx * t).abs() < 5.0 * se);
    assert!((end.1 - start.1 - p.wind_drift_factor * wy * t).abs() < 5.0 * se);
}

#[test]
fn particles_are_only_created_by_emission_and_lost_by_leaving_the_map() {
    for (mask, seed) in [
        (LandMaskKind::Open, 1),
        (LandMaskKind::Border, 2),
        (LandMaskKind::Port, 3),
    ] {
        let p = ScenarioParams {
            land_mask: mask,
            wind_speed_min_mps: 4.0,
            wind_speed_max_mps: 6.0,
            ..ScenarioParams::default()
        };
        let mut sim = Simulation::new(&p, seed).unwrap();
        let cap = p.max_particles_per_cell as f32;
        for _ in 0..200 {
            sim.step();
            let afloat = sim.particles().len() as u64;
            assert_eq!(afloat, sim.emitted() - sim.left_map(), "{mask:?}");
            let counts = sim.counts();
            assert_eq!(counts.iter().sum::<f32>() as u64, afloat);
            assert!(counts.iter().all(|&c| c <= cap));
            for part in sim.particles() {
                assert!(
                    sim.land().is_water(part.y as usize, part.x as usize),
                    "{mask:?}"
                );
            }
        }
        match mask {
            // A closed basin keeps every particle; strong wind pushes some off an open map.
            LandMaskKind::Border => assert_eq!(sim.left_map(), 0),
            LandMaskKind::Open => assert!(sim.left_map() > 0),
            LandMaskKind::Port => {}
        }
        // The source keeps emitting (20 per step) beyond the initial burst.
        assert!(sim.emitted() > u64::from(p.initial_particles) + 100 * 20);
    }
}

#[test]
fn the_source_stops_at_max_particles() {
    // A closed basin, so that nothing leaves and the count only grows.
    let p = ScenarioParams {
        max_particles: 2_500,
        land_mask: LandMaskKind::Border,
        ..ScenarioParams::default()
    };
    let mut sim = Simulation::new(&p, 8).unwrap();
    for _ in 0..100 {
        sim.step();
        assert!(sim.particles().len() <= 2_500);
    }
    assert_eq!(sim.particles().len(), 2_500);
}

#[test]
fn fields_are_normalised_and_zero_on_land() {
    for mask in [LandMaskKind::Open, LandMaskKind::Port] {
        let p = ScenarioParams {
            land_mask: mask,
            ..ScenarioParams::default()
        };
        for seed in 0..5 {
            let s = generate(&p, seed).unwrap();
            assert_eq!(s.field.data.len(), 100 * 100);
            assert!(s.field.data.iter().all(|v| (0.0..=1.0).contains(v)));
            let max = s.field.data.iter().cloned().fold(0.0f32, f32::max);
            assert!((max - 1.0).abs() < 1e-6, "max {max}");
            for (v, &w) in s.field.data.iter().zip(&s.land.water) {
                assert!(w || *v == 0.0);
            }
            // A spill covers a plausible part of the map: neither a dot nor everything.
            let oiled = s.field.data.iter().filter(|&&v| v > 0.05).count();
            assert!((100..8000).contains(&oiled), "seed {seed}: {oiled} cells");
        }
    }
}

#[test]
fn same_seed_same_field_and_different_seeds_differ() {
    let p = ScenarioParams::default();
    let a = generate(&p, 42).unwrap();
    let b = generate(&p, 42).unwrap();
    let bits = |f: &[f32]| f.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.field.data), bits(&b.field.data));
    assert_eq!(a.draw, b.draw);
    let c = generate(&p, 43).unwrap();
    assert_ne!(bits(&a.field.data), bits(&c.field.data));
}

#[test]
fn wind_tide_and_duration_are_drawn_per_scenario() {
    let p = ScenarioParams::default();
    let draws: Vec<_> = (0..200)
        .map(|s| Simulation::new(&p, s).unwrap().draw().clone())
        .collect();
    let speeds: Vec<f64> = draws
        .iter()
        .map(|d| d.wind_mps.0.hypot(d.wind_mps.1))
        .collect();
    assert!(speeds.iter().all(|s| (0.5..=3.0).contains(s)));
    assert!(speeds.iter().any(|&s| s < 1.0) && speeds.iter().any(|&s| s > 2.5));
    for quadrant in 0..4 {
        assert!(draws.iter().any(|d| {
            let a = d
                .wind_mps
                .1
                .atan2(d.wind_mps.0)
                .rem_euclid(std::f64::consts::TAU);
            (a / std::f64::consts::FRAC_PI_2) as i32 == quadrant
        }));
    }
    assert!(draws.iter().all(|d| (50..=200).contains(&d.steps)));
    assert!(draws.iter().any(|d| d.steps < 70) && draws.iter().any(|d| d.steps > 180));
    let orientations: std::collections::BTreeSet<u8> =
        draws.iter().map(|d| d.tide_orientation).collect();
    assert_eq!(orientations.len(), 8);
}

#[test]
fn bad_parameters_are_errors_naming_the_key() {
    let cases: [(&str, ScenarioParams); 4] = [
        (
            "scenario.diffusivity_m2_per_s",
            ScenarioParams {
                diffusivity_m2_per_s: -1.0,
                ..ScenarioParams::default()
            },
        ),
        (
            "scenario.grid_cells",
            ScenarioParams {
                grid_cells: 0,
                ..ScenarioParams::default()
            },
        ),
        (
            "scenario.steps_min",
            ScenarioParams {
                steps_min: 300,
                ..ScenarioParams::default()
            },
        ),
        (
            "scenario.cell_size_m",
            ScenarioParams {
                cell_size_m: f64::NAN,
                ..ScenarioParams::default()
            },
        ),
    ];
    for (key, p) in cases {
        let err = Simulation::new(&p, 1).unwrap_err().to_string();
        assert!(err.contains(key), "{key}: {err}");
    }
}

#[test]
fn the_authors_family_has_origins_on_the_diagonal_one_wind_and_one_tide() {
    use sensor_sim::{OriginKind, TideDraw, WindDirection};
    let quick = ScenarioParams {
        steps_min: 1,
        steps_max: 3,
        initial_particles: 10,
        ..ScenarioParams::default()
    };
    let family = ScenarioParams {
        origin: OriginKind::Diagonal,
        wind_direction: WindDirection::Fixed,
        wind_direction_deg: 30.0,
        wind_speed_min_mps: 2.0,
        wind_speed_max_mps: 2.0,
        tide: TideDraw::Fixed,
        ..quick.clone()
    };
    let mut origins = std::collections::BTreeSet::new();
    let mut default_off_diagonal = 0;
    for seed in 0..30 {
        let d = Simulation::new(&family, seed).unwrap().draw().clone();
        let base = Simulation::new(&quick, seed).unwrap().draw().clone();
        assert_eq!(d.origin_cell.0, d.origin_cell.1, "seed {seed}");
        assert!((10..90).contains(&d.origin_cell.0), "{:?}", d.origin_cell);
        origins.insert(d.origin_cell);
        let (cos, sin) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        assert!(
            (d.wind_mps.0 - 2.0 * cos).abs() < 1e-12 && (d.wind_mps.1 - 2.0 * sin).abs() < 1e-12
        );
        assert_eq!((d.tide_phase_rad, d.tide_orientation), (0.0, 0));
        // The options replace draws; they do not move the others.
        assert_eq!(d.steps, base.steps);
        assert_eq!(d.tide_speed_mps, base.tide_speed_mps);
        default_off_diagonal += usize::from(base.origin_cell.0 != base.origin_cell.1);
    }
    assert!(origins.len() >= 15, "{} distinct origins", origins.len());
    assert!(default_off_diagonal >= 25, "{default_off_diagonal}");
}
