"""The iLQG problem of the whole-body controller: internal model, cost, reference.

Jacobians cost about 5 ms per knot (AutoDiffXd of the SAP step), so
:meth:`WholeBodyProblem.linearize` computes at most ``max_jacobians`` of them
per call and takes the others from a library of earlier ones, like MuJoCo
MPC's derivative skipping but by state rather than by time: every computed
Jacobian is kept with its state, control and contact mode for ``history``
seconds (a walking gait repeats, so the Jacobians of the previous stride are
good candidates); each knot takes the Jacobians of the entry nearest to its
nominal in the same contact mode, by a distance that ignores the horizontal
position of the robot (flat ground: the step's Jacobians do not depend on
it). Fresh Jacobians are computed for the knots whose nearest entry is
farther than ``tolerance`` (worst first, at most ``max_jacobians``), else for
the worst-matched knot every ``every`` calls, and always for the knots that
have no entry in their contact mode (at start-up, or the first knots of a new
contact mode).
"""

import dataclasses
import math
import time

import numpy as np
from numpy.typing import NDArray

from rwalk_drake.common.checks import integer_at_least, non_negative
from rwalk_drake.control.internal_model import WholeBodyModel
from rwalk_drake.control.tracking_cost import KnotTargets, TrackingReference, WholeBodyCost
from rwalk_drake.ilqg import CostTerms, IlqgProblem, Linearization
from rwalk_drake.robot.humanoid import SIDES

FloatArray = NDArray[np.float64]


@dataclasses.dataclass
class RelinearizationConfig:
    """Which knots get fresh Jacobians in each linearisation.

    The distance between a knot ``(x, u)`` and a library entry ``(x', u')`` is
    ``sqrt(|dq|^2 + (velocity_weight |dv|)^2 + (control_weight |du|)^2)``
    with ``dq`` the tangent difference of the positions without the pelvis's
    horizontal position (rad, m), ``dv`` of the velocities, ``du`` of the
    torques.

    Args:
        max_jacobians: At most this many knots are relinearised per call (>= 1);
            knots without a library entry in their contact mode are computed
            beyond it.
        tolerance: Knots whose nearest entry is farther than this are
            relinearised at every call, worst first (rad or m): off the usual
            gait, after a push, the library does not fit.
        every: At every ``every``-th call the worst-matched knot is
            relinearised even within the tolerance (>= 1), so that the library
            follows the gait.
        history: Computed Jacobians are kept this long as candidates for
            later knots, s (>= 0; 0 keeps only those of the current horizon).
        velocity_weight: Weight of the velocity difference in the distance, s.
        control_weight: Weight of the torque difference, rad / (N m).
    """

    max_jacobians: int = 3
    tolerance: float = 0.3
    every: int = 2
    history: float = 1.3
    velocity_weight: float = 0.1
    control_weight: float = 0.005

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        prefix = "controller.relinearization"
        integer_at_least(f"{prefix}.max_jacobians", self.max_jacobians, 1)
        integer_at_least(f"{prefix}.every", self.every, 1)
        non_negative(f"{prefix}.tolerance", self.tolerance)
        non_negative(f"{prefix}.history", self.history, "s")
        non_negative(f"{prefix}.velocity_weight", self.velocity_weight, "s")
        non_negative(f"{prefix}.control_weight", self.control_weight, "rad / (N m)")


@dataclasses.dataclass(frozen=True)
class _CachedJacobian:
    x: FloatArray
    u: FloatArray
    fx: FloatArray
    fu: FloatArray
    mode: tuple[bool, bool]


@dataclasses.dataclass
class LinearizationCache:
    """Jacobians of earlier linearisations, keyed by the knot's time index.

    Attributes:
        entries: ``round(t / dt)`` -> the state, control, contact mode and
            Jacobians computed there (never modified: copies share them).
        computed: Jacobians computed so far (for benchmarks).
        seconds: Wall time spent computing them, s.
        calls: Linearisations so far.
    """

    entries: dict[int, _CachedJacobian] = dataclasses.field(default_factory=dict)
    computed: int = 0
    seconds: float = 0.0
    calls: int = 0

    def copy(self) -> "LinearizationCache":
        """A copy with its own table (the cached entries themselves are shared)."""
        return LinearizationCache(dict(self.entries), self.computed, self.seconds, self.calls)

    def drop_before(self, index: int) -> None:
        """Forget the entries of knots before time index ``index``."""
        for key in [k for k in self.entries if k < index]:
            del self.entries[key]


@dataclasses.dataclass
class KnotValueMemo:
    """Cost values of knots already evaluated, for the next problems on the same reference.

    A real-time iteration takes the previous solution, shifted by one knot, as
    its nominal: the line search compares with the cost of that nominal, whose
    knots are (but for the last) the states and controls whose values the
    previous line-search trial has just computed. A value is a function of the
    knot's time index, whether it is the final knot, its state and its control
    (for one reference), so it is remembered under exactly those, compared
    bit for bit: a hit returns the number the evaluation would compute.

    Attributes:
        reference: The reference the values belong to (another one clears them).
        values: ``(time index, final, state bytes, control bytes)`` -> value.
        hits: Values answered from memory so far (for benchmarks).
    """

    reference: object = None
    values: dict[tuple[int, bool, bytes, bytes], float] = dataclasses.field(default_factory=dict)
    hits: int = 0

    def copy(self) -> "KnotValueMemo":
        """A copy with its own table."""
        return KnotValueMemo(self.reference, dict(self.values), self.hits)

    def start(self, reference: object, index: int) -> None:
        """Serve ``reference`` from time index ``index`` on: forget what cannot recur."""
        if reference is not self.reference:
            self.reference, self.values = reference, {}
        else:
            for key in [key for key in self.values if key[0] < index]:
                del self.values[key]


class WholeBodyProblem(IlqgProblem):
    """Track ``reference`` over ``horizon`` knots of the internal model from ``t0``.

    Args:
        model: The internal SAP model (steps and Jacobians).
        cost: The whole-body cost.
        reference: What to track (the walking plan or a standing reference).
        t0: Time of knot 0, s.
        horizon: Number of control knots.
        cache: Jacobians shared between successive solves.
        relinearization: Which knots get fresh Jacobians.
        force_full: Relinearise every knot (no reuse), e.g. at start-up.
        values: Cost values shared between successive solves (None: none kept).
    """

    def __init__(
        self,
        model: WholeBodyModel,
        cost: WholeBodyCost,
        reference: TrackingReference,
        t0: float,
        horizon: int,
        cache: LinearizationCache,
        relinearization: RelinearizationConfig,
        force_full: bool = False,
        values: KnotValueMemo | None = None,
    ) -> None:
        super().__init__(model.nx, model.nu, horizon, model.time_step, model.u_min, model.u_max)
        self.model = model
        self.cost = cost
        self.reference = reference
        self.t0 = t0
        self.cache = cache
        self.relinearization = relinearization
        self.force_full = force_full
        self._index0 = round(t0 / model.time_step)
        self.values = values
        if values is not None:
            values.start(reference, self._index0)
        times = [self.time_of(k) for k in range(horizon + 1)]
        # The reference at every knot, evaluated once for all rollouts and derivatives.
        self.targets = cost.targets(
            reference,
            times,
            [False] * horizon + [True],
            keys=[self._index0 + k for k in range(horizon + 1)],
        )
        after = [tuple(bool(reference.contact(side, self.time_of(horizon + 1))) for side in SIDES)]
        contact = [tuple(bool(c) for c in row) for row in self.targets.contact] + after
        self._modes = [
            (contact[k][0] or contact[k + 1][0], contact[k][1] or contact[k + 1][1])
            for k in range(horizon)
        ]

    def time_of(self, k: int) -> float:
        """Absolute time of knot ``k``, s."""
        return self.t0 + k * self.dt

    def contact_mode(self, k: int) -> tuple[bool, bool]:
        """Which soles may touch the ground during step ``k`` (k -> k+1).

        A foot is allowed contact if the plan has it on the ground at either
        end of the step, so lift-off and touch-down fall inside a contact step.
        """
        return self._modes[k]

    def step(self, x: FloatArray, u: FloatArray, k: int) -> FloatArray:
        self.model.set_contact_mode(*self._modes[k])
        return self.model.step(x, u)

    def step_derivatives(self, x: FloatArray, u: FloatArray, k: int):
        self.model.set_contact_mode(*self._modes[k])
        _, fx, fu = self.model.step_derivatives(x, u)
        return fx, fu

    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        return self.model.difference(x_from, x_to)

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        return self.model.integrate(x, dx)

    def _features(self, xs: FloatArray, us: FloatArray) -> FloatArray:
        """Weighted coordinates whose Euclidean distances are the library distance."""
        config = self.relinearization
        nq = self.model.nq
        quaternion = xs[:, :4] * np.where(xs[:, :1] < 0.0, -1.0, 1.0)
        return np.concatenate(
            [
                2.0 * quaternion,  # |2 dq| ~ the rotation angle for small angles
                xs[:, 6:nq],  # pelvis height and joint angles (not x, y)
                config.velocity_weight * xs[:, nq:],
                config.control_weight * us,
            ],
            axis=1,
        )

    def linearize(self, xs: FloatArray, us: FloatArray) -> Linearization:
        """Jacobians along ``(xs, us)``: the nearest library entry's, or fresh ones."""
        n = self.horizon
        config = self.relinearization
        entries = self.cache.entries
        self.cache.drop_before(self._index0 - round(config.history / self.dt))
        if self.force_full:
            for k in range(n):
                entries.pop(self._index0 + k, None)
        keys = list(entries)
        distance = np.full((n, len(keys)), math.inf)
        if keys:
            library = [entries[key] for key in keys]
            a = self._features(xs[:n], us)
            b = self._features(np.array([e.x for e in library]), np.array([e.u for e in library]))
            squared = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
            distance = np.sqrt(np.maximum(squared, 0.0))
            modes = np.array([self._modes[k] for k in range(n)])
            library_modes = np.array([e.mode for e in library])
            same = (modes[:, None, :] == library_modes[None, :, :]).all(axis=2)
            distance[~same] = math.inf
        nearest = np.argmin(distance, axis=1) if keys else np.zeros(n, dtype=int)
        gap = distance[np.arange(n), nearest] if keys else np.full(n, math.inf)
        todo = [k for k in range(n) if not math.isfinite(gap[k])]
        ranked = [int(k) for k in np.argsort(-gap, kind="stable") if k not in todo]
        far = [k for k in ranked if gap[k] > config.tolerance]
        todo += far[: max(config.max_jacobians - len(todo), 0)]
        if len(todo) == 0 and ranked and self.cache.calls % config.every == 0:
            todo.append(ranked[0])
        self.cache.calls += 1
        chosen = [entries[keys[nearest[k]]] if keys else None for k in range(n)]
        start = time.perf_counter()
        for k in todo:
            fx, fu = self.step_derivatives(xs[k], us[k], k)
            entry = _CachedJacobian(xs[k].copy(), us[k].copy(), fx, fu, self._modes[k])
            entries[self._index0 + k] = entry
            chosen[k] = entry
        self.cache.computed += len(todo)
        self.cache.seconds += time.perf_counter() - start
        fx = np.stack([entry.fx for entry in chosen])
        fu = np.stack([entry.fu for entry in chosen])
        return Linearization(fx, fu)

    def quadratize(self, xs: FloatArray, us: FloatArray) -> tuple[list[CostTerms], CostTerms]:
        """Cost derivatives of all knots at once (one kinematics query per knot)."""
        n = self.horizon
        kinematics = [self.model.kinematics(xs[k], jacobian=True) for k in range(n + 1)]
        values, lx, lxx = self.cost.derivatives(kinematics, xs, us, self.targets)
        running = []
        for k in range(n):
            lu, luu, lux = self.cost.control_terms(us[k])
            running.append(
                CostTerms(value=float(values[k]), lx=lx[k], lxx=lxx[k], lu=lu, luu=luu, lux=lux)
            )
        return running, CostTerms(value=float(values[n]), lx=lx[n], lxx=lxx[n])

    def running_cost(self, x: FloatArray, u: FloatArray, k: int) -> CostTerms:
        kinematics = [self.model.kinematics(x, jacobian=True)]
        values, lx, lxx = self.cost.derivatives(
            kinematics, x[None], u[None], _knot_targets(self.targets, k)
        )
        lu, luu, lux = self.cost.control_terms(u)
        return CostTerms(value=float(values[0]), lx=lx[0], lxx=lxx[0], lu=lu, luu=luu, lux=lux)

    def final_cost(self, x: FloatArray) -> CostTerms:
        kinematics = [self.model.kinematics(x, jacobian=True)]
        values, lx, lxx = self.cost.derivatives(
            kinematics, x[None], np.zeros((0, self.nu)), _knot_targets(self.targets, self.horizon)
        )
        return CostTerms(value=float(values[0]), lx=lx[0], lxx=lxx[0])

    def running_cost_value(self, x: FloatArray, u: FloatArray, k: int) -> float:
        return self._value(x, u, k)

    def final_cost_value(self, x: FloatArray) -> float:
        return self._value(x, None, self.horizon)

    def _value(self, x: FloatArray, u: FloatArray | None, k: int) -> float:
        """The cost of knot ``k`` at ``(x, u)`` (``u`` None: the final knot), remembered."""
        memo = self.values
        if memo is None:
            return self.cost.value(self.model.kinematics(x, jacobian=False), x, u, self.targets, k)
        final = u is None
        key = (
            self._index0 + k,
            final,
            np.ascontiguousarray(x, dtype=float).tobytes(),
            b"" if final else np.ascontiguousarray(u, dtype=float).tobytes(),
        )
        value = memo.values.get(key)
        if value is not None:
            memo.hits += 1
            return value
        value = self.cost.value(self.model.kinematics(x, jacobian=False), x, u, self.targets, k)
        memo.values[key] = value
        return value


def _knot_targets(targets: KnotTargets, k: int) -> KnotTargets:
    """Knot ``k`` of ``targets`` alone."""
    return KnotTargets(*(getattr(targets, f.name)[k : k + 1] for f in dataclasses.fields(targets)))
