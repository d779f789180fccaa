"""The iLQG problem of the whole-body controller: internal model, cost, reference.

Jacobians cost about 6 ms per knot (AutoDiffXd of the SAP step), so
:meth:`WholeBodyProblem.linearize` keeps those of earlier solves in a
:class:`LinearizationCache` keyed by absolute knot time (so they survive the
shift of the horizon), and computes at most ``max_jacobians`` per call, like
MuJoCo MPC's derivative skipping:

* a knot that was never linearised (the new last knot after a shift) borrows
  the Jacobians of the nearest cached knot in the same contact mode, marked
  provisional; only when there is none (at start-up, or the first knot of a
  new contact mode) is it computed at once, beyond the budget;
* the budget then goes, in this order, to knot 0 if its state moved beyond the
  tolerances (the gains applied next come from it), to provisional knots
  (nearest first), and to the knots whose nominal moved most since their
  Jacobians were computed.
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

    Args:
        max_jacobians: At most this many knots are relinearised per call (>= 1);
            knots that have no cached Jacobian and no cached neighbour in the
            same contact mode are computed beyond it.
        state_tolerance: A cached Jacobian is reused while the knot's nominal
            state is within this distance of where it was computed (Euclidean
            norm of the tangent difference, rad, m, rad/s, m/s mixed).
        control_tolerance: Same for the control, N m.
        borrow: Let a knot never linearised borrow the Jacobians of the
            nearest cached knot in the same contact mode (False: compute it
            at once, beyond the budget).
    """

    max_jacobians: int = 3
    state_tolerance: float = 0.05
    control_tolerance: float = 20.0
    borrow: bool = True

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        prefix = "controller.relinearization"
        integer_at_least(f"{prefix}.max_jacobians", self.max_jacobians, 1)
        non_negative(f"{prefix}.state_tolerance", self.state_tolerance)
        non_negative(f"{prefix}.control_tolerance", self.control_tolerance, "N m")


@dataclasses.dataclass
class _CachedJacobian:
    x: FloatArray
    u: FloatArray
    fx: FloatArray
    fu: FloatArray
    mode: tuple[bool, bool]
    provisional: bool = False


@dataclasses.dataclass
class LinearizationCache:
    """Jacobians of earlier linearisations, keyed by the knot's time index.

    Attributes:
        entries: ``round(t / dt)`` -> the state, control and Jacobians there.
        computed: Jacobians computed so far (for benchmarks).
        seconds: Wall time spent computing them, s.
    """

    entries: dict[int, _CachedJacobian] = dataclasses.field(default_factory=dict)
    computed: int = 0
    seconds: float = 0.0

    def copy(self) -> "LinearizationCache":
        """A copy with its own table (the cached entries themselves are shared)."""
        return LinearizationCache(dict(self.entries), self.computed, self.seconds)

    def drop_before(self, index: int) -> None:
        """Forget the entries of knots before time index ``index``."""
        for key in [k for k in self.entries if k < index]:
            del self.entries[key]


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
        times = [self.time_of(k) for k in range(horizon + 1)]
        # The reference at every knot, evaluated once for all rollouts and derivatives.
        self.targets = cost.targets(reference, times, [False] * horizon + [True])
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

    def linearize(self, xs: FloatArray, us: FloatArray) -> Linearization:
        """Jacobians along ``(xs, us)``, reusing cached ones where still close."""
        n = self.horizon
        config = self.relinearization
        entries = self.cache.entries
        self.cache.drop_before(self._index0)
        if self.force_full:
            for k in range(n):
                entries.pop(self._index0 + k, None)
        todo: list[int] = []
        for k in range(n):
            if self._index0 + k in entries:
                continue
            donor = self._nearest_cached(k) if config.borrow else None
            if donor is None:
                todo.append(k)
            else:
                entries[self._index0 + k] = dataclasses.replace(
                    donor, x=xs[k].copy(), u=us[k].copy(), provisional=True
                )
        deviation = np.zeros(n)
        provisional = []
        for k in range(n):
            if k in todo:
                continue
            entry = entries[self._index0 + k]
            if entry.provisional:
                provisional.append(k)
                continue
            dx = float(np.linalg.norm(self.model.difference(entry.x, xs[k])))
            du = float(np.linalg.norm(us[k] - entry.u))
            if dx > config.state_tolerance or du > config.control_tolerance:
                deviation[k] = dx / max(config.state_tolerance, 1e-12) + du / max(
                    config.control_tolerance, 1e-12
                )
        ranked = [0] if deviation[0] > 0 else []
        ranked += provisional
        ranked += [int(k) for k in np.argsort(-deviation, kind="stable") if deviation[k] > 0]
        ranked = [k for k in dict.fromkeys(ranked) if k not in todo]
        todo += ranked[: max(config.max_jacobians - len(todo), 0)]
        start = time.perf_counter()
        for k in todo:
            fx, fu = self.step_derivatives(xs[k], us[k], k)
            entries[self._index0 + k] = _CachedJacobian(
                xs[k].copy(), us[k].copy(), fx, fu, self._modes[k]
            )
        self.cache.computed += len(todo)
        self.cache.seconds += time.perf_counter() - start
        fx = np.stack([entries[self._index0 + k].fx for k in range(n)])
        fu = np.stack([entries[self._index0 + k].fu for k in range(n)])
        return Linearization(fx, fu)

    def _nearest_cached(self, k: int) -> _CachedJacobian | None:
        """The cached, computed (not provisional) entry nearest to knot ``k`` in
        the same contact mode, within the horizon; None if there is none."""
        mode = self._modes[k]
        for distance in range(1, self.horizon):
            for j in (k - distance, k + distance):
                entry = self.cache.entries.get(self._index0 + j)
                if 0 <= j < self.horizon and entry is not None:
                    if entry.mode == mode and not entry.provisional:
                        return entry
        return None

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
        return self.cost.value(self.model.kinematics(x, jacobian=False), x, u, self.targets, k)

    def final_cost_value(self, x: FloatArray) -> float:
        kinematics = self.model.kinematics(x, jacobian=False)
        return self.cost.value(kinematics, x, None, self.targets, self.horizon)


def _knot_targets(targets: KnotTargets, k: int) -> KnotTargets:
    """Knot ``k`` of ``targets`` alone."""
    return KnotTargets(*(getattr(targets, f.name)[k : k + 1] for f in dataclasses.fields(targets)))
