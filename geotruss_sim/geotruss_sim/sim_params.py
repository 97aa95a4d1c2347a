"""Parameters of the sim bridge node (ROS-free schema; the launcher checks sim.yaml with it)."""

from __future__ import annotations

from typing import Any

from geotruss_core.param_schema import Param, Schema
from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT

from .errors import ScenarioError
from .scenarios import DEFAULT_SCENARIO_FILE, Friction, Scenario, get_scenario

SCHEMA = Schema(
    "sim",
    {
        "scenario": Param(str, "source", description="scenario name in scenarios.yaml"),
        "scenario_file": Param(str, "", description="scenario file ('' = the package's)"),
        "height": Param(
            float,
            0.0,
            min=0.0,
            max=GEOMETRIC_HEIGHT_LIMIT,
            unit="m",
            description="step height H (0 = the scenario's)",
        ),
        "friction": Param(
            float,
            0.0,
            min=0.0,
            max=3.0,
            description="friction of every surface (0 = the scenario's)",
        ),
        "member_force_limit": Param(
            float,
            0.0,
            min=0.0,
            max=10000.0,
            unit="N",
            description="member thrust limit F_max (0 = the scenario's)",
        ),
        "real_time_factor": Param(
            float,
            0.0,
            min=0.0,
            max=1000.0,
            description="sim s per wall s (0 = as fast as possible)",
        ),
        "publish_rate_hz": Param(
            float,
            50.0,
            min=1.0,
            max=500.0,
            unit="Hz",
            description="/truss_state and /clock rate in sim time",
        ),
        "lockstep": Param(
            bool,
            True,
            description="after publishing a state, wait for the "
            "next /actuator_command before stepping on",
        ),
        "pipelined": Param(
            bool,
            False,
            description="lockstep with one period of actuation "
            "delay: step while the controller computes (faster on 2 cores)",
        ),
        "lockstep_timeout_s": Param(
            float,
            0.5,
            min=0.001,
            max=30.0,
            unit="s",
            description="wall time to wait for a command (lockstep)",
        ),
        "command_timeout_s": Param(
            float,
            0.1,
            min=0.001,
            max=10.0,
            unit="s",
            description="sim time after which a command is stale: members hold, wheels stop",
        ),
        "wait_for_plan": Param(
            bool,
            False,
            description="do not advance time until a plan "
            "arrives on /step_plan; then start from its start pose",
        ),
        "settle_s": Param(
            float,
            1.0,
            min=0.0,
            max=10.0,
            unit="s",
            description="gravity ramp + settling after a reset (sim time)",
        ),
        "autostart": Param(
            bool,
            True,
            description="configure and activate on start (there is no lifecycle manager)",
        ),
        "status_period_s": Param(
            float,
            10.0,
            min=0.0,
            max=3600.0,
            unit="s",
            description="wall period of the RTF log line (0 = never)",
        ),
        "sched_priority": Param(
            int,
            0,
            min=0,
            max=99,
            read_only=True,
            description="SCHED_FIFO priority of the node while it steps in "
            "lockstep (0 = normal scheduling), as the controller's",
        ),
    },
)

#: Parameters whose change rebuilds the MuJoCo model (applied on the next /sim/reset).
WORLD_PARAMS = ("scenario", "scenario_file", "height", "friction", "member_force_limit")


def scenario_from_values(values: dict[str, Any]) -> Scenario:
    """The scenario named by the parameters, with the non-zero overrides applied."""
    path = str(values.get("scenario_file") or "") or DEFAULT_SCENARIO_FILE
    sc = get_scenario(str(values["scenario"]), None, path)
    h = float(values.get("height", 0.0))
    f = float(values.get("friction", 0.0))
    fl = float(values.get("member_force_limit", 0.0))
    try:
        if h > 0.0:
            sc = sc.with_(height=h)
        if f > 0.0:
            sc = sc.with_(friction=Friction(f, f, f))
        if fl > 0.0:
            sc = sc.with_(member_force_limit=fl)
    except ScenarioError as err:
        raise ScenarioError(f"sim parameters: {err}") from err
    return sc
