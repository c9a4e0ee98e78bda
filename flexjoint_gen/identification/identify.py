"""The identification stages in order: log -> signals -> observation -> least squares -> consistent -> motor side.

`identify(robot, log_path)` runs them on one fit log (and an optional validation log) and returns an
`Identification`; `report(stage, seconds)` is called after each stage (the CLI prints the lines).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..description import Robot
from ..toolchain import Report, stage_timer
from .consistent import ConsistentFit, consistent_fit
from .least_squares import Fit, fit, prediction_errors
from .log import read_log
from .observation import Observation, derive_model
from .signals import Signals, prepare
from .stiffness import MotorFit, motor_fit


@dataclass
class Identification:
    """Everything identified from a log, and the errors of each fit on the fit and validation logs."""

    robot: Robot
    observation: Observation
    signals: Signals
    least_squares: Fit
    consistent: ConsistentFit | None
    motor: MotorFit | None
    errors: dict  # {"fit"|"validation": {"least_squares"|"consistent": prediction_errors}}
    validation: Signals | None = None
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def chosen(self) -> np.ndarray:
        """beta of the model the outputs recommend: the consistent fit when it was run."""
        return self.consistent.beta if self.consistent is not None else self.least_squares.values


def identify(robot: Robot, log_path: str | Path, validate: str | Path | None = None, *,
             consistent: bool = True, cutoff: float | None = None, report: Report | None = None,
             observation: Observation | None = None) -> Identification:
    """Run every stage (module docstring); `consistent=False` stops at least squares."""
    timings: dict[str, float] = {}
    stage = stage_timer(timings, report)

    joints = tuple(j.name for j in robot.joints)
    with stage("log"):
        log = read_log(log_path, joints, need=("tau",))
        held_out = read_log(validate, joints, need=("tau",)) if validate is not None else None
    with stage("signals"):
        signals = prepare(log, cutoff)
        validation = prepare(held_out, signals.report["cutoff_hz"]) if held_out is not None else None
    with stage("regressor"):
        observation = observation or Observation(derive_model(robot))
        w = observation.matrix(signals["q"], signals["dq"], signals["ddq"])
    with stage("least_squares"):
        ls = fit(w, signals["tau"], observation.names)
    physical = None
    if consistent:
        with stage("consistent"):
            physical = consistent_fit(observation, ls)
    motor = None
    if signals.has("qm"):
        with stage("motor_side"):
            motor = motor_fit(signals, observation.velocity_scale)
    errors = {"fit": _errors(w, signals["tau"], ls, physical)}
    if validation is not None:
        w_val = observation.matrix(validation["q"], validation["dq"], validation["ddq"])
        errors["validation"] = _errors(w_val, validation["tau"], ls, physical)
    return Identification(robot, observation, signals, ls, physical, motor, errors, validation, timings)


def _errors(w, tau, ls: Fit, physical: ConsistentFit | None) -> dict:
    out = {"least_squares": prediction_errors(w, tau, ls.values)}
    if physical is not None:
        out["consistent"] = prediction_errors(w, tau, physical.beta)
    return out
