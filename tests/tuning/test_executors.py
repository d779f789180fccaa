"""Executors: inline, local processes (spawn) and a Dask cluster give the same tuning history."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.evaluation import EvaluationRequest, experiment_fingerprint
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.executors import DaskExecutor, InlineExecutor, make_executor
from rwalk_drake.tuning.tuner import TuningConfig, tune
from tests.support.killed_tuning import kill_when, start_tuning
from tests.support.paths import ROOT

CONFIG = TuningConfig(calls=6, workers=2, seed=5, acq_func="EI", acq_optimizer="sampling")


def history_of(result):
    return [(r["call"], r["beta"], r["gamma"], r["cost"], r["fell"]) for r in result.history]


def test_inline_executor_delivers_results_and_errors():
    executor = InlineExecutor()
    assert executor.submit(pow, 2, 10).result() == 1024
    failed = executor.submit(evaluators.failing, EvaluationRequest({"beta": 0.0}))
    assert isinstance(failed.exception(), RuntimeError)
    executor.shutdown()
    with pytest.raises(RuntimeError, match="after shutdown"):
        executor.submit(pow, 2, 3)


@pytest.mark.parametrize(
    ("kind", "workers", "scheduler", "match"),
    [
        ("ray", 1, "", r"Executor 'ray' not known. Valid names are: \['local', 'dask'\]"),
        ("local", 0, "", r"workers must be an integer >= 1; got 0"),
        ("local", 2, "tcp://127.0.0.1:8786", r"only used with --executor dask"),
        ("dask", 1, "", r"needs a scheduler address"),
    ],
)
def test_bad_executor_arguments(kind, workers, scheduler, match):
    with pytest.raises(ConfigError, match=match):
        make_executor(kind, workers, scheduler)


def test_an_address_that_is_not_one_fails_at_once_and_leaves_no_client(tmp_path):
    """No distributed.Client is made for it, so none times out at exit with a traceback."""
    script = (
        "from rwalk_drake.tuning.executors import DaskExecutor\n"
        "try:\n"
        "    DaskExecutor('notanaddress', timeout=30.0)\n"
        "except Exception as err:\n"
        "    print(type(err).__name__, err)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("ConfigError cannot reach the Dask scheduler at 'notanaddress'")
    assert "missing port number" in proc.stdout
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr


def test_unreachable_scheduler_is_a_config_error_naming_the_timeout():
    # The timeout given (1 s) is the one used; the elapsed time is not asserted
    # (a loaded machine can take longer to start and stop the client).
    with pytest.raises(
        ConfigError, match=r"cannot reach the Dask scheduler at 'tcp://127\.0\.0\.1:1' within 1 s"
    ):
        DaskExecutor("tcp://127.0.0.1:1", timeout=1.0)


def test_processes_and_a_dask_cluster_give_the_inline_history(tmp_path):
    inline = tune(
        CONFIG,
        tmp_path / "inline",
        evaluators.bowl,
        executor=InlineExecutor(),
        plots=False,
        progress=None,
    )

    pool = make_executor("local", 2)
    assert isinstance(pool, cf.ProcessPoolExecutor)
    with pool:
        pids = {
            pool.submit(
                evaluators.pid_bowl, EvaluationRequest({"beta": 1.0, "gamma": 1.0})
            ).result()["pid"]
            for _ in range(2)
        }
        assert os.getpid() not in pids
        local = tune(
            CONFIG, tmp_path / "local", evaluators.bowl, executor=pool, plots=False, progress=None
        )
    assert history_of(local) == history_of(inline)

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
    ):
        config = dataclasses.replace(CONFIG, executor="dask", scheduler=cluster.scheduler_address)
        on_dask = tune(config, tmp_path / "dask", evaluators.bowl, plots=False, progress=None)
        with Client(cluster.scheduler_address) as client:
            assert len(client.scheduler_info()["workers"]) == 2
    assert history_of(on_dask) == history_of(inline)


CLUSTER = """
import sys
from distributed import LocalCluster

with LocalCluster(
    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
) as cluster:
    print(cluster.scheduler_address, flush=True)
    sys.stdin.read()
"""


def _read_line(stream, seconds: float) -> str:
    ready, _, _ = select.select([stream], [], [], seconds)
    return stream.readline().strip() if ready else ""


def test_dask_workers_in_another_folder_get_the_loaded_configuration(tmp_path, monkeypatch):
    """A cluster of worker processes started elsewhere: the configuration travels in the request."""
    cluster_dir = tmp_path / "cluster"
    submit_dir = tmp_path / "submit"
    cluster_dir.mkdir()
    submit_dir.mkdir()
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    proc = subprocess.Popen(
        [sys.executable, "-c", CLUSTER],
        cwd=cluster_dir,
        env={**os.environ, "PYTHONPATH": path},
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        address = _read_line(proc.stdout, 120.0)
        assert address.startswith("tcp://"), f"no scheduler address from the cluster: {address!r}"
        monkeypatch.chdir(submit_dir)
        Path("experiment.yaml").write_text(
            "walk: {duration: 3.5}\nscenarios: {friction: {low_friction: 0.2}}\n"
        )
        experiment = load_experiment("experiment.yaml")  # a relative path, only here
        config = dataclasses.replace(  # the scenario whose friction the file sets
            CONFIG, scenario="friction", executor="dask", scheduler=address, scheduler_timeout=60.0
        )
        result = tune(
            config,
            submit_dir / "out",
            evaluators.where_and_what,
            experiment=experiment,
            plots=False,
            progress=None,
        )
    finally:
        proc.stdin.close()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    # The walk and the run's scenario: what its walks depend on.
    fingerprint = experiment_fingerprint(experiment.of_scenario("friction"))
    assert fingerprint != experiment_fingerprint(ExperimentConfig().of_scenario("friction"))
    assert len(result.history) == CONFIG.calls
    for record in result.history:
        assert Path(record["cwd"]).resolve() == cluster_dir.resolve()
        assert record["pid"] != os.getpid()
        assert record["walk_duration"] == 3.5
        assert record["low_friction"] == 0.2
        assert record["experiment_sha256"] == fingerprint
        assert record["quiet_drake"] is True  # the worker process is configured as rwalk's
    run = json.loads((submit_dir / "out" / "run.json").read_text())
    assert run["fingerprint"]["experiment_sha256"] == fingerprint


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie waiting for its reaper counts as dead)."""
    stat = Path(f"/proc/{pid}/stat")
    if Path("/proc/self/stat").exists():
        try:
            state = stat.read_text().rpartition(")")[2].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return False
        return state not in ("Z", "X")
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def test_workers_exit_when_the_tuning_is_killed(tmp_path):
    pids = tmp_path / "pids"
    pids.mkdir()
    proc = start_tuning(
        tmp_path / "out",
        "pid_slow_bowl",
        {"calls": 40, "workers": 2, "duration": 0.5, "acq_func": "EI", "acq_optimizer": "sampling"},
        env={evaluators.PID_FOLDER_VARIABLE: str(pids)},
    )
    kill_when(proc, lambda: len(list(pids.iterdir())) >= 2, 90.0, "the start of two workers")
    workers = [int(p.name) for p in pids.iterdir()]
    assert proc.pid not in workers
    deadline = time.monotonic() + 10.0
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    survivors = [pid for pid in workers if _alive(pid)]
    for pid in survivors:  # do not leave them behind if the test fails
        os.kill(pid, signal.SIGKILL)
    assert not survivors, f"workers {survivors} outlived their killed parent"
