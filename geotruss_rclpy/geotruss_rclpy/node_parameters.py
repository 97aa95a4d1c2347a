"""A :class:`geotruss_core.param_schema.Schema` on an rclpy node: declare, describe, refuse.

The schema itself is ROS-free (the launcher and ROS-free tools read the same YAML with it);
this module is its rclpy side::

    values = declare_parameters(self, SCHEMA)      # dict name -> value; raises ParamError
    self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from geotruss_core.param_schema import Param, ParamError, Schema, params_files_from_argv

_TYPES = {
    "bool": ParameterType.PARAMETER_BOOL,
    "int": ParameterType.PARAMETER_INTEGER,
    "float": ParameterType.PARAMETER_DOUBLE,
    "str": ParameterType.PARAMETER_STRING,
    "bool[]": ParameterType.PARAMETER_BOOL_ARRAY,
    "int[]": ParameterType.PARAMETER_INTEGER_ARRAY,
    "float[]": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "str[]": ParameterType.PARAMETER_STRING_ARRAY,
}


_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


def floating_point_range(p: Param) -> list[FloatingPointRange]:
    """The rcl range of a bounded scalar float parameter (``[]`` when it has none).

    rcl ranges are closed, and rclpy accepts a value within a relative 1e-6 of either edge, so an
    open bound of the schema appears here as its closed bound: rcl refuses everything clearly
    outside, and the schema's on-set callback (:func:`set_parameters_callback`) refuses the edge
    itself. A missing bound is the largest finite double, so that rcl, like the schema, refuses
    infinities. A parameter that allows non-finite values gets no rcl range: rcl would refuse NaN.
    """
    if p.base != "float" or p.is_array or p.allow_nonfinite:
        return []
    if p.min is None and p.max is None:
        return []
    lo = -math.inf if p.min is None else float(p.min)
    hi = math.inf if p.max is None else float(p.max)
    big = 1.7976931348623157e308  # sys.float_info.max, written out for the descriptor's readers
    return [FloatingPointRange(from_value=max(lo, -big), to_value=min(hi, big), step=0.0)]


def integer_range(p: Param) -> list[IntegerRange]:
    """The rcl range of a bounded scalar int parameter (``[]`` when it has none).

    Integers make open bounds exact: ``(0, 10)`` is ``[1, 9]``; a missing bound is the int64
    limit. ``step=0`` means any integer in the range.
    """
    if p.base != "int" or p.is_array or (p.min is None and p.max is None):
        return []
    lo, hi = _INT64_MIN, _INT64_MAX
    if p.min is not None:
        lo = math.floor(p.min) + 1 if p.min_open else math.ceil(p.min)
    if p.max is not None:
        hi = math.ceil(p.max) - 1 if p.max_open else math.floor(p.max)
    return [IntegerRange(from_value=max(lo, _INT64_MIN), to_value=min(hi, _INT64_MAX), step=0)]


def parameter_descriptor(schema: Schema, name: str) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter: type, description with unit, the valid values
    as text (``additional_constraints``) and, for bounded scalar numbers, the rcl range that
    ``ros2 param describe`` and rqt show and rcl enforces."""
    p = schema.params[name]
    desc = p.description or name
    return ParameterDescriptor(
        name=name,
        type=_TYPES[str(p.kind)],
        description=f"{desc} [{p.unit}]" if p.unit else desc,
        additional_constraints=p.valid_range(),
        read_only=p.read_only,
        floating_point_range=floating_point_range(p),
        integer_range=integer_range(p),
    )


def declare_parameters(node: Node, schema: Schema) -> dict[str, Any]:
    """Declare every parameter of ``schema`` on ``node`` and return the checked values.

    Values given with ``--params-file``/``-p`` override the defaults. A value of the wrong type
    or out of range raises :class:`ParamError` naming the parameter, the file(s) passed on the
    command line and the valid range; let it end the node's ``main`` with a non-zero exit code.
    """
    files = params_files_from_argv(sys.argv)
    src = f"{', '.join(files)}: " if files else ""
    out: dict[str, Any] = {}
    for name, p in schema.params.items():
        where = f"{src}{node.get_name()}.ros__parameters.{name}"
        try:
            param = node.declare_parameter(name, p.default, parameter_descriptor(schema, name))
        except InvalidParameterTypeException as exc:
            raise ParamError(f"{where}: wrong type ({exc}); valid: {p.valid_range()}") from None
        except InvalidParameterValueException as exc:
            # rcl refused the given value through the descriptor's range: say it the schema's way
            given = getattr(node, "_parameter_overrides", {}).get(name)
            if given is not None:
                p.check(given.value, where)
            raise ParamError(f"{where}: invalid value ({exc}); valid: {p.valid_range()}") from None
        out[name] = p.check(param.value, where)
    return out


def set_parameters_callback(
    schema: Schema, apply: Callable[[dict[str, Any]], None] | None = None
) -> Callable[[list[Any]], SetParametersResult]:
    """A callback for ``node.add_on_set_parameters_callback``.

    It rejects (``successful=False`` with the reason) any value of the wrong type, out of range,
    or for a read-only parameter; when all are valid it calls ``apply({name: value})`` (if
    given) and accepts. Parameters not in the schema (use_sim_time ...) pass through.
    """

    def callback(parameters: list[Any]) -> SetParametersResult:
        changes: dict[str, Any] = {}
        try:
            for prm in parameters:
                if prm.name in schema.params and schema.params[prm.name].read_only:
                    raise ParamError(f"{schema.node_name}.{prm.name}: read-only parameter")
                if prm.name in schema.params:
                    changes[prm.name] = schema.check_value(prm.name, prm.value)
            if apply is not None and changes:
                apply(changes)
        except ParamError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback
