"""Where a controller update's wall time goes: exclusive times of its parts.

:class:`SplitTimer` wraps functions: one *root* (an update: the controller's
call of the iLQG solve) and *parts*, each of a named category
(:data:`PARTS`). Timing is exclusive: a wrapped call's time is its wall time
minus that of the wrapped calls made inside it (a part called inside another
part counts for the inner one only), so the parts of one update add up to at
most its wall time; ``rest`` is the difference (bookkeeping, line search
arithmetic, the wrappers' own cost). Calls of a part outside an update are not
timed. :func:`install` wraps the controller's functions for the duration of a
``with`` block and puts the originals back afterwards.

Each wrapped call costs the wrappers about a microsecond (two clock reads and
a list operation); ``wrapped_calls_per_update`` in :func:`summary` says how
many calls an update makes, so a reader can bound it.
"""

from __future__ import annotations

import contextlib
import functools
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

#: The parts of an update, in the order the reports list them.
PARTS = ("model_steps", "backward_pass", "jacobians", "cost_values", "quadratisation")


class SplitError(RuntimeError):
    """A function the split must wrap is not where the benchmark looks for it."""


class SplitTimer:
    """Exclusive wall times of the wrapped parts of every root call (update).

    Args:
        clock: The clock, s (``time.perf_counter``; tests pass a fake one).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self._clock = clock
        # One frame per wrapped call in progress: [category, start, children's time].
        self._stack: list[list[Any]] = []
        self._current: dict[str, float] = {}
        self._calls = 0
        #: Wrapped calls per part inside the updates recorded.
        self.part_calls: dict[str, int] = dict.fromkeys(PARTS, 0)
        #: One dict per finished update: seconds per part, ``rest``, ``total``, ``calls``.
        self.updates: list[dict[str, float]] = []

    def clear(self) -> None:
        """Forget the updates recorded so far (e.g. the start-up solve)."""
        self.updates.clear()
        self.part_calls = dict.fromkeys(PARTS, 0)

    def root(self, function: Callable) -> Callable:
        """``function`` wrapped as an update (a root call inside an update is a plain call)."""

        @functools.wraps(function)
        def timed_update(*args, **kwargs):
            if self._stack:
                return function(*args, **kwargs)
            self._current = dict.fromkeys(PARTS, 0.0)
            self._calls = 0
            self._stack.append(["update", self._clock(), 0.0])
            try:
                return function(*args, **kwargs)
            finally:
                _, start, _ = self._stack.pop()
                total = self._clock() - start
                record = dict(self._current)
                record["rest"] = total - sum(self._current.values())
                record["total"] = total
                record["calls"] = float(self._calls)
                self.updates.append(record)

        return timed_update

    def part(self, category: str, function: Callable) -> Callable:
        """``function`` wrapped as a part of ``category`` (one of :data:`PARTS`)."""
        if category not in PARTS:
            raise ValueError(f"unknown part {category!r}; the parts are {', '.join(PARTS)}")

        @functools.wraps(function)
        def timed_part(*args, **kwargs):
            if not self._stack:
                return function(*args, **kwargs)
            frame = [category, self._clock(), 0.0]
            self._stack.append(frame)
            try:
                return function(*args, **kwargs)
            finally:
                self._stack.pop()
                elapsed = self._clock() - frame[1]
                self._current[category] += elapsed - frame[2]
                self._stack[-1][2] += elapsed
                self._calls += 1
                self.part_calls[category] += 1

        return timed_part


def summary(updates: list[dict[str, float]]) -> dict:
    """The JSON ``update_split`` of recorded updates.

    Returns:
        ``updates`` (how many), ``shares`` (per part and ``rest``: its seconds
        summed over the updates over the updates' summed wall time; they add
        up to 1), ``ms_median`` (per part, ``rest`` and ``total``: the median
        over the updates of its ms in one update; medians do not add up) and
        ``wrapped_calls_per_update`` (mean).
    """
    if not updates:
        raise SplitError("no update was timed: use a longer --duration")
    keys = (*PARTS, "rest")
    total = sum(u["total"] for u in updates)
    return {
        "updates": len(updates),
        "shares": {k: sum(u[k] for u in updates) / total for k in keys},
        "ms_median": {k: 1e3 * statistics.median(u[k] for u in updates) for k in (*keys, "total")},
        "wrapped_calls_per_update": statistics.fmean(u["calls"] for u in updates),
    }


def _module(name: str):
    module = sys.modules.get(name)
    if module is None:
        raise SplitError(f"{name} is not imported: the split cannot find what to time")
    return module


def _attribute(owner: object, name: str, what: str) -> Callable:
    function = getattr(owner, name, None)
    if not callable(function):
        raise SplitError(
            f"{getattr(owner, '__name__', owner)!s} has no {name}() ({what}): the split "
            "cannot time it (run with --no-split, or update benchmarks/update_split.py)"
        )
    return function


def backward_pass_owners() -> list[object]:
    """The imported rwalk_drake modules that hold the backward pass under its name.

    The backward pass is ``rwalk_drake.ilqg.backward_pass.backward_pass``; the
    solver calls it by that name from wherever it imported it. Every loaded
    module of the package whose global ``backward_pass`` is that function is
    returned (its defining module included), so the call is timed whichever
    module of the solver makes it.
    """
    definition = _module("rwalk_drake.ilqg.backward_pass")
    function = _attribute(definition, "backward_pass", "the backward pass")
    return [
        module
        for name, module in list(sys.modules.items())
        if name.startswith("rwalk_drake.") and getattr(module, "backward_pass", None) is function
    ]


@contextlib.contextmanager
def _replaced(owner: object, name: str, wrapped: Callable) -> Iterator[None]:
    had_own = name in vars(owner)
    original = vars(owner).get(name)
    setattr(owner, name, wrapped)
    try:
        yield
    finally:
        if had_own:
            setattr(owner, name, original)
        else:
            delattr(owner, name)


@contextlib.contextmanager
def install(timer: SplitTimer, model_class: type) -> Iterator[None]:
    """Wraps the controller's functions in ``timer`` for the ``with`` block.

    The update is the iLQG solve as the controller module calls it
    (``rwalk_drake.control.ilqg_controller.solve``). The parts:
    ``model_steps``, ``WholeBodyProblem.step`` and ``model_class.step``;
    ``jacobians``, ``WholeBodyProblem.step_derivatives`` and
    ``model_class.step_derivatives``; ``cost_values``,
    ``WholeBodyProblem.running_cost_value`` and ``final_cost_value``;
    ``quadratisation``, ``WholeBodyProblem.quadratize``; ``backward_pass``, the
    backward pass as the solver calls it (:func:`backward_pass_owners`).

    Args:
        timer: Records the updates.
        model_class: The internal model's class (``type(controller.model)``,
            either backend).

    Raises:
        SplitError: One of these is not found.
    """
    controller_module = _module("rwalk_drake.control.ilqg_controller")
    problem_class = _attribute(
        _module("rwalk_drake.control.whole_body_problem"), "WholeBodyProblem", "the problem"
    )
    targets: list[tuple[object, str, Callable]] = [
        (
            controller_module,
            "solve",
            timer.root(_attribute(controller_module, "solve", "the solve")),
        )
    ]
    methods = (
        (problem_class, "step", "model_steps"),
        (model_class, "step", "model_steps"),
        (problem_class, "step_derivatives", "jacobians"),
        (model_class, "step_derivatives", "jacobians"),
        (problem_class, "running_cost_value", "cost_values"),
        (problem_class, "final_cost_value", "cost_values"),
        (problem_class, "quadratize", "quadratisation"),
    )
    for owner, name, category in methods:
        targets.append((owner, name, timer.part(category, _attribute(owner, name, category))))
    owners = backward_pass_owners()
    if not any(module.__name__ != "rwalk_drake.ilqg.backward_pass" for module in owners):
        raise SplitError(
            "no module of rwalk_drake but its own holds backward_pass(): the split cannot "
            "find the solver's call (run with --no-split, or update benchmarks/update_split.py)"
        )
    backward_pass = timer.part("backward_pass", owners[0].backward_pass)
    targets += [(module, "backward_pass", backward_pass) for module in owners]
    with contextlib.ExitStack() as stack:
        for owner, name, wrapped in targets:
            stack.enter_context(_replaced(owner, name, wrapped))
        yield


def check_seen(timer: SplitTimer, jacobians_computed: int) -> None:
    """Raises :class:`SplitError` if the updates timed never called a part they must call.

    Every update rolls out (model steps, cost values), quadratises and runs a
    backward pass; Jacobians are computed only where the controller's cache
    misses, so they must have been called only if ``jacobians_computed``
    (the controller's own count over the same updates) is positive.
    """
    missing = [
        part
        for part, calls in timer.part_calls.items()
        if calls == 0 and (part != "jacobians" or jacobians_computed > 0)
    ]
    if timer.updates and missing:
        raise SplitError(
            f"{len(timer.updates)} updates called no {', '.join(missing)}: the wrapped "
            "functions are not those the solver calls (update benchmarks/update_split.py)"
        )
