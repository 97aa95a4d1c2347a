# tf2_msgs, the ROS 2 interface package of geometry2, built here from its interface definitions
# because it is not on PyPI (geometry_msgs is). The .msg/.srv text and the package name are
# upstream's, so the type hashes and the wire format equal those of ros-jazzy-tf2-msgs. On a ROS
# install tf2_msgs comes from apt (rosdep key tf2_msgs); this copy is for the pip-wheel venv and
# the colcon workspace built against it. Not built: the LookupTransform action (nothing here
# serves it).
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
