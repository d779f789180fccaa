"""Coulomb friction in the plant's actuated joints, as a LeafSystem.

Ports:
    state (input): the plant's state [q, v].
    generalized_force (output): ``-c * tanh(v_j / v0)`` on the velocity of
        every actuated joint j and zero elsewhere, N m; connected to the
        plant's ``applied_generalized_force`` input.

A smooth stand-in for dry friction in a gearbox (the sign function, which a
discrete plant cannot integrate without chatter): the torque reaches 76 % of
``c`` at ``v0`` and opposes the motion. It acts on the simulated plant only;
the controller's model has the joints' nominal (viscous) damping and no
friction. It is explicit in the plant's step, so ``v0`` must not be so small
that the slope ``c / v0`` (N m s/rad) makes a light joint chatter.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem


class JointFriction(LeafSystem):
    """The smooth Coulomb friction torque of the joints at ``velocity_indices``.

    Args:
        plant: The simulated plant (for the state and velocity sizes).
        velocity_indices: Positions, in v, of the joints with friction.
        torque: Coulomb friction torque c, N m (>= 0).
        velocity_scale: The smoothing velocity v0, rad/s (> 0).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        velocity_indices: list[int],
        torque: float,
        velocity_scale: float,
    ) -> None:
        super().__init__()
        self._nq = plant.num_positions()
        self._nv = plant.num_velocities()
        self._indices = np.asarray(velocity_indices, dtype=int)
        self._torque = float(torque)
        self._velocity_scale = float(velocity_scale)
        self._state_port = self.DeclareVectorInputPort("state", self._nq + self._nv)
        self._force_port = self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)

    def get_state_input_port(self):
        """Input port ``state``."""
        return self._state_port

    def get_generalized_force_output_port(self):
        """Output port ``generalized_force``."""
        return self._force_port

    def torque(self, v: np.ndarray) -> np.ndarray:
        """The friction torques (nv, N m) at the generalized velocities ``v``."""
        tau = np.zeros(self._nv)
        tau[self._indices] = -self._torque * np.tanh(v[self._indices] / self._velocity_scale)
        return tau

    def _calc(self, context: Context, output: BasicVector) -> None:
        x = self._state_port.Eval(context)
        output.SetFromVector(self.torque(x[self._nq :]))
