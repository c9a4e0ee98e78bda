"""The layouts the three two-stage controllers share (adaptive, known, pd_gravity): z and theta.

z = [xi, P^, K_l^, K_m^, stage]: the integral of eq 16, the estimates of eqs 38 and 41 and
the stage of the previous sample (the hysteresis rule reads it).  theta: D_m, B_m, the gains
of eqs 7-9, 36 and 40, the adaptation gains Gamma (r + 2n) and Lambda (r), mu's bounds, eps
and eps_hi of the switching rule, Ts, the K^ floor, the torque limit, the rule's index and
the safeguards (docs/method.md, "Safeguards").
"""

from __future__ import annotations

from .registry import Fields


def state_fields(n: int, r: int) -> Fields:
    return (("xi", n), ("P_hat", r), ("Kl_hat", n), ("Km_hat", n), ("stage", 1))


def setting_fields(n: int, r: int) -> Fields:
    return (("Dm", n), ("Bm", n), ("kv1", n), ("kv2", n), ("kd1", n), ("kd2", n), ("kD", n),
            ("Gamma", r + 2 * n), ("Lambda", r), ("mu_min", n), ("mu_max", n), ("pd_kp", n), ("pd_kd", n),
            ("eps", 1), ("eps_hi", 1), ("Ts", 1), ("K_floor", n), ("torque_limit", n), ("rule", 1),
            ("xi_freeze", 1), ("box", 1), ("P_initial", r), ("P_scale", r), ("K_initial", n), ("gain_cap", 1),
            ("sigma", 1))


HINT = ("the switching-free controller singular_perturbation (it held every case on every bundled robot), "
        "a smaller Ts (now {Ts:g} s; the gains are tied to it: keep kd2 Ts / J_m well below 2), "
        "lower gains (kv1, kv2, kd2, gamma)")
