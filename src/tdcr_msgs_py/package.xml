<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tdcr_msgs_py</name>
  <version>0.1.0</version>
  <description>
    ROS 2 message and service definitions of the planar tendon-driven continuum robot (TDCR)
    stack. Builds with colcon (ament_cmake, rosidl_generate_interfaces) on a ROS 2 distribution,
    or with pip (setup.py + pyproject.toml) against the ROS 2 Jazzy wheels from PyPI.
  </description>
  <maintainer email="tdcr-maintainers@example.com">TDCR stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
