waypoint_follower:
  ros__parameters:
    speed_mps: 2.0
    arrival_tolerance_m: 0.01
    start_x_m: 1262.5
    start_y_m: 1262.5
