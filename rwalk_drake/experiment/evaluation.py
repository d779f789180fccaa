"""One evaluation of a weight setting: the request a worker receives, and the rollout it runs.

An :class:`EvaluationRequest` is frozen and pickles: it holds the weights, the
scenario, the duration, the seed and the *loaded* experiment configuration, so
a worker on another machine (a Dask cluster) needs no file of the submitting
one. :func:`experiment_fingerprint` names the configuration by the SHA-256 of
its YAML form, so a run can tell whether two requests saw the same one.

:func:`evaluate` is the default evaluator: a module-level function (process
pools and Dask workers run it by reference) that builds the walking diagram for
the request, simulates it and returns a JSON-friendly dict with at least
``cost`` (J), ``fell``, ``fall_reason`` and ``wall_time_s`` (a metric that is
not defined, such as the velocity RMSE of a rollout that ends before its first
step, is None). A failed rollout is a fall with its reason, never an
exception; a bad argument is a :class:`~rwalk_drake.common.errors.ConfigError`.
The request is checked once, where it arrives (:meth:`EvaluationRequest.validate`),
and the rollout's configuration once, where the rollout starts
(:func:`~rwalk_drake.sim.rollout.run_rollout`); nothing between checks again.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import pathlib
from collections.abc import Callable, Mapping

from pydrake.geometry import Meshcat

from rwalk_drake.common.checks import integer_at_least, positive
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.json_safe import json_safe
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.latin_hypercube import Stratum
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment, walk_config
from rwalk_drake.sim.rollout import run_rollout

#: Metrics copied from the rollout into an evaluation record.
RECORDED_METRICS = (
    "cost",
    "fell",
    "fall_reason",
    "wall_time_s",
    "sim_time_s",
    "distance_m",
    "steps",
    "velocity_rmse_mps",
    "cost_velocity_error",
    "cost_penalty",
    "qp_failures",
)


@dc.dataclass(frozen=True)
class EvaluationRequest:
    """Everything one evaluation needs, sent as one picklable object.

    Args:
        weights: the pattern generator's weights by name (e.g. ``alpha``,
            ``beta``, ``gamma``); weights not given keep the configuration's.
        scenario: the disturbance case, a name among ``experiment.scenarios``.
        duration: simulated walking time, s, > 0; None: the configuration's own.
        seed: seed of the rollout and, if ``randomised``, of its disturbance, >= 0.
        randomised: draw the disturbance from the scenario's ranges with
            ``seed``; False: the scenario's nominal disturbance.
        experiment: the loaded experiment configuration (the walk and the
            scenarios' parameters).
        stratum: with ``randomised``, the draw of a Latin hypercube design
            this disturbance is (:mod:`~rwalk_drake.experiment.latin_hypercube`);
            None: an independent draw.
    """

    weights: Mapping[str, float]
    scenario: str = "none"
    duration: float | None = None
    seed: int = 0
    randomised: bool = False
    experiment: ExperimentConfig = dc.field(default_factory=ExperimentConfig)
    stratum: Stratum | None = None

    def __post_init__(self) -> None:
        # A private copy, so a caller's later change of its dict cannot reach the request.
        object.__setattr__(self, "weights", dict(self.weights))

    def validate(self) -> EvaluationRequest:
        """Checks every field; returns self.

        Raises:
            ConfigError: an unknown weight or scenario, or a value out of range.
        """
        WEIGHTS.check_all(self.weights)
        if not isinstance(self.experiment, ExperimentConfig):
            raise ConfigError(
                "experiment must be a loaded ExperimentConfig (see load_experiment), not "
                f"{type(self.experiment).__name__}."
            )
        self.experiment.scenario(self.scenario)
        if self.duration is not None:
            positive("duration", self.duration, "s")
        integer_at_least("seed", self.seed, 0)
        if self.stratum is not None:
            if not isinstance(self.stratum, Stratum):
                raise ConfigError(
                    f"stratum must be a Stratum or None; got {type(self.stratum).__name__}."
                )
            if not self.randomised:
                raise ConfigError("a stratum needs a randomised disturbance (randomised=True).")
            self.stratum.validate()
        return self


#: What the tuning and the robustness trials call: ``evaluator(request) -> dict``
#: with at least ``cost`` (float) and ``fell`` (bool).
Evaluator = Callable[[EvaluationRequest], dict]


def experiment_yaml(experiment: ExperimentConfig) -> str:
    """The experiment configuration in YAML (``yaml_dump_typed``), as a file would hold it."""
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(experiment)


def experiment_fingerprint(experiment: ExperimentConfig) -> str:
    """SHA-256 (hex) of :func:`experiment_yaml`: equal configurations, equal fingerprints."""
    return hashlib.sha256(experiment_yaml(experiment).encode()).hexdigest()


def evaluate(
    request: EvaluationRequest,
    *,
    html: str | pathlib.Path | None = None,
    meshcat: Meshcat | None = None,
) -> dict[str, object]:
    """J of the request's weights: one rollout of its scenario.

    Args:
        request: the weights, scenario, duration, seed and configuration.
        html: also write a replay of the rollout to this file.
        meshcat: also draw the rollout live in this Meshcat.

    Returns:
        The metrics of :data:`RECORDED_METRICS` and ``disturbance`` (the
        friction coefficient and the pushes the rollout met, and its model
        errors if it had any).
    """
    request.validate()
    experiment = request.experiment
    config = walk_config(
        request.scenario,
        experiment.scenarios[request.scenario],
        request.weights,
        seed=request.seed,
        duration=request.duration,
        randomised=request.randomised,
        base=experiment.walk,
        stratum=request.stratum,
    )
    rollout = run_rollout(config, html=html, meshcat=meshcat)
    record: dict[str, object] = {name: rollout.metrics[name] for name in RECORDED_METRICS}
    record["disturbance"] = {
        "friction": config.plant.friction,
        "pushes": [
            {"start": p.start, "duration": p.duration, "force": p.force} for p in config.pushes
        ],
    }
    if config.model_errors.any():  # Absent without errors: the records of before stay the same.
        record["disturbance"]["model_errors"] = dc.asdict(config.model_errors)
    return json_safe(record)


__all__ = [
    "RECORDED_METRICS",
    "EvaluationRequest",
    "Evaluator",
    "evaluate",
    "experiment_fingerprint",
    "experiment_yaml",
    "load_experiment",
]
