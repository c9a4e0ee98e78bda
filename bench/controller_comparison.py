"""Compare the controllers of a stiffness sweep: one Markdown table from a sweep's results.parquet.

Per controller and reference, for bins of the stiffness scale: converged / runs (diverged in
parentheses), the median final error of the runs that did not diverge, the largest |tau| and
the median number of stage switches per run; then one line per controller over every run.

    flexjoint-gen sweep robots/single_link.toml --spec sweeps/stiffness.toml -o out/stiffness
    python bench/controller_comparison.py out/stiffness/results.parquet
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pyarrow.parquet as pq

BINS = ((0.0, 0.32), (0.32, 1.0), (1.0, 3.2), (3.2, 13.0), (13.0, 1e9))  # right-open stiffness-scale bins


def _cell(rows: list[dict]) -> str:
    if not rows:
        return "-"
    conv = sum(r["converged"] for r in rows)
    div = sum(r["diverged"] for r in rows)
    errors = [r["final_error"] for r in rows if r["final_error"] is not None]
    torques = [r["max_abs_torque"] for r in rows if r["max_abs_torque"] is not None and not r["diverged"]]
    median = f"{np.median(errors):.1e}" if errors else "-"
    peak = f"{max(torques):.0f}" if torques else "-"
    return f"{conv}/{len(rows)} ({div}), {median}, {peak}"


def _label(lo: float, hi: float) -> str:
    return f"< {hi:g}x" if lo == 0 else (f">= {lo:g}x" if math.isinf(hi) or hi > 1e8 else f"{lo:g}-{hi:g}x")


def _name(row: dict, by_safeguards: bool) -> str:
    """The controller, with its safeguards when the sweep varies them."""
    label = {"paper": "no safeguards", "default": "default safeguards", "description": "the description's safeguards"}
    return f"{row['controller']}, {label[row['safeguards']]}" if by_safeguards else row["controller"]


def table(rows: list[dict]) -> str:
    by_safeguards = len({r.get("safeguards") for r in rows}) > 1
    for r in rows:
        r["name"] = _name(r, by_safeguards)
    controllers = list(dict.fromkeys(r["name"] for r in rows))
    references = list(dict.fromkeys(r["reference"] for r in rows))
    head = ["controller", "reference", *(_label(lo, hi) for lo, hi in BINS), "median switches / run"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in controllers:
        for ref in references:
            sub = [r for r in rows if r["name"] == c and r["reference"] == ref]
            cells = [_cell([r for r in sub if lo <= r["stiffness_scale"] < hi]) for lo, hi in BINS]
            switches = [r["stage_switches"] for r in sub if r["stage_switches"] is not None]
            lines.append(f"| {c} | {ref} | " + " | ".join(cells) + f" | {np.median(switches) if switches else 0:g} |")
    lines += ["", "| controller | converged | diverged | peak torque of the runs that did not diverge [N m] "
              "| runs above 50 N m |", "|---|---|---|---|---|"]
    for c in controllers:
        sub = [r for r in rows if r["name"] == c]
        torques = [r["max_abs_torque"] for r in sub if not r["diverged"] and r["max_abs_torque"] is not None]
        converged, diverged = sum(r["converged"] for r in sub), sum(r["diverged"] for r in sub)
        lines.append(f"| {c} | {converged}/{len(sub)} ({100 * converged / len(sub):.1f} %) | {diverged} | "
                     f"{max(torques):.1f} | {sum(t > 50 for t in torques)} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a sweep's results.parquet")
    args = parser.parse_args()
    columns = pq.read_table(args.results).to_pydict()
    rows = [dict(zip(columns, values, strict=True)) for values in zip(*columns.values(), strict=True)]
    print("Cells: converged/runs (diverged), median final error [rad] of the runs that did not diverge, "
          "peak torque [N m]; stiffness-scale bins.\n")
    print(table(rows))


if __name__ == "__main__":
    main()
