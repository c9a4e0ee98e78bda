"""Desired link trajectories q_d(t) in C^4 with their first four derivatives (eqs 4-6 and 34 need them).

A reference is a callable `ref(t) -> array (5, len(t), n)` holding q_d, q_d', q_d'', q_d''', q_d''''.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Derivatives = np.ndarray  # (5, N, n)


class Reference:
    """A q_d(t) evaluated on a whole time grid at once: `ref(t) -> (5, len(t), n)`."""


def _as_joint_vector(value, n: int, what: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        return np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise ValueError(f"{what}: expected a scalar or {n} values, got shape {arr.shape}")
    return arr


@dataclass(frozen=True)
class Constant(Reference):
    """Regulation: q_d = value (the paper's Figure 1.x uses q_d = 1 rad)."""

    value: np.ndarray

    def __call__(self, t: np.ndarray) -> Derivatives:
        out = np.zeros((5, len(t), len(self.value)))
        out[0] = self.value
        return out


@dataclass(frozen=True)
class SumOfSines(Reference):
    """q_d = offset + sum_k a_k cos(w_k t + p_k) per joint (each of shape (K, n))."""

    offset: np.ndarray
    amplitudes: np.ndarray
    omegas: np.ndarray
    phases: np.ndarray

    def __call__(self, t: np.ndarray) -> Derivatives:
        t = np.asarray(t, dtype=float)[None, :, None]
        angle = self.omegas[:, None] * t + self.phases[:, None]  # (K, N, n): wave j's samples contiguous
        cos, sin = np.cos(angle), np.sin(angle)  # d^k/dt^k cos = w^k (cos, -sin, -cos, sin, cos)[k]
        out = np.empty((5, t.shape[1], self.offset.shape[0]))
        for k, (wave, sign) in enumerate(((cos, 1), (sin, -1), (cos, -1), (sin, 1), (cos, 1))):
            weight = sign * self.amplitudes * self.omegas**k  # (K, n): the K waves summed one by one, in place
            np.multiply(wave[0], weight[0], out=out[k])
            for j in range(1, weight.shape[0]):
                out[k] += wave[j] * weight[j]
        out[0] += self.offset
        return out


def cosine(n: int, amplitude=1.0, omega=np.pi / 2, phase=0.0, offset=0.0) -> SumOfSines:
    """The paper's tracking reference q_d = cos(pi t / 2) (defaults), per joint."""
    one = lambda v, w: _as_joint_vector(v, n, w)[None, :]  # noqa: E731
    return SumOfSines(_as_joint_vector(offset, n, "offset"), one(amplitude, "amplitude"), one(omega, "omega"),
                      one(phase, "phase"))


def sum_of_sines(offset, amplitudes, omegas, phases) -> SumOfSines:
    arrays = [np.atleast_2d(np.asarray(a, dtype=float)) for a in (amplitudes, omegas, phases)]
    return SumOfSines(np.asarray(offset, dtype=float), *arrays)


@dataclass(frozen=True)
class Septic(Reference):
    """Smooth rest-to-rest point-to-point: q0 -> q1 over [t0, t0 + duration], C^4 at both ends.

    The septic 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 has zero velocity, acceleration and jerk at
    s = 0 and s = 1; its 4th derivative jumps there (piecewise continuous, bounded).
    """

    q0: np.ndarray
    q1: np.ndarray
    duration: float
    t0: float = 0.0

    COEFFS = np.array([0, 0, 0, 0, 35, -84, 70, -20], dtype=float)

    def __call__(self, t: np.ndarray) -> Derivatives:
        s = np.clip((np.asarray(t, dtype=float) - self.t0) / self.duration, 0.0, 1.0)
        inside = (np.asarray(t) > self.t0) & (np.asarray(t) < self.t0 + self.duration)
        poly = np.polynomial.Polynomial(self.COEFFS)
        out = np.empty((5, len(s), len(self.q0)))
        delta = self.q1 - self.q0
        for k in range(5):
            value = poly.deriv(k)(s) if k else poly(s)
            if k:
                value = np.where(inside, value, 0.0) / self.duration**k
            out[k] = np.outer(value, delta)
        out[0] += self.q0
        return out


@dataclass(frozen=True)
class FromCallable(Reference):
    """A user function t -> (q_d, q_d', q_d'', q_d''', q_d'''') of n-vectors, evaluated per sample."""

    fn: Callable[[float], tuple]
    n: int

    def __call__(self, t: np.ndarray) -> Derivatives:
        out = np.empty((5, len(t), self.n))
        for i, ti in enumerate(t):
            values = self.fn(float(ti))
            if len(values) != 5:
                raise ValueError("a reference callable must return (q_d, q_d', q_d'', q_d''', q_d'''')")
            for k in range(5):
                out[k, i] = np.broadcast_to(np.asarray(values[k], dtype=float), (self.n,))
        return out


def sample_rows(values: Derivatives) -> np.ndarray:
    """(5, N, n) -> (N, 5n): per sample the step Functions' `ref` input, q_d and its derivatives."""
    return values.transpose(1, 0, 2).reshape(values.shape[1], -1)


def as_reference(reference, n: int):
    """Accept a reference object, a number/array (constant) or a callable returning 5 values."""
    if isinstance(reference, Reference):
        return reference
    if callable(reference):
        return FromCallable(reference, n)
    return Constant(_as_joint_vector(reference, n, "reference"))
