"""The paper's four disturbance cases, their parameters and seeded variants.

* ``none``: flat ground, nominal friction, no push.
* ``push``: pushes on the torso while walking.
* ``friction``: the ground's friction coefficient drops to ``low_friction``;
  the pattern generator and the controller keep assuming the nominal one
  (that is what "unknown" means).
* ``push_friction``: both.

Each scenario's parameters live in a :class:`ScenarioConfig` (loadable from
YAML with :func:`load_scenarios`). :func:`make_walk_config` turns a scenario,
weights and a seed into the :class:`WalkConfig` of one rollout; with
``randomised=True`` the pushes' times, directions and magnitudes and the low
friction coefficient are drawn from the scenario's ranges with
``numpy.random.default_rng(seed)``: the same seed gives the same disturbance.
"""

# No `from __future__ import annotations`: these dataclasses load from YAML.

import dataclasses
import math
import pathlib

import numpy as np
from pydrake.common.yaml import yaml_load_typed

from rwalk_drake.common.checks import finite, interval, non_negative
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.planning.config import TUNABLE_WEIGHTS, WEIGHT_BOUND
from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.push_disturbance import Push

SCENARIOS: tuple[str, ...] = ("none", "push", "friction", "push_friction")


@dataclasses.dataclass
class PushSchedule:
    """Pushes on the torso: nominal values and the ranges of their randomisation.

    Args:
        body: The body pushed.
        times: Start times of the pushes, s.
        duration: How long each push acts, s.
        magnitude: Force magnitude, N.
        direction: Horizontal direction of the force, rad from +x (pi/2: +y, a
            lateral push to the left).
        height: Application point above the torso frame origin, m.
        time_jitter: Randomised: each start time moves uniformly within
            +- this, s.
        magnitude_range: Randomised: the magnitude is drawn uniformly in
            [low, high], N.
        direction_range: Randomised: the direction is drawn uniformly in
            [low, high], rad.
    """

    body: str = "torso"
    times: list[float] = dataclasses.field(default_factory=lambda: [1.5, 3.5])
    duration: float = 0.1
    magnitude: float = 80.0
    direction: float = math.pi / 2
    height: float = 0.15
    time_jitter: float = 0.3
    magnitude_range: list[float] = dataclasses.field(default_factory=lambda: [60.0, 100.0])
    direction_range: list[float] = dataclasses.field(default_factory=lambda: [-math.pi, math.pi])

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        for i, t in enumerate(self.times):
            non_negative(f"pushes.times[{i}]", t, "s")
        non_negative("pushes.duration", self.duration, "s")
        non_negative("pushes.magnitude", self.magnitude, "N")
        finite("pushes.direction", self.direction, "rad")
        non_negative("pushes.height", self.height, "m")
        non_negative("pushes.time_jitter", self.time_jitter, "s")
        interval("pushes.magnitude_range", self.magnitude_range, 0.0, unit="N")
        interval("pushes.direction_range", self.direction_range, unit="rad")

    def pushes(self, rng: np.random.Generator | None) -> list[Push]:
        """The pushes: nominal if ``rng`` is None, else drawn from the ranges."""
        pushes = []
        for t in self.times:
            if rng is None:
                start, magnitude, direction = t, self.magnitude, self.direction
            else:
                start = max(0.0, t + rng.uniform(-self.time_jitter, self.time_jitter))
                magnitude = rng.uniform(*self.magnitude_range)
                direction = rng.uniform(*self.direction_range)
            force = [magnitude * math.cos(direction), magnitude * math.sin(direction), 0.0]
            pushes.append(
                Push(
                    body=self.body,
                    start=float(start),
                    duration=self.duration,
                    force=[float(f) for f in force],
                    point=[0.0, 0.0, self.height],
                )
            )
        return pushes


@dataclasses.dataclass
class ScenarioConfig:
    """One disturbance case.

    Args:
        pushes: Pushes on the upper body, if ``push`` is True.
        push: Whether this scenario pushes.
        low_friction: The ground's real friction coefficient when
            ``friction_drop`` is True (the planner and the controller assume
            the nominal one).
        friction_drop: Whether this scenario lowers the friction.
        friction_range: Randomised: the low coefficient is drawn uniformly in
            [low, high].
    """

    push: bool = False
    pushes: PushSchedule = dataclasses.field(default_factory=PushSchedule)
    friction_drop: bool = False
    low_friction: float = 0.1
    friction_range: list[float] = dataclasses.field(default_factory=lambda: [0.08, 0.15])

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        self.pushes.validate()
        non_negative("low_friction", self.low_friction)
        interval("friction_range", self.friction_range, 0.0)


def _push_friction() -> ScenarioConfig:
    # Both disturbances at full strength make every weight setting fall
    # (measured: 30 of 30 tuning calls with 80 N pushes on friction 0.1), so
    # the combined case uses milder ones, calibrated like the others
    # (docs/scenarios.md).
    return ScenarioConfig(
        push=True,
        pushes=PushSchedule(magnitude=50.0, magnitude_range=[40.0, 60.0]),
        friction_drop=True,
        low_friction=0.15,
        friction_range=[0.12, 0.2],
    )


@dataclasses.dataclass
class Scenarios:
    """The parameters of the four cases (a YAML file of this shape overrides them).

    Args:
        nominal_friction: The friction coefficient everyone assumes and the
            undisturbed ground has.
        none, push, friction, push_friction: The cases.
    """

    nominal_friction: float = 1.0
    none: ScenarioConfig = dataclasses.field(default_factory=ScenarioConfig)
    push: ScenarioConfig = dataclasses.field(default_factory=lambda: ScenarioConfig(push=True))
    friction: ScenarioConfig = dataclasses.field(
        default_factory=lambda: ScenarioConfig(friction_drop=True)
    )
    push_friction: ScenarioConfig = dataclasses.field(default_factory=lambda: _push_friction())

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        if not (math.isfinite(self.nominal_friction) and self.nominal_friction > 0):
            raise ConfigError(f"nominal_friction must be > 0, got {self.nominal_friction}")
        for name in SCENARIOS:
            getattr(self, name).validate()

    def get(self, name: str) -> ScenarioConfig:
        """The scenario ``name``; :class:`ConfigError` listing the valid ones otherwise."""
        check_scenario(name)
        return getattr(self, name)


def check_scenario(name: str) -> str:
    """``name`` if it is a scenario, else :class:`ConfigError` listing the valid ones."""
    if name not in SCENARIOS:
        raise ConfigError(f"unknown scenario '{name}'; valid scenarios: {list(SCENARIOS)}")
    return name


def check_weight(name: str, value: float, bound: float = WEIGHT_BOUND) -> float:
    """``value`` if it is a weight in [0, bound], else :class:`ConfigError`."""
    if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value <= bound):
        raise ConfigError(f"{name} must be a number in [0, {bound:g}], got {value}")
    return float(value)


def _load_yaml(schema, path: str | pathlib.Path, what: str):
    path = pathlib.Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} file not found: '{path}'")
    try:
        return yaml_load_typed(schema=schema, filename=str(path))
    except RuntimeError as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else "invalid YAML"
        raise ConfigError(f"{what} file '{path}': {first}") from err


@dataclasses.dataclass
class ExperimentConfig:
    """Everything a command reads from its ``--config FILE.yaml``.

    Args:
        walk: The rollout (simulation, planner, controller, fall, objective).
        scenarios: The disturbance cases.
    """

    walk: WalkConfig = dataclasses.field(default_factory=WalkConfig)
    scenarios: Scenarios = dataclasses.field(default_factory=Scenarios)


def load_experiment(path: str | pathlib.Path | None = None) -> ExperimentConfig:
    """An :class:`ExperimentConfig` from YAML (defaults if None), validated.

    Raises:
        ConfigError: The file is missing, has an unknown key (named in the
            message) or a value out of range.
    """
    config = ExperimentConfig() if path is None else _load_yaml(ExperimentConfig, path, "config")
    config.walk.validate()
    config.scenarios.validate()
    return config


def make_walk_config(
    scenario: str,
    beta: float,
    gamma: float,
    *,
    seed: int = 0,
    duration: float | None = None,
    randomised: bool = False,
    base: WalkConfig | None = None,
    scenarios: Scenarios | None = None,
    extra_weights: dict[str, float] | None = None,
) -> WalkConfig:
    """The rollout of ``scenario`` with weights (beta, gamma).

    Args:
        scenario: One of :data:`SCENARIOS`.
        beta, gamma: The pattern generator's weights, in [0, 1000].
        seed: Seed of the randomisation (and of the rollout).
        duration: Simulated time, s (default: the base config's).
        randomised: Draw the disturbance from the scenario's ranges.
        base: The rollout configuration to start from (defaults if None).
        scenarios: The scenarios' parameters (defaults if None).
        extra_weights: Other pattern-generator weights by field name.
    """
    check_scenario(scenario)
    check_weight("beta", beta)
    check_weight("gamma", gamma)
    if not (isinstance(seed, int) and seed >= 0):
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    scenarios = scenarios or Scenarios()
    case = scenarios.get(scenario)
    config = dataclasses.replace(base) if base is not None else WalkConfig()
    config.scenario = scenario
    config.seed = seed
    if duration is not None:
        config.duration = duration
    config.nominal_friction = scenarios.nominal_friction
    pg = dataclasses.replace(config.pattern_generator, beta=float(beta), gamma=float(gamma))
    for name, value in (extra_weights or {}).items():
        if name not in TUNABLE_WEIGHTS:
            raise ConfigError(
                f"unknown pattern generator weight '{name}'; valid names: {list(TUNABLE_WEIGHTS)}"
            )
        if name != "alpha":
            check_weight(name, value)
        setattr(pg, name, float(value))
    config.pattern_generator = pg
    rng = np.random.default_rng(seed) if randomised else None
    friction = scenarios.nominal_friction
    if case.friction_drop:
        friction = case.low_friction if rng is None else float(rng.uniform(*case.friction_range))
    config.plant = dataclasses.replace(config.plant, friction=friction)
    config.pushes = case.pushes.pushes(rng) if case.push else []
    config.validate()
    return config
