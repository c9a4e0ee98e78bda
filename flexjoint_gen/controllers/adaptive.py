"""The paper's two-stage adaptive controller (eqs 33-41): the default controller.

Stage 1 (eq 36, with the adaptation of eq 38) while ||s_m||^2 > eps (eq 33), stage 2 (eq 40,
eq 41) below; the `[controller] switching` rule chooses between the paper's literal switch,
hysteresis and a blend.  Its law: laws/controller.py, `adaptive_step`.
"""

from __future__ import annotations

from . import two_stage
from .registry import ControllerSpec, register

SPEC = register(ControllerSpec(
    name="adaptive", law="flexjoint_gen.laws.controller:adaptive_step",
    state_fields=two_stage.state_fields, setting_fields=two_stage.setting_fields,
    adapts=True, stages=True, switching="table", panels=("estimates",),
    hint=two_stage.HINT + ', switching = "hysteresis"',
    summary="the paper's two-stage adaptive law (eqs 33-41), P and K estimated"))
