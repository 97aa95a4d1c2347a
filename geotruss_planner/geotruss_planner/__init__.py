"""GeoTrussRover step planner: source solve, primitive projection, partial recomputation, the
/plan_step node, the feasibility analysis and the plan figures (the truss model is
:mod:`geotruss_core.truss`)."""
