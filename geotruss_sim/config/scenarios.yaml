# Step-traversal scenarios of the MuJoCo sim (loaded and validated by geotruss_sim.scenarios).
# Units: m, N, kg, s.  A value left out comes from the truss model (TrussParams: friction 0.8,
# member force limit 54 N), never from a number copied here.
#
#   geotruss-sim-run --height 0.10                       # picks the first scenario of that height
#   geotruss-sim-run --height 0.075 --scenario perturbed
defaults:
  wall_x: 0.0              # m: the step wall, = the planner's step_distance (its wall_x)
  start_offset: [0.0, 0.0] # m: [dx toward the wall, dy to the left] from the plan's start pose
  plan:
    source_height: 0.0     # 0 = the planner's configured source height (0.10 m)
    recompute_policy: auto # recompute only a phase that fails its checks after projection
    compare_full: false
  top_dwell_s: 3.0         # s with all four wheels on the top to pass
  timeout_s: 600.0         # simulated s before the run is stopped without a pass

scenarios:
  source:
    description: The paper's source task, a 0.10 m step (primitives solved at this height).
    height: 0.10

  projected:
    description: >
      0.075 m step with the 0.10 m source primitives projected onto it (no recomputation
      expected).
    height: 0.075

  perturbed:
    description: >
      The projected 0.075 m task with perturbations the planner does not know about:
      the robot starts 20 mm further from the wall, 20 mm to the left of the plan's start
      pose and turned 3 degrees to the left (about the vertical through its wheel centroid:
      the wheel axles start yawed, so the front wheels meet the wall 29 mm apart); a 0.5 kg payload sits on the middle upper-left node ML (an off-centre load,
      +4 % of the robot's mass); every surface has friction 0.7 instead of the planner's 0.8;
      and the published state carries Gaussian measurement noise (1 mm on node positions,
      0.2 mm on member lengths, 0.5 mm/s on member rates, 1 N on member forces, 0.05 rad/s on
      wheel speeds, 2 N on normal forces; seeded). The pass rule is applied to the noise-free
      state (/sim/truth).
    height: 0.075
    start_offset: [-0.02, 0.02]
    start_yaw_deg: 3.0
    payload: {ML: 0.5}
    friction: {ground: 0.7, wall: 0.7, top: 0.7}
    noise:
      node_position_m: 0.001
      length_m: 0.0002
      rate_mps: 0.0005
      force_n: 1.0
      wheel_speed_rps: 0.05
      normal_force_n: 2.0
      seed: 7

  perturbed_no_yaw:
    description: >
      Control case of "perturbed" for attributing its failures: the same payload, friction,
      noise and 20 mm further from the wall, but 10 mm to the left and no start yaw (the
      perturbation the sim could represent before its wheels turned with their axles).
    height: 0.075
    start_offset: [-0.02, 0.01]
    payload: {ML: 0.5}
    friction: {ground: 0.7, wall: 0.7, top: 0.7}
    noise:
      node_position_m: 0.001
      length_m: 0.0002
      rate_mps: 0.0005
      force_n: 1.0
      wheel_speed_rps: 0.05
      normal_force_n: 2.0
      seed: 7

  enhanced:
    description: >
      The paper's enhanced condition: a 0.30 m step with the member force limit raised to
      250 N, planned by transfer from a 0.20 m source (the paper recomputes load transfer and
      rear recovery; ours recomputes only a phase that fails, and plans 0.30 m only with
      --support-distance 0.015).
    height: 0.30
    member_force_limit: 250.0
    plan: {source_height: 0.20, recompute_policy: auto}

  h046:
    description: >
      A 0.46 m step (4.97 wheel radii), near the theoretical morphology limit; the paper ran it
      in Isaac Sim, here it runs in MuJoCo.
    height: 0.46

  prototype:
    description: The 0.195 m step the electric prototype traversed (2.11 wheel radii).
    height: 0.195
