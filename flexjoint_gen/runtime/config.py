"""Controller settings of a simulation, resolved for a generated package.

The schema and the rules are the description's (`description/controller_table.py`);
this module only reads the numbers they need from the package's contract:
its dimensions, nominal values, `[controller]` table (model.json) and D(0).
"""

from __future__ import annotations

import numpy as np

from ..description.controller_table import ArmData, ControllerConfig, gravity_scale
from ..description.controller_table import controller_config as resolve_table


def arm_data(pkg) -> ArmData:
    """The numbers the controller defaults depend on, read off a generated package."""
    n = pkg.N_JOINTS
    fns, p = pkg.functions(), np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float)
    inertia = np.array(fns[f"{pkg.NAME}_inertia"](q=np.zeros(n), P=p)["D"])
    gravity = gravity_scale(lambda q: fns[f"{pkg.NAME}_gravity"](q=q, P=p)["G"], n)
    return ArmData(pkg.NAME, n, tuple(pkg.BASE_PARAMETER_NAMES), p, np.asarray(pkg.STIFFNESS, dtype=float),
                   np.asarray(pkg.MOTOR_INERTIA, dtype=float), inertia, gravity)


def controller_config(pkg, table: dict | None = None, source: str = "controller") -> ControllerConfig:
    """Validated settings for a package from a `[controller]`-style table (default: the description's)."""
    return resolve_table(arm_data(pkg), pkg.MODEL["controller"]["table"] if table is None else table, source)
