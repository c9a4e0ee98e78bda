"""Synthetic logs: a generated package's plant driven along a trajectory, then logged the way real arms log.

The plant is the package's `<robot>_plant` Function (eqs 1-2 of "Adaptive Control of Flexible Joint
Robot Manipulators", Chien & Huang: the rigid link under the spring torque K (q_m - q), the motor
D_m q_m'' + B_m q_m' + K (q_m - q) = u), integrated by RK4 at the control rate.  The motor torque is
the flexible-joint feedforward of the desired trajectory (link torque from the regressor,
q_m = q + tau / K, u = D_m q_m'' + B_m q_m' + tau) plus a motor-side PD, so the arm follows the
trajectory closely and every sample obeys the plant.  `messy_log` then degrades the samples as a
non-real-time logger does (`Mess`): repeated rows, skipped ticks, jittered stamps, torque offsets,
noise and a delayed velocity channel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..description.friction import COULOMB_PARAMETER
from ..toolchain import write_atomically

if TYPE_CHECKING:  # symbolic (sympy): not imported to build the CLI's parser
    from .observation import Observation

SUBSTEPS = 4  # RK4 substeps per control period


@dataclass(frozen=True)
class Mess:
    """What a non-real-time logger does to the samples (defaults: the figures of a real 1 kHz arm log)."""

    duplicate_fraction: float = 0.06  # rows repeated exactly
    skip_fraction: float = 0.05  # rows whose next tick is skipped (gap of 2-8 ticks)
    stamp_jitter: float = 0.15e-3  # s, uniform +- on every time stamp
    offset: float = 0.4  # N m: torque-sensor offsets drawn uniform in +- this
    torque_noise: float = 0.3  # N m, Gaussian standard deviation of tau and u
    position_noise: float = 1e-5  # rad, encoder noise
    velocity_lag: float = 3e-3  # s: the logged velocities are this old


@dataclass(frozen=True)
class Motion:
    """Clean samples of a plant run: t (N,), q, dq, qm, dqm, tau (link side, K (q_m - q)), u (motor), each (N, n)."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qm: np.ndarray
    dqm: np.ndarray
    tau: np.ndarray
    u: np.ndarray


def simulate_plant(plant: ca.Function, observation: Observation, p_base: np.ndarray, flex: dict,
                   t: np.ndarray, q_d: np.ndarray, dq_d: np.ndarray, ddq_d: np.ndarray) -> Motion:
    """Drive the plant (true base parameters p_base, flex = {K, Dm, Bm}) along q_d (module docstring)."""
    n = observation.n
    step = float(t[1] - t[0])
    k, dm, bm = (np.asarray(flex[key], dtype=float) for key in ("K", "Dm", "Bm"))
    beta = np.concatenate([np.asarray(p_base)[observation.rigid_rows], _friction(observation, p_base, "FV"),
                           _friction(observation, p_base, COULOMB_PARAMETER), np.zeros(n)])
    tau_d = observation.matrix(q_d, dq_d, ddq_d) @ beta
    qm_d = q_d + tau_d / k
    dqm_d = np.gradient(qm_d, step, axis=0)
    u_ff = dm * np.gradient(dqm_d, step, axis=0) + bm * dqm_d + tau_d
    kp = 0.5 * k
    kd = 1.4 * np.sqrt(kp * dm)
    x = ca.SX.sym("x", 4 * n)
    ref = ca.SX.sym("ref", 3 * n)  # u_ff, qm_d, dqm_d held over the period
    u = ref[:n] + kp * (ref[n:2 * n] - x[2 * n:3 * n]) + kd * (ref[2 * n:] - x[3 * n:])

    def f(state):
        return plant(x=state, tau=u, P=p_base, K=k, Dm=dm, Bm=bm)["dx"]

    h = step / SUBSTEPS
    state = x
    d = ca.Function("d", [x, ref], [f(x)])
    for _ in range(SUBSTEPS):
        k1 = d(state, ref)
        k2 = d(state + h / 2 * k1, ref)
        k3 = d(state + h / 2 * k2, ref)
        k4 = d(state + h * k3, ref)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    one = ca.Function("one", [x, ref], [state, u])
    refs = np.column_stack([u_ff, qm_d, dqm_d]).T
    x0 = np.concatenate([q_d[0], dq_d[0], qm_d[0], dqm_d[0]])
    states, torques = one.mapaccum("run", len(t) - 1)(x0, refs[:, :-1])
    states = np.column_stack([x0, np.array(states)]).T
    torques = np.array(torques).T
    torques = np.vstack([torques, torques[-1]])
    q, dq, qm, dqm = (states[:, j * n:(j + 1) * n] for j in range(4))
    return Motion(t, q, dq, qm, dqm, k * (qm - q), torques)


def _friction(observation: Observation, p_base: np.ndarray, prefix: str) -> np.ndarray:
    """F_v (prefix FV) or F_c (FC) per joint from the base vector, zero where the regressor has none."""
    names = observation.model.base.names
    return np.array([p_base[names.index(f"{prefix}{j + 1}")] if f"{prefix}{j + 1}" in names else 0.0
                     for j in range(observation.n)])


def messy_log(motion: Motion, joint_names: tuple[str, ...], rng: np.random.Generator,
              mess: Mess = Mess(), offsets: np.ndarray | None = None) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(header, rows, the torque offsets added) of a CSV log of `motion` degraded by `mess` (module docstring).

    `offsets`: the torque sensors' offsets (the same sensors log every run); drawn when not given.
    """
    count, n = motion.q.shape
    step = float(motion.t[1] - motion.t[0])
    ticks = [0]
    while True:
        gap = int(rng.integers(2, 9)) if rng.random() < mess.skip_fraction else 1
        if ticks[-1] + gap >= count:
            break
        ticks.append(ticks[-1] + gap)
    ticks = np.array(ticks)
    lag = int(round(mess.velocity_lag / step))
    offsets = rng.uniform(-mess.offset, mess.offset, n) if offsets is None else np.asarray(offsets, dtype=float)
    m = len(ticks)
    columns = {"q": motion.q[ticks] + rng.normal(0, mess.position_noise, (m, n)),
               "dq": motion.dq[np.maximum(ticks - lag, 0)],
               "qm": motion.qm[ticks] + rng.normal(0, mess.position_noise, (m, n)),
               "tau": motion.tau[ticks] + offsets + rng.normal(0, mess.torque_noise, (m, n)),
               "u": motion.u[ticks] + rng.normal(0, mess.torque_noise, (m, n))}
    stamps = motion.t[ticks] + rng.uniform(-mess.stamp_jitter, mess.stamp_jitter, m)
    stamps[1:] = np.maximum(stamps[1:], stamps[:-1] + 1e-6)  # jitter never reorders the rows
    header = ["t"] + [f"{s}_{name}" for s in columns for name in joint_names]
    rows = np.column_stack([stamps] + [columns[s] for s in columns])
    repeat = np.flatnonzero(rng.random(m) < mess.duplicate_fraction)
    order = np.sort(np.concatenate([np.arange(m), repeat]))
    return header, rows[order], offsets


def write_csv(path, header: list[str], rows: np.ndarray) -> str:
    """The CSV text (header, then rows with 17 significant digits) written to `path`; returns the text."""
    lines = [",".join(header)] + [",".join(f"{v:.17g}" for v in row) for row in rows]
    text = "\n".join(lines) + "\n"
    write_atomically(path, lambda staging: staging.write_text(text, encoding="utf-8"))
    return text
