# The disturbance scenarios (docs/scenarios.md), loaded into
# rwalk_drake.experiment.scenarios.ExperimentConfig.scenarios: one entry per
# scenario, each a ScenarioConfig whose unset fields keep their defaults.
# A new scenario is a new entry here, or under `scenarios:` in a
# `--config FILE.yaml` (the file's entries are merged over these).
scenarios:
  none:
    description: flat ground, nominal friction, no push
  push:
    # Calibrated on the fall-rate maps (docs/scenarios.md): at 60-100 N the
    # corners (0, 0) and (1000, 1000) both walked every held-out draw.
    description: two lateral pushes on the torso (112 N for 0.1 s at 1.5 s and 3.5 s)
    push: true
    pushes:
      magnitude: 112.0
      magnitude_range: [84.0, 140.0]
  friction:
    description: ground friction drops to 0.1, unknown to the planner and the controller
    friction_drop: true
  push_friction:
    # Both disturbances at full strength make every weight setting fall
    # (measured: 30 of 30 tuning calls with 80 N pushes on friction 0.1), so
    # the combined case uses milder ones, calibrated like the others.
    description: both, milder (50 N pushes on friction 0.15)
    push: true
    pushes:
      magnitude: 50.0
      magnitude_range: [40.0, 60.0]
    friction_drop: true
    low_friction: 0.15
    friction_range: [0.12, 0.2]
  model_error:
    # The robot is not the model the planner and the controller use; each
    # field is one real effect (docs/scenarios.md). Not one of the paper's cases.
    description: >-
      the robot is not its model (3 kg payload, masses 5 percent high, joint friction, 4 ms torque
      delay, sensor noise and bias), unknown to the planner and the controller
    model_error: true
    model_errors:
      payload_mass: 3.0
      payload_mass_range: [2.0, 4.0]
      payload_offset: [-0.05, 0.0, 0.15]
      payload_offset_jitter: 0.05
      mass_scale: 0.05
      mass_scale_range: [-0.1, 0.1]
      inertia_scale: 0.05
      inertia_scale_range: [-0.1, 0.1]
      torso_com_offset: [0.02, 0.0, 0.0]
      torso_com_offset_jitter: 0.02
      joint_damping: 0.5
      joint_damping_range: [0.25, 0.75]
      coulomb_friction: 0.5
      coulomb_friction_range: [0.25, 0.75]
      actuation_delay: 0.004
      actuation_delay_range: [0.002, 0.006]
      torque_noise: 1.0
      torque_noise_range: [0.5, 1.5]
      angle_noise: 0.002
      angle_noise_range: [0.001, 0.003]
      velocity_noise: 0.02
      velocity_noise_range: [0.01, 0.03]
      linear_velocity_noise: 0.02
      linear_velocity_noise_range: [0.01, 0.03]
      angle_bias: 0.005
      angle_bias_range: [-0.005, 0.005]
