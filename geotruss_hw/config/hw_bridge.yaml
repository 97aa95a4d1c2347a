# Parameters of the CAN hardware bridge (geotruss-hw-bridge-node, node name "hw_bridge").
# Checked by geotruss_hw.bridge_params.SCHEMA (types and ranges; wrong values are refused with a reason).
# A "period" is one cycle of rate_hz (20 ms at 50 Hz).
/**/hw_bridge:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    # Bus. The robot: socketcan on can0, with the bit rate, automatic bus-off restart and a
    # transmit queue for the 26-frame burst per period set on the link:
    #   ip link set can0 type can bitrate 1000000 restart-ms 100 && ip link set can0 txqueuelen 1000
    # Tests / hardware-in-the-loop: interface "virtual" with emulate: true (python-can's virtual
    # bus only connects buses inside one process).
    interface: "socketcan"
    channel: "can0"
    bitrate: 1000000                 # bit/s
    emulate: false                   # true: host the 25 emulated modules in this process
    physics: ""                      # with emulate: 'module:factory' of the HIL physics backend
    autostart: true                  # configure + activate at start (no lifecycle manager)
    rate_hz: 50.0                    # Hz, set-points out / feedback in / truss state out
    heartbeat_hz: 10.0               # Hz, the bridge's own heartbeat (0x700)
    frame_id: "odom"                 # frame_id of truss_state (the estimator's odom, REP-105)
    sensor_model: true               # with emulate: feedback through geotruss_hw.sensor_model
    sensor_seed: 0                   # with emulate: the sensor model's seed
    can_log: ""                      # file of every CAN frame (.log = candump -L); empty: none
    diagnostics_rate_hz: 2.0         # Hz, periodic /diagnostics (also published on every fault)
    # Command limits (clamped and reported).
    member_rate_max: 0.0065          # m/s
    wheel_speed_max: 4.034           # rad/s
    length_margin: 0.001             # m, no outward motion this close to a stroke end (< the planner's 2 mm)
    # Watchdogs and fault detection.
    heartbeat_timeout_periods: 15    # > 15 periods (300 ms, 3 heartbeats) silent: latched stop
    feedback_timeout_periods: 10     # > 10 periods without valid feedback: latched stop
    command_timeout_periods: 3       # > 3 periods without /actuator_command: modules told to hold
    stuck_periods: 25                # stuck test window (0.5 s)
    stuck_min_rate: 0.001            # m/s, commanded |rate| needed over the whole window
    stuck_fraction: 0.25             # stuck: encoder moved < 25 % of the commanded travel
    overcurrent_force: 64.8          # N, 1.2 x the 54 N rated thrust
    overcurrent_torque: 4.8          # N m, 1.2 x the 4 N m wheel torque
    garbled_limit: 5                 # > 5 garbled frames from one module within 1 s: latched stop
    enable_grace_periods: 10         # module state checks wait this long after enable / reset
    reopen_backoff_min: 0.1          # s, first bus reopen delay after a bus error / bus-off
    reopen_backoff_max: 2.0          # s, the delay doubles up to this
