"""Every bundled robot x every case x every controller, with the description's settings; prints Markdown.

What a new user gets from `flexjoint-gen simulate ROBOT.toml --case CASE --controller C`: each
description's `[controller]` table, robot-scaled defaults where it has none (Ts included), the
description's torque limits and ranges (the cases about its home pose). Per run: final error (mean |e|
over the last 2 s; rad or m), max |tau|, the largest |tau_i| / limit_i (1: a joint reached its limit),
the time spent with a joint at its limit, and the verdict (runtime/verdict.py); then a summary per
controller and robot.  "default" is each description's `[controller] default`.

    python bench/every_robot.py [--robots single_link planar_2r ...] [--controllers default ...] [--t-end 5]
        [--conditions realistic]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from flexjoint_gen.controllers import default_controller, names
from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, load_package, simulate
from flexjoint_gen.runtime.cases import CASES, case_reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.verdict import verdict

ROBOTS = ("single_link", "planar_2r", "scara_rrpr", "gantry_pppr", "puma560", "puma560_textbook", "panda")


def run(pkg, case: str, controller: str, t_end: float, conditions: str) -> tuple[str, str]:
    """The table cells of one run, and its verdict."""
    ref = case_reference(pkg, case, t_end)
    try:
        res = simulate(pkg, ref, controller=controller, t_end=t_end, progress=False, conditions=conditions)
    except SimulationDiverged as exc:
        res = exc.result
    if res.nsamples == 0:
        return "- | - | - | - | diverged at 0 s", "diverged"
    m = res.metrics
    outcome = verdict(m)
    peak = np.max(np.abs(res.tau), axis=0)
    share = peak / res.torque_limit  # inf limit: 0
    limit = f"{np.max(share):.2f}" if np.any(np.isfinite(res.torque_limit)) else "no limit"
    final = "-" if res.diverged or not math.isfinite(m["final_error"]) else f"{m['final_error']:.1e}"
    status = f"diverged at {res.t[-1]:.2f} s" if res.diverged else outcome
    cells = f"{final} | {np.max(peak):.3g} | {limit} | {m.get('time_saturated', 0.0):.2f} s | {status}"
    return cells, outcome


def summary(verdicts: dict[tuple[str, str, str], str], robots, controllers) -> str:
    """Per controller and robot: the cases (of 4) that tracked, then the others with their verdicts."""
    lines = ["| controller | " + " | ".join(robots) + " |", "|---|" + "---|" * len(robots)]
    for controller in controllers:
        cells = []
        for robot in robots:
            others = [f"{case}: {verdicts[robot, case, controller]}" for case in CASES
                      if verdicts[robot, case, controller] != "tracked"]
            cells.append(f"{len(CASES) - len(others)}/{len(CASES)}" + (f" ({'; '.join(others)})" if others else ""))
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS))
    parser.add_argument("--controllers", nargs="+", default=["default", *names()])
    parser.add_argument("--conditions", default="ideal")
    parser.add_argument("--t-end", type=float, default=None, help="default: 20 s for 1-2 joints, else 5 s")
    args = parser.parse_args()
    print(f"conditions: {args.conditions}\n")
    print("| robot | Ts [s] | case | controller | final error [rad] | max abs tau [N m] | max_i abs tau_i / limit_i "
          "| time at a limit | verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    finals = {}
    for name in args.robots:
        pkg = load_package(cached_package_dir(robots_dir() / f"{name}.toml"))
        t_end = args.t_end or (20.0 if pkg.N_JOINTS <= 2 else 5.0)
        ts = controller_config(pkg).Ts
        for case in CASES:
            for controller in args.controllers:
                actual = default_controller(pkg.MODEL["controller"]["table"]) if controller == "default" else controller
                cells, finals[name, case, controller] = run(pkg, case, actual, t_end, args.conditions)
                label = f"default ({actual})" if controller == "default" else controller
                print(f"| {name} | {ts:g} | {case} | {label} | {cells} |", flush=True)
    print("\nCases (of 4) that tracked (final error < 1e-2 rad or m, no torque limit in the last 2 s, no range "
          "left), then the others with their verdicts:\n")
    print(summary(finals, args.robots, args.controllers))


if __name__ == "__main__":
    main()
