planner:
  ros__parameters:
    algorithm: value_greedy
    budget_cells: 20.0
    uncertainty_source: total_std
    sensor_sampling: track_length
    seed: 0
    state_file: bags/fixture_short/planner_state.json
    watchdog:
      resend_after_s: 2.0
      decide_after_s: 30.0
    greedy:
      radius_cells: 30.0
    eps_greedy:
      epsilon_start: 0.1
      epsilon_end: 0.01
      decay_steps: 100
      inverted: false
    value_greedy:
      times_uncertainty: false
    mcts:
      simulations: 2000
      exploration_c: 1.414
      discount: 0.8
      radius_min_cells: 1.0
      radius_max_cells: 4.0
      radius_epsilon: 0.001
      radius_scale: map_mean
      radius_from: uncertainty
      rollout: greedy
      final_choice: most_visited
      rollout_cutoff: 0.01
      tree_reuse: true
      rebuild_threshold: 0.0001
      rebuild_on: information_map
    orienteering:
      horizon_cells: 30.0
      actuation_cells: 5.0
      subgrid_step_cells: 2
      starts: 5
      max_iterations: 200
