"""Step-traversal scenarios: the world (step height, wall position, friction), perturbations
(start offset, payload, measurement noise) and what to ask the planner for.

Scenarios live in ``geotruss_sim/config/scenarios.yaml``::

    defaults: {...}            # fields every scenario inherits (all optional)
    scenarios:
      source: {height: 0.10, description: "...", ...}

Every field is optional except ``height``; an omitted physical value comes from the truss model
(:class:`geotruss_core.truss.TrussParams`: friction, member force limit), never from a number
copied here.  :func:`load_scenarios` validates every value and names the file, the scenario, the
key and the valid range in its :class:`ScenarioError`.

Fields
------
height [m]                 step height H, in (0, GEOMETRIC_HEIGHT_LIMIT]
wall_x [m]                 x of the step wall (the plan's ``step_distance``)
friction {ground, wall, top} [-]   Coulomb coefficients of the three surfaces (wheel contacts)
member_force_limit [N]     thrust limit of every member (F_max), also sent to the planner
payload {NODE: kg}         extra point mass on nodes (NODE_NAMES), unknown to the planner
start_offset [dx, dy] [m]  offset of the start pose from the plan's nominal (x toward the wall)
start_yaw_deg [deg]        yaw of the start pose about the vertical through the wheel centroid
                           (+ turns the robot's nose to the left)
noise {...}                Gaussian noise (standard deviations) on the *published* state only
plan {source_height, recompute_policy, compare_full}   the /plan_step request
top_dwell_s [s]            all four wheels on top this long to pass
timeout_s [s]              simulated time after which the run is stopped without a pass
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT
from geotruss_core.truss.geometry import DEFAULT_PARAMS, NODE_NAMES, TrussParams

from .errors import ScenarioError

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"
DEFAULT_SCENARIO_FILE = CONFIG_DIR / "scenarios.yaml"
RECOMPUTE_POLICIES = ("", "auto", "never", "always")
MAX_FRICTION = 3.0
MAX_PAYLOAD_KG = 20.0
MAX_START_OFFSET_M = 0.5
MAX_START_YAW_DEG = 30.0


@dataclass(frozen=True)
class Friction:
    """Coulomb friction coefficient of each surface against a wheel [-]."""

    ground: float = DEFAULT_PARAMS.friction
    wall: float = DEFAULT_PARAMS.friction
    top: float = DEFAULT_PARAMS.friction

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 < v <= MAX_FRICTION):
                raise ScenarioError(
                    f"friction.{f.name}: {v!r} is outside the valid range (0, {MAX_FRICTION}]"
                )


@dataclass(frozen=True)
class Noise:
    """Standard deviations of zero-mean Gaussian noise added to the published state.

    node_position_m [m], length_m [m], rate_mps [m/s], force_n [N], wheel_speed_rps [rad/s],
    normal_force_n [N]; seed: generator seed (runs are repeatable).  Contact flags and surfaces
    are not perturbed.  The noise-free state is published as well (``/sim/truth``) and the pass
    rule is applied to it.
    """

    node_position_m: float = 0.0
    length_m: float = 0.0
    rate_mps: float = 0.0
    force_n: float = 0.0
    wheel_speed_rps: float = 0.0
    normal_force_n: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "seed":
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ScenarioError(f"noise.seed: {v!r} is not an integer >= 0")
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ScenarioError(f"noise.{f.name}: {v!r} is not a finite number >= 0")

    @property
    def enabled(self) -> bool:
        return any(getattr(self, f.name) > 0.0 for f in fields(self) if f.name != "seed")


@dataclass(frozen=True)
class PlanRequest:
    """What to ask ``/plan_step`` for.  source_height [m] (0: the planner's configured source);
    recompute_policy: "" / "auto" (recompute failing phases), "never", "always"."""

    source_height: float = 0.0
    recompute_policy: str = "auto"
    compare_full: bool = False

    def __post_init__(self) -> None:
        h = self.source_height
        if not (
            isinstance(h, (int, float)) and math.isfinite(h) and 0.0 <= h <= GEOMETRIC_HEIGHT_LIMIT
        ):
            raise ScenarioError(
                f"plan.source_height: {h!r} is outside [0, {GEOMETRIC_HEIGHT_LIMIT}] m "
                "(0 = the planner's configured source)"
            )
        if self.recompute_policy not in RECOMPUTE_POLICIES:
            raise ScenarioError(
                f"plan.recompute_policy: {self.recompute_policy!r} is not one of "
                f"{', '.join(repr(p) for p in RECOMPUTE_POLICIES)}"
            )


@dataclass(frozen=True)
class Scenario:
    """One step-traversal scenario (see the module docstring for units)."""

    name: str
    height: float
    description: str = ""
    wall_x: float = 0.0
    friction: Friction = field(default_factory=Friction)
    member_force_limit: float = DEFAULT_PARAMS.member_force_max
    payload: tuple[tuple[int, float], ...] = ()  # (node index, kg)
    start_offset: tuple[float, float] = (0.0, 0.0)  # m: dx (toward the wall +), dy
    start_yaw_deg: float = 0.0  # deg, about the vertical through the wheel centroid
    noise: Noise = field(default_factory=Noise)
    plan: PlanRequest = field(default_factory=PlanRequest)
    top_dwell_s: float = 3.0
    timeout_s: float = 600.0

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise ScenarioError(f"scenario name must be a non-empty string, got {self.name!r}")
        h = self.height
        if not (
            isinstance(h, (int, float)) and math.isfinite(h) and 0.0 < h <= GEOMETRIC_HEIGHT_LIMIT
        ):
            raise ScenarioError(
                f"{self.name}.height: {h!r} is outside (0, {GEOMETRIC_HEIGHT_LIMIT}] m"
            )
        if not math.isfinite(self.wall_x) or abs(self.wall_x) > 10.0:
            raise ScenarioError(f"{self.name}.wall_x: {self.wall_x!r} is outside [-10, 10] m")
        f = self.member_force_limit
        if not (isinstance(f, (int, float)) and math.isfinite(f) and 0.0 < f <= 10000.0):
            raise ScenarioError(f"{self.name}.member_force_limit: {f!r} is outside (0, 10000] N")
        for node, kg in self.payload:
            if not 0 <= node < len(NODE_NAMES):
                raise ScenarioError(f"{self.name}.payload: node index {node} out of range")
            if not (math.isfinite(kg) and 0.0 <= kg <= MAX_PAYLOAD_KG):
                raise ScenarioError(
                    f"{self.name}.payload.{NODE_NAMES[node]}: {kg!r} is outside "
                    f"[0, {MAX_PAYLOAD_KG}] kg"
                )
        if len(self.start_offset) != 2 or not all(
            math.isfinite(v) and abs(v) <= MAX_START_OFFSET_M for v in self.start_offset
        ):
            raise ScenarioError(
                f"{self.name}.start_offset: {self.start_offset!r} must be [dx, dy] with "
                f"|value| <= {MAX_START_OFFSET_M} m"
            )
        if not (math.isfinite(self.start_yaw_deg) and abs(self.start_yaw_deg) <= MAX_START_YAW_DEG):
            raise ScenarioError(
                f"{self.name}.start_yaw_deg: {self.start_yaw_deg!r} is outside "
                f"[-{MAX_START_YAW_DEG}, {MAX_START_YAW_DEG}] deg"
            )
        if not (math.isfinite(self.top_dwell_s) and 0.0 < self.top_dwell_s <= 60.0):
            raise ScenarioError(f"{self.name}.top_dwell_s: {self.top_dwell_s!r} not in (0, 60] s")
        if not (math.isfinite(self.timeout_s) and 1.0 <= self.timeout_s <= 7200.0):
            raise ScenarioError(f"{self.name}.timeout_s: {self.timeout_s!r} not in [1, 7200] s")

    def params(self, base: TrussParams = DEFAULT_PARAMS) -> TrussParams:
        """The truss parameters of this scenario (the member force limit replaced)."""
        return base.with_(member_force_max=float(self.member_force_limit))

    def with_(self, **changes: Any) -> Scenario:
        """Copy with some fields changed (validated)."""
        return replace(self, **changes)

    def payload_by_node(self) -> dict[int, float]:
        out: dict[int, float] = {}
        for node, kg in self.payload:
            out[node] = out.get(node, 0.0) + kg
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain data for JSON / recording metadata."""
        return {
            "name": self.name,
            "description": self.description,
            "height": self.height,
            "wall_x": self.wall_x,
            "friction": {
                "ground": self.friction.ground,
                "wall": self.friction.wall,
                "top": self.friction.top,
            },
            "member_force_limit": self.member_force_limit,
            "payload": {NODE_NAMES[n]: kg for n, kg in self.payload},
            "start_offset": list(self.start_offset),
            "start_yaw_deg": self.start_yaw_deg,
            "noise": {f.name: getattr(self.noise, f.name) for f in fields(self.noise)},
            "plan": {
                "source_height": self.plan.source_height,
                "recompute_policy": self.plan.recompute_policy,
                "compare_full": self.plan.compare_full,
            },
            "top_dwell_s": self.top_dwell_s,
            "timeout_s": self.timeout_s,
        }


# --- parsing ------------------------------------------------------------------------------------

_SCENARIO_KEYS = {f.name for f in fields(Scenario)} - {"name"}


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{where}: expected a number, got {type(v).__name__} {v!r}")
    return float(v)


def _sub(cls: type, raw: Any, where: str, numeric: bool = True) -> Any:
    if raw is None:
        return cls()
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{where}: expected a mapping, got {type(raw).__name__} {raw!r}")
    names = {f.name: f for f in fields(cls)}
    unknown = set(raw) - set(names)
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {sorted(unknown)} (valid: {sorted(names)})")
    kw: dict[str, Any] = {}
    for k, v in raw.items():
        default = names[k].default
        if isinstance(default, bool):
            if not isinstance(v, bool):
                raise ScenarioError(f"{where}.{k}: expected true/false, got {v!r}")
            kw[k] = v
        elif isinstance(default, int) and not isinstance(default, bool) and k == "seed":
            if isinstance(v, bool) or not isinstance(v, int):
                raise ScenarioError(f"{where}.{k}: expected an integer, got {v!r}")
            kw[k] = v
        elif isinstance(default, str):
            if not isinstance(v, str):
                raise ScenarioError(f"{where}.{k}: expected a string, got {v!r}")
            kw[k] = v
        else:
            kw[k] = _number(v, f"{where}.{k}") if numeric else v
    try:
        return cls(**kw)
    except ScenarioError as err:
        raise ScenarioError(f"{where}: {err}") from err


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def scenario_from_dict(name: str, raw: Mapping[str, Any], where: str = "") -> Scenario:
    """Build and validate one scenario from plain data (YAML)."""
    w = f"{where}scenarios.{name}"
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{w}: expected a mapping, got {type(raw).__name__}")
    unknown = set(raw) - _SCENARIO_KEYS
    if unknown:
        raise ScenarioError(
            f"{w}: unknown key(s) {sorted(unknown)} (valid: {sorted(_SCENARIO_KEYS)})"
        )
    if "height" not in raw:
        raise ScenarioError(f"{w}: 'height' is required (m, in (0, {GEOMETRIC_HEIGHT_LIMIT}])")
    kw: dict[str, Any] = {"name": name}
    for k in ("height", "wall_x", "member_force_limit", "top_dwell_s", "timeout_s"):
        if k in raw:
            kw[k] = _number(raw[k], f"{w}.{k}")
    if "description" in raw:
        if not isinstance(raw["description"], str):
            raise ScenarioError(f"{w}.description: expected a string")
        kw["description"] = raw["description"].strip()
    kw["friction"] = _sub(Friction, raw.get("friction"), f"{w}.friction")
    kw["noise"] = _sub(Noise, raw.get("noise"), f"{w}.noise")
    kw["plan"] = _sub(PlanRequest, raw.get("plan"), f"{w}.plan")
    payload = raw.get("payload") or {}
    if not isinstance(payload, Mapping):
        raise ScenarioError(f"{w}.payload: expected a mapping NODE: kg, got {payload!r}")
    items: list[tuple[int, float]] = []
    for node, kg in payload.items():
        if node not in NODE_NAMES:
            raise ScenarioError(f"{w}.payload: unknown node {node!r} (valid: {NODE_NAMES})")
        items.append((NODE_NAMES.index(node), _number(kg, f"{w}.payload.{node}")))
    kw["payload"] = tuple(items)
    if "start_offset" in raw:
        so = raw["start_offset"]
        if not isinstance(so, (list, tuple)) or len(so) != 2:
            raise ScenarioError(f"{w}.start_offset: expected [dx, dy] in m, got {so!r}")
        kw["start_offset"] = tuple(_number(v, f"{w}.start_offset") for v in so)
    if "start_yaw_deg" in raw:
        kw["start_yaw_deg"] = _number(raw["start_yaw_deg"], f"{w}.start_yaw_deg")
    try:
        return Scenario(**kw)
    except ScenarioError as err:
        msg = str(err)
        raise ScenarioError(msg if msg.startswith(w) else f"{w}: {msg}") from err


def _read(path: str | Path) -> tuple[Path, dict[str, Any], dict[str, Any]]:
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"{p}: scenario file not found")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as err:
        raise ScenarioError(f"{p}: malformed YAML: {err}") from err
    if not isinstance(data, Mapping) or not isinstance(data.get("scenarios"), Mapping):
        raise ScenarioError(f"{p}: expected a top-level 'scenarios:' mapping")
    unknown = set(data) - {"defaults", "scenarios"}
    if unknown:
        raise ScenarioError(f"{p}: unknown top-level key(s) {sorted(unknown)}")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, Mapping):
        raise ScenarioError(f"{p}: defaults: expected a mapping")
    if not data["scenarios"]:
        raise ScenarioError(f"{p}: no scenarios defined")
    return p, dict(defaults), dict(data["scenarios"])


def load_scenarios(path: str | Path = DEFAULT_SCENARIO_FILE) -> dict[str, Scenario]:
    """Read and validate every scenario of a scenario file (defaults merged in)."""
    p, defaults, raw_all = _read(path)
    out: dict[str, Scenario] = {}
    for name, raw in raw_all.items():
        if not isinstance(raw, Mapping):
            raise ScenarioError(f"{p}: scenarios.{name}: expected a mapping")
        out[str(name)] = scenario_from_dict(str(name), _merge(defaults, raw), f"{p}: ")
    return out


def get_scenario(
    name: str | None = None,
    height: float | None = None,
    path: str | Path = DEFAULT_SCENARIO_FILE,
) -> Scenario:
    """Pick a scenario by name, or the first one of a height, or a plain one of that height.

    With both a name and a height, the height must match the scenario's.
    """
    scenarios = load_scenarios(path)
    if name:
        if name not in scenarios:
            raise ScenarioError(
                f"unknown scenario {name!r} (valid: {', '.join(sorted(scenarios))})"
            )
        sc = scenarios[name]
        if height is not None and abs(float(height) - sc.height) > 1e-9:
            raise ScenarioError(
                f"--height {height} does not match scenario {name!r} (height {sc.height} m); "
                "omit --scenario for a plain step of that height"
            )
        return sc
    if height is None:
        raise ScenarioError("give a scenario name or a step height")
    for sc in scenarios.values():
        if abs(sc.height - float(height)) < 1e-9:
            return sc
    p, defaults, _ = _read(path)
    raw = _merge(
        defaults,
        {"height": float(height), "description": "plain step of the requested height (defaults)"},
    )
    return scenario_from_dict(f"custom_{float(height):.3f}", raw, f"{p}: ")
