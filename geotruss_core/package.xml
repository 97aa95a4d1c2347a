<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geotruss_core</name>
  <version>0.1.0</version>
  <description>The ROS-free core below every GeoTrussRover package: the truss model (graph, closure, rigidity, statics, contact, tasks, morphology sets, knot solves), the step-plan value types, typed parameter schemas, the ROS environment rules and the error root. Imports no rclpy.</description>
  <maintainer email="geotruss@example.com">GeoTrussRover maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>casadi-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
