"""The package's exception hierarchy.

Every error that rwalk_drake raises on purpose derives from :class:`RwalkError`,
so a caller (and the command-line interface) can catch one type and print one
line. Each subclass names the role that raised it.
"""

from __future__ import annotations


class RwalkError(Exception):
    """Base class of every error raised by rwalk_drake on purpose."""


class ConfigError(RwalkError, ValueError):
    """A configuration value is out of range, of the wrong kind, or unknown."""


class ModelError(RwalkError):
    """The robot model cannot be loaded, or a name in it does not exist."""


class PlannerError(RwalkError):
    """The pattern generator was asked for something it cannot plan."""


class SolverError(RwalkError):
    """A numerical solver was called with inconsistent problem data."""
