"""Importing the package leaves the process alone; the command line sets it up."""

import json
import subprocess
import sys
import textwrap

_PROBE = textwrap.dedent(
    """
    import importlib, json, logging, pkgutil, sys
    import numpy, scipy.linalg
    from threadpoolctl import threadpool_info

    def snapshot():
        return {
            "blas": sorted((i["filepath"], i["num_threads"]) for i in threadpool_info()
                           if i["user_api"] == "blas"),
            "filters": {name: len(logger.filters)
                        for name, logger in logging.root.manager.loggerDict.items()
                        if isinstance(logger, logging.Logger)},
            "root_filters": len(logging.getLogger().filters),
        }

    before = snapshot()
    import rwalk_drake
    for module in pkgutil.walk_packages(rwalk_drake.__path__, "rwalk_drake."):
        importlib.import_module(module.name)
    after = snapshot()
    # Loggers created by the imports did not exist before: they must have no filter.
    new = {k: v for k, v in after["filters"].items() if k not in before["filters"]}
    after["filters"] = {k: v for k, v in after["filters"].items() if k in before["filters"]}
    from rwalk_drake.common.runtime import configure_process
    configure_process()
    configured = snapshot()
    print(json.dumps({"before": before, "after": after, "new": new, "configured": configured}))
    """
)


def _probe() -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_importing_the_package_changes_no_blas_limit_and_no_logger():
    result = _probe()
    assert result["before"]["blas"], "no BLAS library seen by threadpoolctl"
    assert result["after"] == result["before"]
    assert all(count == 0 for count in result["new"].values()), result["new"]
    # The process-wide setup is what the command line and the workers call.
    assert {threads for _, threads in result["configured"]["blas"]} == {1}
    assert result["configured"]["filters"]["drake"] == 1


def _blas_threads() -> set[int]:
    from threadpoolctl import threadpool_info

    return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_one_blas_thread_restores_the_callers_limit_when_the_last_context_leaves():
    """Two solves of one process overlap (threads of one worker): the one that leaves
    first must not give the other one threaded BLAS back. The exits out of order are
    made by hand here, in one thread."""
    from threadpoolctl import threadpool_limits

    from rwalk_drake.common.runtime import one_blas_thread

    with threadpool_limits(limits=2, user_api="blas"):
        assert _blas_threads() == {2}
        with one_blas_thread():
            assert _blas_threads() == {1}
        assert _blas_threads() == {2}
        first, second = one_blas_thread(), one_blas_thread()
        first.__enter__()
        second.__enter__()
        first.__exit__(None, None, None)
        assert _blas_threads() == {1}
        second.__exit__(None, None, None)
        assert _blas_threads() == {2}
