"""Phase configuration solve (eq. source_solve / eq. projection) with CasADi + IPOPT.

One configuration problem finds (q, l) in the morphology set M_{sigma,H} (eq. morphology_set)
that best meets a phase outcome.  The set is built into the NLP:

* closure g(q, l) = 0 (eq. closure) and stroke bounds on l;
* contact equalities c(q) = 0: each supporting wheel rim touches its surface and rolls without
  lateral slip from the previous configuration (with ``rolling``: its displacement is
  perpendicular to its axle; without: it keeps its y);
* inequalities d(q) >= 0: nodes, wheels and member sample points stay outside the step block
  and above the ground; a wheel on the top is over the top, a wheel on the wall is on the face;
* quasi-static balance (eq. static_balance) at a gravity scale beta_req >= 1 with member forces
  within +-F_max and contact forces in linearised friction cones, in the same contact frames as
  the LP: so beta* >= beta_req holds by construction, and is re-checked by the LP in
  :mod:`.morphology`;
* planning margins: every uncapped supporting wheel carries >= min_normal, the centre of mass
  stays com_margin inside a three-wheel support, ground wheels keep wall_gap from the wall.

Objective:  w_y ||y(q) - y*||^2 + lam ||l - l_ref||^2 + mu_q ||q - q_ref||^2,  with the optional
constraint |y(q) - y*|_inf <= eps_y.  The source solve (eq. source_solve) uses l_ref = l_nom and a
small mu_q (gauge); the projection (eq. projection) uses the source configuration as (q_ref,
l_ref), eps_y, and warm starts.  The NLP is symbolic, with every height-dependent number a
parameter, so one compiled solver serves all heights; solvers are cached by problem structure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .constraints import (
    clearance_inequalities,
    contact_equalities,
    row_settings,
    shape_inequalities,
    smooth_max_conservative,
    support_inequalities,
)
from .contact import Surface
from .geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_COORDS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    WHEEL_AXLE_MEMBER,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
    node_masses,
)
from .statics import gravity_wrench

N_FACETS = 8
STROKE_MARGIN = 0.002  # m kept from each end stop in every planned configuration
BETA_REQUIRED = 1.05  # gravity scale the NLP's equilibrium must carry (checked >= 1 afterwards)


#: ``PointTarget.node`` value that names the centre of mass instead of a node
COM = -1


@dataclass(frozen=True)
class PointTarget:
    """Target y*_k: coordinate ``axis`` (0 x, 1 y, 2 z) of node ``node`` (or of the centre of
    mass, node = COM) should be ``value`` [m].  A ``soft`` target is only a weighted term of the
    objective (w_y), never held to eps_y: it says where to go as far as the constraints allow
    (used to lean the centre of mass towards the middle of a three-wheel support)."""

    node: int
    axis: int
    value: float
    soft: bool = False


def target_value(nodes: FloatArray, t: PointTarget, params: TrussParams = DEFAULT_PARAMS) -> float:
    """Value of a target's coordinate in configuration ``nodes`` (9, 3) [m]."""
    p = np.asarray(nodes, dtype=float).reshape(N_NODES, 3)
    if t.node == COM:
        m = node_masses(params)
        return float(m @ p[:, t.axis] / m.sum())
    return float(p[t.node, t.axis])


@dataclass(frozen=True)
class ConfigProblem:
    """One configuration problem (an endpoint or a continuation knot).

    surfaces: surface under each wheel (NONE = lifted).  targets: y*.  height, wall_x: the step
    [m].  q_ref (27,), l_ref (21,): regularisation references.  fixed_y: (4,) lateral position
    each supporting wheel keeps [m] (NaN = free).  eps_y: inf-norm bound on target error [m]
    (inf = none).  Weights w_y, lam, mu_q.  beta_req, force_limit [N], friction [-].
    load_cap: (4,) largest normal force each supporting wheel may carry at beta_req [N]
    (inf = no cap); used to unload a wheel gradually before it is lifted.  min_normal: smallest
    normal force every uncapped supporting wheel must carry [N]: a support margin, so that a
    three-wheel support does not balance on the diagonal of its other two wheels.
    """

    surfaces: tuple[Surface, Surface, Surface, Surface]
    targets: tuple[PointTarget, ...]
    height: float
    wall_x: float
    q_ref: FloatArray
    l_ref: FloatArray
    fixed_y: FloatArray
    eps_y: float = float("inf")
    w_y: float = 1.0e4
    lam: float = 1.0
    mu_q: float = 1.0e-2
    beta_req: float = BETA_REQUIRED
    force_limit: float = DEFAULT_PARAMS.member_force_max
    friction: float = DEFAULT_PARAMS.friction
    load_cap: FloatArray | None = None
    min_normal: float = 0.0
    #: trust region: every node stays within ``trust_radius`` [m] (Euclidean) of its position in
    #: ``q_anchor`` (27,), the previous knot, so consecutive knots are a short, planned motion
    #: apart and the continuation cannot jump to a distant branch (inf / None = no trust region)
    q_anchor: FloatArray | None = None
    trust_radius: float = float("inf")
    #: support margin as a distance [m]: on a three-wheel support with every wheel on the
    #: ground or the top, the centre of mass projects at least this far inside each edge of
    #: the support triangle (0 = off).  A load margin alone (min_normal) allows a few cm on a
    #: narrow triangle, less than the sim's tracking error moves the centre of mass.
    com_margin: float = 0.0
    #: no lateral slip as rolling: a supporting wheel with a finite ``fixed_y`` on the ground or
    #: the top moves from its position in ``q_anchor`` (the previous knot) perpendicular to its
    #: axle (the axle direction averaged over the two configurations, a trapezoidal step of the
    #: rolling constraint), instead of keeping its y: an axle that yaws steers its wheels, as a
    #: real one does (False, or no q_anchor: the wheel keeps y = fixed_y, exact for straight axles)
    rolling: bool = False
    #: smallest gap [m] between the rim of a wheel supported on the ground and the wall (a
    #: planning margin: a wheel planned at the wall touches it in the sim, and its wall
    #: friction then holds the lift that follows)
    wall_gap: float = 0.0
    #: largest turn [rad] about the vertical of an axle with a supporting wheel on the ground or
    #: the top, from ``q_anchor`` to this knot (with ``rolling``; inf = no bound).  The rolling
    #: constraint is a trapezoidal step, exact for a wheel that keeps its heading between two
    #: knots; the bound keeps the heading change between them small.
    axle_yaw_step: float = float("inf")

    def caps(self) -> FloatArray:
        """load_cap as a (4,) array (inf where uncapped)."""
        if self.load_cap is None:
            return np.full(N_WHEELS, np.inf)
        return np.asarray(self.load_cap, dtype=float)

    def structure(self) -> tuple[Any, ...]:
        """Key of the symbolic structure (what a compiled solver depends on)."""
        return (
            self.surfaces,
            tuple((t.node, t.axis, t.soft) for t in self.targets),
            tuple(bool(np.isfinite(v)) for v in self.fixed_y),
            bool(np.isfinite(self.eps_y)),
            tuple(bool(np.isfinite(v)) for v in self.caps()),
            self.has_trust(),
            self.com_margin > 0.0,
            self.rolls(),
            self.wall_gap > 0.0,
            self.bounds_axle_yaw(),
        )

    def rolls(self) -> bool:
        """Whether the rolling form of the no-slip condition applies (see ``rolling``)."""
        return self.rolling and self.q_anchor is not None

    def bounds_axle_yaw(self) -> bool:
        """Whether the axle turn bound applies (see ``axle_yaw_step``)."""
        return self.rolls() and bool(np.isfinite(self.axle_yaw_step))

    def has_trust(self) -> bool:
        """Whether the trust-region constraint is active."""
        return self.q_anchor is not None and bool(np.isfinite(self.trust_radius))


@dataclass(frozen=True)
class SolveStats:
    """IPOPT accounting for one solve (or a sum of solves)."""

    objective_evaluations: int = 0
    constraint_evaluations: int = 0
    jacobian_evaluations: int = 0
    iterations: int = 0
    solves: int = 0
    time_s: float = 0.0

    def __add__(self, other: SolveStats) -> SolveStats:
        return SolveStats(
            self.objective_evaluations + other.objective_evaluations,
            self.constraint_evaluations + other.constraint_evaluations,
            self.jacobian_evaluations + other.jacobian_evaluations,
            self.iterations + other.iterations,
            self.solves + other.solves,
            self.time_s + other.time_s,
        )


@dataclass(frozen=True)
class ConfigSolution:
    """Result of one configuration solve.

    nodes (9, 3) m, lengths (21,) m, tension (21,) N at beta_req.  target_error: max |y - y*| m.
    x, lam_x, lam_g: primal/dual vectors for warm starts.
    """

    nodes: FloatArray
    lengths: FloatArray
    tension: FloatArray
    success: bool
    message: str
    target_error: float
    stats: SolveStats
    x: FloatArray = field(repr=False)
    lam_x: FloatArray = field(repr=False)
    lam_g: FloatArray = field(repr=False)


_IPOPT_COMMON: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.max_iter": 400,
    "ipopt.linear_solver": "mumps",
}
#: The warm start of a projection (eq. projection): primal and dual values of the source knot,
#: barely pushed off their bounds, with the adaptive barrier strategy (IPOPT's mu oracle picks
#: each barrier parameter from the iterate, starting at mu_init).  Why adaptive: with the
#: monotone strategy a small mu_init suits a short transfer (0.10 -> 0.075 m) and a large one a
#: long transfer (0.20 -> 0.30 m), and either choice loses on the other; the adaptive strategy
#: beats both on both.
_IPOPT_WARM: dict[str, Any] = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mu_init": 1e-8,
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_bound_frac": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9,
    "ipopt.warm_start_slack_bound_frac": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
}


class _CompiledProblem:
    """Symbolic NLP for one structure plus a cold and a warm IPOPT instance."""

    def __init__(self, prob: ConfigProblem, params: TrussParams) -> None:
        active = [w for w in range(N_WHEELS) if prob.surfaces[w] != Surface.NONE]
        nt = len(prob.targets)
        nc = len(active)
        q = ca.SX.sym("q", N_COORDS)
        ell = ca.SX.sym("l", N_MEMBERS)
        ten = ca.SX.sym("t", N_MEMBERS)
        cw = ca.SX.sym("c", nc * N_FACETS)
        x = ca.vertcat(q, ell, ten, cw)
        # parameters
        h, wall = ca.SX.sym("H"), ca.SX.sym("wall")
        ystar = ca.SX.sym("ystar", nt)
        qref, lref = ca.SX.sym("qref", N_COORDS), ca.SX.sym("lref", N_MEMBERS)
        yfix = ca.SX.sym("yfix", N_WHEELS)
        wy, lam, muq = ca.SX.sym("wy"), ca.SX.sym("lam"), ca.SX.sym("muq")
        beta, fmax, mu, eps = ca.SX.sym("beta"), ca.SX.sym("fmax"), ca.SX.sym("mu"), ca.SX.sym("e")
        caps, fmin = ca.SX.sym("caps", N_WHEELS), ca.SX.sym("fmin")
        qanc, trust = ca.SX.sym("qanc", N_COORDS), ca.SX.sym("trust")
        dcom, gap, sin2yaw = ca.SX.sym("dcom"), ca.SX.sym("gap"), ca.SX.sym("sin2yaw")
        p = ca.vertcat(
            h,
            wall,
            ystar,
            qref,
            lref,
            yfix,
            wy,
            lam,
            muq,
            beta,
            fmax,
            mu,
            eps,
            caps,
            fmin,
            qanc,
            trust,
            dcom,
            gap,
            sin2yaw,
        )
        self.n_targets = nt
        self.active = active
        r = params.wheel_radius
        pos = ca.reshape(q, 3, N_NODES).T  # (9, 3)

        g: list[ca.SX] = []
        lbg: list[float] = []
        ubg: list[float] = []

        def eq(expr: ca.SX) -> None:
            g.append(expr)
            lbg.extend([0.0] * expr.numel())
            ubg.extend([0.0] * expr.numel())

        def ge(expr: ca.SX, lo: float = 0.0) -> None:
            g.append(expr)
            lbg.extend([lo] * expr.numel())
            ubg.extend([ca.inf] * expr.numel())

        # closure (eq. closure)
        d = ca.vertcat(*[pos[i, :] - pos[j, :] for i, j in MEMBERS])  # (21, 3)
        eq(0.5 * (ca.sum2(d * d) - ell * ell))
        # contact equalities, no lateral slip, support and clearance inequalities
        for _, expr in contact_equalities(pos, prob.surfaces, h, wall, r):
            eq(expr)
        anc = ca.reshape(qanc, 3, N_NODES).T

        def axle(nodes: ca.SX, w: int) -> ca.SX:
            """Wheel w's axle vector (1, 3): its bottom member, FL - FR or RL - RR."""
            i, j = MEMBERS[WHEEL_AXLE_MEMBER[w]]
            return nodes[i, :] - nodes[j, :]

        for w in active:
            if not np.isfinite(prob.fixed_y[w]):
                continue
            n = WHEEL_NODES[w]
            if prob.rolls() and prob.surfaces[w] in (Surface.GROUND, Surface.TOP):
                mean_axle = 0.5 * (axle(anc, w)[:2] + axle(pos, w)[:2])
                eq(ca.dot(pos[n, :2] - anc[n, :2], mean_axle))
            else:
                eq(pos[n, 1] - yfix[w])
        for _, expr in support_inequalities(pos, prob.surfaces, h, wall, r):
            ge(expr)
        if prob.bounds_axle_yaw():  # |sin(turn)| <= sin(axle_yaw_step), per rolling axle
            for pair in ((0, 1), (2, 3)):  # the wheels of the front and of the rear axle
                if any(prob.surfaces[v] in (Surface.GROUND, Surface.TOP) for v in pair):
                    a0, a1 = axle(anc, pair[0])[:2], axle(pos, pair[0])[:2]
                    turn = a0[0] * a1[1] - a0[1] * a1[0]
                    ge(sin2yaw * ca.sumsqr(a0) * ca.sumsqr(a1) - turn * turn)
        if prob.wall_gap > 0.0:
            for w in active:
                if prob.surfaces[w] == Surface.GROUND:
                    ge(wall - pos[WHEEL_NODES[w], 0] - r - gap)
        for _, expr in shape_inequalities(pos, r):
            ge(expr)
        if prob.has_trust():  # trust region about the previous knot, per node
            dq = pos - anc
            ge(trust * trust - ca.sum2(dq * dq))
        smax = lambda a, b: smooth_max_conservative(a, b, ca.sqrt)  # noqa: E731
        for _, expr in clearance_inequalities(pos, prob.surfaces, h, wall, r, smax, ca.fmax):
            ge(expr)
        # quasi-static balance at beta_req (eq. static_balance), tension positive
        wg = gravity_wrench(params)
        force = [ca.SX.zeros(1, 3) for _ in range(N_NODES)]
        for e, (i, j) in enumerate(MEMBERS):
            u = d[e, :] / ell[e]
            force[i] = force[i] - ten[e] * u
            force[j] = force[j] + ten[e] * u
        th = 2 * np.pi * np.arange(N_FACETS) / N_FACETS
        for k, w in enumerate(active):
            s = prob.surfaces[w]
            nvec = [0.0, 0.0, 1.0] if s in (Surface.GROUND, Surface.TOP) else [-1.0, 0.0, 0.0]
            # the contact frame of the membership LP (contact.contact_frames): rolling direction
            # t = axle x n / |axle x n|, lateral l = n x t, with the axle along the wheel's bottom
            # member (a yawed axle turns its friction cone with it)
            ax = axle(pos, w)
            if s == Surface.WALL:  # n = -x: axle x n = (0, -a_z, a_y)
                tn = ca.sqrt(ax[2] * ax[2] + ax[1] * ax[1])
                tvec = [0.0, -ax[2] / tn, ax[1] / tn]
                lvec = [0.0, ax[1] / tn, ax[2] / tn]
            else:  # n = +z: axle x n = (a_y, -a_x, 0)
                tn = ca.sqrt(ax[0] * ax[0] + ax[1] * ax[1])
                tvec = [ax[1] / tn, -ax[0] / tn, 0.0]
                lvec = [ax[0] / tn, ax[1] / tn, 0.0]
            for f in range(N_FACETS):
                gen = [
                    nvec[a] + mu * (np.cos(th[f]) * tvec[a] + np.sin(th[f]) * lvec[a])
                    for a in range(3)
                ]
                force[WHEEL_NODES[w]] = force[WHEEL_NODES[w]] + cw[k * N_FACETS + f] * ca.horzcat(
                    *gen
                )
        for n in range(N_NODES):
            eq(force[n].T + beta * ca.DM(wg[3 * n : 3 * n + 3]))
        # load caps: each generator has a unit normal component, so the sum is the normal force
        capped = prob.caps()
        for k, w in enumerate(active):
            normal = ca.sum1(cw[k * N_FACETS : (k + 1) * N_FACETS])
            if np.isfinite(capped[w]):
                g.append(caps[w] - normal)
            else:
                g.append(normal - fmin)
            lbg.append(0.0)
            ubg.append(ca.inf)
        # target error and optional eps bound
        mass = node_masses(params)
        com = [
            sum(float(mass[n]) * pos[n, a] for n in range(N_NODES)) / float(mass.sum())
            for a in range(3)
        ]
        flat = all(prob.surfaces[w] in (Surface.GROUND, Surface.TOP) for w in active)
        if prob.com_margin > 0.0 and len(active) == 3 and flat:
            tri = [pos[WHEEL_NODES[w], :2] for w in active]
            for i in range(3):
                a, b, o = tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]
                edge = b - a
                side_c = edge[0] * (com[1] - a[1]) - edge[1] * (com[0] - a[0])
                side_o = edge[0] * (o[1] - a[1]) - edge[1] * (o[0] - a[0])
                # signed distance of the centre of mass from edge ab, positive towards o
                ge(
                    side_c * side_o / (ca.sqrt(ca.sumsqr(edge)) * ca.sqrt(side_o * side_o + 1e-12))
                    - dcom
                )
        yexpr = [com[t.axis] if t.node == COM else pos[t.node, t.axis] for t in prob.targets]
        yerr = ca.vertcat(*yexpr) - ystar if nt else ca.SX()
        hard = [i for i, t in enumerate(prob.targets) if not t.soft]
        if np.isfinite(prob.eps_y) and hard:
            yh = ca.vertcat(*[yerr[i] for i in hard])
            g.append(yh - eps)
            lbg.extend([-ca.inf] * len(hard))
            ubg.extend([0.0] * len(hard))
            g.append(yh + eps)
            lbg.extend([0.0] * len(hard))
            ubg.extend([ca.inf] * len(hard))
        obj = lam * ca.sumsqr(ell - lref) + muq * ca.sumsqr(q - qref)
        if nt:
            obj = obj + wy * ca.sumsqr(yerr)
        nlp = {"x": x, "p": p, "f": obj, "g": ca.vertcat(*g)}
        self.lbg = np.array(lbg)
        self.ubg = np.array(ubg)
        self.nx = x.numel()
        self.nc = nc
        self._nlp = nlp
        self._solvers: dict[str, Any] = {}
        yh_out = ca.vertcat(*[yerr[i] for i in hard]) if hard else ca.SX.zeros(1)
        self.yerr_fn = ca.Function("yerr", [x, p], [yh_out])  # hard targets only

    def solver(self, kind: str) -> Any:
        """The IPOPT instance ``kind`` (SOLVER_KINDS), built on first use: each instance derives
        its own Hessian and Jacobian functions, the larger part of building a structure."""
        if kind not in self._solvers:
            self._solvers[kind] = self.build_solver(kind)
        return self._solvers[kind]

    def build_solver(self, kind: str) -> Any:
        """A new IPOPT instance of this NLP: "cold", "warm" (the projection's warm start),
        "local" (a cold start that stays near its initial point), or "cold_adaptive" /
        "local_adaptive" (the adaptive barrier strategy instead of the monotone one)."""
        if kind not in SOLVER_KINDS:
            raise TrussModelError(f"no IPOPT instance {kind!r}; one of {SOLVER_KINDS}")
        base, _, barrier = kind.partition("_")
        opts = {**_IPOPT_COMMON, **_SOLVER_OPTIONS[base]}
        if barrier:
            opts["ipopt.mu_strategy"] = "adaptive"
        return ca.nlpsol(kind, "ipopt", self._nlp, opts)

    def bounds(self, prob: ConfigProblem, params: TrussParams) -> tuple[FloatArray, FloatArray]:
        lo = np.full(self.nx, -np.inf)
        hi = np.full(self.nx, np.inf)
        o = N_COORDS
        lo[o : o + N_MEMBERS] = params.length_min + STROKE_MARGIN
        hi[o : o + N_MEMBERS] = params.length_max - STROKE_MARGIN
        o += N_MEMBERS
        lo[o : o + N_MEMBERS] = -prob.force_limit
        hi[o : o + N_MEMBERS] = prob.force_limit
        o += N_MEMBERS
        lo[o:] = 0.0
        return lo, hi


#: a cold start that stays near its initial point (small barrier parameter, small bound push):
#: the retry of a continuation step whose default cold start wandered off (the default
#: mu_init = 0.1 pushes every iterate far into the interior, away from a good initial point)
_IPOPT_LOCAL: dict[str, Any] = {
    "ipopt.mu_init": 1e-5,
    "ipopt.bound_push": 1e-6,
    "ipopt.bound_frac": 1e-6,
    "ipopt.slack_bound_push": 1e-6,
    "ipopt.slack_bound_frac": 1e-6,
}


#: IPOPT barrier strategies a cold or local start can use (solve_configuration's ``barrier``)
BARRIER_STRATEGIES = ("monotone", "adaptive")

#: options of each IPOPT instance of a structure, on top of _IPOPT_COMMON
_SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "cold": {},
    "warm": _IPOPT_WARM,
    "local": _IPOPT_LOCAL,
}
SOLVER_KINDS = ("cold", "warm", "local", "cold_adaptive", "local_adaptive")
_CACHE: dict[tuple[Any, ...], _CompiledProblem] = {}


def _compiled(prob: ConfigProblem, params: TrussParams) -> _CompiledProblem:
    key = (prob.structure(), params, row_settings())
    if key not in _CACHE:
        _CACHE[key] = _CompiledProblem(prob, params)
    return _CACHE[key]


def _param_vector(prob: ConfigProblem) -> FloatArray:
    yfix = np.where(np.isfinite(prob.fixed_y), prob.fixed_y, 0.0)
    eps = prob.eps_y if np.isfinite(prob.eps_y) else 0.0
    return np.concatenate(
        [
            [prob.height, prob.wall_x],
            [t.value for t in prob.targets],
            np.asarray(prob.q_ref, float).reshape(-1),
            np.asarray(prob.l_ref, float),
            yfix,
            [prob.w_y, prob.lam, prob.mu_q, prob.beta_req, prob.force_limit, prob.friction, eps],
            np.where(np.isfinite(prob.caps()), prob.caps(), 0.0),
            [prob.min_normal],
            np.asarray(prob.q_anchor, float).reshape(-1)
            if prob.q_anchor is not None
            else np.zeros(N_COORDS),
            [prob.trust_radius if prob.has_trust() else 0.0],
            [prob.com_margin, prob.wall_gap],
            [np.sin(min(prob.axle_yaw_step, 0.5 * np.pi)) ** 2 if prob.bounds_axle_yaw() else 1.0],
        ]
    )


def accepts_warm_start(
    prob: ConfigProblem, init: ConfigSolution, params: TrussParams = DEFAULT_PARAMS
) -> bool:
    """Whether ``init``'s primal and dual vectors fit the NLP of ``prob`` (same support and the
    same constraints), so that ``solve_configuration(prob, init, warm=True)`` warm-starts."""
    comp = _compiled(prob, params)
    return init.x.size == comp.nx and init.lam_g.size == comp.lbg.size


def wheel_normals(sol: ConfigSolution, surfaces: tuple[Surface, ...]) -> FloatArray:
    """Normal force [N] of each wheel (4,) in the equilibrium of ``sol`` at beta_req, solved
    with the support ``surfaces`` (NaN for a lifted wheel): the sum of its cone generators'
    weights, each generator having a unit normal component."""
    active = [w for w in range(N_WHEELS) if surfaces[w] != Surface.NONE]
    cw = np.asarray(sol.x[N_COORDS + 2 * N_MEMBERS :], dtype=float)
    if cw.size != len(active) * N_FACETS:
        raise TrussModelError(
            f"solution has {cw.size} contact weights, the support {surfaces} needs "
            f"{len(active) * N_FACETS}"
        )
    out = np.full(N_WHEELS, np.nan)
    for k, w in enumerate(active):
        out[w] = float(cw[k * N_FACETS : (k + 1) * N_FACETS].sum())
    return out


def solve_configuration(
    prob: ConfigProblem,
    init: ConfigSolution | tuple[FloatArray, FloatArray] | None = None,
    *,
    warm: bool = False,
    params: TrussParams = DEFAULT_PARAMS,
    local: bool = False,
    barrier: str = "monotone",
) -> ConfigSolution:
    """Solve one configuration problem.

    init: a previous solution (its primal and, with ``warm``, dual values start IPOPT), or a
    (nodes, lengths) pair, or None (start from q_ref / l_ref).  ``warm`` selects the warm-start
    IPOPT instance (warm_start_init_point, small mu_init, adaptive barrier); the cold instance
    otherwise.  ``local`` (without duals) selects a cold start that stays near the initial
    point.  ``barrier``: IPOPT's barrier strategy of a cold or local start, "monotone" (the
    default) or "adaptive" (BARRIER_STRATEGIES).
    """
    if prob.height <= 0 or not np.isfinite(prob.height):
        raise TrussModelError(f"step height must be finite and > 0 m, got {prob.height}")
    if barrier not in BARRIER_STRATEGIES:
        raise TrussModelError(f"barrier must be one of {BARRIER_STRATEGIES}, got {barrier!r}")
    comp = _compiled(prob, params)
    pvec = _param_vector(prob)
    lo, hi = comp.bounds(prob, params)
    args: dict[str, Any] = {"p": pvec, "lbx": lo, "ubx": hi, "lbg": comp.lbg, "ubg": comp.ubg}
    if isinstance(init, ConfigSolution) and init.x.size == comp.nx:
        x0 = init.x.copy()
        if warm and init.lam_g.size == comp.lbg.size:
            args["lam_x0"] = init.lam_x
            args["lam_g0"] = init.lam_g
    else:
        if isinstance(init, ConfigSolution):
            nodes0, l0 = init.nodes, init.lengths
        elif init is None:
            nodes0, l0 = np.asarray(prob.q_ref).reshape(N_NODES, 3), np.asarray(prob.l_ref)
        else:
            nodes0, l0 = init
        x0 = np.zeros(comp.nx)
        x0[:N_COORDS] = np.asarray(nodes0).reshape(-1)
        x0[N_COORDS : N_COORDS + N_MEMBERS] = np.clip(l0, lo[N_COORDS], hi[N_COORDS])
        x0[2 * N_MEMBERS + N_COORDS :] = 1.0
    args["x0"] = np.clip(x0, lo, hi)
    if warm and "lam_g0" in args:
        kind = "warm"
    else:
        kind = ("local" if local else "cold") + ("_adaptive" if barrier == "adaptive" else "")
    solver = comp.solver(kind)
    t0 = time.perf_counter()
    try:
        sol = solver(**args)
    except RuntimeError as err:
        raise TrussModelError(f"IPOPT failed to run: {err}") from err
    dt = time.perf_counter() - t0
    st = solver.stats()
    stats = SolveStats(
        int(st.get("n_call_nlp_f", 0)),
        int(st.get("n_call_nlp_g", 0)),
        int(st.get("n_call_nlp_jac_g", 0)),
        int(st.get("iter_count", 0)),
        1,
        dt,
    )
    x = np.asarray(sol["x"]).reshape(-1)
    nodes = x[:N_COORDS].reshape(N_NODES, 3)
    lengths = x[N_COORDS : N_COORDS + N_MEMBERS]
    tension = x[N_COORDS + N_MEMBERS : N_COORDS + 2 * N_MEMBERS]
    yerr = float(np.max(np.abs(np.asarray(comp.yerr_fn(x, pvec))))) if prob.targets else 0.0
    ok = bool(st.get("success", False))
    return ConfigSolution(
        nodes,
        lengths.copy(),
        tension.copy(),
        ok,
        str(st.get("return_status", "")),
        yerr,
        stats,
        x,
        np.asarray(sol["lam_x"]).reshape(-1),
        np.asarray(sol["lam_g"]).reshape(-1),
    )
