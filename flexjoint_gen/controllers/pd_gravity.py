"""The motor PD baseline with gravity compensation: q_md = q_d + K^-1 G(q_d), tau = G(q_d) + k_p e_m + k_d e_m'.

It knows the true P and K (held in z) and has no stages.  Its law: laws/controller.py, `pd_gravity_step`.
"""

from __future__ import annotations

from . import two_stage
from .registry import ControllerSpec, register

SPEC = register(ControllerSpec(
    name="pd_gravity", law="flexjoint_gen.laws.controller:pd_gravity_step",
    state_fields=two_stage.state_fields, setting_fields=two_stage.setting_fields,
    adapts=False, hint=two_stage.HINT,
    summary="motor PD with gravity compensation (gains pd_kp, pd_kd): the simple baseline"))
