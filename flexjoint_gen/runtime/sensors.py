"""What the controller is given in a realistic loop: quantized, noisy positions, filtered-difference
velocities and a torque applied some samples late (the profiles of description/conditions.py).

One sample with sensors, for the plant state x = [q, q', q_m, q_m'] and the sensor state
w = [p_(k-1) (2n: the previous measured q, q_m), v_(k-1) (2n: the previous velocity estimates),
tau_(k-d) .. tau_(k-1) (d n: the torques computed but not yet applied)]:

    p_k   = Quantize(p(t_k)) + noise_k                        (per side: its counts per revolution)
    v_k   = a v_(k-1) + (1 - a) (p_k - p_(k-1)) / Ts,  a = exp(-2 pi f_c Ts)   (f_c = 0: v_k exact)
    y_k   = [q_k, v_q,k, q_m,k, v_qm,k]                       -> the controller, as if it were x
    tau applied over [t_k, t_k+1) = tau_(k-d)                 (d = 0: the torque just computed)

Every function takes the array module's `floor` (numpy or CasADi), so the compiled loop (step.py)
and the plain-Python engine (simulate.py) share one definition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class SensorModel:
    """A condition profile made concrete for one package and Ts (the loop's structure depends on it)."""

    resolution: tuple[float, ...]  # 2n: position quantum of q then q_m (0: exact)
    noise_std: float  # rad or m, after quantization
    alpha: float  # filtered-difference pole a (unused when exact_velocity)
    exact_velocity: bool
    delay: int  # samples
    Ts: float  # the sampling time the filter pole was computed for

    @classmethod
    def of(cls, profile: dict, joint_types, Ts: float) -> "SensorModel":
        per_turn = [2 * math.pi if kind == "revolute" else 1.0 for kind in joint_types]
        res = [span / profile[key] if profile[key] > 0 else 0.0
               for key in ("encoder_counts", "motor_encoder_counts") for span in per_turn]
        cutoff = float(profile["velocity_cutoff"])
        alpha = math.exp(-2 * math.pi * cutoff * Ts) if cutoff else 0.0
        return cls(tuple(res), float(profile["position_noise"]), alpha, cutoff == 0.0, int(profile["delay"]), float(Ts))

    @property
    def ideal(self) -> bool:
        return not any(self.resolution) and self.noise_std == 0 and self.exact_velocity and self.delay == 0

    def state_size(self, n: int) -> int:
        return 4 * n + self.delay * n


def quantize(p, resolution, floor):
    """Round each position to the nearest multiple of its resolution (0: unchanged)."""
    res = np.asarray(resolution, dtype=float)
    if not res.any():
        return p
    safe, exact = np.where(res > 0, res, 1.0), (res == 0).astype(float)
    if not isinstance(p, np.ndarray):
        safe, exact = ca.DM(safe), ca.DM(exact)
    return floor(p / safe + 0.5) * safe * (1 - exact) + p * exact


def filtered_difference(p, p_prev, v_prev, alpha: float, Ts: float):
    """v_k = a v_(k-1) + (1 - a) (p_k - p_(k-1)) / Ts (module docstring)."""
    return alpha * v_prev + (1.0 - alpha) * (p - p_prev) / Ts


def measure(model: SensorModel, x, noise, w, n: int, floor):
    """(y, p, v): the controller's input for true state x, this sample's noise (2n) and sensor state w."""
    positions = _cat(x[:n], x[2 * n:3 * n])
    p = quantize(positions, model.resolution, floor) + noise
    if model.exact_velocity:
        v = _cat(x[n:2 * n], x[3 * n:])
    else:
        v = filtered_difference(p, w[:2 * n], w[2 * n:4 * n], model.alpha, model.Ts)
    return _cat(p[:n], v[:n], p[n:], v[n:]), p, v


def delay_line(model: SensorModel, w, tau, n: int):
    """(applied torque, the buffer after this sample): the oldest waiting torque leaves, tau joins."""
    if model.delay == 0:
        return tau, w[4 * n:4 * n]
    buffer = w[4 * n:]
    return buffer[:n], _cat(buffer[n:], tau)


def initial_sensor_state(model: SensorModel, x0: np.ndarray, n: int) -> np.ndarray:
    """w at t = 0: the arm's positions as the previous measurement, its velocities, no torque waiting."""
    positions = np.concatenate([x0[:n], x0[2 * n:3 * n]])
    velocities = np.concatenate([x0[n:2 * n], x0[3 * n:]])
    return np.concatenate([quantize(positions, model.resolution, np.floor), velocities, np.zeros(model.delay * n)])


def with_sensors(model: SensorModel, c0: np.ndarray, rows: np.ndarray, x0: np.ndarray, n: int, seed):
    """A run's loop inputs with the sensors: c0 + the initial sensor state, the reference rows (steps, 5n) +
    the sample's position noise (2n); unchanged for an ideal model."""
    if model.ideal:
        return c0, rows
    return (np.concatenate([c0, initial_sensor_state(model, x0, n)]),
            np.concatenate([rows, noise_rows(model, rows.shape[0], n, seed)], axis=1))


def noise_rows(model: SensorModel, steps: int, n: int, seed) -> np.ndarray:
    """(steps, 2n) seeded white noise on the measured positions (`seed`: numpy.random.default_rng's)."""
    if model.noise_std == 0:
        return np.zeros((steps, 2 * n))
    return model.noise_std * np.random.default_rng(seed).standard_normal((steps, 2 * n))


def _cat(*parts):
    """Stack column vectors (numpy or CasADi); empty parts dropped (CasADi slices an empty one as 1 x 0)."""
    if all(isinstance(a, np.ndarray) for a in parts):
        return np.concatenate(parts)
    return ca.vertcat(*(a for a in parts if a.numel() > 0))
