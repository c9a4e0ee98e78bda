"""Controller settings of a simulation, resolved for a generated package.

The schema and the rules are the controllers' (`controllers/schema.py`);
this module only reads the numbers they need from the package's contract:
its dimensions, nominal values, `[controller]` table (model.json), D(0) and its gravity scale.
"""

from __future__ import annotations

import numpy as np

from ..controllers import ArmData, ControllerConfig, gravity_scale
from ..controllers import controller_config as resolve_table
from .engine import package_identity

_ARMS: dict[tuple, ArmData] = {}  # package_identity -> its ArmData
_DEFAULTS: dict[tuple, ControllerConfig] = {}  # package_identity -> the description's own settings


def arm_data(pkg) -> ArmData:
    """The numbers the controller defaults depend on, read off a generated package (once per package
    state: D(0) and the gravity scale cost 25 gravity evaluations, and a sweep resolves a table per sample)."""
    key = package_identity(pkg)
    if key not in _ARMS:
        _ARMS[key] = _read_arm_data(pkg)
    return _ARMS[key]


def _read_arm_data(pkg) -> ArmData:
    n = pkg.N_JOINTS
    fns, p = pkg.functions(), np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float)
    inertia = np.array(fns[f"{pkg.NAME}_inertia"](q=np.zeros(n), P=p)["D"])
    gravity = gravity_scale(lambda q: fns[f"{pkg.NAME}_gravity"](q=q, P=p)["G"], n)
    return ArmData(name=pkg.NAME, n=n, base_names=tuple(pkg.BASE_PARAMETER_NAMES), base_values=p,
                   stiffness=np.asarray(pkg.STIFFNESS, dtype=float),
                   motor_inertia=np.asarray(pkg.MOTOR_INERTIA, dtype=float), inertia_at_zero=inertia,
                   gravity_scale=gravity)


def controller_config(pkg, table: dict | None = None, source: str = "controller") -> ControllerConfig:
    """Validated settings for a package from a `[controller]`-style table (default: the description's, resolved
    once per package state: a short run would spend more time resolving them than simulating)."""
    if table is not None:
        return resolve_table(arm_data(pkg), table, source)
    key = (package_identity(pkg), source)
    if key not in _DEFAULTS:
        _DEFAULTS[key] = resolve_table(arm_data(pkg), pkg.MODEL["controller"]["table"], source)
    return _DEFAULTS[key]
