"""The resolved `[controller]` settings, `ControllerConfig`, and their packing into theta and z.

`ControllerConfig.settings` gives every theta field any registered controller may lay out
(by name: gains, eps, mu, Ts, the K^ floor, the switching rule, torque limits, the
safeguards, the arm's scales and the controllers' rules); `initial_state` likewise every z
field at t = 0.  Each controller's spec picks its fields from these (registry.py), so one
packing serves them all.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .registry import spec
from .rules import resolve_rules, rules_table

SWITCHING_RULES = ("literal", "hysteresis", "blend")  # theta["rule"]: the index
K_FLOOR_FRACTION = 1e-3  # every K^ entry stays >= 1e-3 of its initial value (K^ > 0 keeps eq 34 defined)
# How theta's fields (`ControllerConfig.settings`) may be set and what a value must be: the generated
# Controller's keyword overrides and checks are rendered from these (codegen/package_files.py).  Every field
# not named below is a number > 0 that a keyword of its own name sets.
FIXED_SETTINGS = ("Dm", "Bm", "rule", "xi_freeze", "P_scale", "D0", "tau_ref", "P_initial", "K_initial",
                  "adapt_mask")  # the description's, or set through initial_estimates: no keyword
TABLE_NAMES = {"gamma": "Gamma", "lambda": "Lambda", "estimate_box": "box", "switching": "rule",
               "xi_in_stage2": "xi_freeze"}  # the [controller] table's name of a theta field named otherwise
NONNEGATIVE_SETTINGS = ("Gamma", "Lambda", "box", "gain_cap", "sigma", "adapt_mask")  # may be 0 (and the rules
# whose zero is allowed: rules.zero_allowed)
ANY_SIGN_SETTINGS = ("mu_min", "mu_max", "P_initial")
UNBOUNDED_SETTINGS = ("torque_limit",)  # +inf allowed (null in model.json: no limit)


@dataclass(frozen=True, kw_only=True)
class Gains:
    """Positive diagonal gains as vectors (eqs 7-9, 36, 40) and the PD baseline's gains."""

    kv1: np.ndarray
    kv2: np.ndarray
    kd1: np.ndarray
    kd2: np.ndarray
    kD: np.ndarray
    Gamma: np.ndarray  # r + 2n: [P; K_l; K_m]
    Lambda: np.ndarray  # r
    pd_kp: np.ndarray
    pd_kd: np.ndarray


def _empty() -> np.ndarray:
    return np.zeros(0)


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """Every resolved setting of one arm's controllers (schema.py: `controller_config` builds it)."""

    gains: Gains
    eps: float = 0.1
    eps_hi: float = 0.2  # hysteresis: back to stage 1 only above this
    mu_min: np.ndarray = field(default_factory=lambda: np.array([-1.0]))
    mu_max: np.ndarray = field(default_factory=lambda: np.array([1.0]))
    switching: str = "literal"
    P_hat0: np.ndarray = field(default_factory=_empty)
    K_hat0: np.ndarray = field(default_factory=_empty)
    known: tuple[str, ...] = ("motor_inertia", "motor_damping")
    Ts: float = 0.01  # sampling time of the controller (the paper: 0.01 s)
    automatic: tuple[str, ...] = ()  # the settings the table left out: robot-scaled defaults
    xi_in_stage2: str = "integrate"  # safeguard: "freeze" stops xi in stage 2 (anti-windup)
    estimate_box: float = 0.0  # safeguard: > 0 projects P^, K^ onto a box around the initial estimates
    P_nominal: np.ndarray = field(default_factory=_empty)  # the description's P and K (P_scale)
    K_nominal: np.ndarray = field(default_factory=_empty)
    rules: dict = field(default_factory=lambda: resolve_rules({}, "controller"))  # every controller's rules
    D0: np.ndarray = field(default_factory=_empty)  # diag D(0) of the description
    tau_ref: np.ndarray = field(default_factory=_empty)  # torque scale per joint
    adapted: np.ndarray = field(default_factory=_empty)  # 1 per entry of [P; K] not in `known`
    gain_cap: float = 0.0  # safeguard: > 0 caps stage 1's s^T W / ||s_m||^2 at gain_cap min(D_m) / Ts
    sigma: float = 0.0  # safeguard: > 0 is sigma-modification, rate - sigma (P_E^ - P_E^(0))
    default: str = "adaptive"  # the controller the description runs by default ([controller] default)

    def with_overrides(self, **kwargs) -> "ControllerConfig":
        return replace(self, **kwargs)

    def for_controller(self, controller: str, P, K) -> "ControllerConfig":
        """The settings `controller` runs with: a controller that does not adapt (known, pd_gravity) knows
        the true plant, so its z starts at, and keeps, P and K; the adaptive ones start at P^(0), K^(0)."""
        if spec(controller).adapts:
            return self
        return replace(self, P_hat0=np.asarray(P, dtype=float), K_hat0=np.asarray(K, dtype=float))

    def to_table(self) -> dict:
        """The resolved settings as an explicit `[controller]` table (resolving it again gives the same)."""
        g = self.gains
        gains = {"kv1": g.kv1, "kv2": g.kv2, "kd1": g.kd1, "kd2": g.kd2, "kD": g.kD, "pd_kp": g.pd_kp,
                 "pd_kd": g.pd_kd, "gamma": g.Gamma, "lambda": g.Lambda}
        return {"default": self.default, "known": list(self.known), "switching": self.switching, "Ts": self.Ts,
                "eps": self.eps, "eps_hi": self.eps_hi, "mu_min": _floats(self.mu_min),
                "mu_max": _floats(self.mu_max), "gains": {k: _floats(v) for k, v in gains.items()},
                "initial_estimates": {"P": _floats(self.P_hat0), "K": _floats(self.K_hat0)},
                "safeguards": {"xi_in_stage2": self.xi_in_stage2, "estimate_box": self.estimate_box,
                               "gain_cap": self.gain_cap, "sigma": self.sigma},
                **rules_table(self.rules)}

    def settings(self, motor_inertia, motor_damping, Ts: float | None = None,
                 torque_limit=None) -> dict[str, np.ndarray]:
        """theta of the controller step Functions by field name (each spec's `setting_fields` picks its own).

        `torque_limit`: the robot's |tau| limit per joint (a package's TORQUE_LIMIT, None entries
        where no limit is given; None: no limits), +inf in theta where absent.
        """
        g = self.gains
        p_abs = np.abs(self.P_nominal)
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
                "P_scale": np.maximum(p_abs, 1e-2 * max(p_abs.max(initial=0), 1e-12)),
                "D0": self.D0, "tau_ref": self.tau_ref, "P_initial": self.P_hat0,
                "K_initial": self.K_hat0, "adapt_mask": self.adapted,
                **{k: np.array([v]) for k, v in self.rules.items()}}

    def initial_state(self) -> dict[str, np.ndarray]:
        """z at t = 0 by field name, for every controller's layout (each spec's `state_fields` picks its own):
        xi = 0, the estimates (`p_estimate_fields`, `k_estimate_fields`), stage 1; zero filters and command
        filter (`started` = 0: the step starts the command filter at its input)."""
        n, r = len(self.K_hat0), len(self.P_hat0)
        zero = np.zeros(n)
        return {"xi": zero, **p_estimate_fields(self.P_hat0), **k_estimate_fields(self.K_hat0),
                "stage": np.array([1.0]), "d_c": zero, "v_c": zero, "started": np.zeros(1), "Yw_f": np.zeros(n * r),
                "dqm_f": zero, "tau_f": zero, "w_f": zero}


def p_estimate_fields(p0):
    """The z fields that start at P^(0) (the generated Controller's `initial_estimates` uses this source too)."""
    return {"P_hat": p0}


def k_estimate_fields(k0):
    """The z fields that start from K^(0): K_l^, K_m^, one K^ (singular_perturbation), K^-1 (backstepping)."""
    return {"Kl_hat": k0, "Km_hat": k0, "K_hat": k0, "Kinv_hat": 1.0 / k0}


def known_exact(estimate, true, frozen):
    """An initial estimate (P^(0) or K^(0)) with the entries the description lists as known (`frozen`: their
    flags, the P or K part of `known_entries`) exact: the true values (the generated Controller's too)."""
    return np.where(np.asarray(frozen, dtype=bool), true, estimate)


def torque_limits(limits, n: int) -> np.ndarray:
    """Per-joint limits with None (no limit given) as +inf; `limits` None: no joint is limited."""
    if limits is None:
        return np.full(n, np.inf)
    return np.array([np.inf if v is None else float(v) for v in limits])


def known_entries(base_names, n: int, known) -> np.ndarray:
    """The entries of [P; K] the description lists as known (never adapted, no initial error)."""
    return np.array([name in known for name in base_names] + ["stiffness" in known] * n)


def _floats(values) -> list[float]:
    return [float(v) for v in np.atleast_1d(values)]
