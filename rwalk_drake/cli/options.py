"""Options shared by the ``rwalk`` sub-commands, and what they turn into.

* Numbers: argparse types built on :mod:`rwalk_drake.common.checks`.
* The experiment, layered as in Drake's ``examples/hardware_sim``: the
  packaged defaults, then ``--config FILE.yaml``, then each ``--set YAML`` in
  order (:func:`experiment_from_args`).
* The weights: ``--beta``, ``--gamma`` (sugar) and ``--weight NAME=VALUE``
  (any of the pattern generator's tunable weights), the same on ``walk``,
  ``tune`` and ``validate`` (:func:`weights_from_args`).
* ``--scenario NAME``: any scenario of the experiment, the packaged ones or a
  new entry of the ``--config`` file, so it is checked after loading.
* The output folder, checked writable before anything runs
  (:func:`writable_folder`), and removed again if the command fails and
  leaves it empty (:func:`output_folder`): a folder that existed before is
  never removed.
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from rwalk_drake.common import checks
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.scenarios import (
    SCENARIOS,
    ExperimentConfig,
    load_experiment,
    packaged_scenarios,
)
from rwalk_drake.tuning.journal import created_folder

#: Name of the merged experiment configuration a command writes into its
#: output folder when ``--set`` or weight options changed it (its workers read it).
EXPERIMENT_NAME = "experiment.yaml"


def _argument_type(check: Callable[[str, float], float], parse: type = float):
    def convert(text: str) -> float:
        try:
            value = parse(text)
        except ValueError:
            kind = "an integer" if parse is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {kind}, got '{text}'") from None
        try:
            return check("value", value)
        except ConfigError as err:  # "value must be <wanted>; got <value>."
            wanted = str(err).removeprefix("value must be ").rsplit("; got", 1)[0]
            raise argparse.ArgumentTypeError(f"expected {wanted}, got '{text}'") from None

    convert.__name__ = check.__name__
    return convert


positive_float = _argument_type(checks.positive)
non_negative_float = _argument_type(checks.non_negative)
finite_float = _argument_type(checks.finite)
non_negative_int = _argument_type(lambda name, v: checks.integer_at_least(name, v, 0), int)
positive_int = _argument_type(lambda name, v: checks.integer_at_least(name, v, 1), int)


def _weight_assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got '{text}'")
    return name.strip(), finite_float(value)


#: Exit status of bad input (a usage error), before any simulation starts.
EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr, ``PROG: error: ...``
    (exit status :data:`EXIT_BAD_INPUT`): ``rwalk`` and the example scripts."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def add_experiment_options(parser: argparse.ArgumentParser) -> None:
    """``--config FILE.yaml`` and ``--set YAML`` (repeatable)."""
    parser.add_argument(
        "--config",
        default=None,
        metavar="FILE.yaml",
        help="experiment configuration (walk: ..., scenarios: ...) over the defaults",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="YAML",
        help="YAML layered over --config, e.g. 'walk: {duration: 3}' (repeatable, in order)",
    )


def add_scenario_option(parser: argparse.ArgumentParser, default: str | None) -> None:
    """``--scenario NAME``: checked against the loaded experiment's scenarios."""
    cases = packaged_scenarios()
    listing = "; ".join(f"{name}: {cases[name].description}" for name in SCENARIOS)
    listing = listing.replace("%", "%%")  # argparse formats help texts with %.
    parser.add_argument(
        "--scenario",
        default=default,
        metavar="NAME",
        help=f"disturbance scenario (default: {default or 'none'}). Packaged: {listing}. "
        "A --config file may add more under scenarios:",
    )


def add_weight_options(parser: argparse.ArgumentParser, what: str) -> None:
    """``--beta``, ``--gamma`` and ``--weight NAME=VALUE`` (repeatable).

    Args:
        parser: The sub-command's parser.
        what: What the weights are for, in the help (e.g. "the weights walked with").
    """
    parser.add_argument(
        "--beta", type=non_negative_float, default=None, help=f"ZMP weight ({what})"
    )
    parser.add_argument(
        "--gamma", type=non_negative_float, default=None, help=f"RCoF weight ({what})"
    )
    parser.add_argument(
        "--weight",
        type=_weight_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"any weight of {', '.join(WEIGHTS.names)}, e.g. beta_x=400 (repeatable)",
    )


def weights_from_args(args: argparse.Namespace) -> dict[str, float]:
    """The weights given by ``--beta``, ``--gamma`` then ``--weight``, checked.

    Raises:
        ConfigError: An unknown weight name (the valid ones listed), a value out
            of its range, or one weight given twice with different values.
    """
    given: list[tuple[str, float]] = []
    if args.beta is not None:
        given.append(("beta", args.beta))
    if args.gamma is not None:
        given.append(("gamma", args.gamma))
    given.extend(args.weight)
    weights: dict[str, float] = {}
    for name, value in given:
        checks.one_of("weight", name, WEIGHTS.names)
        WEIGHTS.check(name, value)
        if name in weights and weights[name] != value:
            raise ConfigError(f"weight {name} given twice: {weights[name]:g} and {value:g}")
        weights[name] = float(value)
    return weights


def experiment_from_args(
    args: argparse.Namespace, weights: dict[str, float] | None = None
) -> ExperimentConfig:
    """The experiment of ``--config`` and ``--set``, with ``weights`` set on its
    pattern generator, validated (once, with the weights)."""
    return load_experiment(args.config, args.overrides, weights=weights)


def writable_folder(path: str | Path) -> Path:
    """``path``, created if needed and checked writable (before any simulation).

    Raises:
        ConfigError: The folder cannot be created or written.
    """
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".rwalk-write-check-"):
            pass
    except OSError as err:
        reason = err.strerror or str(err)
        raise ConfigError(f"output folder '{folder}' cannot be written: {reason}") from None
    return folder


@contextlib.contextmanager
def output_folder(path: str | Path) -> Iterator[Path]:
    """The command's output folder (:func:`writable_folder`); if the command fails, the
    folders it created here and left empty are removed (one that existed is kept)."""
    with created_folder(path, create=writable_folder) as folder:
        yield folder


def write_experiment(experiment: ExperimentConfig, folder: Path, *, replace: bool = True) -> Path:
    """Writes the experiment's YAML to ``folder/experiment.yaml``; returns the path.

    Args:
        experiment: The configuration to write.
        folder: The output folder.
        replace: Whether a different ``experiment.yaml`` already there may be
            replaced; if not, that is a :class:`ConfigError` (it belongs to
            another run whose results are in the folder).
    """
    from pydrake.common.yaml import yaml_dump_typed

    path = folder / EXPERIMENT_NAME
    text = yaml_dump_typed(experiment)
    if path.exists() and not replace and path.read_text() != text:
        raise ConfigError(
            f"{path} holds another run's experiment configuration; choose another --out"
        )
    path.write_text(text)
    return path
