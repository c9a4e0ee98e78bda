"""`SimulationResult`: the logged closed loop of one simulation and its metrics.

Every array is sampled at the controller instants t_k = k Ts; the state is the
one measured at t_k and tau the torque held over [t_k, t_k + Ts).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..controllers import DEFAULT

FINAL_WINDOW = 2.0  # seconds averaged by final_error
ARRAYS = ("t", "q", "dq", "qm", "dqm", "qd", "qmd", "tau", "stage", "P_hat", "Kl_hat", "Km_hat", "xi", "s", "sm")


@dataclass
class SimulationResult:
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qm: np.ndarray
    dqm: np.ndarray
    qd: np.ndarray
    qmd: np.ndarray  # the desired motor position q_md^ of eq 34, the step output and log field `qmd`
    tau: np.ndarray
    stage: np.ndarray  # 1 or 2 (adaptive/known), 2 - sigma in [1, 2] for the blend rule, 0 for the PD baseline
    P_hat: np.ndarray
    Kl_hat: np.ndarray
    Km_hat: np.ndarray
    xi: np.ndarray
    s: np.ndarray
    sm: np.ndarray
    controller: str = DEFAULT
    switching: str = "literal"  # "none" for the PD baseline; the known-parameter law switches literally
    Ts: float = 0.0  # the controller's sampling time
    parameter_names: tuple[str, ...] = ()
    true_parameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    true_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per joint, inf: none (empty: none)
    position_limits: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (n, 2), +-inf: none
    joint_names: tuple[str, ...] = ()
    diverged: bool = False
    message: str = ""
    metrics: dict = field(default_factory=dict)

    def __post_init__(self):
        steps = self.t.shape[0]
        for name in ARRAYS[1:]:
            value = getattr(self, name)
            if value.shape[0] != steps:
                raise ValueError(f"SimulationResult.{name}: {value.shape[0]} samples, t has {steps}")
        self.metrics = compute_metrics(self)

    @property
    def nsamples(self) -> int:
        return self.t.shape[0]

    @property
    def njoints(self) -> int:
        return self.q.shape[1]

    @property
    def e(self) -> np.ndarray:
        """Link error e = q_d - q (eq 7)."""
        return self.qd - self.q

    @property
    def em(self) -> np.ndarray:
        """Motor error against the estimated desired motor position, e_m^ = q_md^ - q_m (eq 35)."""
        return self.qmd - self.qm

    def plot(self, kind: str, path: str | Path | None = None, title: str | None = None, case: str | None = None):
        """Paper-style figure (see flexjoint_gen.plotting.figures.FIGURES) titled for `case` (runtime/cases.py)
        unless `title` is given; returns the matplotlib Figure."""
        from ..plotting import figures

        return figures.plot(self, kind, path, title, case)

    def to_csv(self, path: str | Path, every: int = 1) -> None:
        """Every array as columns, one row per `every`-th sample (every = 10 at 5 kHz: a 500 Hz log)."""
        columns, header = [], []
        for name in ARRAYS:
            value = getattr(self, name)
            value = value[:, None] if value.ndim == 1 else value
            for j in range(value.shape[1]):
                columns.append(value[:, j])
                header.append(name if value.shape[1] == 1 and name in ("t", "stage") else f"{name}[{j}]")
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            writer.writerows(np.column_stack(columns)[::every].tolist())


def saturated(tau: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Per sample: is any joint at its torque limit?  (The step Functions clip tau to exactly the limit.)"""
    limit = np.broadcast_to(np.inf if limit.size == 0 else limit, tau.shape[1:])
    return np.any(np.abs(tau) >= limit * (1 - 1e-12), axis=1)


def compute_metrics(res: SimulationResult) -> dict:
    """final_error, itae, rms_error, max_abs_torque, torque_limit, time_saturated, time_saturated_final,
    max_deflection, stage_switches, time_in_stage, diverged, per joint final_error_joint,
    rms_error_joint, peak_torque_joint, and position_limit_violated with its first joint and time.

    Stages are counted as integers: a blended sample (stage 2 - sigma < 2) counts as stage 1.
    torque_limit is per joint (None: no limit); time_saturated the seconds with any joint at its
    limit, time_saturated_final those within the final-error window (the last FINAL_WINDOW s).
    """
    if res.nsamples == 0:
        return {"diverged": res.diverged}
    ts = res.Ts or (float(res.t[1] - res.t[0]) if res.nsamples > 1 else 0.0)
    e = res.e
    abs_e, e2, abs_tau = np.abs(e), e * e, np.abs(res.tau)
    window = res.t >= res.t[-1] + ts - FINAL_WINDOW - 1e-9
    stage = res.stage.astype(int)
    limit = res.torque_limit if res.torque_limit.size else np.full(res.njoints, np.inf)
    at_limit = saturated(res.tau, limit)
    return {
        "final_error": float(np.max(np.mean(abs_e[window], axis=0))),
        "itae": float(np.sum(res.t[:, None] * abs_e) * ts),  # summed over the joints
        "rms_error": float(np.sqrt(np.mean(e2))),
        "max_abs_torque": float(np.max(abs_tau)),
        "torque_limit": [float(v) if np.isfinite(v) else None for v in limit],
        "time_saturated": float(np.count_nonzero(at_limit) * ts),
        "time_saturated_final": float(np.count_nonzero(at_limit[window]) * ts),
        "max_deflection": float(np.max(np.abs(res.q - res.qm))),
        "stage_switches": int(np.count_nonzero(np.diff(stage))),
        "time_in_stage": {"1": float(np.count_nonzero(stage == 1) * ts), "2": float(np.count_nonzero(stage == 2) * ts)},
        "diverged": bool(res.diverged),
        "t_end": float(res.t[-1] + ts),
        "final_error_joint": [float(v) for v in np.mean(abs_e[window], axis=0)],
        "rms_error_joint": [float(v) for v in np.sqrt(np.mean(e2, axis=0))],
        "peak_torque_joint": [float(v) for v in np.max(abs_tau, axis=0)],
        **position_limit_metrics(res),
    }


def position_limit_metrics(res: SimulationResult) -> dict:
    """position_limit_violated, and the first joint and time a link position left its range."""
    if not res.position_limits.size:
        return {"position_limit_violated": False, "position_limit_joint": None, "position_limit_time": None}
    lower, upper = res.position_limits[:, 0], res.position_limits[:, 1]
    outside = (res.q < lower) | (res.q > upper)
    if not outside.any():
        return {"position_limit_violated": False, "position_limit_joint": None, "position_limit_time": None}
    k, j = np.argwhere(outside)[0]
    name = res.joint_names[j] if res.joint_names else str(j + 1)
    return {"position_limit_violated": True, "position_limit_joint": name, "position_limit_time": float(res.t[k])}
