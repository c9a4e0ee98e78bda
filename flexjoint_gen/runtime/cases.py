"""The simulation cases a user runs from the CLI: the paper's two and two multi-joint ones.

regulation      q_d = target (the paper: 1 rad), Figures 1.1-1.2
tracking        q_d = amplitude cos(pi t / 2) (the paper), Figures 2.1-2.4
point_to_point  septic rest-to-rest 0 -> target over the first half of the run
sines           a sum of two sines per joint (different frequencies per joint)
"""

from __future__ import annotations

import numpy as np

from .references import Septic, cosine, sum_of_sines

CASES = ("regulation", "tracking", "point_to_point", "sines")
FIGURES = {"regulation": ("fig1_1", "fig1_2", "estimates", "torque"),
           "tracking": ("fig2_1", "fig2_2", "fig2_3", "fig2_4", "estimates", "torque"),
           "point_to_point": ("fig2_1", "fig2_2", "fig2_3", "estimates", "torque"),
           "sines": ("fig2_1", "fig2_2", "fig2_3", "estimates", "torque"),
           "reference": ("fig2_1", "fig2_2", "fig2_3", "estimates", "torque")}  # a user's trajectory file


RANGE_SHARE = 0.8  # a case moves a joint at most this share of the way from home to its nearer range end


def reference(case: str, n: int, t_end: float, target: float = 1.0, amplitude: float = 1.0, home=None,
              limits=None):
    """The case's q_d about `home` (default 0), each joint's excursion scaled into its range (`limits`:
    per joint (lower, upper) or None) so that it stays within RANGE_SHARE of the way to the nearer end."""
    home = np.zeros(n) if home is None else np.asarray(home, dtype=float)
    room = _room(home, limits, n)
    if case == "regulation":
        return home + _within(target, room)
    if case == "tracking":
        return cosine(n, amplitude=_within(amplitude, room), offset=home)
    if case == "point_to_point":
        return Septic(home, home + _within(target, room), duration=t_end / 2)
    if case == "sines":
        j = np.arange(n)
        amps = 0.3 * amplitude * np.ones((2, n))
        amps = amps * np.minimum(1.0, room / (2 * np.sum(amps, axis=0)))  # |q_d - home| <= 2 sum |a|
        omegas = np.vstack([0.8 + 0.15 * j, 1.9 + 0.1 * j])
        phases = np.vstack([0.3 * j, 1.0 + 0.5 * j])
        return sum_of_sines(home - np.sum(amps * np.cos(phases), axis=0), amps, omegas, phases)
    raise ValueError(f"unknown case {case!r}; choose from {', '.join(CASES)}")


def case_reference(pkg, case: str, t_end: float, target: float = 1.0, amplitude: float = 1.0):
    """A built-in case for a generated package: about its home pose, inside its joint ranges (as `simulate`
    and the CLI run it)."""
    return reference(case, pkg.N_JOINTS, t_end, target, amplitude, home=pkg.MODEL.get("home"),
                     limits=pkg.MODEL.get("position_limits"))


def _within(value: float, room: np.ndarray) -> np.ndarray:
    return np.sign(value) * np.minimum(abs(value), room)


def _room(home: np.ndarray, limits, n: int) -> np.ndarray:
    if limits is None:
        return np.full(n, np.inf)
    return np.array([np.inf if lim is None else RANGE_SHARE * min(lim[1] - h, h - lim[0])
                     for h, lim in zip(home, limits)])
