<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tdcr_softening</name>
  <version>0.1.0</version>
  <description>
    Stiffness softening of the planar tendon-driven continuum robot (TDCR): plans tendon
    tension ramps along the stiffness-versus-tension curve of tdcr_model, checks their
    feasibility against the critical (buckling) forces, and brings up the whole graph with one
    command.
  </description>
  <maintainer email="tdcr-maintainers@example.com">TDCR stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tdcr_model</exec_depend>
  <exec_depend>tdcr_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rviz2</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>tdcr_driver</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
