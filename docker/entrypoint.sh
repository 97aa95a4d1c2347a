#!/usr/bin/env bash
# Source ROS 2 Jazzy and the GeoTrussRover workspace, then run the command
# (default: ros2 launch geotruss_bringup robot.launch.py).
set -e
source /opt/ros/jazzy/setup.bash
source /opt/geotruss/ros2_ws/install/setup.bash
exec "$@"
