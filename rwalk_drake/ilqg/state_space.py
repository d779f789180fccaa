"""The geometry of a problem's states: points, tangent vectors and the maps between.

States are *points* (e.g. ``[q; v]`` with a unit quaternion) and derivatives
live in the *tangent* space. A :class:`StateSpace` gives the two maps, which
must agree (``x_to = integrate(x_from, difference(x_from, x_to))``):

* ``difference(x_from, x_to) -> dx``,
* ``integrate(x, dx) -> x'``.

A policy keeps its state space to evaluate its feedback
(:meth:`IlqgPolicy.action`), so a state space should be a small, picklable
value object (no reference to a simulator, a model or a problem):
:class:`VectorSpace` for plain vectors, or one of the application's, such as a
floating-base Lie group.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["FunctionStateSpace", "StateSpace", "VectorSpace"]

FloatArray = NDArray[np.float64]


@runtime_checkable
class StateSpace(Protocol):
    """The two maps between points and tangent vectors of a state space."""

    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """Tangent vector ``dx`` with ``x_to = integrate(x_from, dx)``."""
        ...

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """The point reached from ``x`` along the tangent vector ``dx``."""
        ...


@dataclasses.dataclass(frozen=True)
class VectorSpace:
    """A Euclidean state: ``difference = x_to - x_from``, ``integrate = x + dx``."""

    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """``x_to - x_from``."""
        return np.asarray(x_to, dtype=float) - np.asarray(x_from, dtype=float)

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """``x + dx``."""
        return np.asarray(x, dtype=float) + np.asarray(dx, dtype=float)


@dataclasses.dataclass(frozen=True)
class FunctionStateSpace:
    """A state space from two callables (picklable when they are).

    Attributes:
        difference_function: ``(x_from, x_to) -> dx``; None for ``x_to - x_from``.
        integrate_function: ``(x, dx) -> x'``; None for ``x + dx``.
    """

    difference_function: Callable[[FloatArray, FloatArray], FloatArray] | None = None
    integrate_function: Callable[[FloatArray, FloatArray], FloatArray] | None = None

    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """``difference_function(x_from, x_to)``."""
        if self.difference_function is None:
            return VectorSpace().difference(x_from, x_to)
        return np.asarray(self.difference_function(x_from, x_to), dtype=float)

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """``integrate_function(x, dx)``."""
        if self.integrate_function is None:
            return VectorSpace().integrate(x, dx)
        return np.asarray(self.integrate_function(x, dx), dtype=float)
