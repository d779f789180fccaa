"""Process-wide settings, applied by the programs that own the process.

Importing rwalk_drake changes nothing outside the package. The ``rwalk``
command line (:func:`rwalk_drake.cli.main.main`) and the worker processes of
the tuning (the executor's initialiser) call :func:`configure_process`; a
Python user who wants the same calls it, or the two functions it is made of.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import threading
from collections.abc import Iterator

#: The limits set by :func:`limit_blas_threads` (kept so they are not collected).
_blas_limits: object | None = None

#: Drake's logger, whose messages pydrake forwards to Python's logging.
DRAKE_LOGGER = "drake"


def limit_blas_threads() -> None:
    """Limit numpy's and scipy's BLAS to one thread in this process.

    The solvers here work on small matrices (tens of rows), where a
    multithreaded BLAS only adds synchronisation: on the project's 2-core target
    a threaded Cholesky solve measured 0.6-2.7 ms against 16 us single-threaded.
    Parallelism comes from processes (rollouts in the tuning), not from BLAS
    threads. Idempotent.
    """
    global _blas_limits
    import numpy  # noqa: F401  (load the BLAS libraries before limiting them)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    _blas_limits = threadpool_limits(limits=1, user_api="blas")


@functools.cache
def _threadpool_controller() -> object:
    import numpy  # noqa: F401  (load the BLAS libraries before looking for them)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


#: Guards the nesting count of :func:`one_blas_thread` (BLAS limits are per process).
_one_thread_lock = threading.Lock()
_one_thread_depth = 0
_one_thread_limiter: object | None = None


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """A context in which BLAS runs on one thread; the caller's limits come back after it.

    The iLQG controller runs each update in it, so that a script that never
    called :func:`limit_blas_threads` gets the same speed and the same numbers
    as the command line: on this 2-core machine, with another job on the other
    core, a 2 s walk took 15.6-20.0 s with the default BLAS threads and
    7.7-8.0 s with one. Entering and leaving costs about 20 us.

    BLAS limits belong to the process, so contexts entered by several threads
    (two controllers solving in the threads of one worker) share one limit:
    the first to enter sets it, the last to leave restores the caller's.
    """
    global _one_thread_depth, _one_thread_limiter
    with _one_thread_lock:
        if _one_thread_depth == 0:
            _one_thread_limiter = _threadpool_controller().limit(  # type: ignore[attr-defined]
                limits=1, user_api="blas"
            )
        _one_thread_depth += 1
    try:
        yield
    finally:
        with _one_thread_lock:
            _one_thread_depth -= 1
            if _one_thread_depth == 0:
                _one_thread_limiter.restore_original_limits()  # type: ignore[union-attr]
                _one_thread_limiter = None


class DropHalfSpaceDeformableWarning(logging.Filter):
    """Drake warns on every context that a rigid half space takes no part in
    deformable contact; this project has no deformable bodies."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "half spaces are not currently supported for deformable" not in record.getMessage()


def quiet_drake_warnings() -> None:
    """Drop Drake's warning about half spaces in deformable contact (idempotent)."""
    logger = logging.getLogger(DRAKE_LOGGER)
    if not any(isinstance(f, DropHalfSpaceDeformableWarning) for f in logger.filters):
        logger.addFilter(DropHalfSpaceDeformableWarning())


def configure_process() -> None:
    """Both of the above: what ``rwalk`` and the tuning's workers run first."""
    limit_blas_threads()
    quiet_drake_warnings()
