# MuJoCo sim bridge (geotruss-sim-node, node name "sim"). Checked by geotruss_sim.sim_params.SCHEMA.
# World parameters (scenario ... member_force_limit) take effect on configure or on /sim/reset.
/**/sim:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    scenario: "source"          # name in geotruss_sim/config/scenarios.yaml
    scenario_file: ""           # "" = the package's scenarios.yaml
    height: 0.0                 # m, step height override (0 = the scenario's)
    friction: 0.0               # friction of every surface override (0 = the scenario's)
    member_force_limit: 0.0     # N, member thrust limit override (0 = the scenario's)
    real_time_factor: 0.0       # sim s per wall s; 0 = as fast as possible
    publish_rate_hz: 50.0       # Hz of sim time: /truss_state and /clock
    lockstep: true              # wait for the controller's command after each state
    lockstep_timeout_s: 0.5     # s of wall time to wait for it
    pipelined: true             # step while the controller computes: 20 ms actuation delay, as
                                # on the CAN bus (false: answer every state before stepping)
    command_timeout_s: 0.1      # s of sim time: older commands -> hold members, stop wheels
    wait_for_plan: true         # clock stands still until a plan arrives on /step_plan
    settle_s: 1.0               # s of sim time: gravity ramp + settling after every reset
    autostart: true             # configure + activate without a lifecycle manager
    status_period_s: 10.0       # s of wall time between real-time-factor log lines
    sched_priority: 20          # SCHED_FIFO priority in lockstep, as the controller's (0 = off):
                                # the lockstep pair alternates on the critical path, and a sim
                                # preempted by the recorder or anything else stalls both
