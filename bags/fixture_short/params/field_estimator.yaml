field_estimator:
  ros__parameters:
    model: myopic
    weights_dir: models/ensemble
    gp:
      constant_init: 1.0
      length_scale_init: 10.0
      noise_init: 0.1
      constant_bounds:
      - 0.001
      - 1000.0
      length_scale_bounds:
      - 0.001
      - 10000.0
      noise_bounds:
      - 0.00001
      - 0.1
      restarts: 2
      seed: 0
      max_iterations: 100
    myopic:
      neighbours: 10
      power: 2.0
