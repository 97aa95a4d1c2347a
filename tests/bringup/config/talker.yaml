talker:
  ros__parameters:
    topic: truss_state
    rate_hz: 20.0
