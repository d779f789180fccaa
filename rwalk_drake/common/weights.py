"""The pattern generator's weights as one object: their names, bounds and checks.

The walking QP (paper section 1) weighs the CoM velocity error by alpha, the
ZMP's distance to the support foot by beta and the required coefficient of
friction by gamma; the paper's future work splits beta and gamma into sagittal
(x) and lateral (y) parts and weighs by delta each footstep's distance from the
centre of the area it may land in. :data:`WEIGHTS` is the one description of them that
the planner's configuration, the scenarios, the tuning and the robustness
trials all check against.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Iterable, Mapping

from rwalk_drake.common.errors import ConfigError


@dc.dataclass(frozen=True)
class WeightSpace:
    """The names of the pattern generator's weights and the ranges they may take.

    Args:
        names: every weight a caller may set by name.
        searched: the weights a tuning may search (alpha stays fixed).
        paper: the paper's searched pair.
        split: the paper's future work: beta and gamma split per axis.
        max_weight: the largest value any weight may take in the QP (beyond it
            the QP is badly conditioned).
        search_bound: the upper bound of a searched weight (the paper's
            [0, 1000]); given weights other than alpha must lie in [0, search_bound].
    """

    names: tuple[str, ...] = (
        "alpha",
        "beta",
        "gamma",
        "beta_x",
        "beta_y",
        "gamma_x",
        "gamma_y",
        "delta",
    )
    searched: tuple[str, ...] = (
        "beta",
        "gamma",
        "beta_x",
        "beta_y",
        "gamma_x",
        "gamma_y",
        "delta",
    )
    paper: tuple[str, ...] = ("beta", "gamma")
    split: tuple[str, ...] = ("beta_x", "beta_y", "gamma_x", "gamma_y")
    max_weight: float = 1.0e6
    search_bound: float = 1000.0

    def bound(self, name: str) -> float:
        """The upper bound of weight ``name`` (``max_weight`` for alpha, else ``search_bound``)."""
        self.check_name(name)
        return self.max_weight if name == "alpha" else self.search_bound

    def check_name(self, name: str) -> str:
        """``name`` if it is a weight, else ConfigError listing the valid ones."""
        if name not in self.names:
            raise ConfigError(f"Weight '{name}' not known. Valid names are: {list(self.names)}")
        return name

    def check(self, name: str, value: float) -> float:
        """``value`` as a float if ``name`` is a weight and ``value`` lies in [0, bound(name)]."""
        bound = self.bound(name)
        if not (
            isinstance(value, int | float)
            and not isinstance(value, bool)
            and math.isfinite(value)
            and 0.0 <= value <= bound
        ):
            raise ConfigError(f"weight {name} must be a number in [0, {bound:g}]; got {value!r}.")
        return float(value)

    def check_all(self, weights: Mapping[str, float]) -> dict[str, float]:
        """The weights as floats, each checked with :meth:`check`."""
        return {name: self.check(name, value) for name, value in weights.items()}

    def check_searched(self, names: Iterable[str]) -> list[str]:
        """The names of a tuning's searched weights, checked.

        Raises:
            ConfigError: no name, an unknown or unsearchable name, a name twice,
                or a plain weight together with one of its split parts.
        """
        names = list(names)
        if not names:
            raise ConfigError("dimensions must name at least one weight.")
        for name in names:
            if name not in self.searched:
                raise ConfigError(
                    f"Weight '{name}' not known. Valid names are: {list(self.searched)}"
                )
            if names.count(name) > 1:
                raise ConfigError(f"weight '{name}' appears twice in dimensions.")
            for part in ("x", "y"):
                if name in ("beta", "gamma") and f"{name}_{part}" in names:
                    raise ConfigError(
                        f"weights '{name}' and '{name}_{part}' cannot both be searched "
                        "(the split weights replace the plain one)."
                    )
        return names

    def check_bounds(self, name: str, low: float, high: float) -> tuple[float, float]:
        """(low, high) if they are finite, ordered and inside [0, search_bound]."""
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ConfigError(f"bounds of '{name}' must be finite; got {low!r}, {high!r}.")
        if low >= high:
            raise ConfigError(
                f"bounds of '{name}' are reversed or empty: low {low:g} >= high {high:g}."
            )
        if low < 0.0 or high > self.search_bound:
            raise ConfigError(
                f"bounds of '{name}' must lie in [0, {self.search_bound:g}]; got "
                f"[{low:g}, {high:g}]."
            )
        return float(low), float(high)


#: The pattern generator's weights.
WEIGHTS = WeightSpace()
