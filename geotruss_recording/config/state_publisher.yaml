# Parameters of geotruss-state-publisher (node name "truss_state_publisher"): TrussState ->
# sensor_msgs/JointState and TF. Checked by geotruss_recording.state_publisher_params.SCHEMA.
/**/truss_state_publisher:  # any namespace (geotruss-launch --namespace)
  ros__parameters:
    state_topic: "truss_state"            # relative: a namespace applies
    joint_states_topic: "joint_states"    # relative; TF goes to /tf (absolute by convention)
    frame_prefix: ""                      # e.g. "robot1/" for a second robot on the same /tf
    qos_depth: 50
