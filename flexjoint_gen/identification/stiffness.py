"""Identification stage 6: the motor side, when the log has motor positions (and motor torques).

The flexible joint of "Adaptive Control of Flexible Joint Robot Manipulators" (Chien & Huang,
eqs 1-2) couples link and motor through a spring, tau = K (q_m - q), and drives the motor by

    u = D_m q_m'' + B_m q_m' + F_cm tanh(q_m' / v_s) + K (q_m - q).

Per joint, by least squares on the same filtered, decimated signals as the link fit:
K and the torque sensor's offset from  tau = K (q_m - q) + o;  with u logged, D_m, B_m and the
motor Coulomb level F_cm (+ a constant, which takes the sensor's offset) from
u - tau = D_m q_m'' + B_m q_m' + F_cm tanh(q_m'/v_s) + c.  The measured link torque stands in for
K (q_m - q), so an error in K does not leak into the motor parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.friction import DEFAULT_VELOCITY_SCALE, coulomb_shape
from .signals import Signals


@dataclass(frozen=True)
class MotorFit:
    """Per joint: K and its std; D_m, B_m, F_cm and their stds when u was logged (else None)."""

    stiffness: np.ndarray
    stiffness_std: np.ndarray
    motor_inertia: np.ndarray | None = None
    motor_inertia_std: np.ndarray | None = None
    motor_damping: np.ndarray | None = None
    motor_damping_std: np.ndarray | None = None
    motor_coulomb: np.ndarray | None = None
    motor_coulomb_std: np.ndarray | None = None


def _ols(columns: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and standard deviations of target = columns x (columns (N, c))."""
    x, *_ = np.linalg.lstsq(columns, target, rcond=None)
    residual = target - columns @ x
    dof = max(len(target) - columns.shape[1], 1)
    covariance = np.linalg.pinv(columns.T @ columns) * float(residual @ residual) / dof
    return x, np.sqrt(np.maximum(np.diag(covariance), 0.0))


def motor_fit(signals: Signals, velocity_scale=DEFAULT_VELOCITY_SCALE) -> MotorFit:
    """The fits of the module docstring, joint by joint (`velocity_scale`: v_s, one or per joint)."""
    q, qm, tau = signals["q"], signals["qm"], signals["tau"]
    count, n = q.shape
    scale = np.broadcast_to(np.asarray(velocity_scale, dtype=float), (n,))
    ones = np.ones(count)
    spring = [_ols(np.column_stack([qm[:, j] - q[:, j], ones]), tau[:, j]) for j in range(n)]
    k = np.array([s[0][0] for s in spring])
    k_std = np.array([s[1][0] for s in spring])
    if not signals.has("u"):
        return MotorFit(k, k_std)
    dqm, ddqm, u = signals["dqm"], signals["ddqm"], signals["u"]
    motor = [_ols(np.column_stack([ddqm[:, j], dqm[:, j], coulomb_shape(dqm[:, j], scale[j], np.tanh), ones]),
                  u[:, j] - tau[:, j]) for j in range(n)]
    values = np.array([m[0][:3] for m in motor])
    stds = np.array([m[1][:3] for m in motor])
    return MotorFit(k, k_std, values[:, 0], stds[:, 0], values[:, 1], stds[:, 1], values[:, 2], stds[:, 2])
