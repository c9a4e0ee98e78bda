"""Wall time per simulated second: the package's controller driving MuJoCo vs the built-in engines.

Per robot, pd_gravity on the point_to_point case for --t-end s at the description's Ts and the
runtime's substeps: engine "compiled" (the chunk engine on compiled C), "python" (the readable
reference loop) and "mujoco" (runtime/mujoco_engine.py: the same step Function, MuJoCo's RK4 on
the package's MJCF), best of --repeats after one warm-up run, and the largest |q| difference
between mujoco and compiled.

    python bench/bench_mujoco.py [--robots planar_2r,panda] [--t-end 3] [--repeats 3]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import load_package, simulate
from flexjoint_gen.runtime.cases import case_reference

ENGINES = ("compiled", "python", "mujoco")


FRICTIONLESS = {"friction_scale": 0.0}  # the exported MJCF has no Coulomb friction (the Panda has some)

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="planar_2r,panda")
    parser.add_argument("--t-end", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"# {platform.processor() or platform.machine()}, python {platform.python_version()}; pd_gravity, "
          f"point_to_point, {args.t_end:g} s, best of {args.repeats}")
    print("| robot | Ts | " + " | ".join(f"{e} wall s / sim s" for e in ENGINES) + " | max abs q mujoco - compiled |")
    print("|---|---|" + "---|" * (len(ENGINES) + 1))
    for name in args.robots.split(","):
        pkg = load_package(cached_package_dir(robots_dir() / f"{name}.toml"))
        ref = case_reference(pkg, "point_to_point", args.t_end)
        cost, results = {}, {}
        for engine in ENGINES:
            results[engine] = simulate(pkg, ref, "pd_gravity", t_end=args.t_end, engine=engine, progress=False,
                                       conditions=FRICTIONLESS)
            best = np.inf
            for _ in range(args.repeats):
                start = time.perf_counter()
                simulate(pkg, ref, "pd_gravity", t_end=args.t_end, engine=engine, progress=False,
                         conditions=FRICTIONLESS)
                best = min(best, time.perf_counter() - start)
            cost[engine] = best / args.t_end
        gap = float(np.max(np.abs(results["mujoco"].q - results["compiled"].q)))
        print(f"| {name} | {results['compiled'].Ts:g} | " + " | ".join(f"{cost[e]:.3g}" for e in ENGINES)
              + f" | {gap:.2g} |")


if __name__ == "__main__":
    main()
