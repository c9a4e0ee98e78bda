"""The `[controller]` table's schema: `controller_config(arm, table)` validates it into a ControllerConfig.

The generator resolves the description's table (robot-scaled defaults included, scaled.py)
and the runtime resolves its overrides with the same function.  Every value is validated:
joint gains are positive n-vectors, Gamma has r + 2n and Lambda r non-negative entries,
eps > 0, eps_hi >= eps, mu_min <= mu_max; `default` names a registered controller; each
controller's subtable holds its rules (rules.py).  One `file: field: rule` line per problem.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..errors import ConfigError
from ..estimates import estimates_for
from .config import SWITCHING_RULES, ControllerConfig, Gains, known_entries, known_exact
from .registry import DEFAULT, spec
from .rules import resolve_rules, with_rules
from .scaled import ArmData, default_gains, default_sampling_time, torque_scale

JOINT_GAINS = ("kv1", "kv2", "kd1", "kd2", "kD", "pd_kp", "pd_kd")
GAIN_DEFAULTS = ("kv1", "kv2", "kd1", "kd2", "kD", "pd_kp", "pd_kd", "gamma", "lambda")  # the gain names
FIELDS = ("default", "known", "switching", "eps", "eps_hi", "mu_min", "mu_max", "gains", "initial_estimates", "Ts",
          "safeguards")  # besides the controllers' own subtables
SAFEGUARD_NUMBERS = ("estimate_box", "gain_cap", "sigma")  # each >= 0, 0: off
# on by default: they keep the paper's law bounded to 13x stiffness and cost little at the nominal point
# (docs/method.md, "Safeguards"); xi_in_stage2 = "freeze" and sigma cost at the nominal point: off
SAFEGUARD_DEFAULTS = {"xi_in_stage2": "integrate", "estimate_box": 1.0, "gain_cap": 2.0, "sigma": 0.0}
SAFEGUARD_SETS = ("description", "paper", "default")  # a sweep's `safeguards` axis


def controller_config(arm: ArmData, table: dict, source: str = "controller") -> ControllerConfig:
    """Validated settings for an arm from a `[controller]`-style table (robot-scaled defaults filled in)."""
    table = dict(table)
    n, r = arm.n, len(arm.base_names)
    allowed = {*FIELDS, *with_rules()}
    for key in table:
        if key not in allowed:
            raise ConfigError([f"{source}.{key}: unknown field (allowed: {', '.join(sorted(allowed))})"])
    for key in ("gains", "initial_estimates", "safeguards"):
        if not isinstance(table.get(key, {}), dict):
            raise ConfigError([f"{source}.{key}: must be a table ([{source}.{key}])"])
    default = table.get("default", DEFAULT)
    if not isinstance(default, str):
        raise ConfigError([f"{source}.default: must be a controller's name, got {default!r}"])
    spec(default, f"{source}.default")
    known_list = table.get("known", ["motor_inertia", "motor_damping"])
    if not isinstance(known_list, (list, tuple)) or not all(isinstance(k, str) for k in known_list):
        raise ConfigError([f"{source}.known: must be a list of names, e.g. [\"motor_inertia\", \"motor_damping\"]"])
    ts = _positive_scalar(table["Ts"], f"{source}.Ts") if "Ts" in table else default_sampling_time(arm)
    gains_table = default_gains(arm, ts) | dict(table.get("gains", {}))
    automatic = (("Ts",) if "Ts" not in table else ()) + tuple(
        f"gains.{k}" for k in GAIN_DEFAULTS if k not in table.get("gains", {}))
    for key in gains_table:
        if key not in GAIN_DEFAULTS:
            raise ConfigError([f"{source}.gains.{key}: unknown gain (allowed: {', '.join(GAIN_DEFAULTS)})"])
    known = tuple(known_list)
    _check_known(known, arm, source)
    joint = {k: _vector(gains_table[k], n, f"{source}.gains.{k}", positive=True) for k in JOINT_GAINS}
    gamma = _vector(gains_table["gamma"], r + 2 * n, f"{source}.gains.gamma", nonneg=True)
    lam = _vector(gains_table["lambda"], r, f"{source}.gains.lambda", nonneg=True)
    frozen = known_entries(arm.base_names, n, known)
    gamma, lam = freeze_known(gamma, lam, frozen)
    eps = _positive_scalar(table.get("eps", 0.1), f"{source}.eps")
    eps_hi = _positive_scalar(table.get("eps_hi", 2.0 * eps), f"{source}.eps_hi")
    if eps_hi < eps:
        raise ConfigError([f"{source}.eps_hi: must be >= eps ({eps_hi:g} < {eps:g})"])
    mu_min = _vector(table.get("mu_min", -1.0), n, f"{source}.mu_min")
    mu_max = _vector(table.get("mu_max", 1.0), n, f"{source}.mu_max")
    if np.any(mu_min > mu_max):
        raise ConfigError([f"{source}.mu_min: must be <= mu_max"])
    switching = table.get("switching", "literal")
    if switching not in SWITCHING_RULES:
        raise ConfigError([f"{source}.switching: must be one of {', '.join(SWITCHING_RULES)}, got {switching!r}"])
    p0, k0 = _initial_estimates(arm, table.get("initial_estimates", {}), known, f"{source}.initial_estimates")
    safeguards = _safeguards(table.get("safeguards", {}), f"{source}.safeguards")
    gravity = np.zeros(n) if arm.gravity_scale is None else np.asarray(arm.gravity_scale, dtype=float)
    return ControllerConfig(
        gains=Gains(Gamma=gamma, Lambda=lam, **joint), eps=eps, eps_hi=eps_hi, mu_min=mu_min, mu_max=mu_max,
        switching=switching, P_hat0=p0, K_hat0=k0, known=known, Ts=ts, automatic=automatic,
        xi_in_stage2=safeguards["xi_in_stage2"], estimate_box=safeguards["estimate_box"],
        P_nominal=np.asarray(arm.base_values, dtype=float), K_nominal=np.asarray(arm.stiffness, dtype=float),
        rules=resolve_rules(table, source), D0=np.diag(arm.inertia_at_zero).copy(),
        tau_ref=torque_scale(gravity, arm.inertia_at_zero), adapted=np.where(frozen, 0.0, 1.0),
        gain_cap=safeguards["gain_cap"], sigma=safeguards["sigma"], default=default)


def with_initial_estimates(arm: ArmData, cfg: ControllerConfig, table: dict,
                           source: str = "controller") -> ControllerConfig:
    """`cfg` with P^(0), K^(0) from an `initial_estimates` table, validated as `controller_config` does: the
    same settings as resolving cfg's table with that `initial_estimates` (a sweep resolves the rest once)."""
    p0, k0 = _initial_estimates(arm, table, cfg.known, f"{source}.initial_estimates")
    return replace(cfg, P_hat0=p0, K_hat0=k0)


def freeze_known(gamma: np.ndarray, lam: np.ndarray, frozen) -> tuple[np.ndarray, np.ndarray]:
    """Known parameters are not adapted: their adaptation gains are zero.  `frozen`: one flag per entry of
    [P; K] (`known_entries`); Gamma's K_l and K_m parts follow K's flags."""
    frozen = np.asarray(frozen, dtype=bool)
    r = lam.size
    gamma, lam = gamma.copy(), lam.copy()
    lam[frozen[:r]] = 0.0
    gamma[np.concatenate([frozen, frozen[r:]])] = 0.0
    return gamma, lam


def safeguard_set(name: str) -> dict:
    """`[controller.safeguards]` of a named set: "paper" (none: the paper's law) or "default" (the schema's)."""
    return {"xi_in_stage2": "integrate", **{k: 0.0 for k in SAFEGUARD_NUMBERS}} if name == "paper" \
        else dict(SAFEGUARD_DEFAULTS)


def _safeguards(table: dict, source: str) -> dict:
    """`xi_in_stage2` ("integrate", the paper; or "freeze"); `estimate_box` (f > 0: P^ within
    P^(0) +- f max(|P|, 1 % of max |P|), K^ within K^(0) / (1 + f) .. K^(0) (1 + f)); `gain_cap`
    and `sigma` (docs/method.md, "Safeguards"); defaults SAFEGUARD_DEFAULTS."""
    for key in table:
        if key not in ("xi_in_stage2", *SAFEGUARD_NUMBERS):
            raise ConfigError([f"{source}.{key}: unknown field (allowed: {', '.join(SAFEGUARD_NUMBERS)}, "
                               "xi_in_stage2)"])
    xi = table.get("xi_in_stage2", SAFEGUARD_DEFAULTS["xi_in_stage2"])
    if xi not in ("integrate", "freeze"):
        raise ConfigError([f"{source}.xi_in_stage2: must be \"integrate\" or \"freeze\", got {xi!r}"])
    out = {"xi_in_stage2": xi}
    for key in SAFEGUARD_NUMBERS:
        value = table.get(key, SAFEGUARD_DEFAULTS[key])
        if not _is_numeric(value) or np.ndim(value) != 0 or not math.isfinite(float(value)) or float(value) < 0:
            raise ConfigError([f"{source}.{key}: must be a finite number >= 0 (0: off), got {value!r}"])
        out[key] = float(value)
    return out


def _check_known(known, arm: ArmData, source: str) -> None:
    allowed = {"motor_inertia", "motor_damping", "stiffness", *arm.base_names}
    for name in known:
        if name not in allowed:
            raise ConfigError([f"{source}.known: {name!r} is neither stiffness, motor_inertia, motor_damping nor a "
                               f"base parameter ({', '.join(arm.base_names)})"])
    for required in ("motor_inertia", "motor_damping"):
        if required not in known:
            raise ConfigError([f"{source}.known: must include {required} (the laws use D_m and B_m as known, "
                               "eqs 36 and 40)"])


def _initial_estimates(arm: ArmData, table: dict, known, source: str) -> tuple[np.ndarray, np.ndarray]:
    """P^(0) = P_scale * P, K^(0) = K_scale * K (each a scalar or a vector); known ones exact."""
    n, r = arm.n, len(arm.base_names)
    if "P_names" in table:  # an identified.json's estimates (`initial_estimates = "identified.json"`), P by name
        table = {k: v for k, v in table.items() if k not in ("P_names", "P", "K")} | \
            estimates_for(table, arm.base_names, n, source)
    for key in table:
        if key not in ("P_scale", "K_scale", "P", "K"):
            raise ConfigError([f"{source}.{key}: unknown field (allowed: P_scale, K_scale, P, K)"])
    p_true, k_true = arm.base_values, arm.stiffness
    p0 = (_vector(table["P"], r, f"{source}.P") if "P" in table
          else p_true * _vector(table.get("P_scale", 0.5), r, f"{source}.P_scale"))
    k0 = (_vector(table["K"], n, f"{source}.K", positive=True) if "K" in table
          else k_true * _vector(table.get("K_scale", 1.5), n, f"{source}.K_scale", positive=True))
    frozen = known_entries(arm.base_names, n, known)
    return known_exact(p0, p_true, frozen[:r]), known_exact(k0, k_true, frozen[r:])


def _vector(value, size: int, where: str, *, positive: bool = False, nonneg: bool = False) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float)) if _is_numeric(value) else None
    if arr is None:
        raise ConfigError([f"{where}: must be a number or a list of {size} numbers, got {value!r}"])
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,):
        raise ConfigError([f"{where}: must have {size} entries (got {arr.size})"])
    if not np.all(np.isfinite(arr)):
        raise ConfigError([f"{where}: must be finite"])
    if positive and np.any(arr <= 0):
        raise ConfigError([f"{where}: every entry must be > 0 (got {arr.tolist()})"])
    if nonneg and np.any(arr < 0):
        raise ConfigError([f"{where}: every entry must be >= 0 (got {arr.tolist()})"])
    return arr


def _is_numeric(value) -> bool:
    items = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
    return all(isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) for v in items)


def _positive_scalar(value, where: str) -> float:
    if not _is_numeric(value) or np.ndim(value) != 0 or not math.isfinite(float(value)) or float(value) <= 0:
        raise ConfigError([f"{where}: must be a finite number > 0, got {value!r}"])
    return float(value)
