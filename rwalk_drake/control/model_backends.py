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


def make_whole_body_model(
    config: WholeBodyModelConfig | None = None, *, _checked: bool = False
) -> InternalModel:
    """Build the internal model that ``config.backend`` names.

    Args:
        config: The internal model; :class:`WholeBodyModelConfig` defaults.
        _checked: Internal: the caller has validated ``config`` already.

    Raises:
        ConfigError: A field of ``config`` is out of range or the backend unknown.
    """
    config = config or WholeBodyModelConfig()
    if not _checked:
        config.validate()
    if config.backend == "mujoco":
        return MujocoWholeBodyModel(config, _checked=True)
    return WholeBodyModel(config, _checked=True)
