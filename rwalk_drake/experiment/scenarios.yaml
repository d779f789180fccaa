# The disturbance scenarios (docs/scenarios.md), loaded into
# rwalk_drake.experiment.scenarios.ExperimentConfig.scenarios: one entry per
# scenario, each a ScenarioConfig whose unset fields keep their defaults.
# A new scenario is a new entry here, or under `scenarios:` in a
# `--config FILE.yaml` (the file's entries are merged over these).
scenarios:
  none:
    description: flat ground, nominal friction, no push
  push:
    description: two lateral pushes on the torso (80 N for 0.1 s at 1.5 s and 3.5 s)
    push: true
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
