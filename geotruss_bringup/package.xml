<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geotruss_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up: the graph launcher (geotruss-launch), the graph table config/graphs.yaml and the ROS 2 launch files of the sim and robot graphs.</description>
  <maintainer email="geotruss@example.com">GeoTrussRover maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>geotruss_core</exec_depend>
  <exec_depend>geotruss_planner</exec_depend>
  <exec_depend>geotruss_control</exec_depend>
  <exec_depend>geotruss_hw</exec_depend>
  <exec_depend>geotruss_recording</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
