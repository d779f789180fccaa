"""The pattern generator as a Drake LeafSystem: replans the LIPM walking QP every T.

Ports:
    com_state (input, 6, closed loop only): [c_x, c_y, c_z, cdot_x, cdot_y,
        cdot_z] of the measured CoM in the world (m, m/s). Only the horizontal
        position and velocity are used; the CoM acceleration is not measured
        and is taken from the previous plan's prediction at the replanning
        time; the height is the configured ``com_height``.
    walking_plan (output, abstract): the latest :class:`WalkingPlan`.

State (in the Context):
    abstract state: the latest WalkingPlan (before the first update: a
        standing plan on the initial feet).
    discrete state: [replans, failures, fallbacks], counts of QP solves, of failed
        ones (read them with :meth:`PatternGenerator.replan_count` and
        :meth:`PatternGenerator.failure_count`).

Events: an initialization unrestricted update and a periodic one every T
(offset 0), each running one replanning. On a failed QP the previous plan is
kept, re-anchored at the current time (:meth:`WalkingPlan.shifted`), the failure
is counted, and the unconverged iterate is discarded. In open-loop mode there
is no input port and each replanning starts from the previous plan's
prediction.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, LeafSystem, State

from rwalk_drake.common.errors import PlannerError
from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.gait import Footstep, GaitSchedule, other_side
from rwalk_drake.planning.walking_plan import WalkingPlan
from rwalk_drake.planning.walking_qp import WalkingQp

#: Discrete state layout.
REPLANS, FAILURES, FALLBACKS = 0, 1, 2


class PatternGenerator(LeafSystem):
    """Replans CoM motion and footsteps every T toward the desired velocity.

    Args:
        config: the pattern generator's configuration (validated here).
        open_loop: plan from the system's own prediction (no input port).
        initial_com_xy: (2,) CoM on the ground plane at the start (m);
            default: midway between the initial feet.
        initial_left_foot_xy: (2,) left sole centre at the start (m); default
            (0, +foot_separation/2).
        initial_right_foot_xy: (2,) right sole centre at the start (m);
            default (0, -foot_separation/2).
        yaw: heading of both initial feet and of every footstep (rad).
        _checked: Internal: the caller has validated ``config`` already.

    Raises:
        ConfigError: a configuration field out of range.
        PlannerError: the desired velocity is out of reach.
    """

    def __init__(
        self,
        config: PatternGeneratorConfig,
        open_loop: bool = False,
        initial_com_xy: np.ndarray | None = None,
        initial_left_foot_xy: np.ndarray | None = None,
        initial_right_foot_xy: np.ndarray | None = None,
        yaw: float = 0.0,
        *,
        _checked: bool = False,
    ) -> None:
        super().__init__()
        if not _checked:
            config.validate()
        self._config = config
        self._open_loop = bool(open_loop)
        self._qp = WalkingQp(config, _checked=True)
        self._gait = GaitSchedule(
            config.start_time,
            config.initial_double_support_duration,
            config.step_period,
            config.double_support_duration,
            config.first_swing_side,
        )
        half = 0.5 * config.foot_separation
        left = np.array([0.0, half]) if initial_left_foot_xy is None else initial_left_foot_xy
        right = np.array([0.0, -half]) if initial_right_foot_xy is None else initial_right_foot_xy
        left, right = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
        com = 0.5 * (left + right) if initial_com_xy is None else np.asarray(initial_com_xy)
        for name, v in (
            ("initial_left_foot_xy", left),
            ("initial_right_foot_xy", right),
            ("initial_com_xy", com),
        ):
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise PlannerError(f"{name} must be 2 finite numbers (m); got {v!r}.")
        positions = {"left": left, "right": right}
        swing = config.first_swing_side
        self._initial_footsteps = {
            -1: Footstep(-1, swing, tuple(positions[swing]), yaw, -math.inf, "initial"),
            0: Footstep(
                0,
                other_side(swing),
                tuple(positions[other_side(swing)]),
                yaw,
                -math.inf,
                "initial",
            ),
        }
        standing = WalkingPlan(
            config.start_time,
            config.sampling_period,
            np.array([com, [0.0, 0.0], [0.0, 0.0]]),
            np.zeros((1, 2)),
            config.com_height,
            config.gravity,
            self._initial_footsteps.values(),
            GaitSchedule(config.start_time, math.inf, config.step_period, 0.0, swing),
            config.swing_apex_height,
            converged=False,
        )
        self._plan_index = self.DeclareAbstractState(AbstractValue.Make(standing))
        self._counts_index = self.DeclareDiscreteState(3)
        if self._open_loop:
            self._com_state_port = None
        else:
            self._com_state_port = self.DeclareVectorInputPort("com_state", 6)
        self._plan_port = self.DeclareAbstractOutputPort(
            "walking_plan",
            lambda: AbstractValue.Make(standing),
            self._calc_plan,
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index)},
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._replan)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.sampling_period, 0.0, self._replan)

    # ---------------------------------------------------------------- access
    @property
    def config(self) -> PatternGeneratorConfig:
        """The configuration."""
        return self._config

    @property
    def open_loop(self) -> bool:
        """Whether the system plans from its own prediction."""
        return self._open_loop

    @property
    def gait(self) -> GaitSchedule:
        """The walking gait's timing."""
        return self._gait

    @property
    def qp(self) -> WalkingQp:
        """The walking QP (a solver workspace; the results depend only on the Context)."""
        return self._qp

    def get_com_state_input_port(self):
        """The ``com_state`` input port (closed loop only)."""
        if self._com_state_port is None:
            raise PlannerError("an open-loop PatternGenerator has no com_state input port.")
        return self._com_state_port

    def get_walking_plan_output_port(self):
        """The ``walking_plan`` output port."""
        return self._plan_port

    def plan(self, context: Context) -> WalkingPlan:
        """The plan held in ``context``."""
        return context.get_abstract_state(self._plan_index).get_value()

    def replan_count(self, context: Context) -> int:
        """Number of replannings (QP solves) so far."""
        return int(context.get_discrete_state(self._counts_index).GetAtIndex(REPLANS))

    def failure_count(self, context: Context) -> int:
        """Replannings that produced no plan so far (each kept the previous plan)."""
        return int(context.get_discrete_state(self._counts_index).GetAtIndex(FAILURES))

    def fallback_count(self, context: Context) -> int:
        """Replannings infeasible from the measured state that succeeded from a
        state moved toward the prediction (see ``infeasible_fallback``)."""
        return int(context.get_discrete_state(self._counts_index).GetAtIndex(FALLBACKS))

    # ---------------------------------------------------------------- events
    def _calc_plan(self, context: Context, output: AbstractValue) -> None:
        output.set_value(self.plan(context))

    def _replan(self, context: Context, state: State) -> None:
        t = context.get_time()
        previous = self.plan(context)
        measured = self._measured_state(context, previous, t)
        plan, ok = self.compute_plan(t, previous, measured)
        fallback = False
        if not ok and self._com_state_port is not None and np.all(np.isfinite(measured)):
            # Infeasible from the measurement (e.g. after a push): move the
            # state toward the previous plan's prediction, which was feasible.
            predicted = self._predicted_state(previous, t)
            for weight in self._config.infeasible_fallback:
                plan, ok = self.compute_plan(
                    t, previous, predicted + weight * (measured - predicted)
                )
                if ok:
                    fallback = True
                    break
        state.get_mutable_abstract_state(self._plan_index).set_value(plan)
        counts = np.array(context.get_discrete_state(self._counts_index).get_value())
        counts[REPLANS] += 1
        if fallback:
            counts[FALLBACKS] += 1
        if not ok:
            counts[FAILURES] += 1
        state.get_mutable_discrete_state(self._counts_index).set_value(counts)

    @staticmethod
    def _predicted_state(previous: WalkingPlan, t: float) -> np.ndarray:
        """(3, 2) LIPM state at t predicted by the previous plan."""
        return np.array(
            [
                previous.com_position(t)[:2],
                previous.com_velocity(t)[:2],
                previous.com_acceleration(t)[:2],
            ]
        )

    def _measured_state(self, context: Context, previous: WalkingPlan, t: float) -> np.ndarray:
        """(3, 2) LIPM state to plan from: measured c, cdot; predicted c_ddot."""
        predicted = self._predicted_state(previous, t)
        if self._com_state_port is None:
            return predicted
        m = self._com_state_port.Eval(context)
        predicted[0] = m[0:2]
        predicted[1] = m[3:5]
        return predicted

    def compute_plan(
        self, t: float, previous: WalkingPlan, state: np.ndarray
    ) -> tuple[WalkingPlan, bool]:
        """One replanning (the body of the update event, usable on its own).

        Args:
            t: replanning time (s).
            previous: the plan in force.
            state: (3, 2) LIPM state at t (m, m/s, m/s^2).

        Returns:
            ``(plan, converged)``: on failure, ``previous.shifted(t)`` and False.
        """
        c = self._config
        if not np.all(np.isfinite(state)):
            return previous.shifted(t), False
        landed = self._landed_footsteps(t, previous)
        k_fixed = max(landed)
        guess_jerks = None
        guess_feet = None
        if previous.converged:
            guess_jerks = previous.shifted(t).jerks
            guess_feet = {f.index: f.xy for f in previous.footsteps if f.index > k_fixed}
        sol = self._qp.solve(t, state, landed, self._gait, guess_jerks, guess_feet)
        if not sol.success:
            return previous.shifted(t), False
        yaw = landed[k_fixed].yaw
        footsteps = list(landed.values())
        for k in sorted(sol.footsteps):
            xy = sol.footsteps[k]
            footsteps.append(
                Footstep(
                    k,
                    self._gait.footstep_side(k),
                    (float(xy[0]), float(xy[1])),
                    yaw,
                    self._gait.touchdown_time(k),
                    "qp" if sol.footstep_used[k] else "nominal",
                )
            )
        last = footsteps[-1] if sol.footsteps else landed[k_fixed]
        footsteps += self._nominal_footsteps_after(last, t, yaw)
        plan = WalkingPlan(
            t,
            c.sampling_period,
            state,
            sol.jerks,
            c.com_height,
            c.gravity,
            footsteps,
            self._gait,
            c.swing_apex_height,
            converged=True,
            solve_ms=sol.solve_ms,
        )
        return plan, True

    def _landed_footsteps(self, t: float, previous: WalkingPlan) -> dict[int, Footstep]:
        """The footsteps landed by ``t`` (fixed from now on) that the QP needs, by index."""
        landed: dict[int, Footstep] = {}
        for k, f in self._initial_footsteps.items():
            landed[k] = f
        for f in previous.footsteps:
            if f.index >= 1 and f.touchdown_time <= t + 1e-7:
                src = f.source if f.source in ("initial", "fixed") else "fixed"
                landed[f.index] = Footstep(
                    f.index, f.side, f.position, f.yaw, f.touchdown_time, src
                )
        k_fixed = max(landed)
        return {k: f for k, f in landed.items() if k >= k_fixed - 1}

    def _nominal_footsteps_after(self, last: Footstep, t: float, yaw: float) -> list[Footstep]:
        """Nominal footsteps beyond ``last``, so that the swing targets of every
        step that overlaps the horizon from ``t`` (plus one) exist."""
        c = self._config
        end = t + c.horizon_samples * c.sampling_period
        k_need = self._gait.step_index(end) + 2
        k = last.index
        last_xy = last.xy
        v = np.asarray(c.desired_velocity[:2])
        footsteps = []
        while k < k_need:
            k += 1
            side = self._gait.footstep_side(k)
            lateral = c.foot_separation if side == "left" else -c.foot_separation
            cy, sy = math.cos(yaw), math.sin(yaw)
            last_xy = last_xy + v * c.step_period + lateral * np.array([-sy, cy])
            footsteps.append(
                Footstep(
                    k,
                    side,
                    (float(last_xy[0]), float(last_xy[1])),
                    yaw,
                    self._gait.touchdown_time(k),
                    "nominal",
                )
            )
        return footsteps
