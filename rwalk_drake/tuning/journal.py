"""The run journal: the files of a tuning run's output folder, read and written safely.

- ``run.json``: the run's configuration and its fingerprint (the settings that
  decide the history); a folder holding another run is never mixed with this one.
- ``evaluations.jsonl``: one JSON line per finished evaluation, appended,
  flushed and fsync'ed as soon as it finishes (in completion order).
- ``result.json``: the summary (written by :mod:`rwalk_drake.tuning.report`).

Every file is strict JSON (no NaN or infinity); whole files are written to a
temporary name and renamed, so a kill never leaves half a file.
"""

import dataclasses as dc
import json
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.json_safe import json_safe, write_json
from rwalk_drake.experiment.latin_hypercube import LATTICE_VERSION
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.errors import TuningError, TuningWarning

RUN_NAME = "run.json"
LOG_NAME = "evaluations.jsonl"
RESULT_NAME = "result.json"


def run_fingerprint(
    config: TuningConfig, evaluator: str, experiment_sha256: str, periodic_draws: bool = False
) -> dict:
    """The settings that decide the history; a resumed run must match them exactly.

    Args:
        config: the run's settings.
        evaluator: the evaluator's ``module:qualname``.
        experiment_sha256: the fingerprint of the experiment configuration
            (:func:`rwalk_drake.experiment.evaluation.experiment_fingerprint`).
        periodic_draws: the scenario draws a whole-turn angle
            (:meth:`~rwalk_drake.experiment.scenarios.ScenarioConfig.has_periodic_draws`);
            only then do the ``ends`` and ``corner`` designs depend on the
            lattice's version, which becomes part of the fingerprint.

    ``calls`` (a resumed run may go further), ``workers`` (the batch sizes are
    in the log), the executor and the confirmation (``confirm_candidates``,
    ``confirm_trials``: it comes after the calls) are not part of it.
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
    return fingerprint


def read_log(path: Path, names: Sequence[str]) -> list[dict]:
    """Reads evaluations.jsonl, repairing a truncated last line (TuningWarning).

    A last line cut short by a kill is removed from the file (its point will be
    evaluated again); a complete last line missing only its newline gets one.
    Any other unreadable line raises TuningError.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.split(b"\n")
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


def prepare_folder(
    out: Path, fingerprint: dict, config: TuningConfig, resume: bool, experiment_yaml: str = ""
) -> None:
    """Checks the folder's earlier run (if any) against this one; writes run.json."""
    log = out / LOG_NAME
    run = out / RUN_NAME
    has_log = log.exists() and log.stat().st_size > 0
    earlier = None
    if run.exists():
        try:
            earlier = json.loads(run.read_text())["fingerprint"]
        except (ValueError, KeyError, TypeError):
            earlier = None
    if has_log:
        if earlier is None:
            raise ConfigError(
                f"{out} holds {LOG_NAME} without a readable {RUN_NAME}: it cannot be "
                "matched to this run; choose another --out."
            )
        differences = [
            f"{key}={earlier.get(key)!r} (this run: {value!r})"
            for key, value in fingerprint.items()
            if earlier.get(key) != value
        ]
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
    write_json(
        run,
        {
            "fingerprint": fingerprint,
            "config": dc.asdict(config),
            "calls": int(config.calls),
            "experiment_yaml": experiment_yaml,
        },
    )
