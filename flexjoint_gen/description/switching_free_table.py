"""Stage 1 (description): the settings of the two switching-free adaptive controllers.

`[controller.singular_perturbation]` and `[controller.backstepping]` of a description
(each optional, every key optional) hold a few dimensionless rules, not per-joint gains:
the step Functions (laws/switching_free.py) derive the gains from them, from the arm's
D(0), D_m, torque scale and Ts, and from the estimate K^ (docs/method.md, "Switching-free
controllers"), so they hold on any arm without tuning.  In theta each key is prefixed
(`sp_`, `bs_`); the arm's numbers they share are `D0`, `tau_ref`, `P_initial`, `K_initial`
and `adapt_mask`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..errors import ConfigError

SWITCHING_FREE = ("singular_perturbation", "backstepping")
PREFIX = {"singular_perturbation": "sp", "backstepping": "bs"}

# key: (default, may be zero, meaning)
RULES: dict[str, dict[str, tuple[float, bool, str]]] = {
    "singular_perturbation": {
        "bandwidth_max": (10.0, False, "slow (rigid) loop bandwidth w_s <= this [rad/s]"),
        "bandwidth_Ts": (0.1, False, "w_s <= this / Ts"),
        "spring_ratio": (3.0, False, "w_s <= w_f / this (w_f: the spring mode from K^)"),
        "damping_ratio": (0.7, False, "fast damping k_f = 2 (this) D_m w_f ..."),
        "damping_Ts": (0.5, False, "... capped at (this) D_m / Ts ..."),
        "alias_ratio": (3.0, False, "... times 1 / (1 + (w_f Ts / this)^4): less damping near or above pi / Ts"),
        "adaptation": (0.1, True, "tracking adaptation: Lambda = (this) P_scale^2 / tau_ref"),
        "composite": (30.0, True, "prediction-error adaptation gain of P^ (Ts composite well below 2)"),
        "stiffness_adaptation": (2.0, True, "prediction-error adaptation gain of K^"),
        "filter_bandwidth": (5.0, False, "identification filters lambda_f / (p + lambda_f) [rad/s]"),
        "box": (2.0, False, "estimates kept within P^(0) +- box P_scale, K^(0) / (1 + box) .. K^(0) (1 + box)"),
    },
    "backstepping": {
        "bandwidth_max": (10.0, False, "link loop bandwidth w_1 <= this [rad/s]"),
        "bandwidth_ratio": (1.5, False, "w_1 = min(bandwidth_max, (this) sqrt(K^(0) / D0))"),
        "motor_bandwidth": (10.0, False, "k_v2 of the motor error z [rad/s]"),
        "motor_damping_Ts": (0.3, False, "k_r = (this) D_m / Ts ..."),
        "alias_ratio": (1.5, False, "... times 1 / (1 + (w_f Ts / this)^4), w_f from K^(0): less damping near pi / Ts"),
        "filter_Ts": (0.5, False, "command filter w_c = (this) / Ts"),
        "adaptation": (0.1, True, "tracking adaptation gains Gamma_P, Gamma_theta, Gamma_K"),
        "composite": (10.0, True, "prediction-error adaptation gain (Ts composite well below 2)"),
        "filter_bandwidth": (5.0, False, "identification filters lambda_f / (p + lambda_f) [rad/s]"),
        "box": (2.0, False, "estimates kept within P^(0) +- box P_scale, K^(0) / (1 + box) .. K^(0) (1 + box)"),
    },
}


def setting_names(controller: str) -> tuple[str, ...]:
    """theta's field names of a switching-free controller's rules, in table order."""
    return tuple(f"{PREFIX[controller]}_{key}" for key in RULES[controller])


def zero_allowed() -> tuple[str, ...]:
    """theta's rule fields that may be 0 (adaptation gains: 0 switches that adaptation off)."""
    return tuple(f"{PREFIX[c]}_{key}" for c, rules in RULES.items() for key, (_, zero_ok, _) in rules.items()
                 if zero_ok)


def resolve_rules(table: dict, source: str) -> dict[str, float]:
    """theta's rule fields (prefixed) of both controllers from the `[controller]` table's subtables."""
    out = {}
    for controller, rules in RULES.items():
        sub = table.get(controller, {})
        if not isinstance(sub, dict):
            raise ConfigError([f"{source}.{controller}: must be a table ([{source}.{controller}])"])
        for key in sub:
            if key not in rules:
                raise ConfigError([f"{source}.{controller}.{key}: unknown field (allowed: {', '.join(rules)})"])
        for key, (default, zero_ok, _) in rules.items():
            out[f"{PREFIX[controller]}_{key}"] = _rule(sub.get(key, default), zero_ok, f"{source}.{controller}.{key}")
    return out


def rules_table(rules: dict[str, float]) -> dict[str, dict[str, float]]:
    """The resolved rules as the `[controller.<name>]` subtables (resolving them again gives the same)."""
    return {controller: {key: float(rules[f"{PREFIX[controller]}_{key}"]) for key in keys}
            for controller, keys in RULES.items()}


def _rule(value, zero_ok: bool, where: str) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(float(value))
    if not ok or float(value) < 0 or (float(value) == 0 and not zero_ok):
        bound = ">= 0" if zero_ok else "> 0"
        raise ConfigError([f"{where}: must be a finite number {bound}, got {value!r}"])
    return float(value)


def gravity_scale(gravity: Callable[[np.ndarray], np.ndarray], n: int) -> np.ndarray:
    """max |G_i(q)| over q = (t, .., t), t on 25 points of [-pi, pi]: the arm's static torque scale per joint."""
    return np.max([np.abs(np.asarray(gravity(np.full(n, t)), dtype=float).ravel())
                   for t in np.linspace(-np.pi, np.pi, 25)], axis=0)


def torque_scale(gravity: np.ndarray, inertia_at_zero: np.ndarray) -> np.ndarray:
    """tau_ref_i = max |G_i| + D_ii(0) x 1 rad/s^2, at least 1 % of the arm's largest (a wrist joint with
    neither gravity nor inertia at q = 0 would otherwise get adaptation gains without bound)."""
    scale = np.asarray(gravity, dtype=float) + np.diag(inertia_at_zero)
    return np.maximum(scale, max(1e-2 * float(np.max(scale, initial=0.0)), 1e-6))
