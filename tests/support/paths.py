"""Where the repository and its tests are, for tests that start other processes."""

from pathlib import Path

#: The repository's root folder (the one holding ``pyproject.toml``).
ROOT = Path(__file__).resolve().parents[2]
#: The ``tests/`` folder.
TESTS = ROOT / "tests"
#: ``PYTHONPATH`` entries that let a child process import ``tests.support``.
CHILD_PYTHONPATH = str(ROOT)
