"""Backward-pass inputs recorded from the whole-body controller on the humanoid.

:func:`recording_backward_passes` wraps the backward pass wherever the iLQG
solver calls it and keeps a copy of every call's arguments;
:func:`record_standing_passes` runs the controller alone from the standing
state (its start-up solve and a few periodic updates, about a second of
CPU), :func:`record_walking_passes` a closed-loop walk (slow).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import importlib
import sys
from collections.abc import Iterator

import numpy as np
from pydrake.systems.analysis import Simulator

from rwalk_drake.ilqg.backward_pass import BackwardPassResult, TrajectoryDerivatives
from rwalk_drake.ilqg.settings import BoxQpSettings

backward_pass_module = importlib.import_module("rwalk_drake.ilqg.backward_pass")


@dataclasses.dataclass(frozen=True)
class RecordedBackwardPass:
    """The arguments of one backward-pass call (copies)."""

    derivatives: TrajectoryDerivatives
    us: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    regularisation: float
    regularisation_type: str
    box_qp_settings: BoxQpSettings
    feedforward_warm_start: np.ndarray | None

    def run(self, kernels: str) -> BackwardPassResult:
        """The backward pass on these arguments with the ``kernels`` implementation."""
        settings = dataclasses.replace(self.box_qp_settings, kernels=kernels)
        return backward_pass_module.backward_pass(
            self.derivatives,
            self.us,
            self.u_min,
            self.u_max,
            self.regularisation,
            self.regularisation_type,
            settings,
            self.feedforward_warm_start,
        )


@contextlib.contextmanager
def recording_backward_passes() -> Iterator[list[RecordedBackwardPass]]:
    """Record every backward pass of the iLQG solver while the block runs.

    Every loaded module of ``rwalk_drake.ilqg`` that holds the backward pass
    under its name gets the recording wrapper (and its own back afterwards).
    """
    original = backward_pass_module.backward_pass
    passes: list[RecordedBackwardPass] = []

    def recording(
        derivatives,
        us,
        u_min,
        u_max,
        regularisation,
        regularisation_type="control",
        box_qp_settings=None,
        feedforward_warm_start=None,
    ):
        passes.append(
            RecordedBackwardPass(
                copy.deepcopy(derivatives),
                np.array(us, dtype=float),
                np.array(u_min, dtype=float),
                np.array(u_max, dtype=float),
                float(regularisation),
                str(regularisation_type),
                copy.deepcopy(box_qp_settings or BoxQpSettings()),
                None if feedforward_warm_start is None else np.array(feedforward_warm_start),
            )
        )
        return original(
            derivatives,
            us,
            u_min,
            u_max,
            regularisation,
            regularisation_type,
            box_qp_settings,
            feedforward_warm_start,
        )

    patched = [
        module
        for name, module in list(sys.modules.items())
        if name.startswith("rwalk_drake.ilqg.")
        and name != backward_pass_module.__name__
        and getattr(module, "backward_pass", None) is original
    ]
    if not patched:
        raise RuntimeError("no module of rwalk_drake.ilqg calls the backward pass")
    for module in patched:
        module.backward_pass = recording
    try:
        yield passes
    finally:
        for module in patched:
            module.backward_pass = original


def record_standing_passes(updates: int = 2) -> list[RecordedBackwardPass]:
    """The backward passes of the controller's start-up solve and ``updates`` updates.

    The controller runs alone, its state input fixed at the standing state and
    its plan at standing (as in the controller's own tests).
    """
    from rwalk_drake.control.ilqg_controller import IlqgController

    controller = IlqgController()
    model = controller.model
    context = controller.CreateDefaultContext()
    x = np.concatenate([model.humanoid.standing_positions(), np.zeros(model.nv)])
    controller.get_state_input_port().FixValue(context, x)
    controller.get_walking_plan_input_port().FixValue(context, controller.standing_reference())
    simulator = Simulator(controller, context)
    with recording_backward_passes() as passes:
        simulator.Initialize()
        simulator.AdvanceTo((updates + 0.5) * controller.control_period)
    return passes


def record_walking_passes(duration: float) -> list[RecordedBackwardPass]:
    """The backward passes of a closed-loop walk of ``duration`` s (no disturbance)."""
    from rwalk_drake.sim.diagram import WalkConfig
    from rwalk_drake.sim.rollout import run_rollout

    with recording_backward_passes() as passes:
        rollout = run_rollout(WalkConfig(duration=duration))
    if rollout.fell:
        raise RuntimeError(f"the recorded walk fell: {rollout.fall_reason}")
    return passes
