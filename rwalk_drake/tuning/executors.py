"""Where evaluations run: ``concurrent.futures`` executors for the tuning and validation.

Three executors share the :class:`concurrent.futures.Executor` interface
(``submit(fn, *args)`` returns a :class:`concurrent.futures.Future`), so the
callers neither know nor care where a rollout runs:

- :class:`InlineExecutor`: in this process, one call at a time (``submit``
  runs the call at once). Used for one local worker and in tests.
- a :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` start
  method (a fork of a process that has loaded Drake is not safe): K local
  processes, started once and reused for every batch. Each worker exits when
  the process that started it dies, even by SIGKILL (:func:`exit_with_parent`),
  so a killed tuning leaves no orphans.
- :class:`DaskExecutor`: a ``distributed.Client`` connected to a Dask
  scheduler (the ``dask`` extra: ``pip install "rwalk-drake[dask]"``). Its
  futures are mirrored into ``concurrent.futures`` futures. Every call runs
  in a worker process configured as ``rwalk``'s own
  (:func:`~rwalk_drake.common.runtime.configure_process`: one BLAS thread,
  Drake's half-space warning dropped), once per process.

The submitted function and its arguments must pickle (module-level functions,
plain data), and on a Dask cluster rwalk_drake must be installed on every
worker (the function is pickled by reference). :func:`make_executor` builds
one from the names the command line uses; an address that is not one, or a
scheduler that does not answer within ``timeout`` seconds, raises
:class:`~rwalk_drake.common.errors.ConfigError` (the address is tried before
a client is made, so a failed connection leaves no client behind to time out
at exit).
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from rwalk_drake.common.checks import integer_at_least
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.runtime import configure_process

EXECUTORS = ("local", "dask")

#: Seconds to wait for a Dask scheduler (and for at least one of its workers).
DEFAULT_SCHEDULER_TIMEOUT = 5.0

#: How often a local worker's watchdog checks that its parent is alive, s.
WATCHDOG_PERIOD = 0.5

_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _parent_death_signal() -> bool:
    """Linux: asks the kernel to SIGKILL this process when its parent dies; False elsewhere."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)
        time.sleep(WATCHDOG_PERIOD)


def exit_with_parent(parent_pid: int) -> None:
    """Worker initialiser: the worker ends as soon as the process ``parent_pid`` dies.

    Two mechanisms: on Linux the parent-death signal (``prctl(PR_SET_PDEATHSIG,
    SIGKILL)``, immediate), and everywhere a daemon thread that checks every
    :data:`WATCHDOG_PERIOD` s whether the worker's parent is still
    ``parent_pid`` (an orphan is re-parented) and exits if not. A parent that
    died before this ran is caught at once.

    Args:
        parent_pid: the pid of the process that creates the pool (``os.getpid()`` there).
    """
    _parent_death_signal()
    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(
        target=_watch_parent, args=(parent_pid,), name="parent-watchdog", daemon=True
    ).start()


class InlineExecutor(cf.Executor):
    """Runs every submitted call at once, in this process, and returns its finished future."""

    def __init__(self) -> None:
        self._shutdown = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        if self._shutdown:
            raise RuntimeError("cannot submit to an InlineExecutor after shutdown")
        future: cf.Future = cf.Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except KeyboardInterrupt:
            raise
        except BaseException as err:
            future.set_exception(err)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shutdown = True


class DaskExecutor(cf.Executor):
    """Submits calls to a Dask distributed cluster through a ``distributed.Client``.

    Args:
        address: the scheduler's address, e.g. ``tcp://10.0.0.5:8786``.
        timeout: seconds to wait for the scheduler to answer and for at least
            one worker to be connected; then ConfigError.

    Raises:
        ConfigError: dask[distributed] is not installed, the address is not
            valid, the scheduler does not answer or has no worker.
    """

    def __init__(self, address: str, timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> None:
        try:
            import distributed
        except ImportError:
            raise ConfigError(
                "the dask executor needs dask[distributed]; install it with "
                'pip install "rwalk-drake[dask]"'
            ) from None
        if not address:
            raise ConfigError("the dask executor needs a scheduler address (--scheduler).")
        try:
            _probe(address, timeout)
            self._client = distributed.Client(address, timeout=timeout, set_as_default=False)
        except Exception as err:
            raise ConfigError(
                f"cannot reach the Dask scheduler at '{address}' within {timeout:g} s: "
                f"{type(err).__name__}: {err}"
            ) from None
        try:
            self._client.wait_for_workers(1, timeout=timeout)
        except Exception:
            self._client.close()
            raise ConfigError(
                f"the Dask scheduler at '{address}' has no worker (waited {timeout:g} s)."
            ) from None
        self.address = address

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        mirror: cf.Future = cf.Future()
        mirror.set_running_or_notify_cancel()
        remote = self._client.submit(in_configured_process, fn, *args, pure=False, **kwargs)

        def _copy(done: Any) -> None:
            try:
                mirror.set_result(done.result())
            except BaseException as err:
                mirror.set_exception(err)

        remote.add_done_callback(_copy)
        return mirror

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._client.close()


def _probe(address: str, timeout: float) -> None:
    """Opens and closes one connection to ``address`` (in a thread of its own, with its
    own event loop); raises what ``distributed.comm.connect`` raises: ValueError for an
    address that is not one, OSError for a scheduler that does not answer in time."""
    import asyncio

    from distributed.comm import connect

    async def touch() -> None:
        comm = await connect(address, timeout=timeout)
        await comm.close()

    with cf.ThreadPoolExecutor(max_workers=1) as thread:
        thread.submit(asyncio.run, touch()).result()


_configured = False


def in_configured_process(fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)`` in a process configured as ``rwalk``'s (once per process):
    what a Dask worker runs, since no initialiser of ours starts it."""
    global _configured
    if not _configured:
        configure_process()
        _configured = True
    return fn(*args, **kwargs)


def initialise_worker(parent_pid: int) -> None:
    """Initialiser of a local worker: it exits with its parent (:func:`exit_with_parent`)
    and gets the process-wide settings (:func:`~rwalk_drake.common.runtime.configure_process`)."""
    exit_with_parent(parent_pid)
    configure_process()


def make_executor(
    kind: str,
    workers: int,
    scheduler: str = "",
    timeout: float = DEFAULT_SCHEDULER_TIMEOUT,
) -> cf.Executor:
    """The executor for ``--executor KIND --workers K --scheduler ADDRESS``.

    Args:
        kind: "local" (this machine) or "dask" (a Dask cluster at ``scheduler``).
        workers: local processes, >= 1; one runs in this process
            (:class:`InlineExecutor`). Ignored by "dask", whose cluster has its own.
        scheduler: the Dask scheduler's address (only with "dask").
        timeout: seconds to wait for the Dask scheduler.

    Raises:
        ConfigError: an unknown kind, workers < 1, or a scheduler that cannot be used.
    """
    if kind not in EXECUTORS:
        raise ConfigError(f"Executor '{kind}' not known. Valid names are: {list(EXECUTORS)}")
    integer_at_least("workers", workers, 1)
    if kind == "dask":
        return DaskExecutor(scheduler, timeout=timeout)
    if scheduler:
        raise ConfigError("--scheduler is only used with --executor dask.")
    if workers == 1:
        return InlineExecutor()
    return cf.ProcessPoolExecutor(
        max_workers=int(workers),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=initialise_worker,
        initargs=(os.getpid(),),
    )


def as_completed(futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
    """Like :func:`concurrent.futures.as_completed`, but futures already done come first,
    in the given order (so an :class:`InlineExecutor`'s results keep submission order)."""
    futures = list(futures)
    done = [f for f in futures if f.done()]
    yield from done
    yield from cf.as_completed([f for f in futures if f not in done])


def stop_executor(executor: cf.Executor) -> None:
    """Shuts an executor down without waiting: queued calls are cancelled, local workers killed.

    For an interrupted run (Ctrl-C, an error): the calls in flight are lost,
    everything already finished has been written by the caller.
    """
    if isinstance(executor, cf.ProcessPoolExecutor):
        processes = list(getattr(executor, "_processes", {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5.0)
    else:
        executor.shutdown(wait=False, cancel_futures=True)
