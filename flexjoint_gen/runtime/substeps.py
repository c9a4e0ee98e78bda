"""Runge-Kutta substeps per sample from the integration error they buy, chosen once per package, Ts,
stiffness and integrator.

The sampled loop integrates the plant over each sample with m explicit Runge-Kutta steps under the held
torque (step.py: the seven-stage fifth-order ld7 by default, Tsitouras' fifth-order pair, classical RK4
for MuJoCo's engine).  A method of order p has the global error C h^p, so Richardson's estimate of the
error of m substeps is |q_m - q_2m| 2^p / (2^p - 1).  `default_substeps` runs the PD baseline
(pd_gravity, the true parameters, the description's gains) on the `sines` case for CALIBRATION seconds
(at most 400 samples) on CasADi's virtual machine, for m = the stability floor, then larger counts, and
keeps the first m whose estimate over the whole window is below ERROR_TOL rad.  The PD loop forgets old
errors (it is asymptotically stable), so the estimate of a short window is the estimate of a long run;
the adaptive laws' switching makes their own comparisons chaotic, so they are not used to calibrate
(bench/bench_runtime.py measures every law open loop against DOP853).  A step command (q_d jumps at t =
0, e.g. `regulation` from rest) kicks the spring modes far harder than a smooth path: the Panda's PD
loop after a 0.5 rad step needs 10 RK4 substeps for 1e-7 rad, 4 give 3e-6 rad; pass `substeps=` where
such a transient must be resolved to that level.  The floor keeps h omega_max below STABLE[integrator]
for the fastest spring mode: RK4 does not amplify an undamped oscillation up to 2 sqrt 2 on the
imaginary axis, ld7 up to 1.764 (its R is e^z's Taylor polynomial to z^7), Tsitouras' pair up to 0.478
(beyond it |R(i y)| exceeds 1 slightly: 1 + 1.5e-5 at 0.78).  The spring modes set the error, and ld7
follows them 10 times closer than Tsit5 at the same step (step.py), so for 1e-7 rad (calibration
estimates) the Panda at 1 kHz needs one ld7 step, 7 plant evaluations (Tsit5: 2 steps, 12; RK4: 16), the
single link, SCARA and gantry 7 (Tsit5 6), the planar 2R at 100 Hz 14 (Tsit5 12, RK4 24).  If the PD
loop itself diverges at this Ts (two counts in a row non-finite), nothing can be estimated and h
omega_max <= FALLBACK_OMEGA_H is used.  The choice costs a fraction of a second and is kept in memory
and in `toolchain.cache_dir()` (keyed by the package's functions.py, Ts, K and this module).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from ..controllers import CALIBRATION_CONTROLLER, fastest_mode
from ..toolchain import cache_dir, write_atomically
from .cases import reference
from .config import arm_data, controller_config
from .engine import package_identity
from .references import as_reference, sample_rows
from .step import (
    DEFAULT_INTEGRATOR,
    ORDER,
    Layout,
    for_controller,
    initial_controller_state,
    pack_parameters,
    sample_step,
)

ERROR_TOL = 1e-7  # rad: the integrator's share of q's error over a run
CALIBRATION = 2.0  # s of the PD baseline on the sines case ...
CALIBRATION_SAMPLES = (20, 400)  # ... but no fewer and no more samples than these
CALIBRATION_CASES = ("sines",)  # a smooth path from rest; a step command excites the springs more (module docstring)
DIVERGED = 1e3  # |x| beyond this in the calibration run: the PD loop diverges at this Ts
FALLBACK_OMEGA_H = 0.1  # a calibration loop that diverges: h omega_max <= this (the rule before the estimate)
STABLE = {"ld7": 1.7, "rk4": 2.5, "tsit5": 0.47}  # h omega_max within the imaginary axis' stable stretch (docstring)
CANDIDATES = (1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 200, 256, 320, 400)


def stable_substeps(omega: float, Ts: float, integrator: str = DEFAULT_INTEGRATOR) -> int:
    """The fewest substeps with h omega <= STABLE[integrator]."""
    return max(1, math.ceil(Ts * omega / STABLE[integrator]))


_CHOSEN: dict[tuple, int] = {}


def default_substeps(pkg, Ts: float, stiffness=None, integrator: str = DEFAULT_INTEGRATOR) -> int:
    """Substeps of `integrator` per sample for ERROR_TOL (module docstring); cached in memory and on disk."""
    k = np.asarray(pkg.STIFFNESS if stiffness is None else stiffness, dtype=float)
    key = (package_identity(pkg), float(Ts), tuple(k), integrator)
    if key not in _CHOSEN:
        path = cache_dir() / "substeps" / f"{pkg.NAME}_{integrator}_{_disk_key(pkg, Ts, k)}.json"
        try:
            _CHOSEN[key] = int(json.loads(path.read_text(encoding="utf-8"))["substeps"])
        except (OSError, ValueError, KeyError):
            m, estimates = richardson_substeps(pkg, Ts, k, integrator)
            record = {"substeps": m, "Ts": Ts, "tol": ERROR_TOL, "integrator": integrator, "estimates": estimates}
            write_atomically(path, lambda target: target.write_text(json.dumps(record), encoding="utf-8"))
            _CHOSEN[key] = m
    return _CHOSEN[key]


def _disk_key(pkg, Ts: float, k: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update((Path(pkg.__file__).parent / "functions.py").read_bytes())
    h.update(inspect.getsource(sys.modules[__name__]).encode())
    h.update(f"{Ts!r}|{k.tolist()}|{ca.__version__}".encode())
    return h.hexdigest()[:20]


def richardson_substeps(pkg, Ts: float, stiffness: np.ndarray,
                        integrator: str = DEFAULT_INTEGRATOR) -> tuple[int, dict[int, float]]:
    """(m, {m: Richardson estimate in rad}) for the PD baseline over CALIBRATION (module docstring).

    No candidate meeting ERROR_TOL: the last candidate.
    """
    omega = fastest_mode(arm_data(pkg), stiffness)
    floor = stable_substeps(omega, Ts, integrator)
    candidates = [floor] + [m for m in CANDIDATES if m > floor]
    run = _calibration_run(pkg, Ts, stiffness, integrator)
    factor = 2.0 ** ORDER[integrator] / (2.0 ** ORDER[integrator] - 1.0)
    runs: dict[int, np.ndarray] = {}

    def q(m: int) -> np.ndarray:
        if m not in runs:
            runs[m] = run(m)
        return runs[m]

    estimates: dict[int, float] = {}
    for m in candidates:
        estimates[m] = float(np.max(np.abs(q(m) - q(2 * m)))) * factor
        if estimates[m] <= ERROR_TOL:
            return m, estimates
        if not np.any(np.isfinite(list(estimates.values())[-2:])):  # the PD loop diverges, not the integrator
            return max(floor, math.ceil(Ts * omega / FALLBACK_OMEGA_H)), estimates
    return candidates[-1], estimates


def _calibration_run(pkg, Ts: float, stiffness: np.ndarray, integrator: str):
    """m -> q at every sample of the PD baseline's first CALIBRATION seconds on each of CALIBRATION_CASES,
    stacked (VM, no compiler)."""
    n, layout = pkg.N_JOINTS, Layout.of(pkg, CALIBRATION_CONTROLLER)
    steps = min(max(round(CALIBRATION / Ts), CALIBRATION_SAMPLES[0]), CALIBRATION_SAMPLES[1])
    plant = {"K": stiffness}
    cfg = for_controller(controller_config(pkg), CALIBRATION_CONTROLLER, pkg, plant)
    par = np.repeat(pack_parameters(layout, pkg, cfg, Ts, plant)[:, None], steps, axis=1)
    c0 = initial_controller_state(layout, cfg)
    t = np.arange(steps) * Ts
    refs = [sample_rows(as_reference(reference(case, n, CALIBRATION, target=0.5), n)(t)).T
            for case in CALIBRATION_CASES]  # (5n, steps) each
    fns = pkg.functions()

    def run(m: int) -> np.ndarray:
        step = sample_step(pkg, CALIBRATION_CONTROLLER, m, fns, integrator=integrator)
        acc = step.mapaccum("calibration", steps, 2)
        xs = np.hstack([np.array(acc(np.zeros(4 * n), c0, ref, par)[0]) for ref in refs])
        return xs[:n] if np.all(np.abs(xs) < DIVERGED) else np.full((n, xs.shape[1]), np.nan)

    return run
