"""Evaluation requests on their way to a worker, shared by the tuning and the robustness trials.

The submitting process builds one frozen
:class:`~rwalk_drake.experiment.evaluation.EvaluationRequest` per rollout
(the weights, the scenario, the duration, the seed and the loaded experiment
configuration) and submits ``run_evaluation(evaluator, request)`` to an
executor; nothing on the worker reads a file of the submitting machine.
"""

import time
from collections.abc import Callable

from rwalk_drake.common.errors import RwalkError
from rwalk_drake.experiment.evaluation import EvaluationRequest, Evaluator


def default_evaluator() -> Evaluator:
    """The full-body walking evaluator, ``rwalk_drake.experiment.evaluation.evaluate``."""
    from rwalk_drake.experiment.evaluation import evaluate

    return evaluate


def run_evaluation(evaluator: Evaluator, request: EvaluationRequest) -> dict:
    """Runs one evaluation (in a worker); adds ``wall_time_s`` if the evaluator does not."""
    start = time.perf_counter()
    result = dict(evaluator(request))
    result.setdefault("wall_time_s", time.perf_counter() - start)
    return result


def evaluator_name(evaluator: Callable) -> str:
    """``module:qualname`` of a callable (recorded in run.json)."""
    module = getattr(evaluator, "__module__", None) or type(evaluator).__module__
    name = getattr(evaluator, "__qualname__", None) or type(evaluator).__qualname__
    return f"{module}:{name}"


def cost_and_fall(result: object, error: type[RwalkError]) -> tuple[float, bool]:
    """``(cost, fell)`` of an evaluator's result; ``error`` if it has no finite cost."""
    try:
        cost = float(result["cost"])  # type: ignore[index]
        fell = bool(result["fell"])  # type: ignore[index]
    except (KeyError, TypeError, ValueError) as err:
        raise error(
            f"the evaluator must return a dict with 'cost' and 'fell'; got {result!r} ({err})"
        ) from None
    if cost != cost or cost in (float("inf"), float("-inf")):
        raise error(f"the evaluator returned a non-finite cost {cost!r}")
    return cost, fell
