# Parameters of the live view (geotruss-live-view-node, node name "live_view"), started by
# `geotruss-launch GRAPH --live`. Checked by geotruss_recording.live_view_params.SCHEMA.
/**/live_view:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    host: "127.0.0.1"            # WebSocket server address (0.0.0.0: reachable from the network)
    port: 8765                   # Foxglove's default; 0 = any free port (printed at start)
    state_topic: "truss_state"
    plan_topic: "step_plan"
    status_topic: "controller_status"
    max_rate_hz: 25.0            # Hz of wall-clock time, cap on scene + state messages
    force_scale_n: 54.0          # N, member force drawn fully red (tension) / blue (compression)
