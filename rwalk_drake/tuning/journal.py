"""The run journal: the files of a tuning run's output folder, read and written safely.

- ``run.json``: the run's configuration and its fingerprint (the settings that
  decide the history); a folder holding another run is never mixed with this one.
- ``evaluations.jsonl``: one JSON line per finished evaluation, appended,
  flushed and fsync'ed as soon as it finishes (in completion order).
- ``result.json``: the summary (written by :mod:`rwalk_drake.tuning.report`).

A folder that a failed run created, and left without evaluations, is removed
again (:func:`run_folder`): a failed start (a bad setting, an unreachable
Dask scheduler) leaves nothing behind. ``run.json`` records a run and is not
read back as settings: a resume after an edit of its ``config`` is refused,
naming the field (``config_sha256`` is the digest of that block as written).

Every file is strict JSON (no NaN or infinity); whole files are written to a
temporary name and renamed, so a kill never leaves half a file.
"""

import contextlib
import dataclasses as dc
import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.json_safe import json_safe, write_json
from rwalk_drake.experiment.evaluation import experiment_fingerprint
from rwalk_drake.experiment.latin_hypercube import LATTICE_VERSION
from rwalk_drake.experiment.scenarios import ExperimentConfig
from rwalk_drake.experiment.yaml_loading import load_typed
from rwalk_drake.tuning.aggregates import aggregate_costs
from rwalk_drake.tuning.config import DEFAULT_ACQ_KAPPA, DEFAULT_KERNEL_NU, TuningConfig
from rwalk_drake.tuning.dispatch import cost_and_fall
from rwalk_drake.tuning.errors import TuningError, TuningWarning

RUN_NAME = "run.json"
LOG_NAME = "evaluations.jsonl"
RESULT_NAME = "result.json"

#: Fingerprint fields a run leaves out when they hold their default (so that the
#: fingerprint of such a run reads as it did before the field existed), with
#: the value their absence stands for when two runs are compared.
ABSENT_MEANS = {
    "aggregate": "mean",
    "initial_design": "random",
    "acq_kappa": DEFAULT_ACQ_KAPPA,
    "kernel_nu": DEFAULT_KERNEL_NU,
}


def run_fingerprint(
    config: TuningConfig, evaluator: str, experiment_sha256: str, periodic_draws: bool = False
) -> dict:
    """The settings that decide the history; a resumed run must match them exactly.

    Args:
        config: the run's settings.
        evaluator: the evaluator's ``module:qualname``.
        experiment_sha256: the fingerprint
            (:func:`rwalk_drake.experiment.evaluation.experiment_fingerprint`) of
            what the run's walks depend on: the walk and the run's scenario
            (:meth:`~rwalk_drake.experiment.scenarios.ExperimentConfig.of_scenario`).
            A run.json written before held the whole experiment's; its
            ``experiment_yaml`` is narrowed the same way when it is checked
            (:func:`earlier_fingerprint`).
        periodic_draws: the scenario draws a whole-turn angle
            (:meth:`~rwalk_drake.experiment.scenarios.ScenarioConfig.has_periodic_draws`);
            only then do the ``ends`` and ``corner`` designs depend on the
            lattice's version, which becomes part of the fingerprint.

    ``calls`` (a resumed run may go further), ``workers`` (the batch sizes are
    in the log), the executor and the confirmation (``confirm_candidates``,
    ``confirm_trials``: it comes after the calls) are not part of it. The
    ``aggregate`` is, with its ``cvar_fraction``, when it is "cvar"; a run of
    the mean leaves both out (:data:`ABSENT_MEANS`), as every run did before
    the aggregate could be chosen. The ``initial_design`` is, unless it is
    "random", the ``acq_kappa``, unless it is 1.96, and the ``kernel_nu``,
    unless it is 2.5 (each left out, as before it could be chosen).
    """
    fingerprint = {
        "evaluator": evaluator,
        "scenario": config.scenario,
        "seed": int(config.seed),
        "duration": None if config.duration is None else float(config.duration),
        "alpha": float(config.alpha),
        "dimensions": [[d.name, float(d.low), float(d.high)] for d in config.dimensions],
        "initial_points": int(config.initial_points),
        "acq_func": config.acq_func,
        "acq_optimizer": config.acq_optimizer,
        "search_space": config.search_space,
        "cost_transform": config.cost_transform,
        "cost_cap": float(config.cost_cap),
        "disturbances": int(config.disturbances),
        "experiment_sha256": experiment_sha256,
    }
    if config.disturbances > 1:
        # Only K >= 2 draws disturbances (a run of one nominal one resumes either way).
        fingerprint["disturbance_draws"] = config.disturbance_draws
        if periodic_draws and config.disturbance_draws in ("ends", "corner"):
            # A run drawn on the earlier lattice (no such key) is not resumed on this one.
            fingerprint["lattice_version"] = LATTICE_VERSION
    if config.initial_design != ABSENT_MEANS["initial_design"]:
        fingerprint["initial_design"] = config.initial_design
    for key in ("acq_kappa", "kernel_nu"):
        if float(getattr(config, key)) != ABSENT_MEANS[key]:
            fingerprint[key] = float(getattr(config, key))
    if config.aggregate != ABSENT_MEANS["aggregate"]:
        fingerprint["aggregate"] = config.aggregate
        fingerprint["cvar_fraction"] = float(config.cvar_fraction)
    return fingerprint


def fingerprint_differences(earlier: dict, fingerprint: dict) -> list[str]:
    """The fields in which an earlier run's fingerprint differs from this one's, as
    ``key=earlier (this run: value)``; a field of :data:`ABSENT_MEANS` missing on
    either side counts as its default."""
    keys = [*fingerprint, *(k for k in ABSENT_MEANS if k in earlier and k not in fingerprint)]
    differences = []
    for key in keys:
        before = earlier.get(key, ABSENT_MEANS.get(key))
        value = fingerprint.get(key, ABSENT_MEANS.get(key))
        if before != value:
            differences.append(f"{key}={before!r} (this run: {value!r})")
    return differences


def read_log(path: Path, names: Sequence[str], repair: bool = True) -> list[dict]:
    """Reads evaluations.jsonl, by default repairing a truncated last line (TuningWarning).

    With ``repair`` (a run about to append to the log), a last line cut short by
    a kill is removed from the file (its point will be evaluated again) and a
    complete last line missing only its newline gets one. Without it (a reader
    beside a run that may be writing), the file is not changed and a last line
    without its newline, finished or not, is left out. Any other unreadable line
    raises TuningError.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.split(b"\n")
    if not repair:
        lines[-1] = b""  # "" after the last newline, or a line still being written
    records: list[dict] = []
    good_bytes = 0
    for index, line in enumerate(lines):
        last = index == len(lines) - 1
        if last and line == b"":
            break
        try:
            record = json.loads(line)
            _check_record(record, names)
        except (ValueError, TuningError) as err:
            if last:
                warnings.warn(
                    f"{path}: the last line is incomplete (the run stopped while writing "
                    "it); it is skipped and its point will be evaluated again.",
                    TuningWarning,
                    stacklevel=2,
                )
                with path.open("r+b") as file:
                    file.truncate(good_bytes)
                break
            raise TuningError(
                f"{path}: line {index + 1} is not an evaluation record ({err}); "
                "repair or remove the line."
            ) from None
        if last:  # complete, but the newline was not written
            with path.open("ab") as file:
                file.write(b"\n")
        good_bytes += len(line) + 1
        records.append(record)
    calls = [record["call"] for record in records]
    if len(set(calls)) != len(calls):
        raise TuningError(f"{path}: a call appears twice; the log is corrupt.")
    return records


def _check_record(record: Any, names: Sequence[str]) -> None:
    if not isinstance(record, dict):
        raise TuningError("not a JSON object")
    required = ["call", "batch", "batch_size", "cost", "fell", *names]
    missing = [key for key in required if key not in record]
    if missing:
        raise TuningError(f"missing keys {missing}")


def append_record(path: Path, record: dict) -> None:
    """Appends one JSON line and forces it to disk before returning."""
    line = json.dumps(json_safe(record), allow_nan=False) + "\n"
    with path.open("a", encoding="utf-8") as file:
        file.write(line)
        file.flush()
        os.fsync(file.fileno())


def check_folder(out: Path, fingerprint: dict, config: TuningConfig, resume: bool) -> None:
    """Checks the folder's earlier run (if any) against this one, before anything runs.

    Raises:
        ConfigError: the folder holds evaluations without a readable run.json,
            another run's (a fingerprint field differs, named), this run's
            without ``resume``, or a run.json whose ``config`` was edited by
            hand (the field named: run.json records a run, it is not read as
            settings).
    """
    log = out / LOG_NAME
    run = out / RUN_NAME
    has_log = log.exists() and log.stat().st_size > 0
    earlier = None
    if run.exists():
        try:
            earlier = json.loads(run.read_text())
            earlier["fingerprint"].items()
        except (ValueError, KeyError, TypeError, AttributeError):
            earlier = None
    if not has_log:
        return
    if earlier is None:
        raise ConfigError(
            f"{out} holds {LOG_NAME} without a readable {RUN_NAME}: it cannot be "
            "matched to this run; choose another --out."
        )
    differences = fingerprint_differences(earlier_fingerprint(earlier), fingerprint)
    if differences:
        raise ConfigError(
            f"{out} holds another run's evaluations ({'; '.join(differences)}); "
            "choose another --out."
        )
    if not resume:
        raise ConfigError(
            f"{out} already holds evaluations of this run; pass --resume to continue "
            "it, or choose another --out."
        )
    _check_unedited(run, earlier, config)


def earlier_fingerprint(earlier: dict) -> dict:
    """An earlier run.json's fingerprint, its ``experiment_sha256`` that of the walk and
    the run's scenario.

    A run.json of a run made when the whole experiment (every scenario) was
    fingerprinted holds that experiment as ``experiment_yaml``: its walk and
    its run's scenario are fingerprinted again here, so that such a run still
    resumes after a scenario it did not walk was added. A YAML that no longer
    loads, or one of the run's scenario alone, leaves the fingerprint as it is.
    """
    fingerprint = dict(earlier["fingerprint"])
    text, scenario = earlier.get("experiment_yaml"), fingerprint.get("scenario")
    if not isinstance(text, str) or not text.strip() or not isinstance(scenario, str):
        return fingerprint
    try:
        experiment = load_typed(
            ExperimentConfig,
            source="run.json's experiment_yaml",
            data=text,
            defaults=ExperimentConfig(scenarios={}),
        )
    except ConfigError:
        return fingerprint
    if len(experiment.scenarios) > 1 and scenario in experiment.scenarios:
        fingerprint["experiment_sha256"] = experiment_fingerprint(experiment.of_scenario(scenario))
    return fingerprint


def _config_block(config: TuningConfig) -> dict:
    """``run.json``'s ``config``: the settings as JSON gives them back."""
    return json.loads(json.dumps(json_safe(dc.asdict(config)), allow_nan=False))


def _digest(block: Any) -> str:
    return hashlib.sha256(json.dumps(block, sort_keys=True).encode()).hexdigest()


def _check_unedited(run: Path, earlier: dict, config: TuningConfig) -> None:
    """ConfigError naming the fields of run.json's ``config`` edited since it was written
    that this run does not share (a run.json without ``config_sha256`` is not checked)."""
    block = earlier.get("config")
    digest = earlier.get("config_sha256")
    if digest is None or not isinstance(block, dict) or _digest(block) == digest:
        return
    now = _config_block(config)
    edited = [
        f"{key}={block.get(key)!r} (this run: {now.get(key)!r})"
        for key in dict.fromkeys([*block, *now])
        if block.get(key) != now.get(key)
    ]
    if edited:
        raise ConfigError(
            f"{run} was edited after the run wrote it: its config has {'; '.join(edited)}. "
            "A resumed run takes its settings from the command line and the tuning config, "
            f"not from {RUN_NAME}: give them there, or undo the edit."
        )


def write_run(
    out: Path, fingerprint: dict, config: TuningConfig, experiment_yaml: str = ""
) -> None:
    """Writes run.json: the fingerprint, the settings (and their digest), the experiment."""
    block = _config_block(config)
    write_json(
        out / RUN_NAME,
        {
            "fingerprint": fingerprint,
            "config": block,
            "config_sha256": _digest(block),
            "calls": int(config.calls),
            "experiment_yaml": experiment_yaml,
        },
    )


def logged_anything(out: Path) -> bool:
    """Whether ``out`` holds at least one byte of evaluations.jsonl."""
    log = out / LOG_NAME
    return log.exists() and log.stat().st_size > 0


@contextlib.contextmanager
def created_folder(
    path: str | os.PathLike, create: Callable[[Path], object] | None = None
) -> Iterator[Path]:
    """``path``, created with its missing parents; on an error those left empty are removed.

    Args:
        path: the folder.
        create: makes it (default: ``mkdir(parents=True, exist_ok=True)``); an
            error it raises removes what it created too.

    A folder that existed before is never removed, nor one that holds anything.
    """
    folder = Path(path)
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        if create is None:
            folder.mkdir(parents=True, exist_ok=True)
        else:
            create(folder)
        yield folder
    except BaseException:
        for created in missing:  # the deepest first
            try:
                created.rmdir()
            except OSError:
                break
        raise


@contextlib.contextmanager
def run_folder(out: Path) -> Iterator[Path]:
    """The tuning's folder: on an error before any evaluation was logged, the run.json
    this run wrote is removed, and the folder too if this run created it."""
    had_run = (out / RUN_NAME).exists()
    with created_folder(out):
        try:
            yield out
        except BaseException:
            if not had_run and not logged_anything(out):
                (out / RUN_NAME).unlink(missing_ok=True)
                (out / LOG_NAME).unlink(missing_ok=True)
            raise


def outcome(result: object, seed: int) -> dict:
    """One disturbance's result, checked: ``seed``, ``cost``, ``fell``, ``fall_reason``,
    ``wall_time_s`` (NaN if the evaluator gave none) and the evaluator's other keys.

    Raises:
        TuningError: the result has no finite ``cost`` or no ``fell``.
    """
    cost, fell = cost_and_fall(result, TuningError)
    entry = {"seed": int(seed), **result}  # type: ignore[dict-item]
    entry.update(cost=cost, fell=fell, fall_reason=str(entry.get("fall_reason", "")))
    entry["wall_time_s"] = float(entry.get("wall_time_s", math.nan))
    return entry


def call_record(
    config: TuningConfig,
    call: int,
    batch: int,
    size: int,
    searched: dict[str, float],
    outcomes: list[dict],
) -> dict:
    """The journal line of one call from its K disturbances' outcomes (in disturbance order).

    Its ``cost`` is the call's score by the run's aggregate
    (:func:`~rwalk_drake.tuning.aggregates.aggregate_costs`): the mean J, or
    with ``aggregate`` "cvar" the CVaR, and then ``cost_mean`` holds the mean
    J too. The K rollouts' own J are in ``disturbances`` (K >= 2; with one
    disturbance the record is its rollout), so either score can be recomputed
    (:func:`~rwalk_drake.tuning.aggregates.record_score`).

    Args:
        config: the run's settings.
        call: the call's number (1-based).
        batch: its batch (0-based).
        size: that batch's size.
        searched: the searched weights of the call, by name.
        outcomes: one :func:`outcome` per disturbance.
    """
    record: dict = {"call": call, "batch": batch, "batch_size": size}
    record.update(searched)
    falls = sum(1 for o in outcomes if o["fell"])
    reasons = list(dict.fromkeys(o["fall_reason"] for o in outcomes if o["fall_reason"]))
    costs = [o["cost"] for o in outcomes]
    record["alpha"] = float(config.alpha)
    record["cost"] = aggregate_costs(costs, config.aggregate, config.cvar_fraction)
    if config.aggregate != "mean":
        record["cost_mean"] = aggregate_costs(costs, "mean", config.cvar_fraction)
    record.update(
        {
            "fell": falls > 0,
            "falls": falls,
            "fall_reason": "; ".join(reasons),
            "wall_time_s": float(sum(o["wall_time_s"] for o in outcomes)),
        }
    )
    if config.disturbances == 1:
        for key, value in outcomes[0].items():
            if key not in record and key != "seed":
                record[key] = value
    else:
        record["disturbances"] = outcomes
    return record
