"""The tuning's own error and warning."""

from rwalk_drake.common.errors import RwalkError


class TuningError(RwalkError):
    """The tuning cannot go on: an unreadable log, or an evaluator that failed."""


class TuningWarning(UserWarning):
    """Something in the output folder was repaired (e.g. a truncated last log line)."""
