"""Bring-up: the graph launcher ``geotruss-launch``, the graph table ``config/graphs.yaml`` and
the ROS 2 launch files ``launch/{sim,robot}.launch.py``."""
