"""The safeguards of the paper's law, each alone and together, over the single link's stiffness; prints Markdown.

Single link, the description's gains and initial estimates, Ts = 0.01, 20 s, regulation and
tracking, true K = scale * 15; final error = mean |e| over the last 2 s (diverged: the time).
The random +-50 % estimate errors are the sweep's (sweeps/safeguards.toml).

    python bench/safeguards.py
"""

from __future__ import annotations

from flexjoint_gen.controllers import safeguard_set
from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import SimulationDiverged, load_package, simulate
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.config import controller_config

SCALES = (1.0, 2.0, 4.2, 6.0, 8.0, 13.0, 30.0)
NONE = safeguard_set("paper")
VARIANTS = {"none (the paper)": NONE, "xi frozen in stage 2": NONE | {"xi_in_stage2": "freeze"},
            "estimate box 1": NONE | {"estimate_box": 1.0}, "gain cap 0.5": NONE | {"gain_cap": 0.5},
            "gain cap 2": NONE | {"gain_cap": 2.0},
            "sigma 0.1": NONE | {"sigma": 0.1},
            "defaults (box 1, cap 2)": safeguard_set("default"),
            "all four": {"xi_in_stage2": "freeze", "estimate_box": 1.0, "gain_cap": 2.0, "sigma": 0.1}}


def main() -> None:
    pkg = load_package(cached_package_dir(robots_dir() / "single_link.toml"))
    table = pkg.MODEL["controller"]["table"]
    print("| safeguards | case | " + " | ".join(f"K x {s:g}" for s in SCALES) + " |")
    print("|---|---|" + "---|" * len(SCALES))
    for label, safeguards in VARIANTS.items():
        cfg = controller_config(pkg, table | {"safeguards": safeguards})
        for case in ("regulation", "tracking"):
            cells = []
            for scale in SCALES:
                try:
                    res = simulate(pkg, reference(case, 1, 20.0), config=cfg, t_end=20.0, progress=False,
                                   plant={"K": scale * pkg.STIFFNESS})
                    cells.append(f"{res.metrics['final_error']:.1e}")
                except SimulationDiverged as exc:
                    cells.append(f"div. {exc.result.t[-1]:.1f} s")
            print(f"| {label} | {case} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
