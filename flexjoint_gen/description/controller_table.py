"""Stage 1 (description): the `[controller]` table's schema and its resolved settings.

Gains, eps, mu, switching rule, initial estimates and Ts of one arm.  The
generator resolves the description's table (robot-scaled defaults included)
and the runtime resolves its overrides with the same function,
`controller_config(arm, table)`, where `arm` holds the few numbers the
defaults depend on (`ArmData`: dimensions, nominal values, D(0)).  Every value
is validated: joint gains are positive n-vectors, Gamma has r + 2n and Lambda
r positive entries, eps > 0, mu_min <= mu_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ConfigError
from ..estimates import estimates_for

# the switching-free controllers' part of the schema; laws/ and runtime/ import it through this module
from .switching_free_table import (  # noqa: F401
    PREFIX,
    SWITCHING_FREE,
    gravity_scale,
    resolve_rules,
    rules_table,
    setting_names,
    torque_scale,
    zero_allowed,
)

SWITCHING_RULES = ("literal", "hysteresis", "blend")
CONTROLLERS = ("adaptive", "known", "pd_gravity", *SWITCHING_FREE)
ADAPTIVE = ("adaptive", *SWITCHING_FREE)  # the controllers that start from the initial estimates
JOINT_GAINS = ("kv1", "kv2", "kd1", "kd2", "kD", "pd_kp", "pd_kd")
GAIN_DEFAULTS = ("kv1", "kv2", "kd1", "kd2", "kD", "pd_kp", "pd_kd", "gamma", "lambda")  # the gain names
NICE_SAMPLING_TIMES = (0.01, 0.005, 0.002, 0.001, 0.0005, 0.0002, 0.0001)
OMEGA_TS = 0.4  # default Ts resolves the fastest spring mode: omega_max * Ts <= 0.4
K_FLOOR_FRACTION = 1e-3  # ERRATA 3: every K^ entry stays >= 1e-3 of its initial value


@dataclass(frozen=True)
class ArmData:
    """What the `[controller]` defaults of an arm depend on (from a Robot and its model, or a package)."""

    name: str
    n: int
    base_names: tuple[str, ...]
    base_values: np.ndarray
    stiffness: np.ndarray
    motor_inertia: np.ndarray
    inertia_at_zero: np.ndarray  # D(0), n x n
    gravity_scale: np.ndarray | None = None  # max |G_i(q)| (switching_free_table.gravity_scale); None: 0


@dataclass(frozen=True)
class Gains:
    """Positive diagonal gains as vectors (ERRATA 2, 4, 5), and the PD baseline's gains."""

    kv1: np.ndarray
    kv2: np.ndarray
    kd1: np.ndarray
    kd2: np.ndarray
    kD: np.ndarray
    Gamma: np.ndarray  # r + 2n: [P; K_l; K_m]
    Lambda: np.ndarray  # r
    pd_kp: np.ndarray
    pd_kd: np.ndarray


@dataclass(frozen=True)
class ControllerConfig:
    gains: Gains
    eps: float = 0.1
    eps_hi: float = 0.2  # hysteresis: back to stage 1 only above this
    mu_min: np.ndarray = field(default_factory=lambda: np.array([-1.0]))
    mu_max: np.ndarray = field(default_factory=lambda: np.array([1.0]))
    switching: str = "literal"
    P_hat0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    K_hat0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    known: tuple[str, ...] = ("motor_inertia", "motor_damping")
    Ts: float = 0.01  # sampling time of the controller (the paper: 0.01 s)
    automatic: tuple[str, ...] = ()  # the settings the table left out: robot-scaled defaults
    xi_in_stage2: str = "integrate"  # safeguard: "freeze" stops xi in stage 2 (anti-windup)
    estimate_box: float = 0.0  # safeguard: > 0 projects P^, K^ onto a box around the initial estimates
    P_nominal: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the description's P and K (P_scale)
    K_nominal: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rules: dict = field(default_factory=lambda: resolve_rules({}, "controller"))  # switching-free rules (sp_*, bs_*)
    D0: np.ndarray = field(default_factory=lambda: np.zeros(0))  # diag D(0) of the description
    tau_ref: np.ndarray = field(default_factory=lambda: np.zeros(0))  # torque scale per joint
    adapted: np.ndarray = field(default_factory=lambda: np.zeros(0))  # 1 per entry of [P; K] not in `known`
    gain_cap: float = 0.0  # safeguard: > 0 caps stage 1's s^T W / ||s_m||^2 at gain_cap min(D_m) / Ts
    sigma: float = 0.0  # safeguard: > 0 is sigma-modification, rate - sigma (P_E^ - P_E^(0))
    default: str = "adaptive"  # the controller simulate, Controller(), the C init and a sweep's "default" use

    def with_overrides(self, **kwargs) -> "ControllerConfig":
        return replace(self, **kwargs)

    def for_controller(self, controller: str, P, K) -> "ControllerConfig":
        """The settings `controller` runs with: the baselines (known, pd_gravity) know the true plant,
        so their z starts at, and keeps, P and K; the adaptive controller starts at P^(0), K^(0)."""
        if controller in ADAPTIVE:
            return self
        return replace(self, P_hat0=np.asarray(P, dtype=float), K_hat0=np.asarray(K, dtype=float))

    def to_table(self) -> dict:
        """The resolved settings as an explicit `[controller]` table (resolving it again gives the same)."""
        g = self.gains
        gains = {"kv1": g.kv1, "kv2": g.kv2, "kd1": g.kd1, "kd2": g.kd2, "kD": g.kD, "pd_kp": g.pd_kp,
                 "pd_kd": g.pd_kd, "gamma": g.Gamma, "lambda": g.Lambda}
        return {"default": self.default, "known": list(self.known), "switching": self.switching, "Ts": self.Ts,
                "eps": self.eps,
                "eps_hi": self.eps_hi, "mu_min": _floats(self.mu_min), "mu_max": _floats(self.mu_max),
                "gains": {k: _floats(v) for k, v in gains.items()},
                "initial_estimates": {"P": _floats(self.P_hat0), "K": _floats(self.K_hat0)},
                "safeguards": {"xi_in_stage2": self.xi_in_stage2, "estimate_box": self.estimate_box,
                               "gain_cap": self.gain_cap, "sigma": self.sigma},
                **rules_table(self.rules)}

    def settings(self, motor_inertia, motor_damping, Ts: float | None = None,
                 torque_limit=None) -> dict[str, np.ndarray]:
        """theta of the controller step Functions by field name (laws/controller.py: setting_fields).

        `torque_limit`: the robot's |tau| limit per joint (a package's TORQUE_LIMIT, None entries
        where no limit is given; None: no limits), +inf in theta where absent.
        """
        g = self.gains
        return {"Dm": np.asarray(motor_inertia, dtype=float), "Bm": np.asarray(motor_damping, dtype=float),
                "kv1": g.kv1, "kv2": g.kv2, "kd1": g.kd1, "kd2": g.kd2, "kD": g.kD, "Gamma": g.Gamma,
                "Lambda": g.Lambda, "mu_min": self.mu_min, "mu_max": self.mu_max, "pd_kp": g.pd_kp,
                "pd_kd": g.pd_kd, "eps": np.array([self.eps]), "eps_hi": np.array([self.eps_hi]),
                "Ts": np.array([self.Ts if Ts is None else Ts]), "K_floor": K_FLOOR_FRACTION * self.K_hat0,
                "torque_limit": torque_limits(torque_limit, len(self.K_hat0)),
                "rule": np.array([float(SWITCHING_RULES.index(self.switching))]),
                "xi_freeze": np.array([1.0 if self.xi_in_stage2 == "freeze" else 0.0]),
                "box": np.array([self.estimate_box]), "gain_cap": np.array([self.gain_cap]),
                "sigma": np.array([self.sigma]),
                "P_scale": np.maximum(np.abs(self.P_nominal), 1e-2 * max(np.abs(self.P_nominal).max(initial=0), 1e-12)),
                "D0": self.D0, "tau_ref": self.tau_ref, "P_initial": self.P_hat0,
                "K_initial": self.K_hat0, "adapt_mask": self.adapted,
                **{k: np.array([v]) for k, v in self.rules.items()}}

    def initial_state(self) -> dict[str, np.ndarray]:
        """z at t = 0 by field name, for every controller's layout (laws/controller.py: state_fields):
        xi = 0, the estimates, stage 1; 1 / K^(0) for backstepping; zero filters and command filter
        (`started` = 0: the step starts the command filter at its input)."""
        n, r = len(self.K_hat0), len(self.P_hat0)
        zero = np.zeros(n)
        return {"xi": zero, "P_hat": self.P_hat0, "Kl_hat": self.K_hat0, "Km_hat": self.K_hat0,
                "stage": np.array([1.0]), "K_hat": self.K_hat0, "Kinv_hat": 1.0 / self.K_hat0, "d_c": zero,
                "v_c": zero, "started": np.zeros(1), "Yw_f": np.zeros(n * r),
                "dqm_f": zero, "tau_f": zero, "w_f": zero}


def torque_limits(limits, n: int) -> np.ndarray:
    """Per-joint limits with None (no limit given) as +inf; `limits` None: no joint is limited."""
    if limits is None:
        return np.full(n, np.inf)
    return np.array([np.inf if v is None else float(v) for v in limits])


def _floats(values) -> list[float]:
    return [float(v) for v in np.atleast_1d(values)]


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


def fastest_mode(arm: ArmData, stiffness=None) -> float:
    """Highest natural frequency [rad/s] of the undamped flexible-joint arm linearised at q = 0.

    Generalised eigenvalues of the stiffness [[K, -K], [-K, K]] against the mass blockdiag(D(0), D_m).
    """
    n = arm.n
    mass = np.block([[arm.inertia_at_zero, np.zeros((n, n))], [np.zeros((n, n)), np.diag(arm.motor_inertia)]])
    k = np.diag(arm.stiffness if stiffness is None else np.asarray(stiffness, dtype=float))
    spring = np.block([[k, -k], [-k, k]])
    chol_inv = np.linalg.inv(np.linalg.cholesky(mass))
    return float(np.sqrt(max(np.linalg.eigvalsh(chol_inv @ spring @ chol_inv.T).max(), 0.0)))


def default_sampling_time(arm: ArmData) -> float:
    """The largest of NICE_SAMPLING_TIMES (<= the paper's 0.01 s) with omega_max Ts <= OMEGA_TS.

    A sampled two-stage law cannot act on spring modes near or above pi / Ts: stage 1's
    K^ (q_m - q - xi) terms then feed the aliased vibration back (docs/method.md).
    """
    omega = fastest_mode(arm)
    return next((ts for ts in NICE_SAMPLING_TIMES if ts * omega <= OMEGA_TS), NICE_SAMPLING_TIMES[-1])


def default_gains(arm: ArmData, ts: float) -> dict:
    """Starting gains scaled to the robot and to Ts, for a description without tuned ones.

    kv1 = 0.03 / Ts, kv2 = 0.1 / Ts; kd1 = kD = 0.5 (D_ii(0) + J_m); kd2 = 0.6 J_m / Ts (well below
    the 2 J_m / Ts limit); slow adaptation (0.01); PD baseline 100 and 0.5 J_m / Ts.  They kept all
    four bundled arms and a user URDF bounded on point-to-point and sine references (README); they
    are a start for tuning, not tuned (bench/tune_*.py show how).
    """
    jm = np.asarray(arm.motor_inertia, dtype=float)
    inertia = np.diag(arm.inertia_at_zero) + jm
    return {"kv1": 0.03 / ts, "kv2": 0.1 / ts, "kd1": 0.5 * inertia, "kD": 0.5 * inertia, "kd2": 0.6 * jm / ts,
            "gamma": 0.01, "lambda": 0.01, "pd_kp": 100.0, "pd_kd": 0.5 * jm / ts}


def controller_config(arm: ArmData, table: dict, source: str = "controller") -> ControllerConfig:
    """Validated settings for an arm from a `[controller]`-style table (robot-scaled defaults filled in)."""
    table = dict(table)
    n, r = arm.n, len(arm.base_names)
    allowed = {"default", "known", "switching", "eps", "eps_hi", "mu_min", "mu_max", "gains", "initial_estimates",
               "Ts", "safeguards", *SWITCHING_FREE}
    for key in table:
        if key not in allowed:
            raise ConfigError([f"{source}.{key}: unknown field (allowed: {', '.join(sorted(allowed))})"])
    for key in ("gains", "initial_estimates", "safeguards"):
        if not isinstance(table.get(key, {}), dict):
            raise ConfigError([f"{source}.{key}: must be a table ([{source}.{key}])"])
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
    gamma, lam = _freeze_known(gamma, lam, known, arm)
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
    gains = Gains(joint["kv1"], joint["kv2"], joint["kd1"], joint["kd2"], joint["kD"], gamma, lam,
                  joint["pd_kp"], joint["pd_kd"])
    safeguards = _safeguards(table.get("safeguards", {}), f"{source}.safeguards")
    gravity = np.zeros(n) if arm.gravity_scale is None else np.asarray(arm.gravity_scale, dtype=float)
    return ControllerConfig(gains, eps, eps_hi, mu_min, mu_max, switching, p0, k0, known, ts, automatic,
                            safeguards["xi_in_stage2"], safeguards["estimate_box"],
                            np.asarray(arm.base_values, dtype=float),
                            np.asarray(arm.stiffness, dtype=float), resolve_rules(table, source),
                            np.diag(arm.inertia_at_zero).copy(), torque_scale(gravity, arm.inertia_at_zero),
                            np.where(known_entries(arm.base_names, n, known), 0.0, 1.0),
                            gain_cap=safeguards["gain_cap"], sigma=safeguards["sigma"],
                            default=_default(table, source))


def default_controller(table: dict) -> str:
    """The `[controller] default` of a (validated) table: the controller a run uses when none is named."""
    return table.get("default", "adaptive")


def _default(table: dict, source: str) -> str:
    name = default_controller(table)
    if name not in CONTROLLERS:
        raise ConfigError([f"{source}.default: must be one of {', '.join(CONTROLLERS)}, got {name!r}"])
    return name


SAFEGUARD_NUMBERS = ("estimate_box", "gain_cap", "sigma")  # each >= 0, 0: off
# on by default: they keep the paper's law bounded to 13x stiffness and cost little at the nominal point
# (docs/method.md, "Safeguards"); xi_in_stage2 = "freeze" and sigma cost at the nominal point: off
SAFEGUARD_DEFAULTS = {"xi_in_stage2": "integrate", "estimate_box": 1.0, "gain_cap": 2.0, "sigma": 0.0}
SAFEGUARD_SETS = ("description", "paper", "default")  # a sweep's `safeguards` axis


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
            raise ConfigError([f"{source}.known: must include {required} (the laws use D_m and B_m, ERRATA 4-5)"])


def known_entries(base_names, n: int, known) -> np.ndarray:
    """The entries of [P; K] the description lists as known (never adapted, no initial error)."""
    return np.array([name in known for name in base_names] + ["stiffness" in known] * n)


def _freeze_known(gamma: np.ndarray, lam: np.ndarray, known, arm: ArmData) -> tuple[np.ndarray, np.ndarray]:
    """Known parameters are not adapted: their adaptation gains are zero."""
    gamma, lam = gamma.copy(), lam.copy()
    r, n = len(arm.base_names), arm.n
    for k, name in enumerate(arm.base_names):
        if name in known:
            gamma[k] = lam[k] = 0.0
    if "stiffness" in known:
        gamma[r:r + 2 * n] = 0.0
    return gamma, lam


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
    for k, name in enumerate(arm.base_names):
        if name in known:
            p0[k] = p_true[k]
    if "stiffness" in known:
        k0 = k_true.copy()
    return p0, k0
