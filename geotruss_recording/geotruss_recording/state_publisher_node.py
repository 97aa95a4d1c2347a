"""``geotruss-state-publisher``: the truss's standard topics, the job robot_state_publisher does
for a URDF robot.

Subscribes ``truss_state`` (geotruss_msgs/TrussState, from the sim node, the hardware bridge or
the HIL bridge) and publishes, per state and with its stamp:

- ``joint_states`` (sensor_msgs/JointState): the 21 members as prismatic joints and the 4 wheels
  as continuous joints (names, units and signs: :mod:`geotruss_core.truss.frames`); the wheel
  angles are integrated from the wheel speeds (TrussState carries no angle);
- ``/tf`` (tf2_msgs/TFMessage): ``odom -> base_link`` and ``base_link -> node_<N>`` for the 9
  nodes.  ``/tf`` is absolute by the tf2 convention (every robot shares it; ``frame_prefix``
  keeps two robots' frames apart).  No frame is fixed to another (every node moves with the
  truss's shape), so nothing is published on ``/tf_static``.

One node for every graph (sim, HIL, robot) instead of a copy in each state source: the sim node
and the bridges stay as they are, and a replayed bag's TrussState gets the same topics.  The
extra hop costs a DDS delivery; the control loop does not use these topics.

A state that does not convert (wrong array sizes, NaN) is dropped with a throttled warning; the
node stays up.  On SIGINT / SIGTERM the states already delivered are still answered
(:func:`geotruss_rclpy.spin_wait.drain`), so every state a recorder got has its JointState and
TF.  Parameters: :data:`geotruss_recording.state_publisher_params.SCHEMA`.
"""

from __future__ import annotations

import sys
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import ParamError
from geotruss_core.truss.frames import WheelAngles
from geotruss_core.truss.geometry import TrussModelError
from geotruss_msgs.msg import TrussState
from geotruss_rclpy import spin_wait
from geotruss_rclpy.msg_conversions import state_from_msg
from geotruss_rclpy.node_parameters import declare_parameters
from geotruss_rclpy.standard_msgs import joint_state, tf_message
from geotruss_rclpy.stop_signals import StopSignals
from tf2_msgs.msg import TFMessage

from .state_publisher_params import SCHEMA

TF_TOPIC = "/tf"


def _qos(depth: int) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


class StatePublisherNode(Node):
    """TrussState -> JointState + TF (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(SCHEMA.node_name, **kwargs)
        self._values = declare_parameters(self, SCHEMA)
        depth = int(self._values["qos_depth"])
        self._prefix = str(self._values["frame_prefix"])
        self._wheels = WheelAngles()
        self.published = 0
        self.dropped = 0
        self._joint_pub = self.create_publisher(
            JointState, str(self._values["joint_states_topic"]), _qos(depth)
        )
        self._tf_pub = self.create_publisher(TFMessage, TF_TOPIC, _qos(max(depth, 100)))
        self._sub = self.create_subscription(
            TrussState, str(self._values["state_topic"]), self._on_state, _qos(depth)
        )

    def _on_state(self, msg: TrussState) -> None:
        try:
            s = state_from_msg(msg)
            angles = self._wheels.update(s.stamp, s.wheel_speeds)
            joints = joint_state(s, angles)
            tf = tf_message(s, self._prefix)
        except TrussModelError as err:  # ConversionError is one
            self.dropped += 1
            self.get_logger().warning(
                f"truss_state dropped ({self.dropped} so far): {err}", throttle_duration_sec=5.0
            )
            return
        self._joint_pub.publish(joints)
        self._tf_pub.publish(tf)
        self.published += 1

    def busy_entities(self) -> tuple[list[Any], list[Any]]:
        """For :func:`geotruss_rclpy.spin_wait.spin`: the state subscription, no timer."""
        return [self._sub], []


def main(args: list[str] | None = None) -> int:
    rosenv.apply_for_node()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals().install()
    node = None
    try:
        node = StatePublisherNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spin_wait.spin_then_drain(node, executor, node.busy_entities, stop)
    except ParamError as err:
        print(f"geotruss-state-publisher: {err}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
