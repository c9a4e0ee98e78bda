"""Study: a `SweepSpec` and a generated package -> the inputs of every simulation of the sweep.

Sample i takes grid point i mod (grid size) and draws its random inputs from
`numpy.random.default_rng([seed, i])`, so the table does not depend on the
number of workers or on how a resumed run regroups the samples.

The initial estimates start from the description's values (estimates axis "description") or
from an identified.json (`flexjoint-gen identify`, mapped by flexjoint_gen/estimates.py like
`simulate --estimates`); P_error, K_error are relative errors around that start.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..controllers import ControllerConfig, default_controller, fastest_mode, safeguard_set, with_initial_estimates
from ..description.conditions import IDEAL
from ..errors import ConfigError, SpecError
from ..estimates import load_estimates
from ..runtime.config import arm_data, controller_config
from ..runtime.engine import package_identity
from ..runtime.substeps import default_substeps, stable_substeps
from .spec import DESCRIPTION_START, SweepSpec


@dataclass(frozen=True)
class SampleInputs:
    """Everything one simulation of a sweep needs; P_error, K_error are relative to the start: the true values
    ("description"), or P_start, K_start of the identified.json named by `estimates` (empty: the truth's)."""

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
    estimates: str = DESCRIPTION_START
    P_start: tuple[float, ...] = ()
    K_start: tuple[float, ...] = ()


def sample_inputs(spec: SweepSpec, pkg) -> list[SampleInputs]:
    """The spec's samples for a generated package, in index order (module docstring)."""
    base = controller_config(pkg)
    defaults = {"controller": default_controller(pkg.MODEL["controller"]["table"]), "switching": base.switching,
                "safeguards": "description", "reference": "regulation", "stiffness_scale": 1.0, "conditions": "ideal",
                "payload": 0.0, "friction_scale": 1.0, "estimates": DESCRIPTION_START}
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
    starts = _identified_starts(spec, pkg)
    samples = []
    for i in range(spec.samples):
        rng = np.random.default_rng([spec.seed, i])
        values = defaults | dict(zip((a.name for a in grid_axes), cells[i % len(cells)], strict=True))
        for axis in (a for a in spec.axes if a.is_random):
            values[axis.name] = axis.draw(rng, r + n if axis.name == "estimate_error" else None)
        start = starts.get(values["estimates"], {})
        error = np.broadcast_to(values.get("estimate_error", 0.0 if start else default_error), (r + n,)).copy()
        if start and "K" not in start and "estimate_error" not in values:
            error[r:] = default_error[r:]  # a file without K: the description's K^(0), as simulate --estimates
        error[frozen] = 0.0
        scale = float(values["stiffness_scale"])
        substeps, under = substeps_for(scale, omega, spec.Ts, nominal, spec.max_substeps)
        controller = base.default if values["controller"] == "default" else values["controller"]
        samples.append(SampleInputs(
            i, controller, values["switching"], values["safeguards"], values["reference"], scale,
            values["conditions"], float(values["payload"]), float(values["friction_scale"]),
            tuple((g, float(values[f"gains.{g}"])) for g in spec.gain_names),
            tuple(float(e) for e in error[:r]), tuple(float(e) for e in error[r:]), substeps, under,
            values["estimates"], tuple(start.get("P", ())), tuple(start.get("K", ()))))
    return samples


def _identified_starts(spec: SweepSpec, pkg) -> dict[str, dict]:
    """{axis value: {"P": P^(0)[, "K": K^(0)]}} of the estimates axis' identified.json files, on this package."""
    starts, problems = {}, []
    for value, path in spec.estimates_files:
        try:
            starts[value] = load_estimates(path, pkg.BASE_PARAMETER_NAMES, pkg.N_JOINTS)
        except ConfigError as exc:
            problems.extend(f"axes.estimates: {line}" for line in exc.problems)
    if problems:
        raise SpecError(problems)
    return starts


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
    estimates.  The table without the estimates is resolved once per sweep point (`_BASE_CONFIGS`): resolving
    a whole table took as long as simulating a single-link sample."""
    table = dict(pkg.MODEL["controller"]["table"])
    if sample.safeguards != "description":
        table["safeguards"] = safeguard_set(sample.safeguards)
    table["gains"] = dict(table.get("gains", {})) | dict(sample.gains)
    table["switching"] = sample.switching
    k_true = sample.stiffness_scale * np.asarray(pkg.STIFFNESS, dtype=float)
    p_start = np.asarray(sample.P_start or pkg.BASE_PARAMETER_VALUES, dtype=float)
    k_start = np.asarray(sample.K_start, dtype=float) if sample.K_start else k_true
    p0 = (1.0 + np.asarray(sample.P_error)) * p_start
    table.pop("initial_estimates", None)  # the sample's replace the description's
    key = (package_identity(pkg), repr(table))
    if key not in _BASE_CONFIGS:
        if len(_BASE_CONFIGS) >= MAX_BASE_CONFIGS:  # a random gain axis: a point per sample
            _BASE_CONFIGS.clear()
        _BASE_CONFIGS[key] = controller_config(pkg, table)
    estimates = {"P": p0.tolist(), "K": ((1.0 + np.asarray(sample.K_error)) * k_start).tolist()}
    cfg = with_initial_estimates(arm_data(pkg), _BASE_CONFIGS[key], estimates)
    return cfg.with_overrides(K_hat0=k_true) if "stiffness" in cfg.known else cfg


MAX_BASE_CONFIGS = 256
_BASE_CONFIGS: dict[tuple, ControllerConfig] = {}  # (package, table without initial_estimates) -> its settings
