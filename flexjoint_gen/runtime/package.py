"""Import a generated controller package from its directory (or accept an imported module)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

from ..description.friction import COULOMB_PARAMETER


def load_package(package: str | Path | ModuleType) -> ModuleType:
    """`generated/<name>` (a directory) or an already imported generated module."""
    if isinstance(package, ModuleType):
        return package
    path = Path(package)
    init = path / "__init__.py"
    if not init.is_file():
        raise FileNotFoundError(f"{path} is not a generated package (no __init__.py); run flexjoint-gen generate")
    module_name = f"flexjoint_generated_{path.name}"
    module = sys.modules.get(module_name)
    stamp = (path / "functions.py").stat().st_mtime_ns if (path / "functions.py").exists() else None
    if module is not None and Path(module.__file__).resolve() == init.resolve() and \
            getattr(module, "_flexjoint_stamp", None) == stamp:
        return module
    for stale in [name for name in sys.modules if name.startswith(module_name + ".")]:
        del sys.modules[stale]  # else `from .controller import ...` would bind another package's (same name) module
    spec = importlib.util.spec_from_file_location(module_name, init, submodule_search_locations=[str(path)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    module._flexjoint_stamp = stamp
    return module


def coulomb_entries(pkg) -> np.ndarray:
    """Which base parameters are Coulomb friction levels (FC1..FCn; none when the description has none)."""
    return np.array([name.startswith(COULOMB_PARAMETER) for name in pkg.BASE_PARAMETER_NAMES], dtype=bool)
