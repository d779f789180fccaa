"""One evaluation service for the tuning, its confirmation and the robustness trials.

:class:`EvaluationService` is a context manager around one executor
(:mod:`rwalk_drake.tuning.executors`): it builds and owns it (a local process
pool, one in-process worker or a Dask client) or borrows one the caller
gives. :meth:`EvaluationService.run` submits a list of
:class:`~rwalk_drake.experiment.evaluation.EvaluationRequest` at once and
yields each :class:`Finished` evaluation as it finishes, with its index in
the list (an in-process worker's in submission order), so a caller can write
down every result as soon as it is there. Leaving the context normally shuts
an owned executor down after its calls; leaving it on an error or Ctrl-C
stops it at once (queued calls cancelled, local workers killed), and frees a
borrowed one of this service's calls that have not started.

A call's weights are one :class:`WeightSetting` (the run's fixed ``alpha``
and the searched weights), and every request of a run comes from one
:class:`RequestTemplate` (the scenario, the duration and the experiment it
shares) and a :class:`~rwalk_drake.tuning.disturbances.Disturbance`.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
from collections.abc import Iterator, Mapping, Sequence
from typing import NamedTuple

from rwalk_drake.experiment.evaluation import EvaluationRequest, Evaluator
from rwalk_drake.experiment.scenarios import ExperimentConfig
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.dispatch import run_evaluation
from rwalk_drake.tuning.disturbances import Disturbance
from rwalk_drake.tuning.executors import (
    DEFAULT_SCHEDULER_TIMEOUT,
    as_completed,
    make_executor,
    stop_executor,
)


@dc.dataclass(frozen=True)
class WeightSetting:
    """The weights of one call: the fixed ``alpha`` and the searched weights.

    Args:
        alpha: the CoM velocity weight of every call of a run ((m/s)^-2).
        names: the searched weights' names, in the run's dimension order.
        values: their values, one per name (the units of each weight).
    """

    alpha: float
    names: tuple[str, ...]
    values: tuple[float, ...]

    @classmethod
    def of_point(cls, config: TuningConfig, point: Sequence[float]) -> WeightSetting:
        """The setting of a point of the search (one value per dimension of ``config``)."""
        return cls(float(config.alpha), tuple(config.names), tuple(float(v) for v in point))

    @classmethod
    def of_record(cls, config: TuningConfig, record: Mapping[str, object]) -> WeightSetting:
        """The setting of an evaluation record (or of anything holding the searched weights)."""
        return cls.of_point(config, [float(record[name]) for name in config.names])  # type: ignore[arg-type]

    @property
    def point(self) -> list[float]:
        """The searched weights' values, in dimension order."""
        return list(self.values)

    @property
    def searched(self) -> dict[str, float]:
        """The searched weights by name (without ``alpha``)."""
        return dict(zip(self.names, self.values, strict=True))

    def weights(self) -> dict[str, float]:
        """The weights of the call's rollouts: ``alpha``, then the searched ones."""
        return {"alpha": self.alpha, **self.searched}


@dc.dataclass(frozen=True)
class RequestTemplate:
    """What every evaluation request of a run shares; :meth:`request` adds the rest.

    Args:
        scenario: the disturbance case, a name among ``experiment.scenarios``.
        duration: simulated time of each rollout, s; None: the configuration's own.
        experiment: the loaded experiment configuration sent with every request
            (and fingerprinted by a journal): :meth:`ExperimentConfig.of_scenario`
            of ``scenario`` where a tuning or a validation builds it.
    """

    scenario: str
    duration: float | None
    experiment: ExperimentConfig

    @classmethod
    def of_tuning(cls, config: TuningConfig, experiment: ExperimentConfig) -> RequestTemplate:
        """The template of a tuning run's requests: its scenario and duration, and the
        experiment of that scenario alone (:meth:`ExperimentConfig.of_scenario`)."""
        duration = None if config.duration is None else float(config.duration)
        return cls(config.scenario, duration, experiment.of_scenario(config.scenario))

    def request(
        self, weights: WeightSetting | Mapping[str, float], disturbance: Disturbance
    ) -> EvaluationRequest:
        """The request of one rollout of ``weights`` under ``disturbance``."""
        if isinstance(weights, WeightSetting):
            weights = weights.weights()
        return EvaluationRequest(
            weights=weights,
            scenario=self.scenario,
            duration=self.duration,
            seed=disturbance.seed,
            randomised=disturbance.randomised,
            experiment=self.experiment,
            stratum=disturbance.stratum,
        )


class Finished(NamedTuple):
    """One finished evaluation: its index among the requests, and its result or its error."""

    index: int
    result: dict | None
    error: Exception | None


class EvaluationService:
    """Evaluates requests through one executor, which it owns or borrows.

    Args:
        evaluator: the picklable ``evaluator(request) -> dict`` run for every request.
        executor: an executor to borrow (never shut down here); None: build one
            from ``kind``, ``workers``, ``scheduler`` and ``timeout``
            (:func:`~rwalk_drake.tuning.executors.make_executor`) and own it.
        kind: "local" or "dask".
        workers: local processes (one: in this process).
        scheduler: the Dask scheduler's address.
        timeout: seconds to wait for the Dask scheduler.

    Raises:
        ConfigError: an executor that cannot be built (a bad kind, a
            scheduler that does not answer).
    """

    def __init__(
        self,
        evaluator: Evaluator,
        executor: cf.Executor | None = None,
        *,
        kind: str = "local",
        workers: int = 1,
        scheduler: str = "",
        timeout: float = DEFAULT_SCHEDULER_TIMEOUT,
    ) -> None:
        self.evaluator = evaluator
        self._owned = executor is None
        self._executor = (
            make_executor(kind, workers, scheduler, timeout) if executor is None else executor
        )
        self._futures: list[cf.Future] = []

    @classmethod
    def for_tuning(
        cls, config: TuningConfig, evaluator: Evaluator, executor: cf.Executor | None = None
    ) -> EvaluationService:
        """The service of a tuning run: ``executor``, or the one its settings name."""
        return cls(
            evaluator,
            executor,
            kind=config.executor,
            workers=int(config.workers),
            scheduler=config.scheduler,
            timeout=config.scheduler_timeout,
        )

    def __enter__(self) -> EvaluationService:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        if self._owned:
            if kind is None:
                self._executor.shutdown(wait=True)
            else:
                stop_executor(self._executor)
        elif kind is not None:
            for future in self._futures:
                future.cancel()
        self._futures = []

    def run(self, requests: Sequence[EvaluationRequest]) -> Iterator[Finished]:
        """Submits every request at once; yields each one as it finishes.

        An evaluator that raised gives a :class:`Finished` holding its error
        (the caller decides whether to go on collecting the others).
        """
        futures = {
            self._executor.submit(run_evaluation, self.evaluator, request): index
            for index, request in enumerate(requests)
        }
        self._futures = list(futures)
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as err:
                yield Finished(futures[future], None, err)
                continue
            yield Finished(futures[future], result, None)
