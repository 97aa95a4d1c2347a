<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geotruss_experiments</name>
  <version>0.1.0</version>
  <description>Experiment runners on top of every package: sim-in-the-loop climbs (geotruss-sim-run), hardware-in-the-loop climbs along the CAN path (geotruss-hil-run), the closed-loop controller benchmark and the capability map (geotruss-capability).</description>
  <maintainer email="geotruss@example.com">GeoTrussRover maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geotruss_msgs</exec_depend>
  <exec_depend>geotruss_core</exec_depend>
  <exec_depend>geotruss_rclpy</exec_depend>
  <exec_depend>geotruss_planner</exec_depend>
  <exec_depend>geotruss_control</exec_depend>
  <exec_depend>geotruss_sim</exec_depend>
  <exec_depend>geotruss_hw</exec_depend>
  <exec_depend>geotruss_recording</exec_depend>
  <exec_depend>geotruss_bringup</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
