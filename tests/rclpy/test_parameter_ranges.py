"""Schema ranges reach the rcl ParameterDescriptor (floating_point_range / integer_range), so that
`ros2 param describe` and rqt show them and rcl itself refuses an out-of-range set."""

from __future__ import annotations

import math
import sys

import pytest

from geotruss_core.param_schema import Param, Schema
from geotruss_rclpy.node_parameters import (
    declare_parameters,
    floating_point_range,
    integer_range,
    parameter_descriptor,
)

SCHEMA = Schema(
    "ranged",
    {
        "rate_hz": Param(float, 50.0, min=1.0, max=500.0, unit="Hz"),
        "gain": Param(float, 0.5, min=0.0, max=1.0, min_open=True),
        "speed": Param(float, 0.1, min=0.0),
        "free": Param(float, 0.1),
        "horizon": Param(int, 10, min=1),
        "slot": Param(int, 3, min=0, max=10, min_open=True, max_open=True),
        "weights": Param("float[]", [1.0, 2.0], length=2, min=0.0),
    },
)


def test_bounded_scalars_get_closed_rcl_ranges() -> None:
    (r,) = floating_point_range(SCHEMA.params["rate_hz"])
    assert (r.from_value, r.to_value, r.step) == (1.0, 500.0, 0.0)
    (g,) = floating_point_range(SCHEMA.params["gain"])  # open bound: closed in rcl, schema refuses
    assert (g.from_value, g.to_value) == (0.0, 1.0)
    (s,) = floating_point_range(SCHEMA.params["speed"])  # no upper bound: largest finite double
    assert s.from_value == 0.0 and s.to_value == sys.float_info.max
    assert floating_point_range(SCHEMA.params["free"]) == []
    (h,) = integer_range(SCHEMA.params["horizon"])
    assert (h.from_value, h.to_value, h.step) == (1, 2**63 - 1, 0)
    (k,) = integer_range(SCHEMA.params["slot"])  # open integer bounds are exact
    assert (k.from_value, k.to_value) == (1, 9)
    desc = parameter_descriptor(SCHEMA, "weights")  # rcl applies ranges to scalars only
    assert list(desc.floating_point_range) == [] and list(desc.integer_range) == []
    nonfinite = Param(float, 0.0, min=0.0, allow_nonfinite=True)
    assert floating_point_range(nonfinite) == []  # rcl would refuse NaN


def test_rcl_refuses_out_of_range_through_the_descriptor(ros_env) -> None:
    """No on-set callback is installed: only the descriptor's ranges can refuse these."""
    import rclpy
    from rclpy.parameter import Parameter

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]), args=[])
    try:
        node = rclpy.create_node("ranged", context=context)
        declare_parameters(node, SCHEMA)
        desc = node.describe_parameter("rate_hz")
        assert desc.floating_point_range[0].to_value == 500.0
        for name, value in (
            ("rate_hz", 1000.0),
            ("rate_hz", 0.5),
            ("speed", -1.0),
            ("speed", math.inf),
            ("horizon", 0),
            ("slot", 10),
            ("slot", 0),
        ):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, (name, value)
            assert "out of range" in result.reason, result.reason
            assert node.get_parameter(name).value == SCHEMA.params[name].default
        for name, value in (("rate_hz", 500.0), ("horizon", 7), ("slot", 9), ("speed", 3.0)):
            assert node.set_parameters([Parameter(name, value=value)])[0].successful, name
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("value", [0.0, 1000.0])
def test_declaring_an_out_of_range_override_fails(ros_env, value) -> None:
    """A -p override outside the range is refused when the parameter is declared."""
    import rclpy

    from geotruss_core.param_schema import ParamError

    context = rclpy.Context()
    rclpy.init(
        context=context,
        domain_id=int(ros_env["ROS_DOMAIN_ID"]),
        args=["--ros-args", "-p", f"rate_hz:={value}"],
    )
    try:
        node = rclpy.create_node("ranged", context=context)
        with pytest.raises(ParamError, match="rate_hz"):
            declare_parameters(node, SCHEMA)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
