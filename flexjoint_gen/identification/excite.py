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
the whole admissible motion.  The optimisation is L-BFGS-B from a seeded random start, with the
gradient of log cond(W) by the chain rule (`Cost`): the eigenvectors of the extreme eigenvalues of
the column-normalised W^T W give d/dW; W's derivatives along each joint's q, q', q'' come from one
stacked evaluation of W at 6n perturbed copies of the samples (central differences: W at sample k
depends on sample k alone); the series is linear in the coefficients.  That is 6n + 1 evaluations
of W per gradient instead of one condition number per coefficient (2 n L + 1).  While optimising,
the tightest limit (a maximum over samples, joints and limits: kinks that stall the line search)
is the smooth SOFT_PEAK-norm of the limit ratios (>= the maximum, equal to it within a few %);
the result is scaled with the exact maximum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from .least_squares import scaled_condition_number

if TYPE_CHECKING:  # the observation matrix is symbolic (sympy): not imported to build the CLI's parser
    from .observation import Observation

DEFAULT_RANGE = np.pi / 2  # rad (m for prismatic) either side of the middle when a joint has no limits
RANGE_MARGIN = 0.9  # use this share of each joint's half range
SAMPLES = 240  # points along the trajectory where W is evaluated during the optimisation
DENSE_SAMPLES = 200_001  # points where the final trajectory's limits are checked
STEP = 1e-6  # rad (m): the central-difference step of W along q, q', q''
SOFT_PEAK = 100.0  # the p of the p-norm standing in for the tightest limit during the optimisation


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
        problems = [f"{label}: {name}: must be a finite number > 0, got {getattr(self, name):g}"
                    for name in ("duration", "base_frequency", "max_velocity", "max_acceleration")
                    if not 0 < getattr(self, name) < np.inf]
        if self.harmonics < 1:
            problems.append(f"{label}: harmonics: must be >= 1, got {self.harmonics}")
        if self.iterations < 0:
            problems.append(f"{label}: iterations: must be >= 0, got {self.iterations}")
        if self.seed < 0:
            problems.append(f"{label}: seed: must be >= 0, got {self.seed}")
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


class Cost:
    """log cond(W) of the feasibility-scaled series with coefficients x, and its gradient (module docstring)."""

    def __init__(self, observation: Observation, settings: Excitation):
        self.observation, self.settings = observation, settings
        self.n = observation.n
        self.middle, self.half = joint_ranges(observation)
        self.t = np.linspace(0.0, settings.duration, SAMPLES)
        self.shape = (self.n, 2 * settings.harmonics)
        # the series is linear in each joint's coefficients: q_j - c_j = basis[0] @ x_j, q'_j, q''_j likewise
        two_l = self.shape[1]
        self.basis = fourier(np.eye(two_l), settings, self.t, np.zeros(two_l))  # 3 x (SAMPLES, 2L)

    def motion(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, dq, ddq = (b @ c.T for b in self.basis)
        return self.middle + q, dq, ddq

    def scaled(self, x: np.ndarray) -> np.ndarray:
        c = x.reshape(self.shape)
        return c * feasible_scale(*self.motion(c), self.middle, self.half, self.settings)

    def value(self, x: np.ndarray) -> float:
        return float(np.log(condition_number(self.observation, *self.motion(self.scaled(x)))))

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """(log cond(W), its gradient with respect to x)."""
        c = x.reshape(self.shape)
        peak, peak_gradient = self._peak(c)
        c = c / peak
        motion = self.motion(c)
        w = self.observation.matrix(*motion)
        count, n, p = w.shape
        a = w.reshape(count * n, p)
        normal = a.T @ a
        norms = np.sqrt(np.maximum(np.diag(normal), 1e-300))
        unit = normal / np.outer(norms, norms)
        eig, vectors = np.linalg.eigh(unit)
        eig = np.maximum(eig, 1e-300)  # a rank-deficient W: a huge, finite cost
        low, high = vectors[:, 0], vectors[:, -1]
        value = 0.5 * float(np.log(eig[-1] / eig[0]))
        d_unit = 0.5 * (np.outer(high, high) / eig[-1] - np.outer(low, low) / eig[0])
        d_normal = d_unit / np.outer(norms, norms) - np.diag(np.diag(d_unit @ unit) / norms**2)
        d_w = (2.0 * a @ d_normal).reshape(count, n, p)
        d_c = sum(np.einsum("sj,sl->jl", d_kind, b) for d_kind, b in zip(self._along(motion, d_w), self.basis))
        d_x = d_c / peak - float(np.sum(d_c * c)) / peak * peak_gradient  # c = x / peak(x), peak homogeneous
        return value, d_x.ravel()

    def _along(self, motion, d_w: np.ndarray) -> list[np.ndarray]:
        """sum over W's entries of dcost/dW times dW/d(q_j, q'_j, q''_j) per sample: 3 x (SAMPLES, n)."""
        count, n = motion[0].shape
        copies = [[m.copy() for m in motion] for _ in range(6 * n)]
        for kind in range(3):
            for j in range(n):
                for sign, copy in ((1.0, copies[6 * j + 2 * kind]), (-1.0, copies[6 * j + 2 * kind + 1])):
                    copy[kind][:, j] += sign * STEP
        stacked = [np.concatenate([copy[kind] for copy in copies]) for kind in range(3)]
        w = self.observation.matrix(*stacked).reshape(6 * n, count, n, -1)
        slope = np.einsum("ksip,sip->ks", w[0::2] - w[1::2], d_w) / (2 * STEP)  # (3n, SAMPLES), k = 3 j + kind
        return [slope[kind::3].T for kind in range(3)]

    def _peak(self, c: np.ndarray) -> tuple[float, np.ndarray]:
        """The SOFT_PEAK-norm of every limit ratio (|q - c| / half range, |q'| / v_max, |q''| / a_max at every
        sample; homogeneous of degree 1 in c, like the maximum it stands for) and its gradient (n, 2L)."""
        bounds = (self.half, np.full(self.n, self.settings.max_velocity),
                  np.full(self.n, self.settings.max_acceleration))
        ratios = [(b @ c.T) / bound for b, bound in zip(self.basis, bounds)]  # signed, (SAMPLES, n) each
        top = max(float(np.max(np.abs(r))) for r in ratios)
        if top == 0:
            return 1e-12, np.zeros_like(c)
        soft = top * sum(float(np.sum((np.abs(r) / top) ** SOFT_PEAK)) for r in ratios) ** (1 / SOFT_PEAK)
        # d soft / d |ratio_i| = (|ratio_i| / soft)^(p - 1)
        gradient = sum(((np.abs(r) / soft) ** (SOFT_PEAK - 1) * np.sign(r) / bound).T @ b
                       for r, bound, b in zip(ratios, bounds, self.basis))
        return soft, gradient


def optimise(observation: Observation, settings: Excitation = Excitation(), report=None) -> tuple[np.ndarray, dict]:
    """Feasibility-scaled coefficients (n, 2L) minimising the condition number; a dict of what was found."""
    from scipy.optimize import minimize

    settings.check()
    middle, half = joint_ranges(observation)
    cost = Cost(observation, settings)
    x0 = np.random.default_rng(settings.seed).normal(size=cost.shape).ravel()
    start = float(np.exp(cost.value(x0)))
    calls = [0]

    def progress(intermediate_result):
        calls[0] += 1
        if report is not None:
            report(f"iteration {calls[0]}/{settings.iterations}: condition number "
                   f"{np.exp(intermediate_result.fun):.4g} (smooth limit)")

    result = minimize(cost, x0, jac=True, method="L-BFGS-B", callback=progress,
                      options={"maxiter": settings.iterations})
    found = float(np.exp(cost.value(result.x)))  # with the exact tightest limit
    best = cost.scaled(result.x if found <= start else x0)
    dense = np.linspace(0.0, settings.duration, DENSE_SAMPLES)  # the limits hold between the optimiser's points too
    best = best * min(1.0, feasible_scale(*fourier(best, settings, dense, middle), middle, half, settings))
    return best, {"condition_number_start": start, "condition_number": min(found, start),
                  "iterations": int(result.nit)}


def trajectory_rows(coefficients: np.ndarray, settings: Excitation, middle: np.ndarray,
                    step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t, q, q', q'' of the trajectory sampled every `step` seconds, end included."""
    t = np.linspace(0.0, settings.duration, int(round(settings.duration / step)) + 1)
    return (t, *fourier(coefficients, settings, t, middle))
