# Parameters of the controller node (geotruss-controller-node), checked against
# geotruss_control.config:SCHEMA by the launcher, by the node at start-up and on every
# `param set`. Units and meanings: geotruss_control/geotruss_control/config.py.
/**/controller:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    controller: pg                 # pg | ps | rf
    rate_hz: 50.0                  # [Hz] loop rate, QP step dt = 1/rate_hz (read-only)
    sched_priority: 20             # SCHED_FIFO priority of the control thread, 0 = off (read-only)
    watchdog_periods: 3.0          # state older than this many periods -> stop + FAULT_STALE_STATE
    autostart: true                # configure + activate at start; moves only for an ExecuteStep goal
    diagnostics_rate_hz: 1.0       # [Hz] diagnostics (also on every change of hold reason / fault)

    # eq. (qp) weights; every cost term is in (m/s)^2 (see config.py)
    # Q, TASK_NAMES order: com x y z, omega x y z, front axle x z, rear axle x z, front/rear span
    # x rows (locomotion) 1; rows fixed by shape + contacts small; lateral 0 (straight wall)
    task_weights: [1.0, 0.0, 0.2, 0.05, 0.05, 0.01, 1.0, 0.2, 1.0, 0.2, 0.1, 0.1]
    primitive_weight: 1.0          # w_P, P = w_P/dt^2 I (unused by rf)
    smoothing_weight_members: 0.05 # S on member rates
    smoothing_weight_wheels: 0.05  # S on wheel rim speeds r*omega
    slack_weight: 1.0e+6           # rho on ||xi||^2
    regularization: 1.0e-6

    # task-velocity reference ydot* = ydot_ff + sat(task_gain * e_y)
    task_gain: 1.0                 # [1/s]
    task_correction_max: 0.01      # [m/s]
    angular_correction_max: 0.05   # [rad/s]

    # support inequalities A_sigma u <= b_sigma + xi
    support_tolerance: 1.0e-5      # [m/s] |contact-velocity residual| per wheel and direction
    approach_speed: 0.002          # [m/s] approach of a wheel whose planned contact is missing

    # limits
    member_rate_limit: 0.0065      # [m/s]
    wheel_speed_limit: 4.034       # [rad/s]
    stroke_margin: 0.0005          # [m]

    # load guard (shared by pg, ps, rf): above start * F_max a member's rate in the direction
    # that raises |force| ramps down, zero from full * F_max (F_max: the plan's, else this)
    member_force_limit: 54.0       # [N]
    force_guard_start: 0.85
    force_guard_full: 0.95

    # measurement filter (shared): member lengths predicted with the last command and
    # corrected with the measurement, forces low-passed; 0 = raw measurement
    state_filter_time_constant: 1.0  # [s]

    # sequencer
    reference_rate_fraction: 0.8
    reference_task_speed: 0.015    # [m/s]
    reference_angular_speed: 0.05  # [rad/s]
    knot_length_tolerance: 0.001   # [m]
    knot_task_tolerance: 0.01      # [m]
    knot_angle_tolerance: 0.03     # [rad] roll/pitch
    knot_yaw_tolerance: 0.1        # [rad]
    squaring_yaw_threshold: 0.0087 # [rad] start yaw above which the robot first turns square
    knot_lateral_tolerance: 0.5    # [m] (lateral position is not tracked: sanity bound only)
    lag_length_max: 0.004          # [m]
    lag_task_max: 0.03             # [m]
    contact_debounce_cycles: 2
    invalid_state_periods: 5       # pose / active contacts invalid longer than this -> hold
    contact_gap_threshold: 0.003   # [m]

    # solver and metrics
    solver_eps_abs: 1.0e-7
    solver_max_iter: 200
    solver_max_iter_in: 100
    saturation_tolerance: 0.001
