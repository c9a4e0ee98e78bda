"""Metrics of the multi-joint bundled robots with the gains stored in their descriptions.

For planar_2r and panda: the adaptive two-stage controller, the known-parameter one, the
PD + gravity baseline and the two switching-free controllers on the septic point-to-point move
(0 -> 0.5 rad on every joint over the first half of the run) and on the sum of sines; Ts, eps and
gains from each robot's [controller] table (the panda runs at 1 kHz, see docs/panda_notes.md).

    .venv/bin/python bench/multijoint_table.py [--controllers adaptive ...] [--gain-cap 0.5]
"""

from __future__ import annotations

import argparse

from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, load_package, simulate
from flexjoint_gen.runtime.cases import case_reference
from flexjoint_gen.runtime.config import controller_config

RUNS = {"planar_2r": (("point_to_point", 10.0), ("sines", 20.0)), "panda": (("point_to_point", 8.0), ("sines", 10.0))}
CONTROLLERS = ("adaptive", "known", "pd_gravity", "singular_perturbation", "backstepping")
STAGED = ("adaptive", "known")  # the controllers that switch stages


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--gain-cap", type=float, default=None,
                        help="the two-stage laws' gain_cap safeguard instead of the description's")
    args = parser.parse_args()
    print("| robot | Ts [s] | case | t_end [s] | controller | final_error [rad] | rms_error [rad] | max abs tau [N m] "
          "| max deflection [rad] | stage switches | diverged |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, runs in RUNS.items():
        pkg = load_package(cached_package_dir(robots_dir() / f"{name}.toml"))
        table = dict(pkg.MODEL["controller"]["table"])
        if args.gain_cap is not None:
            table["safeguards"] = dict(table.get("safeguards", {})) | {"gain_cap": args.gain_cap}
        cfg = controller_config(pkg, table)
        ts = cfg.Ts
        for case, t_end in runs:
            for controller in args.controllers:
                try:
                    m = simulate(pkg, case_reference(pkg, case, t_end, target=0.5), controller=controller,
                                 t_end=t_end, config=cfg, progress=False).metrics
                except SimulationDiverged as exc:
                    m = exc.result.metrics
                print(f"| {name} | {ts:g} | {case} | {t_end:g} | {controller} | {m['final_error']:.3e} | "
                      f"{m['rms_error']:.3e} | {m['max_abs_torque']:.1f} | {m['max_deflection']:.3e} | "
                      f"{m['stage_switches'] if controller in STAGED else '-'} | {m['diverged']} |", flush=True)


if __name__ == "__main__":
    main()
