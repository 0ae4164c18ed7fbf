# Parameters of the waypoint_follower node: a kinematic vessel that drives straight to its latest
# waypoint at a constant speed, one step per /clock tick. ROS 2 parameter-file form.
waypoint_follower:
  ros__parameters:
    speed_mps: 2.0               # cruise speed over ground
    arrival_tolerance_m: 0.01    # a waypoint this close counts as reached
    start_x_m: 1262.5            # start in the map frame: the centre of cell (50, 50) of 25 m cells
    start_y_m: 1262.5            # (asv launch sets it to the mission's start cell)
