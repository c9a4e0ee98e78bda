"""The three switching rules side by side: the paper's literal rule, hysteresis, and the blend.

The blend (beyond the paper, whose conclusion names merging the two stages as open work) applies
sigma * stage 1 + (1 - sigma) * stage 2 with sigma rising linearly from 0 at ||s_m||^2 = eps to 1 at
eps_hi (= 2 eps by default); below eps it is pure stage 2, so the stage-1 division is still only
formed above eps.  Same gains (each robot's [controller] table), same references.

    .venv/bin/python bench/switching_rules.py
"""

from __future__ import annotations

from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, load_package, simulate
from flexjoint_gen.runtime.cases import case_reference

RUNS = {"single_link": (("regulation", 20.0), ("tracking", 20.0), ("tracking", 60.0)),
        "planar_2r": (("point_to_point", 10.0), ("sines", 20.0)),
        "panda": (("point_to_point", 8.0), ("sines", 10.0))}
RULES = ("literal", "hysteresis", "blend")


def main() -> None:
    print("| robot | case | t_end [s] | switching | final_error [rad] | rms_error [rad] | max abs tau [N m] "
          "| stage switches | time in stage 1 / 2 [s] | diverged |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, runs in RUNS.items():
        pkg = load_package(cached_package_dir(robots_dir() / f"{name}.toml"))
        for case, t_end in runs:
            for rule in RULES:
                target = 1.0 if name == "single_link" else 0.5
                try:
                    m = simulate(pkg, case_reference(pkg, case, t_end, target=target), switching=rule,
                                 t_end=t_end, progress=False).metrics
                except SimulationDiverged as exc:
                    m = exc.result.metrics
                stages = m["time_in_stage"]
                print(f"| {name} | {case} | {t_end:g} | {rule} | {m['final_error']:.3e} | {m['rms_error']:.3e} | "
                      f"{m['max_abs_torque']:.1f} | {m['stage_switches']} | {stages['1']:.2f} / {stages['2']:.2f} | "
                      f"{m['diverged']} |", flush=True)


if __name__ == "__main__":
    main()
