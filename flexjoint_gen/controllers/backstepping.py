"""Adaptive backstepping with a command filter (dynamic surface control), switching-free.

q_m* = q + Kinv^ o (Ybar P^ + k s), Kinv^ estimating K^-1 (linear in the unknowns, Lozano and
Brogliato 1992), the deflection through a second-order command filter (so no q'' or q''' is
needed), the motor loop on q_m - q - d_c; gains from the dimensionless rules below
(docs/method.md, "Switching-free controllers").  Its law: laws/switching_free.py, `backstepping_step`.
"""

from __future__ import annotations

from functools import partial

from . import switching_free
from .registry import ControllerSpec, Fields, register

RULES = {  # key: (default, may be zero, meaning)
    "bandwidth_max": (10.0, False, "link loop bandwidth w_1 <= this [rad/s]"),
    "bandwidth_ratio": (1.5, False, "w_1 = min(bandwidth_max, (this) sqrt(K^(0) / D0))"),
    "motor_bandwidth": (10.0, False, "k_v2 of the motor error z [rad/s]"),
    "motor_damping_Ts": (0.3, False, "k_r = (this) D_m / Ts ..."),
    "alias_ratio": (1.5, False, "... times 1 / (1 + (w_f Ts / this)^4), w_f from K^(0): less damping near pi / Ts"),
    "filter_Ts": (0.5, False, "command filter w_c = (this) / Ts"),
    "adaptation": (0.1, True, "tracking adaptation gains Gamma_P, Gamma_Kinv, Gamma_K"),
    "composite": (10.0, True, "prediction-error adaptation gain (Ts composite well below 2)"),
    **switching_free.SHARED_RULES,
}
PREFIX = "bs"


def state_fields(n: int, r: int) -> Fields:
    """P^, Kinv^ (link side), K_m^ (motor side), the command filter (d_c, v_c, started), the filters."""
    return (("P_hat", r), ("Kinv_hat", n), ("Km_hat", n), ("d_c", n), ("v_c", n), ("started", 1)) \
        + switching_free.filter_fields(n, r)


setting_fields = partial(switching_free.rule_settings, PREFIX, RULES)


SPEC = register(ControllerSpec(
    name="backstepping", law="flexjoint_gen.laws.switching_free:backstepping_step",
    state_fields=state_fields, setting_fields=setting_fields, adapts=True, rules=RULES, prefix=PREFIX,
    panels=("estimates",), hint=switching_free.hint("backstepping", "singular_perturbation"),
    summary="switching-free adaptive backstepping with a command filter, gains from dimensionless rules"))
