"""The internal model of a configuration: Drake's SAP plant or its MuJoCo twin.

Both backends give the problem and the cost the same interface, in the same
coordinates (see :mod:`rwalk_drake.control.internal_model` and
:mod:`rwalk_drake.control.mujoco_model`).
"""

from __future__ import annotations

from rwalk_drake.control.internal_model import WholeBodyModel, WholeBodyModelConfig
from rwalk_drake.control.mujoco_model import MujocoWholeBodyModel

__all__ = ["InternalModel", "make_whole_body_model"]

#: Either backend's model.
InternalModel = WholeBodyModel | MujocoWholeBodyModel


def make_whole_body_model(config: WholeBodyModelConfig | None = None) -> InternalModel:
    """Build the internal model that ``config.backend`` names (validated here).

    Raises:
        ConfigError: A field of ``config`` is out of range or the backend unknown.
    """
    config = config or WholeBodyModelConfig()
    config.validate()
    if config.backend == "mujoco":
        return MujocoWholeBodyModel(config)
    return WholeBodyModel(config)
