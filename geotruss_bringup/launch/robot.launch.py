r"""ROS 2 launch file for the 'robot' graph (Docker image / a ROS install with colcon):

    ros2 launch geotruss_bringup robot.launch.py \
        [params_dir:=DIR] [domain_id:=N] [discovery_range:=SUBNET] \
        [namespace:=robot_a] [live:=true] [live_port:=8765]

The nodes, executables and parameter files come from geotruss_bringup/config/graphs.yaml, the same
table that `geotruss-launch robot` uses; parameters are checked the same way before anything starts,
and the exit of any node shuts the whole graph down.
"""

from geotruss_bringup.launch_description import generate_launch_description as _graph


def generate_launch_description():
    return _graph("robot")
