"""The ROS-free core below every GeoTrussRover package (imports no rclpy).

- :mod:`.truss` -- the one truss model: graph, closure, rigidity, statics, contact, tasks,
  morphology sets and knot solves;
- :mod:`.step_plan` -- value types that cross package boundaries (configurations, phase plans,
  truss-state and actuator-command samples);
- :mod:`.param_schema` -- typed, range-checked node parameters (the rclpy side is
  :mod:`geotruss_rclpy.node_parameters`);
- :mod:`.ros_environment` -- the DDS rule and process defaults, ROS domain-id reservation;
- :mod:`.errors` -- :class:`~.errors.GeoTrussError`, the root of every package's errors.
"""
