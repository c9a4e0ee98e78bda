"""CPU time to draw and save each figure (plotting/figures.py, sweep_figures.py); prints a Markdown table.

What a sweep's figure processes draw (study/figures.py): each paper-style kind of a
1-joint and a 7-joint run, titled as a sweep's worst case (two lines), and the summary
of a sweep table with 1 and 4 swept gains.  Each figure is drawn and saved as PNG
`--repeats` times in this process; the table gives the best CPU time (time.process_time)
in ms, for a new figure and for `plot(..., reuse=True)` (the process's kept figure of that
structure, as a sweep's figure processes draw the worst cases; "-" where the code run has no
such option, and for the summary, drawn once a sweep).  The first draw of each figure
(fonts, imports) is not timed.  The runs, simulated once before the timing, are the bundled
generated packages' (single_link: the paper's 20 s tracking; panda: 2 s point-to-point,
adaptive).  For an A/B against another checkout, run this script with that checkout first
on the path (PYTHONPATH=/path/to/checkout; the script's folder, not the working directory,
comes first on sys.path, so the checkout's flexjoint_gen is the one imported: its path is printed).

    python bench/bench_figures.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import inspect
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

import flexjoint_gen
from flexjoint_gen.plotting.figures import FIGURES, caption, plot
from flexjoint_gen.plotting.sweep_figures import summary_figure
from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import case_reference
from flexjoint_gen.runtime.package import load_package

ROOT = Path(__file__).resolve().parent.parent
WORST = "worst 1: sample 123 (adaptive, table, K x 0.731): final error 1.00e-03 rad"  # a sweep's second line
RUNS = {"single_link": ("tracking", "adaptive", 20.0), "panda": ("point_to_point", "adaptive", 2.0)}


def run(robot: str):
    case, controller, t_end = RUNS[robot]
    pkg = load_package(ROOT / "generated" / robot)
    return simulate(pkg, case_reference(pkg, case, t_end), controller, t_end=t_end, progress=False), case


def sweep_table(rows: int, gains: int, seed: int = 0) -> pa.Table:
    """A sweep results table's columns for the summary: two controllers and references, `gains` swept gains."""
    rng = np.random.default_rng(seed)
    final = 10 ** rng.uniform(-4, 0, rows)
    diverged = rng.uniform(size=rows) < 0.1
    columns = {"controller": rng.choice(["adaptive", "pd_gravity"], rows).tolist(),
               "reference": rng.choice(["regulation", "tracking"], rows).tolist(),
               "stiffness_scale": (10 ** rng.uniform(-0.5, 0.5, rows)).tolist(),
               "final_error": [None if d else f for f, d in zip(final, diverged)], "diverged": diverged.tolist(),
               "converged": ((final < 1e-2) & ~diverged).tolist(), "gain_kv1": [0.7] * rows}
    for k in range(gains):
        columns[f"gain_k{k}"] = (10 ** rng.uniform(0.3, 0.9, rows)).tolist()
    return pa.table(columns)


def best_ms(draw, repeats: int) -> float:
    draw()  # warm: fonts, lazy imports
    times = []
    for _ in range(repeats):
        start = time.process_time()
        draw()
        times.append(time.process_time() - start)
    return 1000 * min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    package = Path(flexjoint_gen.__file__).parent
    print(f"best of {args.repeats}" + ("" if package == ROOT / "flexjoint_gen" else f", flexjoint_gen from {package}"))
    print()
    reusable = "reuse" in inspect.signature(plot).parameters
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        png = Path(tmp) / "figure.png"
        for robot in RUNS:
            res, case = run(robot)
            for kind in FIGURES:
                if kind == "fig2_4" and "ZZ1" not in res.parameter_names:
                    continue
                title = f"{caption(kind, case)}\n{WORST}"
                new = best_ms(lambda: plot(res, kind, png, title=title), args.repeats)
                kept = (best_ms(lambda: plot(res, kind, png, title=title, reuse=True), args.repeats) if reusable
                        else None)
                rows.append((f"{kind} ({robot}, {res.njoints} joint{'s' * (res.njoints > 1)})", new, kept))
        for gains in (1, 4):
            table = sweep_table(300, gains)
            ms = best_ms(lambda: summary_figure(table, png, 1e-2, "bench"), args.repeats)
            rows.append((f"summary (300 rows, {gains} swept gain{'s' * (gains > 1)})", ms, None))
    print("| figure | CPU ms, new figure | CPU ms, reused |\n|---|---:|---:|")
    for name, new, kept in rows:
        print(f"| {name} | {new:.0f} | {'-' if kept is None else f'{kept:.0f}'} |")


if __name__ == "__main__":
    main()
