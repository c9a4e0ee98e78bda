"""Study: a `SweepSpec` and a generated package -> the inputs of every simulation of the sweep.

Sample i takes grid point i mod (grid size) and draws its random inputs from
`numpy.random.default_rng([seed, i])`, so the table does not depend on the
number of workers or on how a resumed run regroups the samples.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..controllers import ControllerConfig, default_controller, fastest_mode, safeguard_set
from ..description.conditions import IDEAL
from ..errors import SpecError
from ..runtime.config import arm_data, controller_config
from ..runtime.substeps import default_substeps, stable_substeps
from .spec import SweepSpec


@dataclass(frozen=True)
class SampleInputs:
    """Everything one simulation of a sweep needs; P_error, K_error are relative to the true values."""

    index: int
    controller: str
    switching: str
    safeguards: str
    reference: str
    stiffness_scale: float
    conditions: str
    payload: float
    friction_scale: float
    gains: tuple[tuple[str, float], ...]
    P_error: tuple[float, ...]
    K_error: tuple[float, ...]
    substeps: int
    under_resolved: bool


def sample_inputs(spec: SweepSpec, pkg) -> list[SampleInputs]:
    """The spec's samples for a generated package, in index order (module docstring)."""
    base = controller_config(pkg)
    defaults = {"controller": default_controller(pkg.MODEL["controller"]["table"]), "switching": base.switching,
                "safeguards": "description", "reference": "regulation", "stiffness_scale": 1.0, "conditions": "ideal",
                "payload": 0.0, "friction_scale": 1.0}
    profiles = pkg.MODEL.get("conditions") or {"ideal": None}
    for axis in (a for a in spec.axes if a.name == "conditions"):
        unknown = [v for v in (axis.bounds if axis.is_random else axis.values) if v not in profiles]
        if unknown:
            raise SpecError([f"axes.conditions: {', '.join(unknown)}: not a profile of {pkg.NAME}'s description "
                             f"(profiles: {', '.join(profiles)})"])
    grid_axes = [a for a in spec.axes if not a.is_random]
    cells = list(itertools.product(*(a.values for a in grid_axes)))
    n, r = pkg.N_JOINTS, len(pkg.BASE_PARAMETER_NAMES)
    default_error = _default_estimate_error(pkg, base)
    frozen = base.adapted == 0  # the known entries of [P; K]: their initial estimate has no error
    omega, nominal = fastest_mode(arm_data(pkg)), default_substeps(pkg, spec.Ts)
    samples = []
    for i in range(spec.samples):
        rng = np.random.default_rng([spec.seed, i])
        values = defaults | dict(zip((a.name for a in grid_axes), cells[i % len(cells)], strict=True))
        for axis in (a for a in spec.axes if a.is_random):
            values[axis.name] = axis.draw(rng, r + n if axis.name == "estimate_error" else None)
        error = np.broadcast_to(values.get("estimate_error", default_error), (r + n,)).copy()
        error[frozen] = 0.0
        scale = float(values["stiffness_scale"])
        substeps, under = substeps_for(scale, omega, spec.Ts, nominal, spec.max_substeps)
        controller = base.default if values["controller"] == "default" else values["controller"]
        samples.append(SampleInputs(
            i, controller, values["switching"], values["safeguards"], values["reference"], scale,
            values["conditions"], float(values["payload"]), float(values["friction_scale"]),
            tuple((g, float(values[f"gains.{g}"])) for g in spec.gain_names),
            tuple(float(e) for e in error[:r]), tuple(float(e) for e in error[r:]), substeps, under))
    return samples


def _default_estimate_error(pkg, base: ControllerConfig) -> np.ndarray:
    """Without an estimate_error axis: the description's initial estimates, as errors relative to the truth."""
    p_true = np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float)
    p_error = np.divide(base.P_hat0, p_true, out=np.ones_like(p_true), where=p_true != 0) - 1.0
    return np.concatenate([p_error, base.K_hat0 / np.asarray(pkg.STIFFNESS) - 1.0])


def substeps_for(scale: float, omega: float, Ts: float, nominal: int, cap: int) -> tuple[int, bool]:
    """Substeps of the runtime's integrator for a stiffness scale: the fastest spring mode grows as sqrt(scale).

    The nominal count (what `simulate` picks from the error, runtime/substeps.py) doubles until
    h omega is that of the nominal choice and the integrator is stable, so few distinct counts (compiled
    Functions) serve a log-spaced stiffness axis; beyond `cap` the sample runs at `cap` and is
    flagged under-resolved.
    """
    needed = max(stable_substeps(omega * math.sqrt(scale), Ts), math.ceil(nominal * math.sqrt(scale) - 1e-9))
    substeps = nominal
    while substeps < needed:
        substeps *= 2
    return min(substeps, cap), needed > cap


def sample_profile(pkg, sample: SampleInputs) -> dict:
    """The sample's run conditions: its profile with its friction scale."""
    profiles = pkg.MODEL.get("conditions") or {}
    return dict(IDEAL) | profiles.get(sample.conditions, {}) | {"friction_scale": sample.friction_scale}


def sample_config(pkg, sample: SampleInputs) -> ControllerConfig:
    """The description's [controller] table with the sample's gains, switching rule, safeguards and initial
    estimates."""
    table = dict(pkg.MODEL["controller"]["table"])
    if sample.safeguards != "description":
        table["safeguards"] = safeguard_set(sample.safeguards)
    table["gains"] = dict(table.get("gains", {})) | dict(sample.gains)
    table["switching"] = sample.switching
    k_true = sample.stiffness_scale * np.asarray(pkg.STIFFNESS, dtype=float)
    p0 = (1.0 + np.asarray(sample.P_error)) * np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float)
    table["initial_estimates"] = {"P": p0.tolist(), "K": ((1.0 + np.asarray(sample.K_error)) * k_true).tolist()}
    cfg = controller_config(pkg, table)
    return cfg.with_overrides(K_hat0=k_true) if "stiffness" in cfg.known else cfg
