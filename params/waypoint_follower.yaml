# Parameters of the waypoint_follower node: a kinematic vessel that drives straight to its latest
# waypoint at a constant speed, one step per /clock tick. ROS 2 parameter-file form.
waypoint_follower:
  ros__parameters:
    speed_mps: 2.0               # cruise speed over ground
    arrival_tolerance_m: 0.01    # a waypoint this close counts as reached
    start_x_m: 1262.5            # start in the map frame: the centre of cell (50, 50) of 25 m cells
    start_y_m: 1262.5            # (asv launch sets it to the mission's start cell)
    state_file: ""               # checkpoint for a restarted node (asv launch: DIR/follower_state.json)
    tf_subscribers: 0            # before the first odometry, wait for this many /tf subscriptions
                                 # (asv launch: its recorder's, 1)
    start_wait_s: 20.0           # ... at most this long [wall s]
    map_origin:                  # the map origin (outer corner of cell (0, 0)) on the Earth, WGS84:
      latitude_deg: 37.05        # a sample site off Huelva (Spain); set the mission area's own
      longitude_deg: -6.95       # (the planner's map_origin must be the same)
      altitude_m: 0.0            # height of the water surface above the ellipsoid
    fix_std_m: 0.5               # std of the simulated satellite fix's position (its covariance)
