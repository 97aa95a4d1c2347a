listener:
  ros__parameters:
    topic: truss_state
