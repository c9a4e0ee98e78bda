"""Real-time factor of the closed-loop simulation (simulated seconds per wall second) at Ts = 0.01.

For each robot and engine: "compiled" (chunks of 100 samples as one mapaccum Function compiled
to C, DESIGN's fast path), "vm" (the same Function on CasADi's virtual machine) and "python"
(the readable reference loop, one Function call per law per sample).  The one-off compile time
is reported separately; runs after it hit the on-disk and in-memory caches.

    .venv/bin/python bench/bench_runtime.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import casadi as ca

from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, load_package, simulate
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.engine import chunk_function, default_substeps

ROBOTS = (("single_link", 20.0), ("planar_2r", 20.0), ("panda", 5.0))
TARGETS = {"single_link": 1000.0, "planar_2r": None, "panda": 100.0}


def timed_run(pkg, case, t_end, engine, controller, substeps, ts=None):
    start = time.perf_counter()
    try:
        simulate(pkg, reference(case, pkg.N_JOINTS, t_end, target=0.5), controller=controller,
                 t_end=t_end, engine=engine, substeps=substeps, Ts=ts, progress=False)
        simulated, note = t_end, ""
    except SimulationDiverged as exc:
        simulated, note = float(exc.result.t[-1]) if exc.result.nsamples else 0.0, "diverged"
    return simulated, time.perf_counter() - start, note


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="compiled engine only for the panda")
    args = parser.parse_args()
    print(f"# bench_runtime: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, casadi {ca.__version__}, load {os.getloadavg()[0]:.2f}\n")
    print("| robot | joints | Ts [s] | controller | engine | RK4 substeps | build + compile s (once) | simulated s "
          "| wall s | real-time factor | target |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, t_end in ROBOTS:
        pkg = load_package(cached_package_dir(robots_dir() / f"{name}.toml"))
        ts = controller_config(pkg).Ts
        for substeps in sorted({default_substeps(pkg, ts), 10}, reverse=True):
            for controller in ("adaptive", "pd_gravity"):
                start = time.perf_counter()
                chunk_function(pkg, controller, substeps, compiled=True)
                build = time.perf_counter() - start
                engines = ["compiled"] if name == "panda" and (args.quick or substeps > 10) else \
                    ["compiled", "vm", "python"]
                for engine in engines:
                    horizon = t_end if engine == "compiled" else min(t_end, 1.0 if name == "panda" else 5.0)
                    simulated, wall, note = timed_run(pkg, "point_to_point", horizon, engine, controller, substeps)
                    target = TARGETS[name] if engine == "compiled" and controller == "adaptive" else None
                    rtf = simulated / wall if wall > 0 else float("nan")
                    print(f"| {name} | {pkg.N_JOINTS} | {ts:g} | {controller} | {engine} | {substeps} | "
                          f"{build if engine == 'compiled' else float('nan'):.1f} | {simulated:.2f} {note} | "
                          f"{wall:.3f} | {rtf:,.0f}x | {f'>= {target:g}x' if target else ''} |", flush=True)
    paper_rate_row()


def paper_rate_row() -> None:
    """The Panda's PD baseline at the paper's 100 Hz with 10 substeps: the cost the targets assumed."""
    pkg = load_package(cached_package_dir(robots_dir() / "panda.toml"))
    gains = {"pd_kp": 400.0, "pd_kd": list(5.0 * pkg.MOTOR_INERTIA / 0.2)}  # stable at 100 Hz (kd Ts / J_m = 0.25)
    start = time.perf_counter()
    chunk_function(pkg, "pd_gravity", 10, compiled=True)
    build = time.perf_counter() - start
    start = time.perf_counter()
    try:
        simulate(pkg, reference("point_to_point", 7, 5.0, target=0.5), controller="pd_gravity", gains=gains,
                 t_end=5.0, Ts=0.01, substeps=10, progress=False)
        note = ""
    except SimulationDiverged:
        note = "diverged"
    wall = time.perf_counter() - start
    print(f"| panda | 7 | 0.01 | pd_gravity (100 Hz, h omega = 0.8: not accurate) | compiled | 10 | {build:.1f} | "
          f"5.00 {note} | {wall:.3f} | {5.0 / wall:,.0f}x | |", flush=True)


if __name__ == "__main__":
    main()
