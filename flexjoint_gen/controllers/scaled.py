"""Robot-scaled defaults of the `[controller]` table, and the modal analysis they rest on.

What the defaults depend on is `ArmData` (dimensions, nominal values, D(0), the gravity
scale), read off a Robot and its model by the generator or off a generated package by the
runtime, so both resolve a table to the same numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

NICE_SAMPLING_TIMES = (0.01, 0.005, 0.002, 0.001, 0.0005, 0.0002, 0.0001)
OMEGA_TS = 0.4  # default Ts resolves the fastest spring mode: omega_max * Ts <= 0.4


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
    gravity_scale: np.ndarray | None = None  # max |G_i(q)| (`gravity_scale`); None: 0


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


def gravity_scale(gravity: Callable[[np.ndarray], np.ndarray], n: int) -> np.ndarray:
    """max |G_i(q)| over q = (t, .., t), t on 25 points of [-pi, pi]: the arm's static torque scale per joint."""
    return np.max([np.abs(np.asarray(gravity(np.full(n, t)), dtype=float).ravel())
                   for t in np.linspace(-np.pi, np.pi, 25)], axis=0)


def torque_scale(gravity: np.ndarray, inertia_at_zero: np.ndarray) -> np.ndarray:
    """tau_ref_i = max |G_i| + D_ii(0) x 1 rad/s^2, at least 1 % of the arm's largest (a wrist joint with
    neither gravity nor inertia at q = 0 would otherwise get adaptation gains without bound)."""
    scale = np.asarray(gravity, dtype=float) + np.diag(inertia_at_zero)
    return np.maximum(scale, max(1e-2 * float(np.max(scale, initial=0.0)), 1e-6))
