"""A stronger version of a disturbance scenario: its pushes, its friction drop, its model errors.

:func:`stronger` turns a :class:`~rwalk_drake.experiment.scenarios.ScenarioConfig`
into the same case with larger disturbances, by :class:`StrengthFactors`:

* pushes (``push``): the nominal magnitude and both ends of
  ``magnitude_range`` times ``push`` (N; 1.4: pushes 1.4 times as strong).
  Times, durations, directions and the point of application are kept.
* friction (``friction_drop``): ``low_friction`` and both ends of
  ``friction_range`` times ``friction`` (0.7: a ground 0.7 times as slippery
  as the case's, and farther from the nominal friction the controller assumes).
* model errors (``model_error``): every error's nominal value and range
  times ``model_error`` (1.5: errors 1.5 times as large): the payload's mass
  (not where it sits, ``payload_offset`` and its jitter: that is the load's
  place, its mass is the error), the mass and inertia scale errors, the torso
  CoM offset and its jitter, the joint damping and Coulomb friction (not the
  friction's smoothing velocity), the actuation delay (on multiples of the
  plant step: the nominal rounded to the nearest, the range's low end down and
  its high end up, so the range holds the scaled one), the torque and measurement noises
  and the angle bias.

A disturbance the case does not have is left as it is (a factor for pushes
does nothing to ``friction``). With the same seed a randomised draw of the
stronger case is the draw of the case, scaled: a uniform draw in a scaled
range is the scaled draw (common random numbers across strengths).
"""

from __future__ import annotations

import copy
import dataclasses as dc
import math

from rwalk_drake.common.checks import positive
from rwalk_drake.experiment.model_error_schedule import (
    OFFSET_ERRORS,
    SCALAR_ERRORS,
    ModelErrorSchedule,
)
from rwalk_drake.experiment.scenarios import ScenarioConfig


@dc.dataclass(frozen=True)
class StrengthFactors:
    """How much stronger each kind of disturbance is made (1: unchanged).

    Args:
        push: Factor of the push magnitudes, > 0.
        friction: Factor of the low friction coefficient and its range, > 0
            (below 1: a harder ground).
        model_error: Factor of the plant-side model errors, > 0.
    """

    push: float = 1.0
    friction: float = 1.0
    model_error: float = 1.0

    def validate(self) -> None:
        """Raise :class:`~rwalk_drake.common.errors.ConfigError` if a factor is not > 0."""
        for name in ("push", "friction", "model_error"):
            positive(f"strength factor {name}", getattr(self, name))


#: The maps' stronger disturbances: pushes 1.4 times as strong, friction 0.7
#: times as high, model errors 1.5 times as large.
STRONGER = StrengthFactors(push=1.4, friction=0.7, model_error=1.5)

#: Between a case and :data:`STRONGER` (the calibration's next try when the
#: case falls too rarely and the stronger one too often): pushes 1.2 times as
#: strong, friction 0.85 times as high, model errors 1.25 times as large.
BETWEEN = StrengthFactors(push=1.2, friction=0.85, model_error=1.25)

#: The model-error fields :func:`stronger` scales with their ranges (or jitters).
SCALED_MODEL_ERRORS: tuple[str, ...] = (
    *(name for name, _, _ in SCALAR_ERRORS),
    "mass_scale",
    "inertia_scale",
    "angle_bias",
)
#: The offsets scaled with their jitter (the payload's position is not an error).
SCALED_OFFSETS: tuple[str, ...] = tuple(name for name in OFFSET_ERRORS if name != "payload_offset")


def _times(values: list[float], factor: float) -> list[float]:
    return [float(v) * factor for v in values]


#: Plant steps within which a scaled delay counts as on a multiple already.
STEP_TOLERANCE = 1e-9


def _on_step(delay: float, time_step: float | None, rounding: str) -> float:
    """``delay``, s, on a multiple of ``time_step`` (as it is if None).

    Args:
        rounding: "nearest" (half up), "down" or "up".
    """
    if time_step is None:
        return delay
    steps = delay / time_step
    if rounding == "down":
        whole = math.floor(steps + STEP_TOLERANCE)
    elif rounding == "up":
        whole = math.ceil(steps - STEP_TOLERANCE)
    else:
        whole = math.floor(steps + 0.5)
    return whole * time_step


def stronger_model_errors(
    errors: ModelErrorSchedule, factor: float, time_step: float | None = None
) -> ModelErrorSchedule:
    """``errors`` with every error (see :data:`SCALED_MODEL_ERRORS`) ``factor`` times as large.

    Args:
        errors: The case's model errors.
        factor: The factor, > 0.
        time_step: The plant step, s: the scaled delays are put on its
            multiples (see the module's docstring); None: kept as scaled.
    """
    values: dict[str, object] = {}
    for name in SCALED_MODEL_ERRORS:
        values[name] = float(getattr(errors, name)) * factor
        values[name + "_range"] = _times(getattr(errors, name + "_range"), factor)
    for name in SCALED_OFFSETS:
        values[name] = _times(getattr(errors, name), factor)
        values[name + "_jitter"] = float(getattr(errors, name + "_jitter")) * factor
    low, high = values["actuation_delay_range"]  # type: ignore[misc]
    values["actuation_delay"] = _on_step(values["actuation_delay"], time_step, "nearest")  # type: ignore[arg-type]
    values["actuation_delay_range"] = [
        _on_step(low, time_step, "down"),
        _on_step(high, time_step, "up"),
    ]
    return dc.replace(errors, **values)


def stronger(
    case: ScenarioConfig,
    factors: StrengthFactors = STRONGER,
    time_step: float | None = None,
) -> ScenarioConfig:
    """The scenario ``case`` with its disturbances made stronger by ``factors`` (a new copy).

    Args:
        case: The scenario (not changed).
        factors: The factor of each kind of disturbance (default :data:`STRONGER`).
        time_step: The plant step, s (the scaled actuation delays are rounded
            to its multiples); None: not rounded.

    Raises:
        ConfigError: A factor that is not > 0, or a stronger case out of range
            (for instance a mass scale error pushed to or below -100 %).
    """
    factors.validate()
    result = copy.deepcopy(case)
    result.description = (
        f"{case.description} [stronger: pushes x{factors.push:g}, friction x{factors.friction:g}, "
        f"model errors x{factors.model_error:g}]"
    )
    if case.push:
        pushes = result.pushes
        pushes.magnitude = float(pushes.magnitude) * factors.push
        pushes.magnitude_range = _times(pushes.magnitude_range, factors.push)
    if case.friction_drop:
        result.low_friction = float(case.low_friction) * factors.friction
        result.friction_range = _times(case.friction_range, factors.friction)
    if case.model_error:
        result.model_errors = stronger_model_errors(
            case.model_errors, factors.model_error, time_step
        )
    result.validate(time_step)
    return result
