cmake_minimum_required(VERSION 3.16)
project(vehicle_dcc_msgs)

# ROS 2 from Python wheels (a venv as the underlay): see the file; a no-op on a ROS install from apt.
include(cmake/wheel_toolchain.cmake)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ChamberPressures.msg"
  "msg/StrokeState.msg"
  "msg/ValveCommand.msg"
  "msg/CornerTelemetry.msg"
  "msg/StrokeReference.msg"
  "msg/BusStatistics.msg"
  "msg/TopicTraffic.msg"
  "msg/BodyState.msg"
  "msg/CornerState.msg"
  "msg/PlantState.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
