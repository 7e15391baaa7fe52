cmake_minimum_required(VERSION 3.8)
project(tdcr_msgs_py)

# colcon / ament_cmake build on a ROS 2 distribution (Jazzy).
# The same package.xml and msg/ are also built with pip (setup.py + pyproject.toml) against
# the ROS 2 Jazzy wheels from PyPI; keep both in sync: every file in msg/ and srv/ must be
# listed here (tests/tdcr_msgs_py/test_msgs_build.py checks it).

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Configuration.msg"
  "msg/RobotDesign.msg"
  "msg/SofteningCommand.msg"
  "msg/SofteningState.msg"
  "msg/StabilityMargin.msg"
  "srv/ForwardStatics.srv"
  "srv/InverseStatics.srv"
  "srv/SetSofteningCommand.srv"
  "srv/Stability.srv"
  "srv/TipStiffness.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()
