"""The whole-body iLQG controller as a Drake LeafSystem.

Every ``control_period`` (0.01 s) a periodic unrestricted update solves iLQG
over ``horizon`` knots (0.2 s) of the internal SAP model from the measured
state, warm started from the previous solution shifted by the elapsed knots,
and keeps the resulting policy in the Context. The ``actuation`` output
evaluates that policy at the plant's rate, through :meth:`IlqgPolicy.action`::

    u(t) = clip(u_bar_0 + K_0 (x(t) (-) x_ref(t)))

with ``x_ref`` interpolated along the nominal between knots 0 and 1 (in the
:class:`FloatingBaseStateSpace`), so that the feedback acts on the deviation
from where the plan expects the robot to be at ``t``, not where it was at the
update. (A stiff feedback held constant for 0.01 s is unstable on this robot;
evaluated at the plant rate it is not.)

Ports:
    state (input): plant state [q (28), v (27)].
    walking_plan (input, abstract): a :class:`TrackingReference`, normally the
        pattern generator's :class:`WalkingPlan` (or a standing one).
    actuation (output): joint torques (21), N m, within the torque limits.
    solver_statistics (output): the latest solve, a :data:`SolverStatistics`
        vector (counts, wall time, iterations, status code, regularisation,
        Jacobians computed); log it at the control period to see every solve.
"""

import dataclasses
import math
import time

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State

from rwalk_drake.common.checks import in_range, integer_at_least
from rwalk_drake.common.runtime import one_blas_thread
from rwalk_drake.control.floating_base_state_space import FloatingBaseStateSpace
from rwalk_drake.control.internal_model import WholeBodyModelConfig
from rwalk_drake.control.model_backends import InternalModel, make_whole_body_model
from rwalk_drake.control.standing_reference import StandingReference
from rwalk_drake.control.tracking_cost import TrackingReference, WholeBodyCost, WholeBodyCostConfig
from rwalk_drake.control.whole_body_problem import (
    KnotValueMemo,
    LinearizationCache,
    RelinearizationConfig,
    WholeBodyProblem,
)
from rwalk_drake.ilqg import IlqgPolicy, IlqgSettings, IlqgStatus, solve
from rwalk_drake.robot.humanoid import SIDES

#: The ``solver_statistics`` output: the latest solve. ``solves`` and
#: ``failures`` count from the start (the start-up solve is solve 1);
#: ``solve_seconds`` is its wall time, s; ``status`` its :data:`STATUS_CODES`
#: code; ``regularisation`` the final lambda; ``jacobians`` the knot Jacobians
#: it computed. All NaN before the first solve.
SolverStatistics = namedview(
    "SolverStatistics",
    ["solves", "failures", "solve_seconds", "iterations", "status", "regularisation", "jacobians"],
)

#: Codes of the ``status`` statistic: the :class:`IlqgStatus` values in order,
#: and -1 for a non-finite measured state (no solve).
STATUS_CODES: dict[str, int] = {"nan_state": -1} | {
    str(status): i for i, status in enumerate(IlqgStatus)
}


def _default_mpc_settings() -> IlqgSettings:
    # One iteration per update on the previous solution as it is (no separate
    # rollout of the warm start), one line-search trial: one rollout per update.
    # Tassa's rule (every accepted step shrinks lambda), as measured in the walks.
    return IlqgSettings(
        max_iterations=1,
        regularisation_initial=1e-3,
        warm_start_rollout=False,
        line_search_alphas=[1.0],
        regularisation_decrease_step=0.0,
        regularisation_increase_step=0.0,
    )


def _default_startup_settings() -> IlqgSettings:
    return IlqgSettings(
        max_iterations=8,
        regularisation_initial=1e-2,
        regularisation_decrease_step=0.0,
        regularisation_increase_step=0.0,
    )


#: Least regularisation an MPC solve starts from (each starts from the last
#: solve's final one).
MPC_REGULARISATION_FLOOR = 1e-6


@dataclasses.dataclass
class IlqgControllerConfig:
    """The whole-body iLQG controller.

    Args:
        horizon: Knots of the iLQG problem (20 knots of 0.01 s = 0.2 s).
        model: The internal model; its time step is the control period, s.
        cost: Weights of the tracking cost.
        relinearization: Which knots get fresh Jacobians at each update.
        mpc_solver: Solver settings of each periodic update (typically one
            iteration: a real-time iteration scheme).
        startup_solver: Solver settings of the first solve, at initialisation.
    """

    horizon: int = 20
    model: WholeBodyModelConfig = dataclasses.field(default_factory=WholeBodyModelConfig)
    cost: WholeBodyCostConfig = dataclasses.field(default_factory=WholeBodyCostConfig)
    relinearization: RelinearizationConfig = dataclasses.field(
        default_factory=RelinearizationConfig
    )
    mpc_solver: IlqgSettings = dataclasses.field(default_factory=_default_mpc_settings)
    startup_solver: IlqgSettings = dataclasses.field(default_factory=_default_startup_settings)

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        integer_at_least("controller.horizon", self.horizon, 1)
        self.model.validate()
        self.cost.validate()
        self.relinearization.validate()
        self.mpc_solver.validate()
        # Each MPC solve starts from the last solve's regularisation, floored.
        in_range(
            "controller.mpc_solver.regularisation_max",
            self.mpc_solver.regularisation_max,
            low=MPC_REGULARISATION_FLOOR,
        )
        self.startup_solver.validate()


@dataclasses.dataclass
class ControllerMemory:
    """What the controller keeps between updates (its abstract state).

    Attributes:
        policy: The latest iLQG policy (None before the first solve).
        cache: Jacobians reused across updates.
        values: Knot cost values reused across updates (the shifted nominal's).
        regularisation: Regularisation at the end of the last solve.
        solves: Number of solves so far.
        failures: Solves that did not produce a usable policy (NaN dynamics or
            derivatives, or the regularisation cap); the previous policy,
            shifted, is kept then.
        last_status: Status of the last solve.

    The statistics of the latest solve are not kept here: they are the
    discrete state behind the ``solver_statistics`` output port.
    """

    policy: IlqgPolicy | None = None
    cache: LinearizationCache = dataclasses.field(default_factory=LinearizationCache)
    values: KnotValueMemo = dataclasses.field(default_factory=KnotValueMemo)
    regularisation: float = 1e-3
    solves: int = 0
    failures: int = 0
    last_status: str = ""

    def copy(self) -> "ControllerMemory":
        """An independent copy; the policy (immutable) and the cached Jacobian
        arrays (never written after they are computed) are shared."""
        return dataclasses.replace(self, cache=self.cache.copy(), values=self.values.copy())

    def __deepcopy__(self, memo) -> "ControllerMemory":
        # Drake copies abstract state for each new context and around every
        # unrestricted update; sharing the immutable parts keeps that cheap.
        return self.copy()


#: Solves whose policy is not used (the previous one, shifted, is kept): NaN
#: anywhere, or no backward pass succeeded under the regularisation cap (the
#: gains would be zero, an open-loop policy).
_BAD_STATUSES = {
    IlqgStatus.NAN_DYNAMICS,
    IlqgStatus.NAN_COST,
    IlqgStatus.NAN_DERIVATIVES,
    IlqgStatus.REGULARISATION_CAP,
}


class IlqgController(LeafSystem):
    """Box-constrained iLQG whole-body controller (see the module docstring).

    Args:
        config: Controller settings; :class:`IlqgControllerConfig` defaults.
        model: An internal model to use (built from ``config.model`` if None).
        _checked: Internal: the caller has validated ``config`` already.
    """

    def __init__(
        self,
        config: IlqgControllerConfig | None = None,
        model: InternalModel | None = None,
        *,
        _checked: bool = False,
    ) -> None:
        super().__init__()
        self._config = config or IlqgControllerConfig()
        if not _checked:
            self._config.validate()
        self._model = model or make_whole_body_model(self._config.model, _checked=True)
        humanoid = self._model.humanoid
        self._cost = WholeBodyCost(
            self._model,
            self._config.cost,
            humanoid.actuated_positions(humanoid.standing_positions()),
            _checked=True,
        )
        self.control_period = self._model.time_step
        self._state_space = self._model.state_space
        nx_point = self._model.nq + self._model.nv
        self._state_port = self.DeclareVectorInputPort("state", nx_point)
        self._plan_port = self.DeclareAbstractInputPort(
            "walking_plan", AbstractValue.Make(self.standing_reference())
        )
        self._memory_index = self.DeclareAbstractState(AbstractValue.Make(ControllerMemory()))
        self._statistics_index = self.DeclareDiscreteState(
            np.full(len(SolverStatistics._fields), np.nan)
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=self.control_period, offset_sec=self.control_period, update=self._update
        )
        self._actuation_port = self.DeclareVectorOutputPort(
            "actuation", self._model.nu, self._calc_actuation
        )
        self._statistics_port = self.DeclareStateOutputPort(
            "solver_statistics", self._statistics_index
        )

    # -- ports ----------------------------------------------------------------
    def get_state_input_port(self):
        """Input port ``state``."""
        return self._state_port

    def get_walking_plan_input_port(self):
        """Input port ``walking_plan``."""
        return self._plan_port

    def get_actuation_output_port(self):
        """Output port ``actuation``."""
        return self._actuation_port

    def get_solver_statistics_output_port(self):
        """Output port ``solver_statistics`` (see :data:`SolverStatistics`)."""
        return self._statistics_port

    @property
    def state_space(self) -> FloatingBaseStateSpace:
        """The state space of the controller's policies."""
        return self._state_space

    @property
    def model(self) -> InternalModel:
        """The internal model."""
        return self._model

    def standing_reference(self) -> StandingReference:
        """A reference that holds the nominal standing pose (CoM over the feet)."""
        humanoid = self._model.humanoid
        x = np.concatenate([humanoid.standing_positions(), np.zeros(self._model.nv)])
        self._model.set_state(x)
        com, _, _ = self._model.com(jacobian=False)
        feet = {}
        for side in SIDES:
            p = self._model.sole_pose(side, jacobian=False)[0].translation()
            feet[side] = (float(p[0]), float(p[1]), 0.0)
        return StandingReference(com=(float(com[0]), float(com[1]), float(com[2])), feet=feet)

    def memory(self, context: Context) -> ControllerMemory:
        """The controller's memory in ``context`` (policy, statistics)."""
        return context.get_abstract_state(self._memory_index).get_value()

    # -- events ---------------------------------------------------------------
    def _initialize(self, context: Context, state: State) -> None:
        self._solve(context, state, startup=True)

    def _update(self, context: Context, state: State) -> None:
        self._solve(context, state, startup=False)

    def _solve(self, context: Context, state: State, startup: bool) -> None:
        # Small matrices: threaded BLAS only adds synchronisation (see
        # one_blas_thread); the caller's limits are restored after the update.
        with one_blas_thread():
            self._solve_single_threaded(context, state, startup)

    def _solve_single_threaded(self, context: Context, state: State, startup: bool) -> None:
        memory = self.memory(context)
        x0 = np.array(self._state_port.Eval(context), dtype=float)
        reference: TrackingReference = self._plan_port.Eval(context)
        t0 = context.get_time()
        config = self._config
        new_memory = memory.copy()
        problem = WholeBodyProblem(
            self._model,
            self._cost,
            reference,
            t0,
            config.horizon,
            new_memory.cache,
            config.relinearization,
            force_full=startup or memory.policy is None,
            values=new_memory.values,
        )
        if memory.policy is None or startup:
            warm = np.zeros((config.horizon, self._model.nu))
            settings = config.startup_solver
        else:
            elapsed = round((t0 - memory.policy.t0) / self.control_period)
            elapsed = min(max(elapsed, 0), config.horizon - 1)
            warm = memory.policy.shifted(elapsed) if elapsed > 0 else memory.policy
            settings = dataclasses.replace(
                config.mpc_solver,
                regularisation_initial=max(memory.regularisation, MPC_REGULARISATION_FLOOR),
            )
            if elapsed > 0 and not settings.warm_start_rollout:
                warm = self._extend(problem, warm, elapsed)
        start = time.perf_counter()
        finite_state = bool(np.all(np.isfinite(x0)))
        result = solve(problem, x0, warm, settings, t0=t0, _checked=True) if finite_state else None
        elapsed_s = time.perf_counter() - start
        new_memory.solves += 1
        if result is None or result.status in _BAD_STATUSES:
            new_memory.failures += 1
            new_memory.last_status = "nan_state" if result is None else str(result.status)
            if memory.policy is not None:
                shift = min(
                    max(round((t0 - memory.policy.t0) / self.control_period), 0),
                    config.horizon - 1,
                )
                new_memory.policy = memory.policy.shifted(shift)
        else:
            # The policy keeps the light state space, not the problem's methods.
            new_memory.policy = dataclasses.replace(result.policy, state_space=self._state_space)
            new_memory.regularisation = float(result.regularisation)
            new_memory.last_status = str(result.status)
        statistics = SolverStatistics(np.full(len(SolverStatistics._fields), np.nan))
        statistics.solves = new_memory.solves
        statistics.failures = new_memory.failures
        statistics.solve_seconds = elapsed_s
        statistics.iterations = 0 if result is None else result.iterations
        statistics.status = STATUS_CODES[new_memory.last_status]
        statistics.regularisation = math.nan if result is None else float(result.regularisation)
        statistics.jacobians = new_memory.cache.computed - memory.cache.computed
        state.get_mutable_abstract_state(self._memory_index).set_value(new_memory)
        state.get_mutable_discrete_state(self._statistics_index).SetFromVector(statistics[:])

    @staticmethod
    def _extend(problem: WholeBodyProblem, policy: IlqgPolicy, elapsed: int) -> IlqgPolicy:
        """A shifted policy whose last ``elapsed`` states are simulated, not repeated.

        :meth:`IlqgPolicy.shifted` pads the end by repeating the last state;
        taken as the nominal as it is (``warm_start_rollout`` False), the
        padded knots must follow the model.
        """
        xs = np.array(policy.xs, dtype=float)
        n = problem.horizon
        for k in range(n - elapsed, n):
            x_next = problem.step(xs[k], np.asarray(policy.us[k], dtype=float), k)
            if not np.all(np.isfinite(x_next)):
                break
            xs[k + 1] = x_next
        return dataclasses.replace(policy, xs=xs)

    # -- output ---------------------------------------------------------------
    def _calc_actuation(self, context: Context, output: BasicVector) -> None:
        policy = self.memory(context).policy
        if policy is None:
            output.SetFromVector(np.zeros(self._model.nu))
            return
        x = np.array(self._state_port.Eval(context), dtype=float)
        output.SetFromVector(policy.action(x, context.get_time()))


def solve_time_statistics(statistics: np.ndarray) -> dict[str, float]:
    """Solve-time figures of ``metrics.json`` from a log of ``solver_statistics``.

    Args:
        statistics: Logged :data:`SolverStatistics` rows, shape (n, 7), in
            time order; a solve seen in several rows counts once (by its
            ``solves`` count), rows before the first solve are ignored.

    Returns:
        ``controller_step_ms_median`` and ``controller_step_ms_p95`` (wall time
        of the periodic solves, ms; of the start-up solve if it is the only
        one) and ``controller_failures``.
    """
    rows = np.asarray(statistics, dtype=float).reshape(-1, len(SolverStatistics._fields))
    solves = rows[:, SolverStatistics._fields.index("solves")]
    rows = rows[np.isfinite(solves)]
    _, first = np.unique(rows[:, 0], return_index=True)
    rows = rows[np.sort(first)]
    if rows.shape[0] == 0:
        return {
            "controller_step_ms_median": math.nan,
            "controller_step_ms_p95": math.nan,
            "controller_failures": 0,
        }
    view = SolverStatistics(rows.T)
    periodic = view.solves > 1
    seconds = view.solve_seconds[periodic] if periodic.any() else view.solve_seconds
    times = 1e3 * seconds
    return {
        "controller_step_ms_median": float(np.median(times)),
        "controller_step_ms_p95": float(np.percentile(times, 95)),
        "controller_failures": int(np.max(view.failures)),
    }
