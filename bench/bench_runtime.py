"""Closed loop at each robot's own Ts on the `sines` case: cost per sample, substeps, integration error, speed.

Per robot and controller (adaptive, pd_gravity), compiled engine, the default integrator (ld7, seven
stages, runtime/step.py) and its substeps chosen from the error (runtime/substeps.py); the
bundled robots and a 10-joint spatial chain at 1 kHz (bench_dynamics_peers.chain_toml):

* instructions per sample: the plant (one evaluation per stage and substep) and the controller step
  (the flat form the compiled loop is built from, `functions(inline=True)`), CasADi instructions;
* the integration error of q, in rad: the PD loop against 4x the substeps (closed loop), and for
  both laws the run's own zero-order-hold torques re-integrated open loop by
  `solve_ivp(DOP853, rtol=1e-11, atol=1e-12)`: per sample from the logged state (local) and from
  t = 0 over the first ERROR_HORIZON seconds (global, no feedback);
* the real-time factor: simulated / wall seconds, best of --repeats, one process; and of that best run's
  wall time per sample, the share of the compiled chunk calls (the engine's evaluate, timed by a
  wrapper this bench installs) against the whole `simulate` (reference, bookkeeping, results): the
  C share bounds the factor from above (1 / (C seconds per simulated second)).

    python bench/bench_runtime.py [--robots single_link,panda,chain10] [--t-end 10] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, engine, load_package, simulate
from flexjoint_gen.runtime.cases import case_reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.engine import chunk_function
from flexjoint_gen.runtime.step import DEFAULT_INTEGRATOR, TABLEAUS
from flexjoint_gen.runtime.substeps import default_substeps

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_dynamics_peers import chain_toml  # noqa: E402  (a sibling script)

ROBOTS = ("single_link", "planar_2r", "scara_rrpr", "gantry_pppr", "panda", "chain10")
CHAIN_JOINTS = 10
ERROR_HORIZON = 1.0  # s re-integrated by DOP853 (Python-speed)
TARGETS = {("panda", "adaptive"): 100.0, ("panda", "pd_gravity"): 200.0, ("single_link", "adaptive"): 5000.0,
           ("chain10", "adaptive"): 20.0, ("chain10", "pd_gravity"): 20.0}
EVALUATIONS = len(TABLEAUS[DEFAULT_INTEGRATOR][0])  # plant evaluations per substep


def description(name: str, folder: Path) -> Path:
    """A bundled robot's TOML, or the 10-joint chain written to `folder` with Ts = 1 ms."""
    if name != f"chain{CHAIN_JOINTS}":
        return robots_dir() / f"{name}.toml"
    path = folder / f"{name}.toml"
    path.write_text(chain_toml(CHAIN_JOINTS) + "\n[controller]\nTs = 0.001\n", encoding="utf-8")
    return path


def dop853_errors(pkg, res, horizon: float) -> tuple[float, float]:
    """(local, global) max |q error| of the logged run against DOP853 on its own held torques."""
    n, plant = pkg.N_JOINTS, pkg.functions()[f"{pkg.NAME}_plant"]
    truth = dict(P=pkg.BASE_PARAMETER_VALUES, K=pkg.STIFFNESS, Dm=pkg.MOTOR_INERTIA, Bm=pkg.MOTOR_DAMPING)
    logged = np.column_stack([res.q, res.dq, res.qm, res.dqm])
    ts = res.t[1] - res.t[0]
    x, local, drift = logged[0], 0.0, 0.0
    for k in range(min(res.nsamples - 1, round(horizon / ts))):
        def rhs(_t, z, tau=res.tau[k]):
            return np.array(plant(x=z, tau=tau, **truth)["dx"]).ravel()
        x = solve_ivp(rhs, (0, ts), x, method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
        step = solve_ivp(rhs, (0, ts), logged[k], method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
        local = max(local, float(np.max(np.abs(step - logged[k + 1])[:n])))
        drift = max(drift, float(np.max(np.abs(x - logged[k + 1])[:n])))
    return local, drift


def run(pkg, ref, controller, t_end, ts, substeps=None):
    """The result, also of a run that diverged (its samples before it)."""
    try:
        return simulate(pkg, ref, controller=controller, t_end=t_end, Ts=ts, substeps=substeps, progress=False)
    except SimulationDiverged as exc:
        return exc.result


class ChunkClock:
    """Wraps the engine's compiled chunk call (`engine._mapped`'s evaluate) to sum the seconds spent in it."""

    def __init__(self):
        self.seconds = 0.0
        mapped = engine._mapped

        def timed_mapped(fn, batch):
            buffer, evaluate, arg_slots, res_slots = mapped(fn, batch)

            def timed():
                start = time.perf_counter()
                evaluate()
                self.seconds += time.perf_counter() - start
            return buffer, timed, arg_slots, res_slots
        engine._mapped = timed_mapped


CLOCK = ChunkClock()


def best_rate(pkg, ref, controller, t_end, ts, repeats) -> tuple[float, float, float]:
    """(simulated seconds per wall second, us per sample in the compiled chunk, us per sample in all), best
    of `repeats`."""
    best = (0.0, 0.0, 0.0)
    for _ in range(repeats):
        CLOCK.seconds = 0.0
        start = time.perf_counter()
        res = run(pkg, ref, controller, t_end, ts)
        wall = time.perf_counter() - start
        if res.nsamples * ts / wall > best[0]:
            best = (res.nsamples * ts / wall, CLOCK.seconds / res.nsamples * 1e6, wall / res.nsamples * 1e6)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default=",".join(ROBOTS))
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"# bench_runtime: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, casadi {ca.__version__}, load {os.getloadavg()[0]:.2f}\n")
    print(f"command: python bench/bench_runtime.py {' '.join(sys.argv[1:])}; integrator {DEFAULT_INTEGRATOR}, "
          f"C flags {os.environ.get('FLEXJOINT_GEN_CFLAGS') or 'default'}\n")
    print(f"| robot | n | Ts [s] | controller | {DEFAULT_INTEGRATOR} substeps (choice s) "
          "| instr./sample plant + controller "
          "| q error vs 4x substeps | vs DOP853 local / over 1 s | real-time factor "
          "| us/sample: compiled chunk / all | target |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bench_runtime_") as tmp:
        for name in args.robots.split(","):
            pkg = load_package(cached_package_dir(description(name, Path(tmp))))
            ts, n = controller_config(pkg).Ts, pkg.N_JOINTS
            start = time.perf_counter()
            m = default_substeps(pkg, ts)
            choice = time.perf_counter() - start
            flat = pkg.functions(inline=True)
            ref = case_reference(pkg, "sines", args.t_end)
            for controller in ("adaptive", "pd_gravity"):
                chunk_function(pkg, controller, m, compiled=True)  # compile outside the timing
                plant_cost = EVALUATIONS * m * flat[f"{name}_plant"].n_instructions()
                ctrl_cost = flat[f"{name}_{controller}_step"].n_instructions()
                res = run(pkg, ref, controller, args.t_end, ts)
                note = f" (diverged at {res.t[-1]:.1f} s)" if res.diverged else ""
                local, drift = dop853_errors(pkg, res, ERROR_HORIZON)
                vs4 = ""
                if controller == "pd_gravity":
                    fine = run(pkg, ref, controller, args.t_end, ts, 4 * m)
                    k = min(fine.nsamples, res.nsamples)
                    vs4 = f"{np.max(np.abs(fine.q[:k] - res.q[:k])):.1e}"
                rate, chunk_us, all_us = best_rate(pkg, ref, controller, args.t_end, ts, args.repeats)
                target = TARGETS.get((name, controller))
                print(f"| {name} | {n} | {ts:g} | {controller}{note} | {m} ({choice:.2f}) | "
                      f"{plant_cost:,} + {ctrl_cost:,} | "
                      f"{vs4} | {local:.1e} / {drift:.1e} | {rate:,.0f}x | {chunk_us:.2f} / {all_us:.2f} | "
                      f"{f'>= {target:g}x' if target else ''} |", flush=True)
                choice = 0.0
    print(f"\n# load at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
