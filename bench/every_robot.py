"""Every bundled robot x every case x every controller, with the description's settings; prints Markdown.

What a new user gets from `flexjoint-gen simulate ROBOT.toml --case CASE --controller C`: each
description's `[controller]` table, robot-scaled defaults where it has none (Ts included), the
description's torque limits. Per run: final error (mean |e| over the last 2 s; rad or m), max |tau|,
the largest |tau_i| / limit_i (1: a joint reached its limit), the time spent with a joint at its
limit, and whether (and when) it diverged; then a summary per controller and robot.

    python bench/every_robot.py [--robots single_link planar_2r ...] [--controllers ...] [--t-end 5]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from flexjoint_gen.controllers import names
from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, load_package, simulate
from flexjoint_gen.runtime.cases import CASES, reference
from flexjoint_gen.runtime.config import controller_config

ROBOTS = ("single_link", "planar_2r", "scara_rrpr", "gantry_pppr", "puma560", "puma560_textbook", "panda")


def run(pkg, case: str, controller: str, t_end: float) -> tuple[str, float | None]:
    """The table cells of one run, and its final error (None if it diverged)."""
    try:
        res = simulate(pkg, reference(case, pkg.N_JOINTS, t_end), controller=controller, t_end=t_end, progress=False)
        status = "no"
    except SimulationDiverged as exc:
        res = exc.result
        status = f"at {res.t[-1]:.2f} s" if res.nsamples else "at 0 s"
    if res.nsamples == 0:
        return f"- | - | - | - | {status}", None
    m = res.metrics
    peak = np.max(np.abs(res.tau), axis=0)
    share = peak / res.torque_limit  # inf limit: 0
    limit = f"{np.max(share):.2f}" if np.any(np.isfinite(res.torque_limit)) else "no limit"
    final = "-" if status != "no" or not math.isfinite(m["final_error"]) else f"{m['final_error']:.1e}"
    cells = f"{final} | {np.max(peak):.3g} | {limit} | {m.get('time_saturated', 0.0):.2f} s | {status}"
    return cells, (None if status != "no" else float(m["final_error"]))


def summary(finals: dict[tuple[str, str, str], float | None], robots, controllers) -> str:
    """Per controller and robot: the cases (of 4) ending below 1e-2, then those that diverged or ended above."""
    lines = ["| controller | " + " | ".join(robots) + " |", "|---|" + "---|" * len(robots)]
    for controller in controllers:
        cells = []
        for robot in robots:
            diverged = [case for case in CASES if finals[robot, case, controller] is None]
            above = [case for case in CASES if case not in diverged and not finals[robot, case, controller] < 1e-2]
            cell = f"{len(CASES) - len(diverged) - len(above)}/{len(CASES)}"
            cell += f" div: {', '.join(diverged)}" if diverged else ""
            cells.append(cell + (f" >1e-2: {', '.join(above)}" if above else ""))
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS))
    parser.add_argument("--controllers", nargs="+", default=list(names()))
    parser.add_argument("--t-end", type=float, default=None, help="default: 20 s for 1-2 joints, else 5 s")
    args = parser.parse_args()
    print("| robot | Ts [s] | case | controller | final error [rad] | max abs tau [N m] | max_i abs tau_i / limit_i "
          "| time at a limit | diverged |")
    print("|---|---|---|---|---|---|---|---|---|")
    finals = {}
    for name in args.robots:
        pkg = load_package(cached_package_dir(robots_dir() / f"{name}.toml"))
        t_end = args.t_end or (20.0 if pkg.N_JOINTS <= 2 else 5.0)
        ts = controller_config(pkg).Ts
        for case in CASES:
            for controller in args.controllers:
                cells, finals[name, case, controller] = run(pkg, case, controller, t_end)
                print(f"| {name} | {ts:g} | {case} | {controller} | {cells} |", flush=True)
    print("\nCases (of 4) ending below 1e-2 (rad or m), then the cases that diverged or ended above:\n")
    print(summary(finals, args.robots, args.controllers))


if __name__ == "__main__":
    main()
