"""Exciting trajectories: finite Fourier series optimised for the condition number of the observation matrix.

Per joint j (Swevers, Ganseman, De Schutter, Van Brussel, "Generation of periodic and optimal
robot excitation trajectories", 1997),

    f_j(t) = sum_{l=1}^{L} a_jl / (l w_f) sin(l w_f t) - b_jl / (l w_f) cos(l w_f t),
    q_j(t) = c_j + r(t) (f_j(t) - f_j(0)),

with c_j the middle of the joint's range and r(t) a cosine ramp (0 -> 1 over the first `ramp`
seconds, 1 -> 0 over the last, its rate a raised cosine: `_ramp`), so the trajectory starts and
ends at rest at c_j.  The coefficients minimise the condition number of the observation matrix W
(observation.py, unit-norm columns) sampled along the trajectory; every candidate is first scaled so that its tightest
limit (joint range, velocity, acceleration) is reached exactly, which keeps it feasible and uses
the whole admissible motion.  The optimisation is L-BFGS-B from a seeded random start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .least_squares import scaled_condition_number
from .observation import Observation

DEFAULT_RANGE = np.pi / 2  # rad (m for prismatic) either side of the middle when a joint has no limits
RANGE_MARGIN = 0.9  # use this share of each joint's half range
SAMPLES = 240  # points along the trajectory where W is evaluated during the optimisation
DENSE_SAMPLES = 200_001  # points where the final trajectory's limits are checked


@dataclass(frozen=True)
class Excitation:
    """The settings of an exciting trajectory (module docstring)."""

    duration: float = 20.0  # s
    base_frequency: float = 0.1  # Hz
    harmonics: int = 5
    ramp: float = 1.0  # s
    max_velocity: float = 1.0  # rad/s (m/s)
    max_acceleration: float = 3.0  # rad/s^2 (m/s^2)
    iterations: int = 60
    seed: int = 0

    def check(self, label: str = "excite") -> None:
        problems = [f"{label}: {name}: must be > 0, got {getattr(self, name):g}"
                    for name in ("duration", "base_frequency", "max_velocity", "max_acceleration")
                    if not getattr(self, name) > 0]
        if self.harmonics < 1:
            problems.append(f"{label}: harmonics: must be >= 1, got {self.harmonics}")
        if not 0 <= 2 * self.ramp < self.duration:
            problems.append(f"{label}: ramp: 2 x {self.ramp:g} s must be shorter than the duration")
        if problems:
            raise ConfigError(problems)


def joint_ranges(observation: Observation) -> tuple[np.ndarray, np.ndarray]:
    """(middle, usable half range) per joint, from the description's limits (DEFAULT_RANGE where none)."""
    middle, half = [], []
    for joint in observation.model.robot.joints:
        lower, upper = joint.limits if joint.limits else (-DEFAULT_RANGE, DEFAULT_RANGE)
        middle.append(0.5 * (lower + upper))
        half.append(RANGE_MARGIN * 0.5 * (upper - lower))
    return np.array(middle), np.array(half)


def fourier(coefficients: np.ndarray, settings: Excitation, t: np.ndarray,
            middle: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q', q'' (N, n) of the series with coefficients (n, 2L) = [a | b] (module docstring)."""
    n, two_l = coefficients.shape
    a, b = coefficients[:, :two_l // 2], coefficients[:, two_l // 2:]
    w = 2 * np.pi * settings.base_frequency * np.arange(1, two_l // 2 + 1)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    f = (s / w) @ a.T - (c / w) @ b.T
    df = c @ a.T + s @ b.T
    ddf = (-s * w) @ a.T + (c * w) @ b.T
    f = f - ((-1 / w) @ b.T)  # f - f(0)
    r, dr, ddr = _ramp(t, settings)
    q = middle + r[:, None] * f
    dq = dr[:, None] * f + r[:, None] * df
    ddq = ddr[:, None] * f + 2 * dr[:, None] * df + r[:, None] * ddf
    return q, dq, ddq


def _ramp(t: np.ndarray, settings: Excitation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """r(t) = s - sin(2 pi s) / (2 pi), s = t / T_r, at the start (mirrored at the end, 1 between); derivatives.

    Its rate is a raised cosine, (1 - cos(2 pi s)) / T_r: r' and r'' vanish at both ends of the ramp, so
    the trajectory's acceleration is continuous.
    """
    r, dr, ddr = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    if settings.ramp <= 0:
        return r, dr, ddr
    w = 2 * np.pi / settings.ramp
    for mask, tau, sign in ((t < settings.ramp, t, 1.0), (t > settings.duration - settings.ramp,
                                                           settings.duration - t, -1.0)):
        x = tau[mask]
        r[mask] = x / settings.ramp - np.sin(w * x) / (2 * np.pi)
        dr[mask] = sign * (1 - np.cos(w * x)) / settings.ramp
        ddr[mask] = w * np.sin(w * x) / settings.ramp
    return r, dr, ddr


def feasible_scale(q, dq, ddq, middle, half, settings: Excitation) -> float:
    """The factor that brings the tightest limit of this motion exactly to its bound."""
    peaks = [np.max(np.abs(q - middle) / half), np.max(np.abs(dq)) / settings.max_velocity,
             np.max(np.abs(ddq)) / settings.max_acceleration]
    return 1.0 / max(max(peaks), 1e-12)


def condition_number(observation: Observation, q, dq, ddq) -> float:
    return scaled_condition_number(observation.matrix(q, dq, ddq).reshape(-1, len(observation.names)))


def optimise(observation: Observation, settings: Excitation = Excitation(), report=None) -> tuple[np.ndarray, dict]:
    """Feasibility-scaled coefficients (n, 2L) minimising the condition number; a dict of what was found."""
    from scipy.optimize import minimize

    settings.check()
    n = observation.n
    middle, half = joint_ranges(observation)
    t = np.linspace(0.0, settings.duration, SAMPLES)
    shape = (n, 2 * settings.harmonics)

    def scaled(x: np.ndarray) -> np.ndarray:
        c = x.reshape(shape)
        return c * feasible_scale(*fourier(c, settings, t, middle), middle, half, settings)

    def cost(x: np.ndarray) -> float:
        return float(np.log(condition_number(observation, *fourier(scaled(x), settings, t, middle))))

    x0 = np.random.default_rng(settings.seed).normal(size=shape).ravel()
    start = float(np.exp(cost(x0)))
    calls = [0]

    def progress(xk):
        calls[0] += 1
        if report is not None:
            report(f"iteration {calls[0]}/{settings.iterations}: condition number {np.exp(cost(xk)):.4g}")

    result = minimize(cost, x0, method="L-BFGS-B", callback=progress, options={"maxiter": settings.iterations})
    best = scaled(result.x if result.fun <= cost(x0) else x0)
    dense = np.linspace(0.0, settings.duration, DENSE_SAMPLES)  # the limits hold between the optimiser's points too
    best = best * min(1.0, feasible_scale(*fourier(best, settings, dense, middle), middle, half, settings))
    return best, {"condition_number_start": start, "condition_number": float(np.exp(min(result.fun, cost(x0)))),
                  "iterations": int(result.nit)}


def trajectory_rows(coefficients: np.ndarray, settings: Excitation, middle: np.ndarray,
                    step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t, q, q', q'' of the trajectory sampled every `step` seconds, end included."""
    t = np.linspace(0.0, settings.duration, int(round(settings.duration / step)) + 1)
    return (t, *fourier(coefficients, settings, t, middle))
