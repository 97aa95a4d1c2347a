"""``geotruss-launch``: start a named node graph as separate processes, with YAML parameters.

    geotruss-launch GRAPH [--params-dir DIR] [--domain-id N] [--discovery-range LOCALHOST|SUBNET]
                          [--namespace NS] [--live [--live-port PORT]] [--graph-file FILE]
                          [--dry-run]

``--namespace NS`` starts every node in namespace ``/NS`` (topics, services and node names
resolve under it; ``/clock``, ``/rosout``, ``/tf`` stay global). ``--live`` adds the live-view
node (:data:`.graph_table.LIVE_VIEW_NODE`): a Foxglove WebSocket server on ``--live-port``.

The graphs are data: ``geotruss_bringup/config/graphs.yaml`` (or ``--graph-file``)::

The graphs are data (:mod:`.graph_table` reads them); :mod:`.process_supervisor` runs them.
forwarded to every node; when one node dies the others are stopped, the dead node is named and
the launcher exits 1. Process groups are killed at the end, so no node leaves orphans.

Exit codes: 0 stopped on request (Ctrl-C, SIGTERM); 1 a node died or could not start;
2 bad input (unknown graph, missing or malformed YAML, a parameter of the wrong type).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from geotruss_core import ros_environment as rosenv

from .graph_table import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    PROG,
    GraphError,
    check_namespace,
    default_graph_file,
    load_graphs,
    log,
    resolve_graph,
    with_live_view,
)
from .process_supervisor import Supervisor

# --- command line ---


def _graph_listing(graph_file: Path) -> str:
    try:
        graphs = load_graphs(graph_file)
    except GraphError as exc:
        return f"graphs: (cannot read the graph file: {exc})"
    width = max(len(g) for g in graphs)
    lines = [f"graphs (from {graph_file}):"]
    for g in graphs.values():
        nodes = ", ".join(n.name for n in g.nodes)
        lines.append(f"  {g.name.ljust(width)}  {g.description}".rstrip())
        lines.append(f"  {' ' * width}  nodes: {nodes}")
    return "\n".join(lines)


def _domain_id(text: str) -> int:
    try:
        return rosenv.check_domain_id(text)
    except rosenv.RosEnvError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _discovery(text: str) -> str:
    try:
        v = rosenv.check_discovery_range(text)
    except rosenv.RosEnvError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return v


def build_parser(graph_file: Path) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Start a GeoTrussRover node graph. Every node is a separate process, started\n"
        "from its console script with --ros-args --params-file <yaml>. Ctrl-C stops\n"
        "all of them; if one node dies, the others are stopped and the launcher\n"
        "names it and exits 1. Parameters are checked before anything starts.",
        epilog=_graph_listing(graph_file) + "\n\nexit codes: 0 stopped on request, 1 a node died "
        "or could not start, 2 bad input.\nDDS discovery stays on this machine "
        "(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless --discovery-range says otherwise.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("graph", metavar="GRAPH", help="name of the graph to start (see below)")
    ap.add_argument(
        "--params-dir",
        metavar="DIR",
        type=Path,
        help="look for the nodes' parameter files in DIR first (then in each package's config/)",
    )
    ap.add_argument(
        "--domain-id",
        metavar="N",
        type=_domain_id,
        help=f"ROS_DOMAIN_ID for every node, 0..{rosenv.MAX_DOMAIN_ID} (default: inherited)",
    )
    ap.add_argument(
        "--discovery-range",
        metavar="RANGE",
        type=_discovery,
        default=None,
        help="DDS discovery range: LOCALHOST (default: nothing leaves this machine) "
        "or SUBNET (explicitly widen discovery to the local network, e.g. on "
        "the robot computer)",
    )
    ap.add_argument(
        "--namespace",
        metavar="NS",
        default="",
        help="ROS namespace of every node, e.g. robot_a (default: the root namespace); "
        "a second robot on the same domain needs its own",
    )
    ap.add_argument(
        "--live",
        action="store_true",
        help="also start the live view: a Foxglove WebSocket server (3D truss, wheel loads, "
        "phase, member forces); open ws://127.0.0.1:PORT in Foxglove",
    )
    ap.add_argument(
        "--live-port",
        metavar="PORT",
        type=int,
        default=8765,
        help="port of the live view's WebSocket server (default 8765, Foxglove's default)",
    )
    ap.add_argument(
        "--graph-file",
        metavar="FILE",
        type=Path,
        default=graph_file,
        help=f"graph definitions (default: {graph_file})",
    )
    ap.add_argument(
        "--dry-run",
        action="store_true",
        help="check everything and print the node command lines, start nothing",
    )
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--graph-file", type=Path, default=None)
    known, _ = pre.parse_known_args(args_list)
    graph_file = known.graph_file or default_graph_file()
    ap = build_parser(graph_file)
    try:
        args = ap.parse_args(args_list)
    except SystemExit as exc:  # argparse: --help exits 0, bad usage exits 2
        return int(exc.code or 0)
    try:
        graphs = load_graphs(args.graph_file)
        if args.graph not in graphs:
            raise GraphError(
                f"unknown graph '{args.graph}' (graphs in {args.graph_file}: "
                f"{', '.join(sorted(graphs))})"
            )
        graph = graphs[args.graph]
        if args.params_dir is not None and not args.params_dir.is_dir():
            raise GraphError(f"--params-dir {args.params_dir}: no such directory")
        namespace = check_namespace(args.namespace)
        if args.live:
            graph = with_live_view(graph, args.live_port)
        env = rosenv.ros_env(discovery_range=args.discovery_range, domain_id=args.domain_id)
        nodes = resolve_graph(graph, args.params_dir, env, namespace)
    except GraphError as exc:
        log(f"error: {exc}")
        return EXIT_BAD_INPUT
    if args.discovery_range not in (None, "LOCALHOST"):
        log(
            f"DDS discovery widened explicitly: ROS_AUTOMATIC_DISCOVERY_RANGE="
            f"{args.discovery_range}"
        )
    elif (
        os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST").upper() != "LOCALHOST"
        and args.discovery_range is None
    ):
        log(
            "note: ROS_AUTOMATIC_DISCOVERY_RANGE from the environment is ignored; nodes use "
            "LOCALHOST (pass --discovery-range SUBNET to widen discovery)"
        )
    log(f"graph '{graph.name}': {rosenv.describe(env)}, namespace '{namespace or '/'}'")
    for rn in nodes:
        files = ", ".join(str(f) for f in rn.params_files) or "(none)"
        log(f"node '{rn.spec.name}': params {files}")
    if args.dry_run:
        for rn in nodes:
            print(" ".join(rn.argv), flush=True)
        return EXIT_OK
    return Supervisor(graph, nodes).run()


if __name__ == "__main__":
    sys.exit(main())
