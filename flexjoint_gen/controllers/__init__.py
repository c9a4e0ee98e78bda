"""The controllers: one module each, registered in one table; the `[controller]` table's schema.

    registry.py   ControllerSpec, register, names, spec, default_controller (the table)
    adaptive.py, known.py, pd_gravity.py, singular_perturbation.py, backstepping.py (one spec each;
                  two_stage.py and switching_free.py hold the layouts two or three of them share)
    schema.py     controller_config(arm, table): the validated ControllerConfig
    config.py     ControllerConfig, and its packing into theta and z by field name
    rules.py      the controllers' own subtables [controller.<name>] (dimensionless rules)
    scaled.py     ArmData, the robot-scaled defaults and the modal analysis they rest on

A controller of one's own is a module that registers its spec: import it before generating, or
name it in the environment, FLEXJOINT_GEN_CONTROLLERS="my_module[,other]" (imported here, so the
CLI, a sweep's worker processes and any subprocess know it too).

A leaf: it imports nothing of flexjoint_gen but errors, so the generator and the runtime
both use it; the laws themselves (SX) are laws/'s, named by each spec as "module:function".
"""

from __future__ import annotations

import importlib
import os

from .config import K_FLOOR_FRACTION, SWITCHING_RULES, ControllerConfig, Gains, known_entries, torque_limits
from .registry import (
    CALIBRATION_CONTROLLER,
    DEFAULT,
    PAPER,
    PLUGINS,
    ControllerSpec,
    default_controller,
    names,
    register,
    registry_digest,
    spec,
    specs,
    unregister,
)
from .rules import zero_allowed
from .scaled import ArmData, default_gains, default_sampling_time, fastest_mode, gravity_scale, torque_scale
from .schema import (
    GAIN_DEFAULTS,
    SAFEGUARD_DEFAULTS,
    SAFEGUARD_SETS,
    controller_config,
    freeze_known,
    safeguard_set,
    with_initial_estimates,
)

SHIPPED = ("adaptive", "known", "pd_gravity", "singular_perturbation", "backstepping")
for _module in SHIPPED:  # registered in this order: model.json's and the C enum's order
    importlib.import_module(f"{__name__}.{_module}")
for _module in filter(None, (m.strip() for m in os.environ.get(PLUGINS, "").split(","))):
    importlib.import_module(_module)  # a controller registered from outside flexjoint_gen

__all__ = ["CALIBRATION_CONTROLLER", "DEFAULT", "PAPER", "PLUGINS", "ControllerSpec", "default_controller", "names",
           "register", "registry_digest", "spec", "specs", "unregister", "ArmData", "ControllerConfig", "Gains",
           "K_FLOOR_FRACTION", "SWITCHING_RULES", "GAIN_DEFAULTS", "SAFEGUARD_DEFAULTS", "SAFEGUARD_SETS",
           "controller_config", "default_gains", "default_sampling_time", "fastest_mode", "freeze_known",
           "gravity_scale", "known_entries", "safeguard_set", "torque_limits", "torque_scale",
           "with_initial_estimates", "zero_allowed"]
