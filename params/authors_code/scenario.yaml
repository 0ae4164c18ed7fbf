# The authors' code preset (params/authors_code/): every setting of the authors' public code that
# the reference notes list, where ours differ from the paper's text; a scenario family like
# their generator's (origins on the diagonal, one wind for the dataset, one tide, a land border).
# Parameters of the sensor_sim node: the oil-spill scenario generator and the point sensor.
# ROS 2 parameter-file form; nested keys are the dotted ROS parameter names (scenario.grid_cells).
# Every key is optional (defaults below); an unknown key is an error.
#
# Physical calibration: with 25 m cells and 60 s steps, D = 7.5 m^2/s gives a random-walk step std of
# sqrt(2 D dt) = 30 m = 1.2 cells, the authors' W_R = 1.2; wind drift 0.035 x 0.5-3 m/s is
# 0.04-0.25 cells per step (authors: W_W 0.2 x wind); tides of 0.05-0.15 m/s peak.
sensor_sim:
  ros__parameters:
    scenario:
      grid_cells: 100              # cells per side (the paper: 100 x 100)
      cell_size_m: 25.0            # [m]
      time_step_s: 60.0            # [s]
      steps_min: 50                # steps per scenario, drawn uniformly (authors: 50-200)
      steps_max: 200
      diffusivity_m2_per_s: 7.5    # horizontal eddy diffusivity (OpenDrift / GNOME examples: 10)
      wind_speed_min_mps: 1.75     # one wind for the dataset: speed fixed, direction fixed below
      wind_speed_max_mps: 1.75
      wind_drift_factor: 0.035     # OpenOil windage for oil
      tide_speed_min_mps: 0.1      # one tide: peak speed fixed, orientation and phase fixed below
      tide_speed_max_mps: 0.1
      tide_period_s: 44712.0       # M2, 12.42 h
      initial_particles: 2000      # initial burst (authors: N_PARTICLES 2000)
      spill_radius_cells: 3.0      # burst spread (authors: SPILL_RADIUS 3)
      emission_per_step: 20        # continuous release (authors: EMISSION_RATE 20)
      emission_spread_cells: 0.5
      max_particles: 50000         # the source stops at this many afloat (authors: MAX_FUEL)
      max_particles_per_cell: 50   # a move into a full cell is undone
      spill_margin_cells: 10       # source drawn in [10, 90)^2
      land_mask: border            # open (the paper) | border (authors' code, 8 cells) | port
      land_border_cells: 8
      raster_sigma_cells: 1.5      # Gaussian filter of the particle counts
      origin: diagonal             # spill source: anywhere (within the margin) | diagonal (row = column,
                                   # the authors' generator)
      wind_direction: fixed        # uniform per scenario | fixed (wind_direction_deg: one angle per
      wind_direction_deg: 45.0     # dataset, as the authors' generator) [deg ccw from east, blowing to]
      tide: fixed                  # per_scenario (orientation, phase drawn) | fixed (orientation 0, phase 0)
    sensor:
      noise_std: 0.01              # the authors' code (the paper: 0.1)
      sampling: longer_axis        # readings along a move: track_length (one per cell of path) |
                                   # cells_touched (every cell touched) | longer_axis (authors' code)
    seed: 8589934592               # scenario of the node's mission: the first held-out test seed (2^33)
    time_scale: 100.0              # /clock: sim seconds per wall second (live)
    clock_rate_hz: 50.0            # /clock ticks per wall second (live)
    state_file: ""                 # checkpoint for a restarted node (asv launch: DIR/sensor_state.json)
