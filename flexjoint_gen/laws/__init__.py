"""Stage 3 (laws): the regressor as SX -> every CasADi Function of the generated package.

Takes `LawContext` (the SX regressor Y(q, q', q'_ref, q''_ref) over the base
parameters, from symbolic/) and builds, in SX, every law of the paper as docs/method.md states it:
the plant and D, C, G and the bias C q' + G (rigid.py), eq 34 and both stages' control and
adaptation laws and the known-parameter controller (two_stage.py), and one
sample of each whole sampled controller (controller.py).
"""

from __future__ import annotations

import casadi as ca

from ..controllers import specs
from .context import REFERENCE_INPUTS, LawContext
from .rigid import bias, coriolis, gravity, inertia, plant, regressor
from .two_stage import (
    known_control,
    motor_reference,
    stage1_adaptation,
    stage1_control,
    stage2_adaptation,
    stage2_control,
)

__all__ = ["LawContext", "REFERENCE_INPUTS", "LAWS", "build_functions"]

LAWS = (inertia, coriolis, gravity, bias, regressor, plant, motor_reference, stage1_control, stage1_adaptation,
        stage2_control, stage2_adaptation, known_control)


def build_functions(ctx: LawContext) -> dict[str, ca.Function]:
    """Every Function of the generated package, keyed by its name `<robot>_<quantity>`: the laws above,
    then one `<robot>_<controller>_step` per registered controller (its spec's law builder)."""
    functions = {}
    for law in LAWS:
        f = law(ctx)
        functions[f.name()] = f
    for controller in specs():
        controller.check_layouts(ctx.n, ctx.r)
        f = controller.law_builder()(ctx, controller)
        if f.name() != f"{ctx.name}_{controller.name}_step":
            raise ValueError(f"controller {controller.name}: its law built {f.name()!r}, "
                             f"not {ctx.name}_{controller.name}_step")
        functions[f.name()] = f
    return functions
