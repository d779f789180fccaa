"""Strict JSON for result files: no NaN or infinity, no numpy scalars."""

import math

import numpy as np


def json_safe(value):
    """``value`` with every non-finite float replaced by None and numpy scalars
    by Python ones, recursively through dicts, lists and tuples."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_json(path, data) -> None:
    """Writes ``json_safe(data)`` as strict, indented JSON to ``path`` atomically.

    The text goes to ``path`` + ``.tmp`` first, which is then renamed over
    ``path``: a reader (or a kill) never sees half a file.
    """
    import json
    import os
    from pathlib import Path

    path = Path(path)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")
    os.replace(temporary, path)
