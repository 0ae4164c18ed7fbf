# ROS 2 interface package: `colcon build --packages-select asv_msgs` on a vessel computer
# gives `ros2 topic echo` the types of our custom topics.
cmake_minimum_required(VERSION 3.8)
project(asv_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Observation.msg"
  "msg/MissionStatus.msg"
  "msg/MapInfo.msg"
  "msg/MapMetrics.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
