"""Bounds that prove no plan exists at a cell, without any local solve.

A cell is called ``impossible`` only with a bound here; a planner failure alone leaves it
``unknown``.  The bounds:

- geometric reach: above ``GEOMETRIC_HEIGHT_LIMIT`` the front axle cannot be raised onto the
  step at all (the longest chain of two fully extended members above a wheel on the ground,
  less a wheel radius);
- a lifted wheel's node: every wheel leaves its surface at some phase of a climb.  In the
  planner's quasi-static model (lumped masses at the nodes) a lifted wheel node of mass m is in
  equilibrium only if its members' axial forces carry m g:  m g = |sum_i f_i u_i,z| <= deg * F
  for deg members of limit F meeting there, whatever the configuration.  So F < m g / deg rules
  the cell out.
"""

from __future__ import annotations

import numpy as np

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    NODE_NAMES,
    WHEEL_NODES,
    TrussParams,
    node_masses,
)

from .cells import Cell, LimitEvidence


def geometric_reach(cell: Cell) -> LimitEvidence | None:
    """The height bound of the fully extended truss."""
    if cell.height <= GEOMETRIC_HEIGHT_LIMIT:
        return None
    return LimitEvidence(
        "geometric reach",
        f"H = {cell.height:.3f} m is above the highest step the fully extended truss can reach "
        f"({GEOMETRIC_HEIGHT_LIMIT:.2f} m)",
    )


def lifted_wheel_force_bound(params: TrussParams = DEFAULT_PARAMS) -> tuple[float, str]:
    """The least member force limit [N] that can hold every lifted wheel node, and that node."""
    masses = node_masses(params)
    degree = np.bincount(np.asarray(MEMBERS).ravel(), minlength=len(NODE_NAMES))
    need = {NODE_NAMES[n]: masses[n] * params.gravity / degree[n] for n in WHEEL_NODES}
    node = max(need, key=need.__getitem__)
    return float(need[node]), node


def lifted_wheel(cell: Cell, params: TrussParams = DEFAULT_PARAMS) -> LimitEvidence | None:
    """The lifted-wheel equilibrium bound (see the module docstring)."""
    need, node = lifted_wheel_force_bound(params)
    if cell.force_limit >= need:
        return None
    return LimitEvidence(
        "lifted wheel equilibrium",
        f"a lifted wheel node {node} needs members of at least {need:.2f} N to carry its weight; "
        f"the limit is {cell.force_limit:.2f} N",
    )


def proven_limit(cell: Cell, params: TrussParams = DEFAULT_PARAMS) -> LimitEvidence | None:
    """The first bound that rules the cell out, or None when none does."""
    for bound in (geometric_reach(cell), lifted_wheel(cell, params)):
        if bound is not None:
            return bound
    return None
