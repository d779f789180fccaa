"""Samples the walking plan at the current time into a vector, for logging.

Ports:
    walking_plan (input, abstract): a :class:`~rwalk_drake.planning.walking_plan.WalkingPlan`.
    plan_sample (output): the plan evaluated at the context's time, laid out as
        :data:`PLAN_SAMPLE_FIELDS` (m, m/s; flags are 0 or 1), followed by the
        plan's own replanning time (s), QP solve time (ms) and convergence flag.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from rwalk_drake.planning.walking_plan import WalkingPlan

#: Names of the entries of ``plan_sample``, in order.
PLAN_SAMPLE_FIELDS: tuple[str, ...] = (
    "com_x", "com_y", "com_z",
    "com_vx", "com_vy", "com_vz",
    "zmp_x", "zmp_y",
    "left_x", "left_y", "left_z",
    "right_x", "right_y", "right_z",
    "left_contact", "right_contact",
    "plan_start_time", "qp_solve_ms", "plan_converged",
)  # fmt: skip


class PlanSampler(LeafSystem):
    """Evaluates the ``walking_plan`` input at the current time."""

    def __init__(self) -> None:
        super().__init__()
        self._plan_port = self.DeclareAbstractInputPort(
            "walking_plan",
            AbstractValue.Make(
                WalkingPlan.standing(
                    np.zeros(2), np.array([0.0, 0.09]), np.array([0.0, -0.09]), 0.78
                )
            ),
        )
        self._sample_port = self.DeclareVectorOutputPort(
            "plan_sample", len(PLAN_SAMPLE_FIELDS), self._calc
        )

    def get_walking_plan_input_port(self):
        """Input port ``walking_plan``."""
        return self._plan_port

    def get_plan_sample_output_port(self):
        """Output port ``plan_sample``."""
        return self._sample_port

    def _calc(self, context: Context, output: BasicVector) -> None:
        plan: WalkingPlan = self._plan_port.Eval(context)
        t = context.get_time()
        output.SetFromVector(
            np.concatenate(
                [
                    plan.com_position(t),
                    plan.com_velocity(t),
                    plan.zmp(t)[:2],
                    plan.foot_position("left", t),
                    plan.foot_position("right", t),
                    [float(plan.contact("left", t)), float(plan.contact("right", t))],
                    [plan.start_time, plan.solve_ms, float(plan.converged)],
                ]
            )
        )
