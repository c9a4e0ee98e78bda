"""The layouts the switching-free controllers share (singular_perturbation, backstepping).

theta: the arm's numbers (D_m, B_m, diag D(0), the torque scale tau_ref, Ts, the torque limit,
P^(0), P_scale, K^(0), the adaptation mask of [P; K]) then the controller's rules (prefixed).
z ends with the identification filters of eqs 1 + 2 and of eq 2 (laws/switching_free.py).
"""

from __future__ import annotations

from .registry import Fields

FILTERS = ("Yw_f", "dqm_f", "tau_f", "w_f")
SHARED_RULES = {  # the last rules of both (key: default, may be zero, meaning): the filters and the box
    "filter_bandwidth": (5.0, False, "identification filters lambda_f / (p + lambda_f) [rad/s]"),
    "box": (2.0, False, "estimates kept within P^(0) +- box P_scale, K^(0) / (1 + box) .. K^(0) (1 + box)"),
}


def filter_fields(n: int, r: int) -> Fields:
    return (("Yw_f", n * r), ("dqm_f", n), ("tau_f", n), ("w_f", n))


def arm_settings(n: int, r: int) -> Fields:
    return (("Dm", n), ("Bm", n), ("D0", n), ("tau_ref", n), ("Ts", 1), ("torque_limit", n), ("P_initial", r),
            ("P_scale", r), ("K_initial", n), ("adapt_mask", r + n))


def rule_settings(prefix: str, rules: dict, n: int, r: int) -> Fields:
    """theta of a switching-free controller: the arm's numbers, then one `<prefix>_<rule>` per rule
    (bound as `partial(rule_settings, PREFIX, RULES)`: its spec's `setting_fields`)."""
    return arm_settings(n, r) + tuple((f"{prefix}_{key}", 1) for key in rules)


def hint(name: str, other: str) -> str:
    return (f"a smaller Ts (now {{Ts:g}} s), the other switching-free controller ({other}), "
            f"lower adaptation ([controller.{name}] adaptation, composite)")
