"""The real-arm gauntlet: one robot's sweep under realistic conditions -> the issue's three numbers per controller.

Runs (or resumes) the sweep, then prints one Markdown table: per controller the share of runs that
converged (verdict "tracked": no divergence, no torque limit in the final 2 s, no joint range left,
final error < converged_below), the verdicts of the others, the median RMS tracking error on the sines
and on the point-to-point move, and the ratios of the default controller's median RMS on the sines to
pd_gravity's and to the known-parameter law's.  A box plot of the RMS errors goes to --figure.

    python bench/gauntlet.py robots/panda.toml sweeps/gauntlet_panda.toml --out out/gauntlet_panda \
        --figure docs/figures/gauntlet_panda.png
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np

from flexjoint_gen import study
from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.runtime.package import load_package


def summary(rows: list[dict], default: str) -> str:
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    head = ["controller", "runs", "converged", "did not track", "saturated", "left a range", "diverged",
            "median RMS sines [rad]", "median RMS point-to-point [rad]", "median final error [rad]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    medians = {}
    for c in controllers:
        sub = [r for r in rows if r["controller"] == c]
        count = {v: sum(r["verdict"] == v for r in sub) for v in
                 ("tracked", "did not track", "saturated", "left a joint range", "diverged")}
        rms = {ref: [r["rms_error"] for r in sub if r["reference"] == ref and not r["diverged"]]
               for ref in ("sines", "point_to_point")}
        finals = [r["final_error"] for r in sub if r["final_error"] is not None]
        medians[c] = np.median(rms["sines"]) if rms["sines"] else float("nan")
        label = f"{c} (default)" if c == default else c
        lines.append(f"| {label} | {len(sub)} | {100 * count['tracked'] / len(sub):.0f} % | {count['did not track']} | "
                     f"{count['saturated']} | {count['left a joint range']} | {count['diverged']} | "
                     f"{_median(rms['sines'])} | {_median(rms['point_to_point'])} | {_median(finals)} |")
    if default in medians:
        for other in ("pd_gravity", "known"):
            if other in medians and other != default:
                lines.append(f"\nmedian RMS on the sines, {default} / {other}: {medians[default] / medians[other]:.2f}")
    return "\n".join(lines)


def _median(values) -> str:
    return f"{np.median(values):.2e}" if values else "-"


def figure(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, ref in zip(axes, ("sines", "point_to_point")):
        data = [[r["rms_error"] for r in rows if r["controller"] == c and r["reference"] == ref and not r["diverged"]]
                for c in controllers]
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=controllers)
        ax.set_yscale("log")
        ax.set_title(ref)
        ax.tick_params(axis="x", rotation=30)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("RMS tracking error [rad] (runs that did not diverge)")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot")
    parser.add_argument("spec")
    parser.add_argument("--out", default=None, help="sweep output folder (default out/gauntlet_<robot>)")
    parser.add_argument("--figure", default=None, help="where to write the box plot (PNG)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    pkg = load_package(cached_package_dir(args.robot))
    out = Path(args.out or f"out/gauntlet_{pkg.NAME}")
    res = study.sweep(args.robot, args.spec, out, workers=args.workers, figures=False)
    rows = res.table.to_pylist()
    default = pkg.MODEL["controller"]["table"].get("default", "adaptive")
    print(f"# gauntlet: {pkg.NAME}, {args.spec}, {len(rows)} runs ({res.computed} simulated now, "
          f"{res.seconds:.0f} s on {args.workers} workers); {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    print(summary(rows, default))
    if args.figure:
        figure(rows, Path(args.figure), f"{pkg.NAME}: realistic conditions, unknown payload, +-30 % estimates")
    return 0


if __name__ == "__main__":
    sys.exit(main())
