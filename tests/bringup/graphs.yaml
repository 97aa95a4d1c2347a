# Test graphs for tests/bringup/test_launcher.py: small real rclpy processes stand in for the nodes.
params_dir: config
graphs:
  pair:
    description: a TrussState talker and a listener
    stop_timeout_s: 5.0
    nodes:
      - name: talker
        command: ["{python}", "{graph_dir}/nodes/truss_talker.py"]
        params: [talker.yaml]
        parameters: {spawn_child: true}
        schema: nodes/schemas.py:TALKER
      - name: listener
        command: ["{python}", "{graph_dir}/nodes/truss_listener.py"]
        params: [listener.yaml]
        schema: nodes/schemas.py:LISTENER
  crash:
    description: the talker crashes (exit code 3) after 2 s; the listener must be stopped
    nodes:
      - name: talker
        command: ["{python}", "{graph_dir}/nodes/truss_talker.py"]
        params: [talker.yaml]
        parameters: {die_after_s: 2.0, exit_code: 3, spawn_child: true}
        schema: nodes/schemas.py:TALKER
      - name: listener
        command: ["{python}", "{graph_dir}/nodes/truss_listener.py"]
        params: [listener.yaml]
        schema: nodes/schemas.py:LISTENER
  stubborn:
    description: the talker ignores SIGINT and SIGTERM and must be killed
    stop_timeout_s: 1.0
    nodes:
      - name: talker
        command: ["{python}", "{graph_dir}/nodes/truss_talker.py"]
        params: [talker.yaml]
        parameters: {stubborn: true}
        schema: nodes/schemas.py:TALKER
