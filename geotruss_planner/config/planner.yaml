# Primitive planner node (geotruss-planner-node). Checked against geotruss_planner.planner_params.
/**/planner:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    source_height: 0.10        # m, solved on start (eq. source_solve)
    max_height: 0.46           # m, requests above are rejected at once
    step_distance: 0.0         # m, x of the step wall
    eps_y: 0.001               # m, projection target tolerance (eq. projection)
    w_y: 10000.0               # source target weight
    lam: 1.0                   # length regularisation toward l_nom
    mu_q: 0.01                 # gauge regularisation toward the previous knot
    proj_wq: 1.0               # projection weight on q - q^0
    proj_lam: 1.0              # projection weight on l - l^0
    recompute_policy: auto     # auto | never | always
    member_force_limit: 54.0   # N
    friction: 0.8
    support_distance: 0.035    # m, centre of mass inside a three-wheel support (sim-derived)
    continuation_barrier: monotone  # monotone | adaptive: IPOPT barrier of source and Full solves
    compare_full: false        # also run Full for every request (for accounting)
    precompile: true           # build and run every projection NLP at start-up, not on the first request
