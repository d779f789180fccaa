"""Times the README's two commands (after their install) and prints one JSON object.

The commands are read from README.md as ``.ci/run`` reads the test command:
the line two lines after ``<!-- main-command -->`` and ``<!-- test-command -->``,
without its ``python -m pip install ... &&`` part (the install is not timed).
The main command, ``rwalk tune`` on its defaults, runs in a temporary folder
(its output, out/tune/, goes there); the test command runs from the
repository's root. ``plant_step_ms``, one 0.002 s SAP step of the simulated
plant standing (``benchmarks/plant_step.py``), is measured in the same run
before and after the commands (mean of the two medians); ``in_plant_steps`` is
a command's wall time over it, a figure that scales to another machine.

``--tune-args`` and ``--pytest-args`` change the commands (e.g. the smallest
check: ``--tune-args '--calls 2 --duration 0.2' --pytest-args '-q tests/common'``);
the JSON's ``command`` fields say what ran.
"""

import argparse
import json
import os
import pathlib
import platform
import shlex
import subprocess
import sys
import tempfile
import time

from plant_step import plant_step_seconds

REPOSITORY = pathlib.Path(__file__).resolve().parents[1]
MARKERS = {"main": "<!-- main-command -->", "test": "<!-- test-command -->"}


def readme_command(readme: pathlib.Path, marker: str) -> str:
    """The README's command after ``marker``, without the install before its ``&&``."""
    lines = readme.read_text().splitlines()
    if marker not in lines:
        raise SystemExit(f"error: {readme} has no line {marker}")
    index = lines.index(marker) + 2
    if index >= len(lines):
        raise SystemExit(f"error: {readme} has no command two lines after {marker}")
    return lines[index].split("&&")[-1].strip()


def timed(command: str, cwd: pathlib.Path) -> dict:
    """Runs ``command`` (with this Python's environment) in ``cwd``; its wall time, s."""
    bin_dir = str(pathlib.Path(sys.executable).parent)
    env = {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", "")}
    start = time.perf_counter()
    done = subprocess.run(
        shlex.split(command), cwd=cwd, env=env, capture_output=True, text=True, check=False
    )
    wall_s = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"error: `{command}` failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return {"command": command, "wall_s": wall_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tune-args", default="", help="appended to the main command")
    parser.add_argument(
        "--pytest-args", default=None, help="replace the test command's pytest arguments"
    )
    args = parser.parse_args()
    readme = REPOSITORY / "README.md"
    tune = f"{readme_command(readme, MARKERS['main'])} {args.tune_args}".strip()
    tests = readme_command(readme, MARKERS["test"])
    if args.pytest_args is not None:
        tests = f"python -m pytest {args.pytest_args}"
    before = plant_step_seconds()
    with tempfile.TemporaryDirectory(prefix="rwalk-commands-") as folder:
        commands = [timed(tune, pathlib.Path(folder))]
        result = json.loads((pathlib.Path(folder) / "out" / "tune" / "result.json").read_text())
    commands.append(timed(tests, REPOSITORY))
    plant_step_s = 0.5 * (before + plant_step_seconds())
    for c in commands:
        c["in_plant_steps"] = c["wall_s"] / plant_step_s
    print(
        json.dumps(
            {
                "commands": commands,
                "tune_best_cost": result["best_cost"],
                "tune_best_weights": result["best_weights"],
                "plant_step_ms": 1e3 * plant_step_s,
                "machine": {
                    "cpu_count": os.cpu_count(),
                    "platform": platform.platform(),
                    "python": platform.python_version(),
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
