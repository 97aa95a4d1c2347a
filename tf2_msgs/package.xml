<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>The tf2 messages (TFMessage, TF2Error) and the FrameGraph service, built from the
    upstream ROS 2 interface definitions (ros2/geometry2) for the pip-wheel ROS 2 install, which
    has no tf2_msgs. A ROS install takes tf2_msgs from its distribution instead.</description>
  <maintainer email="geotruss@example.com">GeoTrussRover maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <url type="repository">https://github.com/ros2/geometry2</url>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
