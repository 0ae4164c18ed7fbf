sensor_sim:
  ros__parameters:
    scenario:
      grid_cells: 100
      cell_size_m: 25.0
      time_step_s: 60.0
      steps_min: 50
      steps_max: 200
      diffusivity_m2_per_s: 7.5
      wind_speed_min_mps: 0.5
      wind_speed_max_mps: 3.0
      wind_drift_factor: 0.035
      tide_speed_min_mps: 0.05
      tide_speed_max_mps: 0.15
      tide_period_s: 44712.0
      initial_particles: 2000
      spill_radius_cells: 3.0
      emission_per_step: 20
      emission_spread_cells: 0.5
      max_particles: 50000
      max_particles_per_cell: 50
      spill_margin_cells: 10
      land_mask: open
      land_border_cells: 8
      raster_sigma_cells: 1.5
    sensor:
      noise_std: 0.1
      sampling: track_length
    seed: 8589934592
    time_scale: 100.0
    clock_rate_hz: 50.0
