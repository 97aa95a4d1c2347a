# Parameters of the MCAP recorder (geotruss-recorder-node, node name "recorder").
# Checked by geotruss_recording.config.SCHEMA (the node and the launcher both use it).
/**/recorder:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    # Directory: each run is a rosbag2 bag directory run_<UTC stamp>/ inside it (metadata.yaml +
    # run_<UTC stamp>_0.mcap). Or a full *.mcap path: its folder is the bag directory.
    output: "runs"
    # Recorded topics, 'topic:package/msg/Type'. Relative names take the node's namespace
    # (geotruss-launch --namespace); the bag holds the resolved names (/truss_state, /ns/truss_state).
    topics:
      - "truss_state:geotruss_msgs/msg/TrussState"
      - "actuator_command:geotruss_msgs/msg/ActuatorCommand"
      - "controller_status:geotruss_msgs/msg/ControllerStatus"
      - "step_plan:geotruss_msgs/msg/StepPlan"
      - "/clock:rosgraph_msgs/msg/Clock"
      - "truss_markers:visualization_msgs/msg/MarkerArray"
      - "diagnostics:diagnostic_msgs/msg/DiagnosticArray"
      - "/rosout:rcl_interfaces/msg/Log"
      - "joint_states:sensor_msgs/msg/JointState"    # from geotruss-state-publisher
      - "/tf:tf2_msgs/msg/TFMessage"
      - "/tf_static:tf2_msgs/msg/TFMessage"        # no fixed frames yet: no publisher
    # latched publishers: late-joining subscription (/rosout keeps each node's last 1000 lines)
    transient_local_topics: ["step_plan", "/rosout", "/tf_static"]
    best_effort_topics: ["/clock"]           # a best-effort subscription matches any publisher
    qos_depth: 1000                          # messages queued per subscription
    compression: "zstd"                      # zstd | lz4 | none
    chunk_size_kib: 256                      # KiB of records per chunk
    flush_period_s: 1.0                      # s; after a crash at most this much is lost
    publish_markers: true                    # publish + record /truss_markers from /truss_state
    marker_rate_hz: 10.0                     # Hz of truss-state stamp time (sim time in sim)
    marker_max_wall_hz: 25.0                 # Hz of wall-clock time, cap (faster-than-real-time)
    marker_topic: "truss_markers"
    state_topic: "truss_state"
    plan_topic: "step_plan"
    step_height: 0.0                         # m, metadata only (0: take it from the plan)
    scenario: ""                             # metadata only
    run_label: ""                            # metadata only
    git_dir: ""                              # empty: the checkout this package runs from
    log_period_s: 10.0                       # s, message-count log line (0: only at close)
