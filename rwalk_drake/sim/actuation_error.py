"""The path from the controller's torques to the plant: a delay and Gaussian noise, as a LeafSystem.

Ports:
    actuation (input): the commanded joint torques, N m.
    actuation (output): the torques the plant receives, N m: the command of
        ``delay_steps`` plant steps before, plus a Gaussian sample per step.

The delay is a line of ``delay_steps`` commands in the discrete state, shifted
at every plant step (a periodic update at the plant's step, so the plant's
step at ``t_k`` reads the command of ``t_{k - d}``); before the first command
it holds :meth:`ActuationError.set_history` (zeros by default). The noise is
:class:`~rwalk_drake.sim.seeded_noise.SeededNoise`: the same for every
evaluation within a step, the same sequence for the same seed.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from rwalk_drake.robot.model_errors import TORQUE_NOISE_STREAM
from rwalk_drake.sim.seeded_noise import SeededNoise, step_index


class ActuationError(LeafSystem):
    """Delays the commanded torques by whole plant steps and adds seeded Gaussian noise.

    Args:
        size: Number of actuators.
        time_step: The plant's step, s.
        delay_steps: The delay, in plant steps (>= 0).
        noise_std: Standard deviation of the torque noise, N m (>= 0).
        seed: The rollout's seed (the noise).
    """

    def __init__(
        self, size: int, time_step: float, delay_steps: int, noise_std: float, seed: int
    ) -> None:
        super().__init__()
        self._size = size
        self._time_step = float(time_step)
        self._delay_steps = int(delay_steps)
        self._noise = SeededNoise(noise_std, size, seed, TORQUE_NOISE_STREAM) if noise_std else None
        self._input = self.DeclareVectorInputPort("actuation", size)
        if self._delay_steps > 0:
            self._line = self.DeclareDiscreteState(size * self._delay_steps)
            self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._shift)
            self._output = self.DeclareVectorOutputPort(
                "actuation", size, self._calc, prerequisites_of_calc={self.xd_ticket()}
            )
        else:
            self._output = self.DeclareVectorOutputPort("actuation", size, self._calc)

    @property
    def delay_steps(self) -> int:
        """The delay, in plant steps."""
        return self._delay_steps

    def get_actuation_input_port(self):
        """Input port ``actuation``: the command."""
        return self._input

    def get_actuation_output_port(self):
        """Output port ``actuation``: what the plant receives."""
        return self._output

    def set_history(self, context: Context, actuation: np.ndarray) -> None:
        """Fill the delay line with ``actuation`` (N m): the command "before" the start."""
        if self._delay_steps > 0:
            context.SetDiscreteState(np.tile(np.asarray(actuation, dtype=float), self._delay_steps))

    def _shift(self, context: Context, update: DiscreteValues) -> None:
        line = context.get_discrete_state_vector().get_value()
        command = self._input.Eval(context)
        update.set_value(np.concatenate([line[self._size :], command]))

    def _calc(self, context: Context, output: BasicVector) -> None:
        if self._delay_steps > 0:
            torque = context.get_discrete_state_vector().get_value()[: self._size].copy()
        else:
            torque = np.array(self._input.Eval(context), dtype=float)
        if self._noise is not None:
            torque += self._noise.sample(step_index(context.get_time(), self._time_step))
        output.SetFromVector(torque)
