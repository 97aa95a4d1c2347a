"""A :class:`geotruss_core.param_schema.Schema` on an rclpy node: declare, describe, refuse.

The schema itself is ROS-free (the launcher and ROS-free tools read the same YAML with it);
this module is its rclpy side::

    values = declare_parameters(self, SCHEMA)      # dict name -> value; raises ParamError
    self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from geotruss_core.param_schema import ParamError, Schema, params_files_from_argv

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


def parameter_descriptor(schema: Schema, name: str) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter: type, description with unit, valid range."""
    p = schema.params[name]
    desc = p.description or name
    return ParameterDescriptor(
        name=name,
        type=_TYPES[str(p.kind)],
        description=f"{desc} [{p.unit}]" if p.unit else desc,
        additional_constraints=p.valid_range(),
        read_only=p.read_only,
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
