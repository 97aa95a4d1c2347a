"""Parameters of ``geotruss-state-publisher`` (node name ``truss_state_publisher``): the schema
shared with the launcher.  ROS-free.  Defaults for the graphs:
``geotruss_recording/config/state_publisher.yaml``.
"""

from __future__ import annotations

from geotruss_core.param_schema import Param, Schema

NODE_NAME = "truss_state_publisher"

SCHEMA = Schema(
    NODE_NAME,
    {
        "state_topic": Param(str, "truss_state", description="TrussState input (relative name)"),
        "joint_states_topic": Param(
            str, "joint_states", description="sensor_msgs/JointState output (relative name)"
        ),
        "frame_prefix": Param(
            str,
            "",
            description="put in front of every TF frame name (odom, base_link, node_*), e.g. "
            "'robot1/' when two robots share /tf",
        ),
        "qos_depth": Param(int, 50, min=1, max=10000, description="queue depth of each topic"),
    },
)
