"""Runtime: a generated package + reference + settings -> `SimulationResult` (paper section 4).

Three engines run the same sampled loop (step.py):

* "compiled": the chunk engine (engine.py) on C compiled once per package and
  controller (cached), so Python is out of the inner loop (bench/bench_runtime.py measures it);
* "vm": the same chunk Function on CasADi's virtual machine (no compiler);
* "python": the readable reference: a plain Python loop calling the
  package's Functions one by one; the tests check the engines against it.

A NaN, an inf or a state beyond `engine.BOUNDS` stops the run with
`SimulationDiverged`, which names the time and the stage and keeps the
partial result.
"""

from __future__ import annotations

import sys

import numpy as np

from ..controllers import DEFAULT, ControllerConfig, fastest_mode, spec, torque_limits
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
from .package import load_package
from .references import as_reference, sample_rows
from .result import SimulationResult
from .step import LOG_FIELDS, Layout, for_controller, initial_controller_state, pack_parameters, rk4
from .substeps import RK4_STABLE, default_substeps

ENGINES = ("compiled", "vm", "python")
MAX_SUBSTEPS = 400  # beyond this Ts is far too coarse for the robot: refuse rather than build a huge loop


class SimulationDiverged(RuntimeError):
    """The closed loop blew up; `result` holds the samples before it."""

    def __init__(self, message: str, result: SimulationResult):
        super().__init__(message)
        self.result = result


def simulate(package, reference, controller: str = DEFAULT, gains: dict | None = None,
             initial_estimates: dict | None = None, t_end: float = 20.0, Ts: float | None = None,
             switching: str | None = None, *, eps: float | None = None, substeps: int | None = None,
             engine: str = "compiled", plant: dict | None = None, x0=None, config: ControllerConfig | None = None,
             progress: bool | None = None) -> SimulationResult:
    """Simulate the flexible-joint arm of a generated package under one controller.

    `gains` and `initial_estimates` override the package's `[controller]` defaults
    (keys as in the robot description); `plant` may override the true "P" or "K"
    (robustness studies); `x0` is the initial [q, q', q_m, q_m'] (default rest at 0).
    `Ts` defaults to the description's `controller.Ts`, else the paper's 0.01 s.
    """
    pkg = load_package(package)
    spec(controller)  # a registered controller, or one ConfigError line listing them
    if config is not None and any(v is not None for v in (gains, initial_estimates, switching, eps)):
        raise ConfigError(["config: pass either a ControllerConfig or gains/initial_estimates/switching/eps, not both"])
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
    refs = as_reference(reference, layout.n)(t)
    x = np.zeros(4 * layout.n) if x0 is None else _finite_vector(x0, 4 * layout.n, "x0")
    par = pack_parameters(layout, pkg, cfg, Ts, plant)
    c = initial_controller_state(layout, cfg)
    if substeps is not None and (isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer))
                                 or substeps < 1):
        raise ConfigError([f"substeps: must be an integer >= 1, got {substeps!r}"])
    substeps = substeps or default_substeps(pkg, Ts, (plant or {}).get("K"))
    if substeps > MAX_SUBSTEPS:
        omega = fastest_mode(arm_data(pkg), (plant or {}).get("K"))
        raise ConfigError([f"Ts: {Ts:g} s needs {substeps} RK4 substeps to resolve the fastest spring mode "
                           f"({omega:.0f} rad/s); use Ts <= {MAX_SUBSTEPS * RK4_STABLE / omega:.2g} s"])
    show = sys.stderr.isatty() if progress is None else progress
    if engine == "python":
        xs, cs, logs = _run_python(pkg, controller, substeps, x, c, refs, par, layout, show)
    else:
        fn = chunk_function(pkg, controller, substeps, compiled=(engine == "compiled"))
        ref_rows = sample_rows(refs)[None]  # one run: (1, steps, 5n)
        [(xs, cs, logs)] = run_chunks(fn, x[None], c[None], ref_rows, par[None], steps, _progress if show else None)
    return result_from_logs(pkg, layout, controller, cfg, t, refs, xs, cs, logs)


def _config(pkg, gains, initial_estimates, switching, eps) -> ControllerConfig:
    table = dict(pkg.MODEL["controller"]["table"])
    if gains:
        table["gains"] = dict(table.get("gains", {})) | dict(gains)
    if initial_estimates:
        table["initial_estimates"] = dict(initial_estimates)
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


def _run_python(pkg, controller, substeps, x, c, refs, par, layout: Layout, show: bool):
    """Readable reference: one sample at a time, the package's step and plant Functions called by name."""
    fns = pkg.functions()
    step, plant = fns[f"{pkg.NAME}_{controller}_step"], fns[f"{pkg.NAME}_plant"]
    truth = Layout.split(par, layout.parameter_fields)
    theta = par[layout.r + layout.n:]
    xs, cs, logs = [], [], []
    rows = sample_rows(refs)
    steps = rows.shape[0]
    for k in range(steps):
        xs.append(x.copy())
        cs.append(c.copy())
        out = {key: np.array(v).ravel() for key, v in step(y=x, ref=rows[k], z=c, theta=theta).items()}
        logs.append(np.concatenate([out[key] for key in LOG_FIELDS]))
        x = np.array(rk4(plant, x, out["tau"], truth, truth["Ts"][0] / substeps, substeps)).ravel()
        c = out["z_next"]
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
        qd=refs[0, :keep], qmd_hat=lfields["qmd"].T, tau=lfields["tau"].T, stage=lfields["stage"][0],
        P_hat=est["P_hat"].T, Kl_hat=est["Kl_hat"].T, Km_hat=est["Km_hat"].T, xi=est["xi"].T,
        s=lfields["s"].T, sm=lfields["sm"].T, controller=controller,
        switching=cfg.switching if spec(controller).switching == "table" else spec(controller).switching,
        Ts=float(t[1] - t[0]) if t.shape[0] > 1 else float(cfg.Ts),
        parameter_names=tuple(pkg.BASE_PARAMETER_NAMES), true_parameters=np.asarray(pkg.BASE_PARAMETER_VALUES),
        true_stiffness=np.asarray(pkg.STIFFNESS), torque_limit=torque_limits(pkg.TORQUE_LIMIT, n),
        diverged=bad is not None or done < t.shape[0])
    if res.diverged:
        k = min(keep, t.shape[0] - 1)
        stage = int(logs[k, n]) if k < logs.shape[0] else int(res.stage[-1]) if keep else 1
        res.message = (f"simulation diverged at t = {t[k]:.2f} s in stage {stage} "
                       f"({controller}, {cfg.switching}): state non-finite or beyond bounds; "
                       f"{divergence_hint(res.Ts, controller)}")
        raise SimulationDiverged(res.message, res)
    return res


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
    angles = np.concatenate([xs[:, :n], xs[:, 2 * n:3 * n]], axis=1)
    ok = (np.all(np.isfinite(xs), axis=1) & np.all(np.isfinite(logs), axis=1)
          & np.all(np.abs(angles) < BOUNDS["angle"], axis=1) & np.all(np.abs(xs) < BOUNDS["velocity"], axis=1)
          & np.all(np.abs(logs[:, :n]) < BOUNDS["torque"], axis=1))
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else None

