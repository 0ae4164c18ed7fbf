# Parameters of the planner node. ROS 2 parameter-file form; nested keys are the dotted ROS
# parameter names (mcts.simulations). Every key is optional; an unknown key is an error.
# The authors' code preset: each choice of the authors' code where it differs from the paper's text.
planner:
  ros__parameters:
    algorithm: mcts              # eps_greedy | value_greedy | uncertainty_greedy | mcts | orienteering
    budget_cells: 300.0          # Euclidean path length of a mission [cells]
    uncertainty_source: total_std  # the map the planners maximise: epistemic_variance
                                 # (paper) | epistemic_std | total_std: sqrt(epi + ale) (authors' code)
    reward_halfwidth_cells: 0.0  # MCTS and orienteering credit a move with the cells within this
                                 # distance of it [cells] (0: the cells it crosses; else >= 1)
    search_until_oil: false      # true: MCTS and orienteering fly uncertainty greedy's legs until a
                                 # reading shows oil, then plan ahead (params/; not the authors' code)
    sensor_sampling: longer_axis   # must equal sensor_sim's sensor.sampling (scenario.yaml)
    seed: 0                      # seed of the planners' random choices
    state_file: ""               # node: mission checkpoint, resumed after a restart ("": none)
    map_origin:                  # the map origin on the Earth (WGS84), for waypoint_geo; the same
      latitude_deg: 37.05        # as waypoint_follower's (asv launch refuses a mismatch)
      longitude_deg: -6.95
      altitude_m: 0.0
    watchdog:                    # node: a segment that does not complete (a waypoint or reading lost)
      resend_after_s: 2.0        # no progress this long [wall s]: the waypoint is sent again (then 2x, 4x, ...)
      decide_after_s: 30.0       # arrived, map short of readings this long [wall s]: decide on it
      navigation_map_s: 10.0     # at the start, wait this long for /asv/navigation_map (land) [wall s]
      waypoint_subscribers: 1    # before the first waypoint, wait for this many waypoint subscriptions (asv launch: all it starts)
      status_subscribers: 0      # ... and this many status subscriptions (asv launch: its monitor's and recorder's, 2)
      start_wait_s: 20.0         # ... at most this long [wall s]
    greedy:
      radius_cells: 30.0         # candidates within this distance (eps/value/uncertainty greedy)
    eps_greedy:
      epsilon_start: 0.10        # linear decay to epsilon_end over decay_steps decisions
      epsilon_end: 0.01
      decay_steps: 100
      inverted: true             # true: the authors' code (random with probability 1 - epsilon)
    value_greedy:
      times_uncertainty: true    # true: the authors' code (argmax of mean x uncertainty)
    mcts:
      simulations: 2000
      exploration_c: 1.414       # UCT constant
      discount: 0.8                # the paper and the authors' code
      radius_min_cells: 1.0      # adaptive branching radius bounds (paper eq. adaptive_radius)
      radius_max_cells: 4.0
      radius_epsilon: 0.001
      radius_scale: linear       # map_mean: the paper's equation on sigma / mean sigma | absolute (literal:
                                 # r = r_max whenever sigma < 1) | linear (the authors' code: r_min where the
                                 # normalised sigma > 0.8, else r_max - round((r_max - r_min) sigma))
      radius_from: information_map  # sigma from the uncertainty map | information_map (authors' code:
                                 # zero at observed cells, so the vessel's own cell steps at r_max)
      rollout: random            # greedy (towards the most informative cell) | random (authors' code)
      final_choice: best_mean    # most_visited | best_mean (authors' code)
      visit_marks: disc          # cells a simulated move gains and marks: track | swath (marks their 8 neighbours)
                                 # | disc (the authors' code: each new crossed cell reads itself and its 4
                                 # neighbours, anneal_radius 1; compass moves only)
      uct_values: raw            # Q in UCT: normalised among siblings | raw (the authors' code)
      actions: compass           # compass (8 moves of the adaptive radius: the paper, the authors' code) |
                                 # legs (straight legs to the sub-grid cells of most information per cell)
      leg_grid_cells: 3          # with legs: sub-grid spacing of leg ends [cells]
      leg_reach_cells: 15.0      # with legs: longest leg [cells]
      leg_candidates: 8          # with legs: legs per node (1-16)
      leg_discount: 0.95         # with legs: gamma per radius_max_cells of travel
      actuation_cells: 0.0       # plan followed before searching again (0: search every move, the paper)
      rollout_cutoff: 0.01       # depth = budget left, cut where gamma^depth < this
      tree_reuse: false          # the authors' code keeps a subtree only if its simulated state equals the real
                                 # one, which its visited sets (discs) never do: a fresh tree at every call
      rebuild_threshold: 0.0001  # rebuild when mean |change| of the rebuild_on map exceeds this
      rebuild_on: uncertainty    # information_map (normalised) | uncertainty (the raw map: the authors' code)
    orienteering:
      horizon_cells: 30.0
      actuation_cells: 5.0       # path followed before replanning
      subgrid_step_cells: 2      # candidate sub-grid
      starts: 1                  # greedy constructions (authors' experiments: 1)
      max_iterations: 200        # hill-climbing moves
