# Parameters of the field_estimator node. ROS 2 parameter-file form; nested keys are the dotted
# ROS parameter names (gp.restarts). Every key is optional; an unknown key is an error.
field_estimator:
  ros__parameters:
    model: ensemble              # ensemble (Deep Ensemble of U-Nets) | gp | myopic
    weights_dir: models/ensemble # ensemble.json + one safetensors file per member
    grid_cells: 100              # the maps' grid: cells per side (asv launch: scenario.grid_cells)
    cell_size_m: 25.0            # [m] (asv launch: scenario.cell_size_m)
    observations_durability: volatile  # volatile (any sensor) | transient_local (also readings kept from
                                 # before the node started: a respawn keeps them; asv launch with sensor_sim)
    state_file: ""               # every reading taken, appended; a restarted node takes them back
                                 # ("": none; asv launch: DIR/estimator_readings.jsonl)
    gp:                          # scikit-learn's C x RBF + White, as the authors ran it
      constant_init: 1.0
      length_scale_init: 10.0    # in coordinates normalised to [0, 1]
      noise_init: 0.1            # in normalised target units
      constant_bounds: [0.001, 1000.0]
      length_scale_bounds: [0.001, 10000.0]
      noise_bounds: [0.00001, 0.1]
      restarts: 2                # random log-uniform restarts after the initial values
      seed: 0
      max_iterations: 100        # L-BFGS iterations per start
    myopic:                      # kNN + inverse-distance weighting
      neighbours: 10
      power: 2.0
