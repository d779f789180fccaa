"""Executors: inline, local processes (spawn) and a Dask cluster give the same tuning history."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import os
import time

import pytest
import tuning_objectives as objectives
from distributed import Client, LocalCluster

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning.executors import DaskExecutor, InlineExecutor, make_executor
from rwalk_drake.tuning.tuner import TuningConfig, tune

CONFIG = TuningConfig(calls=6, workers=2, seed=5, acq_func="EI", acq_optimizer="sampling")


def history_of(result):
    return [(r["call"], r["beta"], r["gamma"], r["cost"], r["fell"]) for r in result.history]


def test_inline_executor_delivers_results_and_errors():
    executor = InlineExecutor()
    assert executor.submit(pow, 2, 10).result() == 1024
    failed = executor.submit(objectives.failing, {"beta": 0.0}, "none", 1.0, 0, None)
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


def test_unreachable_scheduler_is_a_config_error_within_seconds():
    start = time.perf_counter()
    with pytest.raises(
        ConfigError, match=r"cannot reach the Dask scheduler at 'tcp://127\.0\.0\.1:1'"
    ):
        DaskExecutor("tcp://127.0.0.1:1", timeout=1.0)
    assert time.perf_counter() - start < 5.0


def test_processes_and_a_dask_cluster_give_the_inline_history(tmp_path):
    inline = tune(
        CONFIG,
        tmp_path / "inline",
        objectives.bowl,
        executor=InlineExecutor(),
        plots=False,
        progress=None,
    )

    pool = make_executor("local", 2)
    assert isinstance(pool, cf.ProcessPoolExecutor)
    with pool:
        pids = {
            pool.submit(
                objectives.pid_objective, {"beta": 1.0, "gamma": 1.0}, "none", 1.0, 0, None
            ).result()["pid"]
            for _ in range(2)
        }
        assert os.getpid() not in pids
        local = tune(
            CONFIG, tmp_path / "local", objectives.bowl, executor=pool, plots=False, progress=None
        )
    assert history_of(local) == history_of(inline)

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
    ):
        config = dataclasses.replace(CONFIG, executor="dask", scheduler=cluster.scheduler_address)
        on_dask = tune(config, tmp_path / "dask", objectives.bowl, plots=False, progress=None)
        with Client(cluster.scheduler_address) as client:
            assert len(client.scheduler_info()["workers"]) == 2
    assert history_of(on_dask) == history_of(inline)
