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
    # Calibrated on the fall-rate maps (docs/scenarios.md): 1.25 times the first
    # guess, at which the weights decide whether the hardest draws fall.
    description: >-
      the robot is not its model (3.75 kg payload, masses 6 percent high, joint friction, 6 ms torque
      delay, sensor noise and bias), unknown to the planner and the controller
    model_error: true
    model_errors:
      payload_mass: 3.75
      payload_mass_range: [2.5, 5.0]
      payload_offset: [-0.05, 0.0, 0.15]
      payload_offset_jitter: 0.05
      mass_scale: 0.0625
      mass_scale_range: [-0.125, 0.125]
      inertia_scale: 0.0625
      inertia_scale_range: [-0.125, 0.125]
      torso_com_offset: [0.025, 0.0, 0.0]
      torso_com_offset_jitter: 0.025
      joint_damping: 0.625
      joint_damping_range: [0.3125, 0.9375]
      coulomb_friction: 0.625
      coulomb_friction_range: [0.3125, 0.9375]
      actuation_delay: 0.006
      actuation_delay_range: [0.002, 0.008]
      torque_noise: 1.25
      torque_noise_range: [0.625, 1.875]
      angle_noise: 0.0025
      angle_noise_range: [0.00125, 0.00375]
      velocity_noise: 0.025
      velocity_noise_range: [0.0125, 0.0375]
      linear_velocity_noise: 0.025
      linear_velocity_noise_range: [0.0125, 0.0375]
      angle_bias: 0.00625
      angle_bias_range: [-0.00625, 0.00625]
