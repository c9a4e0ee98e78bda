"""The generated plant as scipy's `solve_ivp` right-hand side, evaluated through a zero-copy buffer.

A DOP853 run at rtol 1e-11 calls it tens of thousands of times; a CasADi call with six numpy
arguments converts each to a DM (about 150 us), more than the plant itself costs.  The buffer
evaluates the very same Function on the same inputs (the same numbers, bit for bit).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def plant_rhs(plant: ca.Function, tau, truth: dict):
    """fun(t, x) = plant(x=x, tau=tau, **truth)["dx"] (tau and truth: P, K, Dm, Bm held)."""
    buffer, evaluate = plant.buffer()
    held = {name: np.ascontiguousarray(value, dtype=float) for name, value in (truth | {"tau": tau}).items()}
    x = np.empty(plant.size1_in("x"))
    dx = np.empty(plant.size1_out("dx"))
    for name, value in (held | {"x": x}).items():
        buffer.set_arg(plant.index_in(name), memoryview(value))
    buffer.set_res(plant.index_out("dx"), memoryview(dx))

    def fun(_t, z):
        x[:] = z
        evaluate()
        return dx.copy()

    fun.keep = (plant, buffer, held, x, dx)  # `evaluate` needs the buffer, the buffer these arrays: alive with fun
    return fun
