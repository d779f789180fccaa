"""The range checks of every configuration's ``validate()``.

Each check returns the value it accepted (converted to ``float`` or ``int``) or
raises :class:`~rwalk_drake.common.errors.ConfigError` whose message names the
field, the value and what would be valid, for example::

    duration must be a finite number > 0 s; got -1.0.
    friction_cone 'cone' is not valid. Valid values are: ['pyramid', 'octagon'].

``name`` is the field as a user writes it in YAML (dotted for a nested one,
e.g. ``plant.time_step``); ``unit`` (e.g. ``"s"``, ``"m"``) is appended to the
range. A bool is never accepted as a number (YAML's ``yes`` is not 1).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from typing import Any, TypeVar

from rwalk_drake.common.errors import ConfigError

T = TypeVar("T")

__all__ = [
    "finite",
    "finite_vector",
    "in_range",
    "integer_at_least",
    "interval",
    "non_negative",
    "one_of",
    "positive",
]


def _fail(name: str, requirement: str, value: Any) -> ConfigError:
    return ConfigError(f"{name} must be {requirement}; got {value!r}.")


def _with_unit(text: str, unit: str) -> str:
    return f"{text} {unit}" if unit else text


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def finite(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float if it is a finite number."""
    if not (_is_real(value) and math.isfinite(value)):
        raise _fail(name, _with_unit("a finite number", unit), value)
    return float(value)


def positive(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float if it is a finite number > 0."""
    if not (_is_real(value) and math.isfinite(value) and value > 0):
        raise _fail(name, _with_unit("a finite number > 0", unit), value)
    return float(value)


def non_negative(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float if it is a finite number >= 0."""
    if not (_is_real(value) and math.isfinite(value) and value >= 0):
        raise _fail(name, _with_unit("a finite number >= 0", unit), value)
    return float(value)


def in_range(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a float if it is a finite number between ``low`` and ``high``.

    Args:
        name: The field, as written in YAML.
        value: The value to check.
        low, high: The bounds (in the field's unit); an infinite one is no bound.
        low_open, high_open: Exclude the bound.
        unit: The field's unit, for the message.
    """
    ok = _is_real(value) and math.isfinite(value)
    if ok:
        ok = (value > low if low_open else value >= low) and (
            value < high if high_open else value <= high
        )
    if not ok:
        if math.isinf(high):
            wanted = f"a finite number {'>' if low_open else '>='} {low:g}"
        elif math.isinf(low):
            wanted = f"a finite number {'<' if high_open else '<='} {high:g}"
        else:
            lb = "(" if low_open else "["
            ub = ")" if high_open else "]"
            wanted = f"in {lb}{low:g}, {high:g}{ub}"
        raise _fail(name, _with_unit(wanted, unit), value)
    return float(value)


def integer_at_least(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    """``value`` as an int if it is an integer >= ``minimum`` (and <= ``maximum``).

    A float is not an integer here (2.0 is refused: it would fail later in
    ``range``); numpy integers are.
    """
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool) and value >= minimum
    if maximum is not None:
        ok = ok and value <= maximum
    if not ok:
        wanted = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise _fail(name, f"an integer {wanted}", value)
    return int(value)


def one_of(name: str, value: T, choices: Iterable[T]) -> T:
    """``value`` if it is one of ``choices``."""
    choices = list(choices)
    if value not in choices:
        raise ConfigError(f"{name} {value!r} is not valid. Valid values are: {choices}.")
    return value


def finite_vector(name: str, value: Any, size: int, unit: str = "") -> list[float]:
    """``value`` as a list of floats if it holds exactly ``size`` finite numbers."""
    ok = isinstance(value, Sequence) and not isinstance(value, str) and len(value) == size
    ok = ok and all(_is_real(v) and math.isfinite(v) for v in value)
    if not ok:
        raise _fail(name, _with_unit(f"{size} finite numbers", unit), value)
    return [float(v) for v in value]


def interval(
    name: str, value: Any, low: float = -math.inf, high: float = math.inf, unit: str = ""
) -> tuple[float, float]:
    """``value`` as (a, b) if it is a pair [a, b] of finite numbers, low <= a <= b <= high."""
    bounds = ""
    if math.isfinite(low) or math.isfinite(high):
        bounds = f" within [{low:g}, {high:g}]"
    requirement = _with_unit(f"[low, high] with low <= high{bounds}", unit)
    try:
        a, b = finite_vector(name, value, 2)
    except ConfigError:
        raise _fail(name, requirement, value) from None
    if not (low <= a <= b <= high):
        raise _fail(name, requirement, value)
    return a, b
