"""The graphs of ``config/graphs.yaml`` as ROS 2 launch descriptions (``launch/<graph>.launch.py``,
used by ``ros2 launch`` in the Docker image), checked exactly as ``geotruss-launch`` checks them."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import params_for_node

from .graph_table import (
    check_namespace,
    default_graph_file,
    load_graphs,
    load_schema,
    resolve_params_file,
    substitute,
    with_live_view,
)


def generate_launch_description(graph_name: str, graph_file: str | Path | None = None) -> Any:
    """A ``launch.LaunchDescription`` for a graph of the same graph file (used by
    ``launch/<graph>.launch.py``). Launch arguments: ``params_dir``, ``domain_id``,
    ``discovery_range`` (LOCALHOST unless given), ``namespace`` (of every node), ``live``
    (``true``: add the Foxglove live view) and ``live_port``. The parameters are checked
    exactly as by ``geotruss-launch``; any node's exit shuts the whole launch down."""
    # (in the venv, mypy and Python see geotruss_bringup/launch/ as a namespace package `launch`)
    from launch import LaunchDescription  # type: ignore[attr-defined,unused-ignore]
    from launch.actions import (
        DeclareLaunchArgument,
        ExecuteProcess,
        OpaqueFunction,
        SetEnvironmentVariable,
        Shutdown,
    )
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    gfile = Path(graph_file) if graph_file else default_graph_file()

    def setup(context: Any) -> list[Any]:
        graph = load_graphs(gfile)[graph_name]
        if LaunchConfiguration("live").perform(context).lower() in ("1", "true", "yes"):
            graph = with_live_view(graph, int(LaunchConfiguration("live_port").perform(context)))
        ns = check_namespace(LaunchConfiguration("namespace").perform(context))
        pdir_text = LaunchConfiguration("params_dir").perform(context)
        pdir = Path(pdir_text) if pdir_text else None
        rng = rosenv.check_discovery_range(
            LaunchConfiguration("discovery_range").perform(context) or "LOCALHOST"
        )
        dom = LaunchConfiguration("domain_id").perform(context)
        actions: list[Any] = [SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", rng)]
        if dom:
            actions.append(
                SetEnvironmentVariable("ROS_DOMAIN_ID", str(rosenv.check_domain_id(dom)))
            )
        for spec in graph.nodes:
            files = [str(resolve_params_file(f, spec, graph, pdir)) for f in spec.params]
            values, origin = params_for_node(files, spec.name, ns or "/")
            values.update(spec.parameters)
            if spec.schema:
                load_schema(spec.schema, graph, spec).check_values(values, origin)
            on_exit = Shutdown(reason=f"node '{spec.name}' exited")
            if spec.command is not None:
                cmd = [substitute(a, graph) for a in spec.command]
                ros = ["--ros-args"] + (["-r", f"__ns:={ns}"] if ns else [])
                ros += ["-r", f"__node:={spec.name}"] if spec.remap_name else []
                for f in files:
                    ros += ["--params-file", f]
                actions.append(
                    ExecuteProcess(
                        cmd=cmd + spec.args + ros,
                        name=spec.name,
                        output="screen",
                        additional_env=spec.env,
                        on_exit=on_exit,
                    )
                )
                continue
            parameters: list[Any] = list(files)
            if spec.parameters:
                parameters.append(dict(spec.parameters))
            extra = {"name": spec.name} if spec.remap_name else {}  # name= renames all nodes
            actions.append(
                Node(
                    package=spec.package,
                    executable=spec.executable,
                    parameters=parameters,
                    arguments=spec.args,
                    output="screen",
                    additional_env=spec.env or None,
                    on_exit=on_exit,
                    namespace=ns or None,
                    **extra,
                )
            )
        return actions

    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_dir",
                default_value="",
                description="directory searched first for the params files",
            ),
            DeclareLaunchArgument(
                "domain_id",
                default_value="",
                description="ROS_DOMAIN_ID for all nodes (default: inherited)",
            ),
            DeclareLaunchArgument(
                "namespace",
                default_value="",
                description="ROS namespace of every node (default: the root namespace)",
            ),
            DeclareLaunchArgument(
                "live", default_value="false", description="true: add the Foxglove live view"
            ),
            DeclareLaunchArgument(
                "live_port", default_value="8765", description="the live view's WebSocket port"
            ),
            DeclareLaunchArgument(
                "discovery_range",
                default_value="LOCALHOST",
                description="LOCALHOST (default) or SUBNET to widen discovery",
            ),
            SetEnvironmentVariable(
                "RMW_IMPLEMENTATION", os.environ.get("RMW_IMPLEMENTATION", rosenv.DEFAULT_RMW)
            ),
            OpaqueFunction(function=setup),
        ]
    )
