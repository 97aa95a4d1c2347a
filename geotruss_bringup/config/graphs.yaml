# Node graphs started by `geotruss-launch GRAPH` (and by launch/GRAPH.launch.py in the Docker image).
# Each node is a separate process: its console script with
#   --ros-args --params-file <file>... [-p <name>:=<value>...]
# `name` is the name the node gives itself (its params-file key is `/**/<name>`, any namespace);
# nodes are not renamed. `geotruss-launch --namespace NS` puts every node in /NS.
# Relative params files are looked up in --params-dir, then in <package>/config/.
# `schema: module:ATTR` names the node's geotruss_core.param_schema.Schema; the launcher checks every
# value against it before any process starts. Package owners: add your node's schema here.
graphs:
  sim:
    description: planner, controller, MuJoCo sim bridge and recorder, on simulated time (/clock)
    stop_timeout_s: 5.0
    nodes:
      - name: recorder
        package: geotruss_recording
        executable: geotruss-recorder-node
        params: [recorder.yaml]
        parameters: {use_sim_time: true}
        schema: geotruss_recording.config:SCHEMA
      - name: sim
        package: geotruss_sim
        executable: geotruss-sim-node
        params: [sim.yaml]
        schema: geotruss_sim.sim_params:SCHEMA
        env: {MUJOCO_GL: egl}
      - name: truss_state_publisher
        package: geotruss_recording
        executable: geotruss-state-publisher
        params: [state_publisher.yaml]
        # joint_states + /tf from truss_state; no use_sim_time: it copies the state's stamps and
        # has no timer (as the planner)
        schema: geotruss_recording.state_publisher_params:SCHEMA
      - name: planner
        package: geotruss_planner
        executable: geotruss-planner-node
        params: [planner.yaml]
        # no use_sim_time: the planner has no time-critical timer, and on sim time its executor
        # would take every /clock message for nothing (same choice as geotruss-sim-run)
        schema: geotruss_planner.planner_params:SCHEMA
      - name: controller
        package: geotruss_control
        executable: geotruss-controller-node
        params: [controller.yaml]
        schema: geotruss_control.config:SCHEMA
        parameters: {use_sim_time: true}
  robot:
    description: planner, controller, CAN hardware bridge and recorder, on wall-clock time
    stop_timeout_s: 5.0
    nodes:
      # One run directory runs/run_<stamp>/ (relative to the working directory, as recorder.yaml's
      # output): the bag (metadata.yaml + .mcap) and can.log, every CAN frame in candump -L format.
      - name: recorder
        package: geotruss_recording
        executable: geotruss-recorder-node
        params: [recorder.yaml]
        parameters: {output: "runs/run_{run_stamp}/run_{run_stamp}_0.mcap"}
        schema: geotruss_recording.config:SCHEMA
      - name: hw_bridge
        package: geotruss_hw
        executable: geotruss-hw-bridge-node
        params: [hw_bridge.yaml]
        parameters: {can_log: "runs/run_{run_stamp}/can.log"}
        schema: geotruss_hw.bridge_params:SCHEMA
      - name: truss_state_publisher
        package: geotruss_recording
        executable: geotruss-state-publisher
        params: [state_publisher.yaml]
        schema: geotruss_recording.state_publisher_params:SCHEMA
      - name: planner
        package: geotruss_planner
        executable: geotruss-planner-node
        params: [planner.yaml]
        schema: geotruss_planner.planner_params:SCHEMA
      - name: controller
        package: geotruss_control
        executable: geotruss-controller-node
        params: [controller.yaml]
        schema: geotruss_control.config:SCHEMA
