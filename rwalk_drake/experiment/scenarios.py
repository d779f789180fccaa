"""Disturbance scenarios, the experiment configuration and its layered loading.

The scenarios are a mapping from a name to a :class:`ScenarioConfig`, shipped
as package data (``rwalk_drake/experiment/scenarios.yaml``): the paper's four
cases,

* ``none``: flat ground, nominal friction, no push;
* ``push``: pushes on the torso while walking;
* ``friction``: the ground's friction coefficient drops to ``low_friction``;
  the pattern generator and the controller keep assuming the nominal one
  (that is what "unknown" means);
* ``push_friction``: both;
* ``model_error``: the simulated robot is not the model the planner and the
  controller use (:mod:`~rwalk_drake.experiment.model_error_schedule`): a
  payload, mass and inertia errors, joint friction, a torque delay and noise,
  a noisy and biased measured state. Not one of the paper's cases
  (:data:`PAPER_SCENARIOS`).

A new scenario is a new YAML entry, in that file or under ``scenarios:`` in an
experiment file. :func:`load_experiment` layers, as Drake's
``examples/hardware_sim`` does, the packaged defaults, then a ``--config`` file,
then any number of ``--set`` YAML snippets, each with ``yaml_load_typed(...,
defaults=...)``. :func:`make_walk_config` turns a scenario, weights and a seed
into the :class:`WalkConfig` of one rollout; with ``randomised=True`` the
pushes' times, directions and magnitudes and the low friction coefficient are
drawn from the scenario's ranges with ``numpy.random.default_rng(seed)``, then
the model errors: the same seed gives the same disturbance.
"""

# No `from __future__ import annotations`: these dataclasses load from YAML.

import copy
import dataclasses
import functools
import importlib.resources
import math
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

from rwalk_drake.common.checks import finite, integer_at_least, interval, non_negative, positive
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.latin_hypercube import LatinHypercubeDraws, Stratum, uniform_draw
from rwalk_drake.experiment.model_error_schedule import ModelErrorSchedule
from rwalk_drake.experiment.yaml_loading import load_typed
from rwalk_drake.robot.model_errors import ModelErrors
from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.push_disturbance import Push

#: The packaged scenarios file.
SCENARIOS_FILE = "scenarios.yaml"


#: How close to 2 pi, rad, the width of an angle range must be to count as a
#: whole turn (YAML cannot write pi: [-3.1416, 3.1416] is one).
WHOLE_TURN_TOLERANCE = 1e-4


def is_whole_turn(low: float, high: float) -> bool:
    """Whether the angle range [low, high], rad, is one whole turn (its ends one direction).

    The width ``high - low`` must be 2 pi within :data:`WHOLE_TURN_TOLERANCE`.
    """
    return abs((high - low) - 2.0 * math.pi) <= WHOLE_TURN_TOLERANCE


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
            [low, high], rad, at most one turn wide. A whole turn (high - low
            = 2 pi within :data:`WHOLE_TURN_TOLERANCE`, the default) is
            periodic: a lattice design spaces its K directions evenly around
            the circle instead of putting one at each end.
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
        low, high = interval("pushes.direction_range", self.direction_range, unit="rad")
        if high - low > 2.0 * math.pi + WHOLE_TURN_TOLERANCE:
            raise ConfigError(
                f"pushes.direction_range must span at most one turn (2 pi rad, e.g. "
                f"[-3.1416, 3.1416]); got {self.direction_range!r}, {high - low:.4g} rad."
            )

    def pushes(self, rng: np.random.Generator | LatinHypercubeDraws | None) -> list[Push]:
        """The pushes: nominal if ``rng`` is None, else drawn from the ranges (its ``uniform``)."""
        pushes = []
        for t in self.times:
            if rng is None:
                start, magnitude, direction = t, self.magnitude, self.direction
            else:
                start = max(0.0, t + rng.uniform(-self.time_jitter, self.time_jitter))
                magnitude = uniform_draw(rng, *self.magnitude_range, worst="high")
                direction = uniform_draw(
                    rng, *self.direction_range, periodic=is_whole_turn(*self.direction_range)
                )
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
        description: One line for ``--help`` and the logs.
        pushes: Pushes on the upper body, if ``push`` is True.
        push: Whether this scenario pushes.
        low_friction: The ground's real friction coefficient when
            ``friction_drop`` is True (the planner and the controller assume
            the nominal one).
        friction_drop: Whether this scenario lowers the friction.
        friction_range: Randomised: the low coefficient is drawn uniformly in
            [low, high].
        model_error: Whether the simulated robot differs from the model the
            planner and the controller use (``model_errors``).
        model_errors: The plant-side errors: payload, mass and inertia scales,
            torso CoM offset, joint damping and friction, actuation delay and
            noise, measurement noise and bias (docs/scenarios.md).
    """

    description: str = ""
    push: bool = False
    pushes: PushSchedule = dataclasses.field(default_factory=PushSchedule)
    friction_drop: bool = False
    low_friction: float = 0.1
    friction_range: list[float] = dataclasses.field(default_factory=lambda: [0.08, 0.15])
    model_error: bool = False
    model_errors: ModelErrorSchedule = dataclasses.field(default_factory=ModelErrorSchedule)

    def disturbs(self) -> bool:
        """Whether the scenario pushes, lowers the friction or changes the plant.

        If not, every rollout of a weight setting is the same, randomised or not.
        """
        return bool(self.push or self.friction_drop or self.model_error)

    def has_periodic_draws(self) -> bool:
        """Whether a randomised disturbance draws a whole-turn angle (a push direction).

        Only such scenarios draw differently on the lattice of version 2
        (:data:`~rwalk_drake.experiment.latin_hypercube.LATTICE_VERSION`).
        """
        return self.push and is_whole_turn(*self.pushes.direction_range)

    def validate(self, time_step: float | None = None) -> None:
        """Raise :class:`ConfigError` if a field is out of range.

        Args:
            time_step: The plant step, s: if given, the actuation delays must be
                multiples of it.
        """
        self.pushes.validate()
        non_negative("low_friction", self.low_friction)
        interval("friction_range", self.friction_range, 0.0)
        self.model_errors.validate(time_step)


@dataclasses.dataclass
class _ScenarioFile:
    """The shape of the packaged scenarios file."""

    scenarios: dict[str, ScenarioConfig] = dataclasses.field(default_factory=dict)


@functools.cache
def _packaged_scenarios() -> dict[str, ScenarioConfig]:
    resource = importlib.resources.files("rwalk_drake.experiment") / SCENARIOS_FILE
    loaded = load_typed(
        _ScenarioFile,
        source=f"packaged scenarios file '{SCENARIOS_FILE}'",
        data=resource.read_text(),
    )
    return loaded.scenarios


def packaged_scenarios() -> dict[str, ScenarioConfig]:
    """The scenarios shipped with the package (a fresh copy), by name."""
    return copy.deepcopy(_packaged_scenarios())


#: Names of the packaged scenarios; an experiment file may add more.
SCENARIOS: tuple[str, ...] = tuple(_packaged_scenarios())

#: The paper's four cases (a)-(d), the default of the scripts that reproduce it.
PAPER_SCENARIOS: tuple[str, ...] = ("none", "push", "friction", "push_friction")


def check_scenario(name: str, scenarios: Mapping[str, ScenarioConfig] | None = None) -> str:
    """``name`` if it is a scenario, else :class:`ConfigError` listing the valid ones.

    Args:
        name: The scenario asked for.
        scenarios: The scenarios to choose from (the packaged ones if None).
    """
    names = list(SCENARIOS if scenarios is None else scenarios)
    if name not in names:
        raise ConfigError(f"unknown scenario '{name}'; valid scenarios: {names}")
    return name


@dataclasses.dataclass
class ExperimentConfig:
    """Everything a command reads from its ``--config FILE.yaml`` and ``--set YAML``.

    Args:
        walk: The rollout (simulation, planner, controller, fall, objective).
            Its ``nominal_friction`` is the friction of the undisturbed ground
            and the one the planner and the controller always assume.
        scenarios: The disturbance scenarios by name (the packaged ones,
            with a file's entries merged over them).
    """

    walk: WalkConfig = dataclasses.field(default_factory=WalkConfig)
    scenarios: dict[str, ScenarioConfig] = dataclasses.field(default_factory=packaged_scenarios)

    def validate(self) -> None:
        """Raise :class:`ConfigError` (or PlannerError) naming the first bad field."""
        self.walk.validate()
        if not self.scenarios:
            raise ConfigError("scenarios must hold at least one scenario")
        for name, case in self.scenarios.items():
            try:
                case.validate(self.walk.plant.time_step)
            except ConfigError as err:
                raise ConfigError(f"scenario '{name}': {err}") from None

    def scenario(self, name: str) -> ScenarioConfig:
        """The scenario ``name``; :class:`ConfigError` listing the valid ones otherwise."""
        return self.scenarios[check_scenario(name, self.scenarios)]

    def of_scenario(self, name: str) -> "ExperimentConfig":
        """What the walks of scenario ``name`` depend on: the walk and that scenario alone.

        A tuning, a confirmation and a validation send and fingerprint this
        experiment, so a scenario added to (or changed in) the rest of the
        configuration leaves their journals resumable. :class:`ConfigError` for
        an unknown ``name``.
        """
        return ExperimentConfig(walk=self.walk, scenarios={name: self.scenario(name)})


def load_experiment(
    path: str | pathlib.Path | None = None,
    overrides: Sequence[str] = (),
    *,
    defaults: ExperimentConfig | None = None,
    weights: Mapping[str, float] | None = None,
) -> ExperimentConfig:
    """The experiment configuration: defaults, then a file, then YAML overrides, then weights.

    Each layer is read with ``yaml_load_typed(..., defaults=<the layers below>)``:
    a field it names replaces the one below, a list replaces the whole list,
    a mapping (such as ``scenarios``) is merged key by key.

    Args:
        path: An experiment YAML file (``walk: ...``, ``scenarios: ...``), or None.
        overrides: YAML snippets applied in order after the file, e.g.
            ``"walk: {duration: 3}"`` (``rwalk ... --set``).
        defaults: The bottom layer (``ExperimentConfig()`` if None).
        weights: Pattern-generator weights by field name set over every layer
            (``rwalk ... --beta``, ``--weight``), checked with the rest.

    Raises:
        ConfigError: The file is missing or unreadable, a layer is malformed
            YAML, has an unknown key (named with the valid ones) or a value of
            the wrong type or out of range.
    """
    config = ExperimentConfig() if defaults is None else defaults
    if path is not None:
        config = load_typed(
            ExperimentConfig, source=f"config file '{path}'", filename=path, defaults=config
        )
    for text in overrides:
        config = load_typed(ExperimentConfig, source=f"--set '{text}'", data=text, defaults=config)
    if weights:
        config.walk.pattern_generator = dataclasses.replace(
            config.walk.pattern_generator, **weights
        )
    config.validate()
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
    scenarios: Mapping[str, ScenarioConfig] | None = None,
    extra_weights: dict[str, float] | None = None,
    stratum: Stratum | None = None,
) -> WalkConfig:
    """The rollout of ``scenario`` with weights (beta, gamma).

    The arguments are checked here; the configuration as a whole is checked
    where the rollout starts (:func:`~rwalk_drake.sim.rollout.run_rollout`).

    Args:
        scenario: A name in ``scenarios``.
        beta, gamma: The pattern generator's weights, in [0, 1000].
        seed: Seed of the randomisation (and of the rollout), >= 0.
        duration: Simulated time, s (default: the base config's).
        randomised: Draw the disturbance from the scenario's ranges.
        base: The rollout configuration to start from (defaults if None).
        scenarios: The scenarios by name (the packaged ones if None).
        extra_weights: Other pattern-generator weights by field name.
        stratum: With ``randomised``, draw the disturbance as this draw of a
            Latin hypercube design (:mod:`~rwalk_drake.experiment.latin_hypercube`)
            instead of independently.

    Raises:
        ConfigError: An unknown scenario or weight, or an argument out of range.
    """
    scenarios = packaged_scenarios() if scenarios is None else scenarios
    case = scenarios[check_scenario(scenario, scenarios)]
    WEIGHTS.check_all({"beta": beta, "gamma": gamma, **(extra_weights or {})})
    integer_at_least("seed", seed, 0)
    if duration is not None:
        positive("duration", duration, "s")
    if stratum is not None:
        if not randomised:
            raise ConfigError("a stratum needs a randomised disturbance (randomised=True).")
        stratum.validate()
    weights = {"beta": float(beta), "gamma": float(gamma), **(extra_weights or {})}
    return walk_config(
        scenario,
        case,
        weights,
        seed=seed,
        duration=duration,
        randomised=randomised,
        base=base,
        stratum=stratum,
    )


def walk_config(
    name: str,
    case: ScenarioConfig,
    weights: Mapping[str, float],
    *,
    seed: int,
    duration: float | None,
    randomised: bool,
    base: WalkConfig | None,
    stratum: Stratum | None,
) -> WalkConfig:
    """:func:`make_walk_config` of arguments checked before (an evaluation request's).

    Args:
        name: The scenario's name (the rollout's label).
        case: The scenario.
        weights: Pattern-generator weights by field name (the others keep the base's).
        seed, duration, randomised, base, stratum: As for :func:`make_walk_config`.
    """
    config = dataclasses.replace(base) if base is not None else WalkConfig()
    config.scenario = name
    config.seed = seed
    if duration is not None:
        config.duration = duration
    config.pattern_generator = dataclasses.replace(
        config.pattern_generator, **{k: float(v) for k, v in weights.items()}
    )
    rng = np.random.default_rng(seed) if randomised else None
    if rng is not None and stratum is not None:
        rng = LatinHypercubeDraws(stratum, rng)
    friction = config.nominal_friction
    if case.friction_drop:
        friction = (
            case.low_friction
            if rng is None
            else uniform_draw(rng, *case.friction_range, worst="low")
        )
    config.plant = dataclasses.replace(config.plant, friction=friction)
    config.pushes = case.pushes.pushes(rng) if case.push else []
    # Drawn last, so that the friction's and the pushes' draws stay what they were.
    config.model_errors = (
        case.model_errors.realise(rng, config.plant.time_step)
        if case.model_error
        else ModelErrors()
    )
    return config
