"""Sweep figures: a results table (sweep.py) -> one summary PNG (matplotlib, Agg, never plt.show()).

One colour per controller and one marker (hatch in the bars) per reference.  Top row:
the final error against the stiffness scale (a scatter: the axes are often drawn at
random, and a line between random samples means nothing), the converged fraction in
bins of the stiffness scale (its distinct values for a grid axis, log-spaced bins for
a random one; bars labelled with the rows in each bin) and the final-error histogram.
Below, the final error against each swept gain.  Diverged rows have no final error:
they are marked x along the top of the scatters and counted in the legend, which sits
below the panels, off the data.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa
from matplotlib import ticker

from .figures import DPI, STYLE, save

# The layout, in inches (fixed margins, no measured layout: see figures.py): LEFT and WSPACE hold a y label
# and log tick labels (2 x 10^-12: a range under a decade labels the minor ticks too); HSPACE a row's x tick
# labels (the rate panel's two lines) and x label over the next row's title; TOP the suptitle and a title;
# BOTTOM the x labels over a legend of LEGEND_ROW rows.
WIDTH, LEFT, RIGHT, WSPACE, HSPACE, TOP, BOTTOM, LEGEND_ROW = 15.0, 1.1, 0.3, 1.1, 0.95, 0.85, 0.75, 0.17

MARKERS = ("o", "^", "s", "D")  # one per reference
HATCHES = ("", "//", "..", "xx")
MAX_GRID_POINTS = 10  # more distinct stiffness scales than this (a random axis) are binned
SCALE_BINS = 6
GAIN_COLUMNS = 3  # gain panels per row


def _columns(table: pa.Table) -> dict[str, np.ndarray]:
    """Null (not applicable, e.g. the final error of a diverged run) becomes NaN."""
    types = {"controller": str, "reference": str, "stiffness_scale": float, "final_error": float, "diverged": bool,
             "converged": bool}
    cols = {name: np.array(table.column(name).to_pylist(), dtype=kind) for name, kind in types.items()}
    for name in table.column_names:
        if name.startswith("gain_"):
            cols[name] = np.array(table.column(name).to_pylist(), dtype=float)
    return cols


def _scale_bins(scales: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """(bin of each row, bin label): the distinct scales of a grid axis, log-spaced bins of a random one."""
    distinct = np.unique(scales)
    if distinct.size <= MAX_GRID_POINTS:
        return np.searchsorted(distinct, scales), [f"{v:.3g}" for v in distinct]
    edges = np.geomspace(distinct[0], distinct[-1] * (1 + 1e-12), SCALE_BINS + 1)
    which = np.clip(np.searchsorted(edges, scales, side="right") - 1, 0, SCALE_BINS - 1)
    return which, [f"{a:.2g}-{b:.2g}" for a, b in zip(edges[:-1], edges[1:])]


def _swept_gains(cols: dict) -> tuple[list[str], dict[str, float]]:
    """(gains that vary over the table, gains held at one value)."""
    swept, fixed = [], {}
    for name in (k for k in cols if k.startswith("gain_")):
        values = cols[name][np.isfinite(cols[name])]
        if np.unique(values).size > 1:
            swept.append(name)
        elif values.size:
            fixed[name[5:]] = float(values[0])
    return swept, fixed


def _scatter(ax, x: np.ndarray, cols: dict, groups: list, converged_below: float) -> None:
    for mine, style in groups:
        ok = mine & ~cols["diverged"]
        ax.scatter(x[ok], cols["final_error"][ok], s=10, alpha=0.7, color=style["color"], marker=style["marker"])
        gone = mine & cols["diverged"]
        ax.scatter(x[gone], np.full(gone.sum(), 0.97), marker="x", s=16, color=style["color"],
                   transform=ax.get_xaxis_transform())
    ax.axhline(converged_below, color="k", linestyle=":", linewidth=1)
    ax.set(xscale="log", yscale="log", ylabel="final error [rad]")
    ax.xaxis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))  # a narrow log range: 0.3 ... 3
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    _minor_ticks(ax.xaxis)
    _minor_ticks(ax.yaxis)
    ax.grid(True, alpha=0.3)


def _minor_ticks(axis) -> None:
    """A log axis's minor ticks at 2 and 5 times each decade, not 2 ... 9: a quarter of the minor Tick objects
    (matplotlib makes ~48 per shared log axis over five decades, most of the summary's drawing time)."""
    axis.set_minor_locator(ticker.LogLocator(subs=(2.0, 5.0)))


def summary_figure(table: pa.Table, path: str | Path, converged_below: float, robot: str = "") -> Path:
    """Final error vs stiffness scale and each swept gain, binned convergence rate, final-error histogram."""
    cols = _columns(table)
    swept, fixed = _swept_gains(cols)
    gain_rows = math.ceil(len(swept) / GAIN_COLUMNS)
    height = 4.4 + 3.4 * gain_rows
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=(WIDTH, height), dpi=DPI)
        grid = fig.add_gridspec(1 + gain_rows, GAIN_COLUMNS, height_ratios=[1.2] + [1.0] * gain_rows)
        error_ax, rate_ax, hist_ax = (fig.add_subplot(grid[0, k]) for k in range(3))
        gain_axes = [fig.add_subplot(grid[1 + k // GAIN_COLUMNS, k % GAIN_COLUMNS], sharey=error_ax)
                     for k in range(len(swept))]
    controllers = list(dict.fromkeys(cols["controller"].tolist()))
    references = list(dict.fromkeys(cols["reference"].tolist()))
    groups, handles = [], []
    for controller, ref in itertools.product(controllers, references):
        mine = (cols["controller"] == controller) & (cols["reference"] == ref)
        if not mine.any():
            continue
        style = {"color": f"C{controllers.index(controller)}", "marker": MARKERS[references.index(ref) % 4],
                 "hatch": HATCHES[references.index(ref) % 4]}
        groups.append((mine, style))
        label = (f"{controller}, {ref}: {int(cols['converged'][mine].sum())} converged, "
                 f"{int(cols['diverged'][mine].sum())} diverged of {int(mine.sum())}")
        handles.append(plt.Line2D([], [], color=style["color"], marker=style["marker"], linestyle="", label=label))
    handles.append(plt.Line2D([], [], color="k", linestyle=":", label=f"converged below {converged_below:g} rad"))
    handles.append(plt.Line2D([], [], color="k", marker="x", linestyle="", label="diverged (no final error)"))

    _scatter(error_ax, cols["stiffness_scale"], cols, groups, converged_below)
    error_ax.set(xlabel="stiffness scale K / K_description [-]", title="final error vs stiffness")

    which, labels = _scale_bins(cols["stiffness_scale"]) if cols["controller"].size else (np.zeros(0, int), [])
    width = 0.8 / max(len(groups), 1)
    for g, (mine, style) in enumerate(groups):
        rates = [cols["converged"][mine & (which == k)].mean() if np.any(mine & (which == k)) else np.nan
                 for k in range(len(labels))]
        x = np.arange(len(labels)) - 0.4 + width * (g + 0.5)
        rate_ax.bar(x, rates, width, color=style["color"], hatch=style["hatch"], edgecolor="white", alpha=0.85)
        rate_ax.scatter(x, rates, s=12, color=style["color"], marker=style["marker"], zorder=3)  # 0 shows too
    counts = [int(np.sum(which == k)) for k in range(len(labels))]
    rate_ax.set_xticks(np.arange(len(labels)), [f"{lab}\n(n={c})" for lab, c in zip(labels, counts)], fontsize=7)
    rate_ax.set(ylim=(-0.03, 1.05), xlabel="stiffness scale K / K_description [-] (bins)",
                ylabel="converged fraction [-]", title="convergence rate per stiffness bin")
    rate_ax.grid(True, axis="y", alpha=0.3)

    finite = cols["final_error"][np.isfinite(cols["final_error"]) & (cols["final_error"] > 0)]
    bins = np.geomspace(max(finite.min(), 1e-12), finite.max() * 1.01, 30) if finite.size > 1 else 20
    for mine, style in groups:
        errors = cols["final_error"][mine & ~cols["diverged"]]
        hist_ax.hist(errors[errors > 0], bins=bins, histtype="step", color=style["color"],
                     linestyle=("-", "--", ":", "-.")[MARKERS.index(style["marker"])])
    hist_ax.axvline(converged_below, color="k", linestyle=":", linewidth=1)
    hist_ax.set(xscale="log", xlabel="final error [rad]", ylabel="simulations", title="final error histogram")
    _minor_ticks(hist_ax.xaxis)
    hist_ax.grid(True, alpha=0.3)

    for ax, name in zip(gain_axes, swept):
        _scatter(ax, cols[name], cols, groups, converged_below)
        ax.set(xlabel=f"{name[5:]} (swept gain)", title=f"final error vs {name[5:]}")
    held = ", ".join(f"{k} = {v:.3g}" for k, v in fixed.items())
    fig.suptitle(f"{robot} sweep: {table.num_rows} simulations" + (f" (held: {held})" if held else ""), fontsize=10,
                 y=1 - 0.12 / height, va="top")
    fig.legend(handles=handles, loc="lower center", ncol=min(3, len(handles)), fontsize=8, frameon=False)
    bottom = BOTTOM + LEGEND_ROW * math.ceil(len(handles) / 3)
    axes_width = (WIDTH - LEFT - RIGHT - (GAIN_COLUMNS - 1) * WSPACE) / GAIN_COLUMNS
    axes_height = (height - TOP - bottom - gain_rows * HSPACE) / (1 + gain_rows)
    fig.subplots_adjust(left=LEFT / WIDTH, right=1 - RIGHT / WIDTH, top=1 - TOP / height, bottom=bottom / height,
                        wspace=WSPACE / axes_width, hspace=HSPACE / axes_height)  # spaces: of the mean axes size
    path = Path(path)
    save(fig, path)
    return path
