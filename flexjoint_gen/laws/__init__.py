"""Stage 3 (laws): the regressor as SX -> every CasADi Function of the generated package.

Takes `LawContext` (the SX regressor Y(q, q', q'_ref, q''_ref) over the base
parameters, from symbolic/) and builds, in SX, every law of ERRATA.md:
the plant and D, C, G and the bias C q' + G (rigid.py), eq 34 and both stages' control and
adaptation laws and the known-parameter controller (two_stage.py), and one
sample of each whole sampled controller (controller.py).
"""

from __future__ import annotations

import casadi as ca

from .context import REFERENCE_INPUTS, LawContext
from .controller import CONTROLLERS, STEPS, SWITCHING_RULES, setting_fields, state_fields
from .rigid import bias, coriolis, gravity, inertia, plant, regressor
from .two_stage import (
    known_control,
    motor_reference,
    stage1_adaptation,
    stage1_control,
    stage2_adaptation,
    stage2_control,
)

__all__ = ["LawContext", "REFERENCE_INPUTS", "LAWS", "build_functions", "CONTROLLERS", "SWITCHING_RULES",
           "state_fields", "setting_fields"]

LAWS = (inertia, coriolis, gravity, bias, regressor, plant, motor_reference, stage1_control, stage1_adaptation,
        stage2_control, stage2_adaptation, known_control, *STEPS)


def build_functions(ctx: LawContext) -> dict[str, ca.Function]:
    """Every Function of the generated package, keyed by its name `<robot>_<quantity>`."""
    functions = {}
    for law in LAWS:
        f = law(ctx)
        functions[f.name()] = f
    return functions
