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
           "sines": ("fig2_1", "fig2_2", "fig2_3", "estimates", "torque")}


def reference(case: str, n: int, t_end: float, target: float = 1.0, amplitude: float = 1.0):
    if case == "regulation":
        return np.full(n, target)
    if case == "tracking":
        return cosine(n, amplitude=amplitude)
    if case == "point_to_point":
        return Septic(np.zeros(n), np.full(n, target), duration=t_end / 2)
    if case == "sines":
        j = np.arange(n)
        amps = 0.3 * amplitude * np.ones((2, n))
        omegas = np.vstack([0.8 + 0.15 * j, 1.9 + 0.1 * j])
        phases = np.vstack([0.3 * j, 1.0 + 0.5 * j])
        return sum_of_sines(-np.sum(amps * np.cos(phases), axis=0), amps, omegas, phases)
    raise ValueError(f"unknown case {case!r}; choose from {', '.join(CASES)}")
