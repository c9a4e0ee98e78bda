"""The two-stage law with the true P and K (eqs 19 and 30): what adaptation is compared with.

z holds the true parameters and never changes them; the switch is the paper's literal one.
Its law: laws/controller.py, `known_step`.
"""

from __future__ import annotations

from . import two_stage
from .registry import ControllerSpec, register

SPEC = register(ControllerSpec(
    name="known", law="flexjoint_gen.laws.controller:known_step",
    state_fields=two_stage.state_fields, setting_fields=two_stage.setting_fields,
    adapts=False, stages=True, switching="literal", hint=two_stage.HINT,
    summary="the two-stage law with the true P and K (eqs 19, 30): the known-parameter baseline"))
