"""The scripts of ``examples/``, imported as modules for their tests."""

import importlib.util
from types import ModuleType

from tests.support.paths import ROOT


def load_example(name: str) -> ModuleType:
    """``examples/<name>.py`` as a fresh module named ``<name>_under_test``."""
    path = ROOT / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"{name}_under_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
