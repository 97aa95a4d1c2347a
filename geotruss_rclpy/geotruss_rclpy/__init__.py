"""rclpy helpers every GeoTrussRover node uses (this package imports rclpy; the core does not).

- :mod:`.msg_conversions` -- geotruss_msgs messages <-> :mod:`geotruss_core.step_plan` types;
- :mod:`.node_parameters` -- a :class:`geotruss_core.param_schema.Schema` declared on a node;
- :mod:`.spin_wait` -- the direct wait on a node's busy subscriptions and timers.
"""
