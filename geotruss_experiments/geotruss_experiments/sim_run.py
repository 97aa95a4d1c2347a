"""``geotruss-sim-run``: one sim-in-the-loop step traversal through the whole ROS graph.

    geotruss-sim-run --height H [--scenario NAME] [--controller pg|ps|rf] [--json FILE]
                     [--render FILE] [--timeout S] [--out DIR] [--real-time-factor X]

1. Starts the ``sim`` graph of ``geotruss_bringup/config/graphs.yaml`` (planner, controller, sim
   bridge, recorder) as separate processes with :mod:`geotruss_bringup.launcher`, on a ROS
   domain id reserved for this run and DDS discovery limited to this machine; each node's
   output goes to ``OUT/logs/<node>.log``.
2. Requests the plan through ``/plan_step`` (height, source height, recompute policy and member
   force limit of the scenario; the planner keeps its own friction: perturbations are not told),
   waits until the sim has put the robot at the plan's start pose and the controller tracks it.
3. Runs until a verdict is reached: all four wheels on the top for the scenario's dwell (+0.5 s)
   with the controller's restoration finished, a tip-over, the controller finished without it,
   the scenario's sim-time limit, ``--timeout``
   of wall time, or a node dying.  Then stops every process (the recorder closes the MCAP).
4. Applies the pass rule (:func:`geotruss_recording.verdict.evaluate_run`) to the recorded,
   noise-free state (``/sim/truth`` when the scenario adds measurement noise, else
   ``/truss_state``) from the moment the robot was placed; QP times and E_perp/E come from the
   recorded ``/controller_status`` (:mod:`geotruss_recording.analyze`).
5. ``--render FILE`` (.mp4 or .gif) replays the recorded states into MuJoCo afterwards and
   writes the side-camera animation (headless EGL), so rendering never slows the run.

The graph and its supervisor are :mod:`.sim_graph`, the watch of steps 2-3 :mod:`.climb_watch`,
the judgement and the animation :mod:`.run_evaluation`; this module is the command line and
the result's JSON and summary lines.

Exit codes: 0 passed, 1 failed (the reason is printed and in the JSON), 2 bad input.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_bringup import graph_table
from geotruss_core import ros_environment as rosenv
from geotruss_experiments.climb_watch import LiveRun, drive
from geotruss_experiments.run_evaluation import evaluate, render
from geotruss_experiments.sim_graph import PROG, LogFileSupervisor, build_graph, log
from geotruss_sim.errors import ScenarioError, SimError
from geotruss_sim.scenarios import get_scenario

EXIT_PASS, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2
CONTROLLERS = ("pg", "ps", "rf")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Plan a step, climb it in MuJoCo through the ROS graph, and judge "
        "the run (exit 0 pass, 1 fail, 2 bad input).",
    )
    ap.add_argument("--height", type=float, required=True, help="step height H [m]")
    ap.add_argument(
        "--scenario",
        default=None,
        help="scenario in geotruss_sim/config/scenarios.yaml (default: the first one "
        "of that height, else a plain step)",
    )
    ap.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="pg",
        help="pg: primitive-guided QP, ps: primitive subspace, rf: reference-free",
    )
    ap.add_argument("--json", type=Path, default=None, help="write the result JSON here")
    ap.add_argument(
        "--render",
        type=Path,
        default=None,
        help="write an animation (.mp4 or .gif) from the fixed side camera",
    )
    ap.add_argument("--timeout", type=float, default=1800.0, help="wall-time limit [s]")
    ap.add_argument("--plan-timeout", type=float, default=600.0, help="wall time for planning [s]")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run directory for the MCAP and logs (default runs/sim_<scenario>_...)",
    )
    ap.add_argument(
        "--real-time-factor",
        type=float,
        default=0.0,
        help="cap on sim speed (0 = as fast as the controller keeps up)",
    )
    ap.add_argument("--render-fps", type=float, default=5.0, help="animation frame rate")
    ap.add_argument(
        "--support-distance",
        type=float,
        default=None,
        help="the planner's support distance [m] (default: its configured 0.035; the sim rocked "
        "off a wheel at 0.017)",
    )
    ap.add_argument(
        "--member-force-limit",
        type=float,
        default=None,
        help="every member's thrust limit F_max [N], in the sim, the plan request and the pass "
        "rule (default: the scenario's; the truss model's 54 N unless the scenario sets one)",
    )
    ap.add_argument(
        "--pipelined",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the sim steps while the controller computes: one period (20 ms) of actuation "
        "delay, as on the CAN bus, and a higher real-time factor on two cores (default: on; "
        "--no-pipelined answers every state before stepping)",
    )
    ap.add_argument(
        "--live",
        action="store_true",
        help="serve the run to Foxglove while it runs (the live view node: 3D truss, wheel "
        "loads, phase, member forces); open ws://127.0.0.1:PORT in Foxglove",
    )
    ap.add_argument(
        "--live-port", type=int, default=8765, help="the live view's WebSocket port (8765)"
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        scenario = get_scenario(args.scenario, args.height)
        if args.member_force_limit is not None:
            scenario = replace(scenario, member_force_limit=args.member_force_limit)
        if not (args.timeout > 0 and args.plan_timeout > 0 and args.real_time_factor >= 0):
            raise ScenarioError("--timeout and --plan-timeout must be > 0, --real-time-factor >= 0")
        if args.render is not None and args.render.suffix.lower() not in (".mp4", ".gif"):
            raise ScenarioError(f"--render {args.render}: use a .mp4 or .gif file name")
    except ScenarioError as err:
        log(f"error: {err}")
        return EXIT_BAD_INPUT
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    default_out = Path("runs") / f"sim_{scenario.name}_{args.controller}_{stamp}"
    out_dir = (args.out or default_out).resolve()
    mcap = out_dir / "run.mcap"
    log(
        f"scenario '{scenario.name}' (H={scenario.height:.3f} m), controller {args.controller}; "
        f"run directory {out_dir}"
    )
    try:
        graph = build_graph(
            scenario,
            args.controller,
            mcap,
            args.real_time_factor,
            pipelined=args.pipelined,
            support_distance=args.support_distance,
        )
        if args.live:
            graph = graph_table.with_live_view(graph, args.live_port)
    except graph_table.GraphError as err:
        log(f"error: {err}")
        return EXIT_BAD_INPUT
    with rosenv.reserve_domain_id() as domain_id:
        rosenv.apply(domain_id=domain_id)
        try:
            nodes = graph_table.resolve_graph(graph, None, rosenv.ros_env(domain_id=domain_id))
        except graph_table.GraphError as err:
            log(f"error: {err}")
            return EXIT_BAD_INPUT
        log(
            f"starting graph 'sim' on ROS_DOMAIN_ID={domain_id} (discovery LOCALHOST); "
            f"logs in {out_dir / 'logs'}"
        )
        sup = LogFileSupervisor(graph, nodes, out_dir / "logs")
        if args.live:
            log(f"live view: ws://127.0.0.1:{args.live_port} (Foxglove: Open connection)")
        live = LiveRun()
        try:
            if sup.start():
                drive(
                    scenario, sup, live, wall_timeout=args.timeout, plan_timeout=args.plan_timeout
                )
            else:
                live.stop_reason = f"node {sup.died} could not start"
        except KeyboardInterrupt:
            live.stop_reason = "interrupted (Ctrl-C)"
        finally:
            log(f"stopping the graph ({live.stop_reason})")
            sup.stop()
    result = evaluate(scenario, args.controller, live, mcap)
    result["pipelined"] = bool(args.pipelined)  # one period of actuation delay (the default)
    if args.render is not None and math.isfinite(live.t_start) and mcap.is_file():
        try:
            result["render"] = render(
                scenario, mcap, args.render.resolve(), live.t_start, args.render_fps
            )
        except SimError as err:
            result["render"] = f"failed: {err}"
            log(f"render failed: {err}")
    text = json.dumps(_clean(result), indent=2, allow_nan=False)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    (out_dir / "result.json").parent.mkdir(parents=True, exist_ok=True)
    (out_dir / "result.json").write_text(text + "\n")
    verdict = "PASS" if result["passed"] else "FAIL"
    qp = result["qp_solve_ms"]
    print(
        f"{verdict}: {scenario.name} H={scenario.height:.3f} m, controller {args.controller}: "
        f"{result['reason']}"
    )
    print(
        f"  time to traverse {_fmt(result['time_to_traverse_s'], 's')}, RTF "
        f"{_fmt(result['real_time_factor'])}, peak member force "
        f"{_fmt(result['peak_member_force_N'], 'N')}, min stroke reserve "
        f"{_fmt(None if result['min_stroke_reserve_m'] is None else 1e3 * result['min_stroke_reserve_m'], 'mm')}, "  # noqa: E501
        f"E_perp/E {_fmt(result['E_perp_over_E'])}, QP solve median/p99 "
        f"{_fmt(qp['median'])}/{_fmt(qp['p99'], 'ms')}"
    )
    print(f"  recording: {mcap}")
    if "render" in result:
        print(f"  animation: {result['render']}")
    if args.json is not None:
        print(f"  result: {args.json}")
    return EXIT_PASS if result["passed"] else EXIT_FAIL


def _fmt(v: Any, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.3g}{(' ' + unit) if unit else ''}"


def _clean(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return _clean(o.item())
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    return o


if __name__ == "__main__":
    raise SystemExit(main())
