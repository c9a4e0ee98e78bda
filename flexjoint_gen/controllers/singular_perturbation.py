"""Spong's composite (singular-perturbation) adaptive controller, switching-free.

The slow rigid adaptive law on the reduced model q_m ~ q plus fast damping of the deflection
rate, with eq 34's desired deflection fed forward; gains scheduled on the estimate K^ through
the spring mode w_f, from the dimensionless rules below (docs/method.md, "Switching-free
controllers").  Its law: laws/switching_free.py, `singular_perturbation_step`.
"""

from __future__ import annotations

from functools import partial

from . import switching_free
from .registry import ControllerSpec, Fields, register

RULES = {  # key: (default, may be zero, meaning)
    "bandwidth_max": (10.0, False, "slow (rigid) loop bandwidth w_s <= this [rad/s]"),
    "bandwidth_Ts": (0.1, False, "w_s <= this / Ts"),
    "spring_ratio": (3.0, False, "w_s <= w_f / this (w_f: the spring mode from K^)"),
    "damping_ratio": (0.7, False, "fast damping k_f = 2 (this) D_m w_f ..."),
    "damping_Ts": (0.5, False, "... capped at (this) D_m / Ts ..."),
    "alias_ratio": (3.0, False, "... times 1 / (1 + (w_f Ts / this)^4): less damping near or above pi / Ts"),
    "adaptation": (0.1, True, "tracking adaptation: Lambda = (this) P_scale^2 / tau_ref"),
    "composite": (30.0, True, "prediction-error adaptation gain of P^ (Ts composite well below 2)"),
    "stiffness_adaptation": (2.0, True, "prediction-error adaptation gain of K^"),
    **switching_free.SHARED_RULES,
}
PREFIX = "sp"


def state_fields(n: int, r: int) -> Fields:
    """The estimates P^ and one K^ (both sides of the spring), then the identification filters."""
    return (("P_hat", r), ("K_hat", n)) + switching_free.filter_fields(n, r)


setting_fields = partial(switching_free.rule_settings, PREFIX, RULES)


SPEC = register(ControllerSpec(
    name="singular_perturbation", law="flexjoint_gen.laws.switching_free:singular_perturbation_step",
    state_fields=state_fields, setting_fields=setting_fields, adapts=True, rules=RULES, prefix=PREFIX,
    panels=("estimates",), hint=switching_free.hint("singular_perturbation", "backstepping"),
    summary="switching-free composite law (Spong), gains from dimensionless rules"))
