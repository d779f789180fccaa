"""Start a tuning in a child process and SIGKILL it once a condition holds.

The kill tests of the tuning loop and of the executors share this: the child
runs :func:`rwalk_drake.tuning.tuner.tune` with one of the fake evaluators of
:mod:`tests.support.tuning_evaluators`, so no walk is simulated.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import pytest

from tests.support.paths import ROOT

_SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[1])
import tests.support.tuning_evaluators as evaluators
from rwalk_drake.tuning.tuner import TuningConfig, tune
tune(TuningConfig(**json.loads(sys.argv[4])), sys.argv[2], getattr(evaluators, sys.argv[3]),
     progress=None, plots=False)
"""


def start_tuning(
    out: Path, evaluator: str, config: Mapping[str, object], env: Mapping[str, str] | None = None
) -> subprocess.Popen:
    """Starts ``tune(TuningConfig(**config), out, tuning_evaluators.<evaluator>)`` in a child."""
    import json

    return subprocess.Popen(
        [sys.executable, "-c", _SCRIPT, str(ROOT), str(out), evaluator, json.dumps(dict(config))],
        env={**os.environ, **(env or {})},
    )


def kill_when(
    proc: subprocess.Popen, ready: Callable[[], bool], seconds: float, waiting_for: str
) -> None:
    """SIGKILLs ``proc`` once ``ready()`` holds; fails the test if it ends first or times out.

    ``seconds`` guards against a hung child, it is not a speed test: on a loaded
    machine the child's imports alone can take a minute.
    """
    deadline = time.monotonic() + seconds
    try:
        while not ready():
            if proc.poll() is not None:
                pytest.fail(f"the tuning process ended early with status {proc.returncode}")
            if time.monotonic() > deadline:
                pytest.fail(f"{waiting_for} did not happen within {seconds:.0f} s")
            time.sleep(0.01)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
