"""Runtime: a generated package + reference + settings -> `SimulationResult` (paper section 4).

Three engines run the same sampled loop (step.py):

* "compiled": the chunk engine (engine.py) on C compiled once per package and
  controller (cached), so Python is out of the inner loop (bench/bench_runtime.py measures it);
* "vm": the same chunk Function on CasADi's virtual machine (no compiler);
* "python": the readable reference: a plain Python loop calling the
  package's Functions one by one; the tests check the engines against it;
* "mujoco": the same loop with MuJoCo's RK4 on the package's MJCF model as the
  plant (mujoco_engine.py; the optional `mujoco` package).

A NaN, an inf or a state beyond `engine.BOUNDS` stops the run with
`SimulationDiverged`, which names the time and the stage and keeps the
partial result.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..controllers import ControllerConfig, default_controller, fastest_mode, spec, torque_limits
from ..description.conditions import IDEAL, resolve_conditions
from ..errors import ConfigError
from .config import arm_data, controller_config
from .engine import (
    BOUNDS,
    CHUNK,
    chunk_function,
    leaves_bounds,
    run_chunks,
    sample_count,
)
from .mujoco_engine import run_mujoco
from .package import coulomb_entries, load_package
from .payload import payload_parameters
from .references import as_reference, sample_rows
from .result import SimulationResult
from .sensors import SensorModel, delay_line, measure, with_sensors
from .step import (
    DEFAULT_INTEGRATOR,
    INTEGRATORS,
    LOG_FIELDS,
    Layout,
    for_controller,
    initial_controller_state,
    pack_parameters,
    rest_at_home,
    runge_kutta,
)
from .substeps import STABLE, default_substeps
from .trajectory_file import reference_from_file

ENGINES = ("compiled", "vm", "python", "mujoco")
MAX_SUBSTEPS = 400  # beyond this Ts is far too coarse for the robot: refuse rather than build a huge loop


class SimulationDiverged(RuntimeError):
    """The closed loop blew up; `result` holds the samples before it."""

    def __init__(self, message: str, result: SimulationResult):
        super().__init__(message)
        self.result = result


def simulate(package, reference, controller: str | None = None, gains: dict | None = None,
             initial_estimates: dict | None = None, t_end: float = 20.0, Ts: float | None = None,
             switching: str | None = None, *, eps: float | None = None, substeps: int | None = None,
             engine: str = "compiled", plant: dict | None = None, x0=None, config: ControllerConfig | None = None,
             progress: bool | None = None, conditions: str | dict = "ideal", payload=None,
             seed=0, integrator: str | None = None) -> SimulationResult:
    """Simulate the flexible-joint arm of a generated package under one controller.

    `reference`: a reference object, a constant, a callable or the path of a CSV file
    (trajectory_file.py). `controller` defaults to the description's `[controller] default`.
    `gains` and `initial_estimates` override the package's `[controller]` defaults
    (keys as in the robot description; initial estimates of P alone keep the description's K^(0), as the
    generated Controller does, and the other way round); `plant` may override the true "P" or "K"
    (robustness studies); `x0` is the initial [q, q', q_m, q_m'] (default rest at the home pose).
    `Ts` defaults to the description's `controller.Ts`, else the paper's 0.01 s.
    `conditions` names a profile of the description (`ideal`, `realistic`, ...: sensors, delay,
    friction scale; description/conditions.py) or is a profile table itself; `seed` seeds its noise.
    `payload`: an unknown point mass at the tip, kg, or {"mass": kg, "offset": [x, y, z]} (payload.py),
    added to the true plant only.  A reference that leaves a joint's range is refused before the run.
    `integrator`: the plant's Runge-Kutta method over a sample (step.INTEGRATORS), by default the
    seven-stage fifth-order "ld7" (step.py), or Tsitouras' pair ("tsit5"); the mujoco engine is MuJoCo's RK4
    ("rk4").  `substeps` default to the
    integrator's own count for the error target (substeps.py).
    """
    pkg = load_package(package)
    controller = default_controller(pkg.MODEL["controller"]["table"]) if controller is None else controller
    spec(controller)  # a registered controller, or one ConfigError line listing them
    if config is not None and any(v is not None for v in (gains, initial_estimates, switching, eps)):
        raise ConfigError(["config: pass either a ControllerConfig or gains/initial_estimates/switching/eps, not both"])
    profile = condition_profile(pkg, conditions)
    plant = true_plant(pkg, plant, profile, payload)
    cfg = config or _config(pkg, gains, initial_estimates, switching, eps)
    cfg = for_controller(cfg, controller, pkg, plant)
    Ts = cfg.Ts if Ts is None else float(Ts)
    if engine not in ENGINES:
        raise ConfigError([f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}"])
    if not (np.isfinite(t_end) and t_end > 0 and np.isfinite(Ts) and 0 < Ts <= t_end):
        raise ConfigError([f"t_end, Ts: need 0 < Ts <= t_end (got Ts={Ts}, t_end={t_end})"])
    layout = Layout.of(pkg, controller)
    steps = sample_count(t_end, Ts)
    t = np.arange(steps) * Ts
    refs = _reference(pkg, reference, layout.n)(t)
    check_reference_in_range(pkg, t, refs[0])
    x = rest_at_home(pkg) if x0 is None else _finite_vector(x0, 4 * layout.n, "x0")
    par = pack_parameters(layout, pkg, cfg, Ts, plant)
    sensors = SensorModel.of(profile, pkg.JOINT_TYPES, Ts)
    c, ref_rows = with_sensors(sensors, initial_controller_state(layout, cfg), sample_rows(refs), x, layout.n, seed)
    integrator = ("rk4" if engine == "mujoco" else DEFAULT_INTEGRATOR) if integrator is None else integrator
    if integrator not in INTEGRATORS or (engine == "mujoco" and integrator != "rk4"):
        allowed = "rk4 (MuJoCo's own)" if engine == "mujoco" else ", ".join(INTEGRATORS)
        raise ConfigError([f"integrator: must be {allowed} for engine {engine}, got {integrator!r}"])
    if substeps is not None and (isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer))
                                 or substeps < 1):
        raise ConfigError([f"substeps: must be an integer >= 1, got {substeps!r}"])
    substeps = substeps or default_substeps(pkg, Ts, (plant or {}).get("K"), integrator)
    if substeps > MAX_SUBSTEPS:
        omega = fastest_mode(arm_data(pkg), (plant or {}).get("K"))
        raise ConfigError([f"Ts: {Ts:g} s needs {substeps} {integrator} substeps to resolve the fastest spring mode "
                           f"({omega:.0f} rad/s); use Ts <= {MAX_SUBSTEPS * STABLE[integrator] / omega:.2g} s"])
    show = sys.stderr.isatty() if progress is None else progress
    if engine == "python":
        xs, cs, logs = _run_python(pkg, controller, (integrator, substeps), x, c, ref_rows, par, layout, show,
                                   sensors)
    elif engine == "mujoco":
        if not sensors.ideal:
            raise ConfigError(["engine: the mujoco engine runs ideal conditions only (exact sensors, no delay); "
                               "use the compiled engine for other conditions"])
        if np.any(Layout.split(par, layout.parameter_fields)["P"][coulomb_entries(pkg)] != 0):
            print("warning: engine mujoco: the exported model has no Coulomb friction (MuJoCo's frictionloss is "
                  "another model): the description's FC parameters act in the built-in engine only", file=sys.stderr)
        xs, cs, logs = run_mujoco(pkg, controller, substeps, x, c, refs, par, layout, plant,
                                  _progress if show else None)
    else:
        fn = chunk_function(pkg, controller, substeps, compiled=(engine == "compiled"), sensors=sensors,
                            integrator=integrator)
        [(xs, cs, logs)] = run_chunks(fn, x[None], c[None], ref_rows[None], par[None], steps,
                                      _progress if show else None)
    return result_from_logs(pkg, layout, controller, cfg, t, refs, xs, cs, logs)


def _reference(pkg, reference, n: int):
    return reference_from_file(reference, pkg) if isinstance(reference, (str, Path)) else as_reference(reference, n)


def check_reference_in_range(pkg, t: np.ndarray, qd: np.ndarray) -> None:
    """Refuse, before the run, a reference that leaves a joint's range (one line: joint, time, value)."""
    problems = []
    for j, limits in enumerate(pkg.MODEL.get("position_limits") or []):
        if limits is None:
            continue
        outside = np.flatnonzero((qd[:, j] < limits[0] - 1e-12) | (qd[:, j] > limits[1] + 1e-12))
        if outside.size:
            k = outside[0]
            problems.append(f"reference: joint {pkg.JOINT_NAMES[j]}: q_d = {qd[k, j]:.4g} at t = {t[k]:.3f} s is "
                            f"outside its range [{limits[0]:g}, {limits[1]:g}]")
    if problems:
        raise ConfigError(problems)


def condition_profile(pkg, conditions) -> dict:
    """A named profile of the package's description (model.json `conditions`), or a profile table."""
    profiles = pkg.MODEL.get("conditions") or {"ideal": dict(IDEAL)}
    if isinstance(conditions, dict):
        return resolve_conditions({"given": conditions}, "conditions")["given"]
    if conditions not in profiles:
        raise ConfigError([f"conditions: must be one of {', '.join(profiles)}, got {conditions!r}"])
    return profiles[conditions]


def true_plant(pkg, plant: dict | None, profile: dict, payload) -> dict | None:
    """The true plant's P and K: the description's (or `plant`'s overrides), the Coulomb levels scaled by the
    profile's friction_scale, and an unknown payload added; None where nothing changes."""
    scale, has_payload = float(profile.get("friction_scale", 1.0)), payload is not None
    if plant is None and scale == 1.0 and not has_payload:
        return None
    plant = dict(plant or {})
    p = np.array(plant.get("P", pkg.BASE_PARAMETER_VALUES), dtype=float)
    p[coulomb_entries(pkg)] *= scale
    if has_payload:
        mass, offset = (payload.get("mass"), payload.get("offset", (0.0, 0.0, 0.0))) if isinstance(payload, dict) \
            else (payload, (0.0, 0.0, 0.0))
        p = p + payload_parameters(pkg, float(mass), offset)
    plant["P"] = p
    return plant


def _config(pkg, gains, initial_estimates, switching, eps) -> ControllerConfig:
    if not gains and not initial_estimates and switching is None and eps is None:
        return controller_config(pkg)
    table = dict(pkg.MODEL["controller"]["table"])
    if gains:
        table["gains"] = dict(table.get("gains", {})) | dict(gains)
    if initial_estimates:  # over the description's: a P (or K) not given keeps the description's P^(0) (K^(0))
        start, given = dict(table.get("initial_estimates", {})), dict(initial_estimates)
        for group in (("P", "P_scale"), ("K", "K_scale")):
            if any(key in given for key in group):
                for key in group:
                    start.pop(key, None)
        table["initial_estimates"] = start | given
    if switching is not None:
        table["switching"] = switching
    if eps is not None:
        table["eps"] = eps
    return controller_config(pkg, table)


def _finite_vector(value, size: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ConfigError([f"{what}: must be {size} finite numbers"])
    return arr


def _progress(done: int, total: int) -> None:
    width = 30
    filled = width * done // total
    end = "\n" if done == total else ""
    print(f"\r  simulating [{'#' * filled}{'.' * (width - filled)}] {done}/{total} s-chunks", end=end,
          file=sys.stderr, flush=True)



# ------------------------------------------------------------- python reference engine


def _run_python(pkg, controller, method: tuple[str, int], x, c, rows, par, layout: Layout, show: bool,
                sensors: SensorModel):
    """Readable reference: one sample at a time, the package's step and plant Functions called by name;
    `method` = (integrator, substeps)."""
    integrator, substeps = method
    fns = pkg.functions()
    step, plant = fns[f"{pkg.NAME}_{controller}_step"], fns[f"{pkg.NAME}_plant"]
    truth = Layout.split(par, layout.parameter_fields)
    theta = par[layout.r + layout.n:]
    n, nz, ts = layout.n, Layout.size(layout.controller_fields), truth["Ts"][0]
    xs, cs, logs = [], [], []
    steps = rows.shape[0]
    for k in range(steps):
        xs.append(x.copy())
        cs.append(c.copy())
        y, z, w = x, c[:nz], c[nz:]
        if not sensors.ideal:
            y, p, v = measure(sensors, x, rows[k, 5 * n:], w, n, np.floor)
        out = {key: np.array(v).ravel() for key, v in step(y=y, ref=rows[k, :5 * n], z=z, theta=theta).items()}
        logs.append(np.concatenate([out[key] for key in LOG_FIELDS]))
        applied, buffer = delay_line(sensors, w, out["tau"], n)
        x = np.array(runge_kutta(plant, x, applied, truth, ts / substeps, substeps, integrator)).ravel()
        c = out["z_next"] if sensors.ideal else np.concatenate([out["z_next"], p, v, buffer])
        if show and (k + 1) % CHUNK == 0:
            _progress((k + 1) // CHUNK, -(-steps // CHUNK))
        if leaves_bounds(x):
            break
    return np.array(xs), np.array(cs), np.array(logs)


# ------------------------------------------------------------- result


def result_from_logs(pkg, layout: Layout, controller, cfg, t, refs, xs, cs, logs) -> SimulationResult:
    n = layout.n
    done = xs.shape[0]
    bad = _first_bad(xs, logs)
    keep = done if bad is None else bad
    est = estimates(Layout.split(cs[:keep].T, layout.controller_fields), n)
    lfields = Layout.split(logs[:keep].T, layout.log_fields)
    res = SimulationResult(
        t=t[:keep], q=xs[:keep, :n], dq=xs[:keep, n:2 * n], qm=xs[:keep, 2 * n:3 * n], dqm=xs[:keep, 3 * n:],
        qd=refs[0, :keep], qmd=lfields["qmd"].T, tau=lfields["tau"].T, stage=lfields["stage"][0],
        P_hat=est["P_hat"].T, Kl_hat=est["Kl_hat"].T, Km_hat=est["Km_hat"].T, xi=est["xi"].T,
        s=lfields["s"].T, sm=lfields["sm"].T, controller=controller,
        switching=cfg.switching if spec(controller).switching == "table" else spec(controller).switching,
        Ts=float(t[1] - t[0]) if t.shape[0] > 1 else float(cfg.Ts),
        parameter_names=tuple(pkg.BASE_PARAMETER_NAMES), true_parameters=np.asarray(pkg.BASE_PARAMETER_VALUES),
        true_stiffness=np.asarray(pkg.STIFFNESS), torque_limit=torque_limits(pkg.TORQUE_LIMIT, n),
        position_limits=position_limits(pkg), joint_names=tuple(pkg.JOINT_NAMES),
        diverged=bad is not None or done < t.shape[0])
    if res.diverged:
        k = min(keep, t.shape[0] - 1)
        stage = int(logs[k, n]) if k < logs.shape[0] else int(res.stage[-1]) if keep else 1
        res.message = (f"simulation diverged at t = {t[k]:.2f} s in stage {stage} "
                       f"({controller}, {cfg.switching}): state non-finite or beyond bounds; "
                       f"{divergence_hint(res.Ts, controller)}")
        raise SimulationDiverged(res.message, res)
    return res


def position_limits(pkg) -> np.ndarray:
    """(n, 2) lower and upper position limits, +-inf where the description gives no range."""
    limits = pkg.MODEL.get("position_limits") or [None] * pkg.N_JOINTS
    return np.array([(-np.inf, np.inf) if lim is None else tuple(lim) for lim in limits], dtype=float)


def estimates(fields: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    """P^, K_l^, K_m^ and xi of any controller's z: singular_perturbation has one K^ (both sides),
    backstepping K_l^ = 1 / theta^ (theta^ estimates K^-1); xi = 0 where the law has none."""
    zero = np.zeros((n, next(iter(fields.values())).shape[1]))
    if "K_hat" in fields:
        return {"P_hat": fields["P_hat"], "Kl_hat": fields["K_hat"], "Km_hat": fields["K_hat"], "xi": zero}
    if "Kinv_hat" in fields:
        return {"P_hat": fields["P_hat"], "Kl_hat": 1.0 / fields["Kinv_hat"], "Km_hat": fields["Km_hat"], "xi": zero}
    return {k: fields[k] for k in ("P_hat", "Kl_hat", "Km_hat", "xi")}


def divergence_hint(Ts: float, controller: str) -> str:
    """What to try when a run blows up (the usual causes, most likely first: the controller's spec's hint)."""
    hint = spec(controller).hint.format(Ts=Ts) or f"a smaller Ts (now {Ts:g} s)"
    return f"try {hint}, or the point_to_point case (a smooth start; regulation and tracking start 1 rad off)"


def _first_bad(xs: np.ndarray, logs: np.ndarray) -> int | None:
    n4 = xs.shape[1]
    n = n4 // 4
    if (xs.shape[0] and max(np.max(xs), -np.min(xs)) < BOUNDS["angle"] and np.isfinite(np.sum(logs))
            and max(np.max(logs[:, :n]), -np.min(logs[:, :n])) < BOUNDS["torque"]):
        return None  # the usual run: every sample within every bound (NaN fails each comparison), 5 reductions
    angles = np.concatenate([xs[:, :n], xs[:, 2 * n:3 * n]], axis=1)
    ok = (np.all(np.isfinite(xs), axis=1) & np.all(np.isfinite(logs), axis=1)
          & np.all(np.abs(angles) < BOUNDS["angle"], axis=1) & np.all(np.abs(xs) < BOUNDS["velocity"], axis=1)
          & np.all(np.abs(logs[:, :n]) < BOUNDS["torque"], axis=1))
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else None

