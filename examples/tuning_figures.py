"""Redraws the figures of finished tuning runs from their logs (no rollout is run).

For each run folder (written by ``rwalk tune --out DIR``), reads DIR/run.json and
DIR/evaluations.jsonl and writes DIR/convergence.png and DIR/surrogate.png; the
surrogate is a Gaussian process fitted afresh to the logged evaluations with the
run's settings, with the lowest J seen (star) and the surrogate rule's
recommendation (diamond; a confirmed run's own surrogate.png marks the
confirmed call instead).

    python examples/tuning_figures.py out/tune
"""

import argparse
import json
import pathlib

import numpy as np

from rwalk_drake.plotting.tuning import plot_convergence, plot_surrogate, tuning_title
from rwalk_drake.tuning.config import TuningConfig, WeightDimension
from rwalk_drake.tuning.journal import read_log
from rwalk_drake.tuning.optimizer import surrogate_mean
from rwalk_drake.tuning.recommendation import recommend


def redraw(folder: pathlib.Path) -> tuple[str, list[pathlib.Path]]:
    """Write ``folder``'s convergence.png and surrogate.png; returns the scenario and paths."""
    settings = json.loads((folder / "run.json").read_text())["config"]
    dimensions = [WeightDimension(**d) for d in settings.pop("dimensions")]
    known = set(TuningConfig.__dataclass_fields__)
    config = TuningConfig(
        dimensions=dimensions, **{k: v for k, v in settings.items() if k in known}
    )
    names = [d.name for d in dimensions]
    records = read_log(folder / "evaluations.jsonl", names)
    costs = [float(r["cost"]) for r in records]
    fell = [bool(r["fell"]) for r in records]
    best = records[int(np.argmin(costs))]
    title = tuning_title(
        config.scenario, config.seed, config.duration, int(settings.get("disturbances", 1))
    )
    convergence = plot_convergence(
        costs, fell, folder / "convergence.png", title, initial_points=config.initial_points
    )
    mean = surrogate_mean(config, records)
    recommended = recommend(config, records, mean)
    surrogate = plot_surrogate(
        mean,
        names=names,
        bounds=[(d.low, d.high) for d in dimensions],
        points=np.array([[float(r[n]) for n in names] for r in records]),
        costs=np.array(costs),
        best=np.array([float(best[n]) for n in names]),
        path=folder / "surrogate.png",
        fell=fell,
        title=title,
        log_axes=config.search_space == "log",
        recommended=np.array([recommended.weights[n] for n in names]),
    )
    return config.scenario, [convergence, surrogate]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("folders", nargs="+", type=pathlib.Path, help="tuning run folders")
    args = parser.parse_args()
    for folder in args.folders:
        for name in ("run.json", "evaluations.jsonl"):
            if not (folder / name).is_file():
                parser.error(f"{folder} has no {name}: not a tuning run folder")
    for folder in args.folders:
        _, paths = redraw(folder)
        for path in paths:
            print(f"wrote {path}")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
