"""Sweep figures: a results table (sweep.py) -> one summary PNG (matplotlib, Agg, never plt.show()).

Three panels, one colour per controller (and one line style per reference when
the sweep has several): the convergence rate and the final error against the
stiffness scale, and the histogram of the final error.  Diverged rows have no
final error; they are counted in the legends and marked along the top of the
middle panel.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa

LINE_STYLES = ("-", "--", ":", "-.")  # one per reference
MARKERS = ("o", "^", "s", "D")
MAX_SCALE_POINTS = 30  # more distinct stiffness scales than this (a random axis) are binned


def _columns(table: pa.Table) -> dict[str, np.ndarray]:
    """Null (not applicable, e.g. the final error of a diverged run) becomes NaN."""
    types = {"controller": str, "reference": str, "stiffness_scale": float, "final_error": float, "diverged": bool,
             "converged": bool}
    return {name: np.array(table.column(name).to_pylist(), dtype=kind) for name, kind in types.items()}


def _scale_bins(scales: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(bin of each row, bin centre): the distinct scales, or log-spaced bins when there are many."""
    distinct = np.unique(scales)
    if distinct.size <= MAX_SCALE_POINTS:
        return np.searchsorted(distinct, scales), distinct
    edges = np.geomspace(distinct[0], distinct[-1] * (1 + 1e-12), MAX_SCALE_POINTS // 2 + 1)
    return np.clip(np.searchsorted(edges, scales, side="right") - 1, 0, edges.size - 2), np.sqrt(edges[:-1] * edges[1:])


def summary_figure(table: pa.Table, path: str | Path, converged_below: float, robot: str = "") -> Path:
    """Convergence rate and final error vs stiffness scale per controller (and reference), final-error histograms."""
    cols = _columns(table)
    fig, (rate_ax, error_ax, hist_ax) = plt.subplots(1, 3, figsize=(15, 4.6))
    which, centres = _scale_bins(cols["stiffness_scale"]) if cols["controller"].size else (np.zeros(0, int), [])
    finite = cols["final_error"][np.isfinite(cols["final_error"]) & (cols["final_error"] > 0)]
    bins = np.geomspace(max(finite.min(), 1e-12), finite.max() * 1.01, 40) if finite.size > 1 else 20
    controllers = list(dict.fromkeys(cols["controller"].tolist()))
    references = list(dict.fromkeys(cols["reference"].tolist()))
    for controller, ref in itertools.product(controllers, references):
        mine = (cols["controller"] == controller) & (cols["reference"] == ref)
        if not mine.any():
            continue
        label = controller if len(references) == 1 else f"{controller}, {ref}"
        style = {"color": f"C{controllers.index(controller)}", "linestyle": LINE_STYLES[references.index(ref) % 4]}
        rates = [cols["converged"][mine & (which == k)].mean() if np.any(mine & (which == k)) else np.nan
                 for k in range(len(centres))]
        rate_ax.plot(centres, rates, marker="o", markersize=3, label=label, **style)
        ok = mine & ~cols["diverged"]
        error_ax.scatter(cols["stiffness_scale"][ok], cols["final_error"][ok], s=8, alpha=0.6,
                         color=style["color"], marker=MARKERS[references.index(ref) % 4], label=label)
        gone = mine & cols["diverged"]
        error_ax.scatter(cols["stiffness_scale"][gone], np.full(gone.sum(), 0.97), marker="x", s=14,
                         color=style["color"], transform=error_ax.get_xaxis_transform())
        errors = cols["final_error"][ok]
        hist_ax.hist(errors[errors > 0], bins=bins, histtype="step", **style,
                     label=f"{label} ({gone.sum()} of {mine.sum()} diverged)")
    rate_ax.set(xscale="log", ylim=(-0.05, 1.05), xlabel="stiffness scale K / K_description [-]",
                ylabel="converged fraction [-]", title="convergence rate")
    error_ax.set(xscale="log", yscale="log", xlabel="stiffness scale K / K_description [-]",
                 ylabel="final error [rad]", title="final error (x along the top: diverged)")
    hist_ax.set(xscale="log", xlabel="final error [rad]", ylabel="simulations", title="final error histogram")
    for ax in (error_ax, hist_ax):
        (ax.axhline if ax is error_ax else ax.axvline)(converged_below, color="k", linestyle=":", linewidth=1,
                                                        label=f"converged below {converged_below:g} rad")
    for ax in (rate_ax, error_ax, hist_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{robot} sweep: {table.num_rows} simulations", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
