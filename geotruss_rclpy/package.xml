<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geotruss_rclpy</name>
  <version>0.1.0</version>
  <description>rclpy helpers every GeoTrussRover node uses: message to core-type conversions, declaring a parameter schema on a node, and the direct spin-wait of the 50 Hz loops.</description>
  <maintainer email="geotruss@example.com">GeoTrussRover maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>geotruss_msgs</exec_depend>
  <exec_depend>geotruss_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
