"""Every function in rwalk_drake/ fits on a screen: at most 80 lines, def to last line."""

from __future__ import annotations

import ast
import pathlib
from collections.abc import Iterator

#: Longest function allowed, in lines (docstring included).
MAX_LINES = 80

#: Functions allowed to be longer, each with the reason. Keep it short.
ALLOWED: dict[str, str] = {}

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "rwalk_drake"


def function_lengths(root: pathlib.Path) -> dict[str, int]:
    """``"module/path.py:Qualified.name" -> lines`` of every function under ``root``."""
    lengths: dict[str, int] = {}
    for path in sorted(root.rglob("*.py")):
        module = path.relative_to(root).as_posix()
        tree = ast.parse(path.read_text(), filename=str(path))
        for name, lines in _functions(tree, ""):
            lengths[f"{module}:{name}"] = lines
    return lengths


def _functions(node: ast.AST, prefix: str) -> Iterator[tuple[str, int]]:
    """``(qualified name, lines)`` of the functions in ``node``, nested ones too."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
            name = f"{prefix}{child.name}"
            yield name, child.end_lineno - child.lineno + 1
            yield from _functions(child, f"{name}.")
        elif isinstance(child, ast.ClassDef):
            yield from _functions(child, f"{prefix}{child.name}.")
        else:
            yield from _functions(child, prefix)


def test_the_scan_sees_the_package() -> None:
    lengths = function_lengths(PACKAGE)
    assert "sim/rollout.py:run_rollout" in lengths
    assert "planning/walking_qp.py:WalkingQp.build" in lengths


def test_no_function_is_longer_than_a_screen() -> None:
    lengths = function_lengths(PACKAGE)
    too_long = {
        name: lines for name, lines in lengths.items() if lines > MAX_LINES and name not in ALLOWED
    }
    listing = "\n".join(f"  {name}: {lines} lines" for name, lines in sorted(too_long.items()))
    assert not too_long, f"functions over {MAX_LINES} lines (split them):\n{listing}"


def test_the_allow_list_names_only_long_functions() -> None:
    lengths = function_lengths(PACKAGE)
    stale = [name for name in ALLOWED if lengths.get(name, 0) <= MAX_LINES]
    assert not stale, f"allow-list entries that are not (or no longer) over {MAX_LINES}: {stale}"
