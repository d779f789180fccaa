"""The centre-of-mass state of the plant, computed exactly from its state, as a LeafSystem.

This is kinematics, not estimation: the full plant state is measured, and the
CoM position and velocity follow from it through the model (no filter, no noise).

Ports:
    state (input): plant state [q, v].
    com_state (output): [c_x, c_y, c_z, cdot_x, cdot_y, cdot_z] in the world
        frame, m and m/s: what the pattern generator replans from.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem


class ComKinematics(LeafSystem):
    """Computes the CoM position and velocity of ``plant`` from its state.

    Args:
        plant: The plant whose state arrives on ``state`` (a finalized
            MultibodyPlant; only its kinematics are used, on a private context).
    """

    def __init__(self, plant: MultibodyPlant) -> None:
        super().__init__()
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._state_port = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        self._com_state_port = self.DeclareVectorOutputPort("com_state", 6, self._calc)

    def get_state_input_port(self):
        """Input port ``state``."""
        return self._state_port

    def get_com_state_output_port(self):
        """Output port ``com_state``."""
        return self._com_state_port

    def _calc(self, context: Context, output: BasicVector) -> None:
        x = self._state_port.Eval(context)
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        c = self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)
        v = self._plant.CalcCenterOfMassTranslationalVelocityInWorld(self._plant_context)
        output.SetFromVector(np.concatenate([c, v]))
