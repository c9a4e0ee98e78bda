"""Pipeline stage 8: `SimulationResult` -> paper-style figures (matplotlib, Agg, never plt.show()).

Kinds follow the paper's figures (section 4), each with a stage-timeline strip:

    fig1_1  regulation: q_d, q and the estimate q_md^          (Figure 1.1)
    fig1_2  link and motor errors e, e_m                       (Figure 1.2)
    fig2_1  tracking: q_d and q                                (Figure 2.1)
    fig2_2  q_md^ and q_m                                      (Figure 2.2)
    fig2_3  e and e_m                                          (Figure 2.3)
    fig2_4  estimates of J_l and C_l against their true values (Figure 2.4)
    estimates  every base-parameter estimate as P^ / P; near-zero or far-off ones in absolute value
    torque     the held control torque tau (dotted: the torque limits)

Titles come from the run's case (`caption(kind, case)`): the paper's figure number only for
the paper's case, the case's own name otherwise.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..controllers import spec  # noqa: E402

CASE_NAMES = {"regulation": "Regulation", "tracking": "Tracking", "point_to_point": "Point-to-point",
              "sines": "Sum of sines"}
PAPER_FIGURES = {"fig1_1": ("Figure 1.1", "regulation"), "fig1_2": ("Figure 1.2", "regulation"),
                 "fig2_1": ("Figure 2.1", "tracking"), "fig2_2": ("Figure 2.2", "tracking"),
                 "fig2_3": ("Figure 2.3", "tracking"), "fig2_4": ("Figure 2.4", "tracking")}
CAPTIONS = {
    "fig1_1": "desired and actual link position, estimate of the desired motor position",
    "fig1_2": "the link and motor rotor position error",
    "fig2_1": "the desired and actual link trajectory",
    "fig2_2": "the estimate of desired motor rotor trajectory and the actual trajectory",
    "fig2_3": "the link and motor rotor position error",
    "fig2_4": "the adaptation process for J_l and C_l",
    "estimates": "base-parameter estimates P^ against their true values P",
    "torque": "control torque (zero-order hold)",
}
FIGURES = tuple(CAPTIONS)
RATIO_RANGE = 10.0  # an estimate whose |P^ / P| leaves [0, 10] (or P ~ 0) is drawn in absolute value instead
NEAR_ZERO = 1e-3  # |P| below this fraction of max |P|: a ratio to it means nothing
DPI = 110  # of the saved PNGs; figures are made at it, so the text metrics of a legend measured serve the draw too
# Titles at a fixed height over the axes (there are no top ticks to clear): matplotlib would otherwise measure
# the y tick labels once more per title at each draw, to see whether an offset text ("1e-5") reaches the title.
STYLE = {"axes.titley": 1.0}
PNG = {"compress_level": 1}  # zlib's fastest level: the encoding in ~2/3 of the time for ~8 % more bytes


# The layout, in inches: the figures' structure is fixed (a title of one or two lines, 1-2 data panels, the
# stage strip), so fixed margins replace a measured layout (tight_layout measured every tick label twice a
# figure, most of its time).  LEFT holds 8-character tick labels ("-0.00004", ScalarFormatter's longest before
# it switches to an offset) and the y label; BOTTOM the strip's tick labels and x label; GAP a panel's title
# of one line over the upper panel's tick marks; a legend beside the axes is measured (its labels only).
LEFT, RIGHT, BOTTOM, GAP, EDGE = 1.1, 0.3, 0.55, 0.42, 0.1
WIDTH = 8.5  # of a figure, unless a legend beside the axes would leave them less than MIN_AXES ...
MIN_AXES = 3.5  # ... (a 15-joint arm's ~150 estimates; a two-line heading fits over it): the figure is widened
LINE = 1.2 / 72  # a text line, inches per point of font size
OFFSET = 10 * LINE  # an axis's offset text ("1e-6+1"), over which its title is raised
SUBPLOT_PARAMETERS = ("left", "right", "bottom", "top", "wspace", "hspace")
LEGEND_ROWS = {1: 18, 2: 13}  # rows of 7 pt labels a data panel of a 1- or 2-panel figure holds (~10.4 pt each)
TITLE_PAD = 6 / 72  # rcParams["axes.titlepad"]


def _offset_shown(ax) -> bool:
    """Whether the y axis will print an offset or a multiplier over its top left ("1e-6+1"), at its data's
    limits: it would reach the axis's title, which sits at a fixed height (STYLE)."""
    formatter = ax.yaxis.get_major_formatter()
    formatter.set_locs(ax.yaxis.get_majorticklocs())
    return bool(formatter.get_offset())


def _place(fig, heading: str, panels: int, beside: list, raised: list) -> None:
    """Margins for the heading's lines (over two data panels: the suptitle over their one-line titles), the
    legends `beside` the axes (the figure widened where they would leave the axes less than MIN_AXES) and an
    offset text under the titles of the `raised` axes (those titles lifted over it)."""
    width, height = WIDTH, fig.get_figheight()
    top = EDGE + TITLE_PAD + 9 * LINE * (heading.count("\n") + 1)
    if panels == 2:
        top += 8 / 72 + 8 * LINE
    axes = fig.axes[:panels]
    top += OFFSET if axes[0] in raised else 0.0
    gap = GAP + (OFFSET if any(ax in raised for ax in axes[1:]) else 0.0)  # each of the `panels` gaps
    right = RIGHT
    if beside:  # measured on the figure as plt.figure makes it (a kept figure: as the last plot left it)
        fig.set_size_inches(WIDTH, height)
        fig.subplots_adjust(**{k: matplotlib.rcParams[f"figure.subplot.{k}"] for k in SUBPLOT_PARAMETERS})
        renderer = fig.canvas.get_renderer()
        legend = max(lg.get_window_extent(renderer).width for lg in beside) / fig.dpi
        right = max(right, (0.01 * (width - LEFT) + legend + EDGE) / 1.01)  # anchored at 1.01 axes widths
        if width - LEFT - right < MIN_AXES:
            right = 0.01 * MIN_AXES + legend + EDGE
            width = LEFT + MIN_AXES + right
    fig.set_size_inches(width, height)
    axes_height = height - top - BOTTOM - panels * gap
    fig.subplots_adjust(left=LEFT / width, right=1 - right / width, top=1 - top / height, bottom=BOTTOM / height,
                        hspace=gap * (panels + 1) / axes_height)  # hspace: of the mean axes height
    panel_height = axes_height / (4 * panels + 1)  # height ratios 4 .. 4, 1
    for ax in raised:
        ax.title.set_y(1 + OFFSET / (4 * panel_height))


def caption(kind: str, case: str | None = None) -> str:
    """The title of a figure of `kind` for a run of `case` (runtime/cases.py).

    The paper's figure number only where the case is the paper's (Figure 2.1 is tracking);
    every case gets its own name, so a point-to-point run is not titled "Tracking".
    """
    if kind not in CAPTIONS:
        raise ValueError(f"unknown figure kind {kind!r}; choose from {', '.join(FIGURES)}")
    number, paper_case = PAPER_FIGURES.get(kind, ("", None))
    name = CASE_NAMES.get(case or paper_case or "", (case or "").replace("_", " ").capitalize())
    text = CAPTIONS[kind]
    if number and (case is None or case == paper_case):
        return f"{number} {name}: {text}"
    return f"{name}: {text}" if name else text[0].upper() + text[1:]


def _joint_label(symbol: str, j: int, n: int) -> str:
    return symbol if n == 1 else f"{symbol}[{j + 1}]"


def _lines(ax, t, series: list[tuple[str, np.ndarray, str]]) -> None:
    for label, values, style in series:
        n = values.shape[1]
        for j in range(n):
            ax.plot(t, values[:, j], style, label=_joint_label(label, j, n), linewidth=1.2)


def _stage_strip(ax, res) -> None:
    ax.step(res.t, res.stage, where="post", color="tab:gray", linewidth=0.8)
    ax.set_ylim(-0.2, 2.5)
    ax.set_yticks([1, 2] if spec(res.controller).stages else [0])
    ax.set_ylabel("stage")
    ax.set_xlabel("time t [s]")
    ax.set_title(f"{res.metrics.get('stage_switches', 0)} stage switches ({res.switching} rule)", fontsize=8)


def _estimate_series(res, names: tuple[str, ...]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    out = []
    for name in names:
        if name in res.parameter_names:
            k = res.parameter_names.index(name)
            out.append((name, res.P_hat[:, k], res.true_parameters[k]))
    return out


def estimate_groups(res) -> tuple[list[str], list[str]]:
    """(drawn as P^ / P, drawn in absolute value): a ratio only where it reads right.

    P ~ 0 (|P| < NEAR_ZERO max |P|, e.g. a zero first moment) or an estimate whose ratio leaves
    [0, RATIO_RANGE] (a small P that the adaptation moves by the size of the others) would read
    as a huge or negative multiple; those get their own axis, in absolute value beside the truth.
    """
    scale = float(np.max(np.abs(res.true_parameters))) if res.true_parameters.size else 0.0
    ratio, absolute = [], []
    for name, values, true in _estimate_series(res, res.parameter_names):
        near_zero = abs(true) <= NEAR_ZERO * scale or abs(true) < 1e-300
        fits = not near_zero and np.all((values / true >= 0) & (values / true <= RATIO_RANGE))
        (ratio if fits else absolute).append(name)
    return ratio, absolute


def _draw_estimates(axes, res, ratio: list[str], absolute: list[str]) -> None:
    t = res.t
    groups = [(names, names is ratio) for names in (ratio, absolute) if names]
    for (names, as_ratio), ax in zip(groups, axes):
        for k, (name, values, true) in enumerate(_estimate_series(res, tuple(names))):
            color = f"C{k % 10}"
            ax.plot(t, values / true if as_ratio else values, color=color, label=name, linewidth=0.9,
                    linestyle=("-", "--", "-.", ":")[(k // 10) % 4])
            if not as_ratio:
                ax.axhline(true, color=color, linestyle=":", linewidth=0.8)
        if as_ratio:
            ax.axhline(1.0, color="k", linestyle=":", linewidth=1.0, label="true value")
            ax.set_ylabel("P^ / P [-]")
        else:
            ax.set_ylabel("P^ (dotted: P) [SI]")
            ax.set_title("near-zero or far-off parameters, in absolute value", fontsize=8)


def _draw(kind: str, ax, res) -> None:
    t = res.t
    if kind in ("fig1_1", "fig2_1"):
        series = [("q_d", res.qd, "--"), ("q", res.q, "-")]
        if kind == "fig1_1":
            series.append(("q_md^", res.qmd, ":"))
        _lines(ax, t, series)
        ax.set_ylabel("angle [rad]")
    elif kind == "fig2_2":
        _lines(ax, t, [("q_md^", res.qmd, "--"), ("q_m", res.qm, "-")])
        ax.set_ylabel("motor angle [rad]")
    elif kind in ("fig1_2", "fig2_3"):
        _lines(ax, t, [("e", res.e, "-"), ("e_m", res.em, "--")])
        ax.set_ylabel("error [rad]")
    elif kind == "fig2_4":
        labels = {"ZZ1": "J_l^ [kg m^2]", "FV1": "C_l^ [N m s/rad]"}
        for name, values, true in _estimate_series(res, ("ZZ1", "FV1")):
            line = ax.plot(t, values, label=labels[name])[0]
            ax.axhline(true, color=line.get_color(), linestyle=":", label=f"true {labels[name].split()[0][:-1]}")
        ax.set_ylabel("estimate")
    elif kind == "torque":
        _lines(ax, t, [("tau", res.tau, "-")])
        limit = np.asarray(getattr(res, "torque_limit", np.zeros(0)), dtype=float)
        finite = np.unique(limit[np.isfinite(limit)])
        for k, value in enumerate(finite):
            label = "torque limit" if k == 0 else None
            ax.axhline(value, color="k", linestyle=":", linewidth=0.8, label=label)
            ax.axhline(-value, color="k", linestyle=":", linewidth=0.8)
        ax.set_ylabel("torque [N m] / force [N]")
    else:
        raise ValueError(f"unknown figure kind {kind!r}; choose from {', '.join(FIGURES)}")


def _legend(ax, rows: int):
    """Inside the axes when it is small, else beside them (off the data) in columns of at most `rows`: the
    legend if beside, else None."""
    _, labels = ax.get_legend_handles_labels()
    if not labels:
        return None
    if len(labels) <= 6:
        ax.legend(loc="best", fontsize=8)
        return None
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, ncol=-(-len(labels) // rows),
                     borderaxespad=0.0)


_KEPT: dict[int, Figure] = {}  # this process's figures for plot(..., reuse=True), by their number of data panels


def _figure(panels: int, reuse: bool):
    """(figure, axes): `panels` data panels over the stage strip, new or (`reuse`) this process's kept one of
    that structure, cleared of what the kinds draw (lines, legends, the colour cycle, data limits) with its
    axes and their Tick objects kept: making those is about half of a figure's drawing time."""
    if reuse and panels in _KEPT:
        fig = _KEPT[panels]
        for ax in fig.axes:
            for artist in [*ax.lines, *ax.collections]:
                artist.remove()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            ax.set_prop_cycle(None)
            ax.relim()
            ax.autoscale(True)
        return fig, fig.axes
    size = {"figsize": (WIDTH, 3.0 + 2.0 * panels), "dpi": DPI}
    with plt.rc_context(STYLE):
        if reuse:  # kept here, not among pyplot's open figures
            fig = _KEPT[panels] = Figure(**size)
            FigureCanvasAgg(fig)
        else:
            fig = plt.figure(**size)
        axes = fig.subplots(panels + 1, 1, sharex=True, gridspec_kw={"height_ratios": [4] * panels + [1]})
    return fig, list(axes)


def plot(res, kind: str, path: str | Path | None = None, title: str | None = None, case: str | None = None,
         reuse: bool = False):
    """One figure of `kind` with its stage strip; saved as PNG if `path` is given.

    The title is `title`, else `caption(kind, case)`; `estimates` has one panel of ratios P^ / P
    and, when some parameters are near zero or far off, one of those in absolute value.
    `reuse`: draw into this process's kept figure of the same structure, the same pixels as a new one in
    about 0.6x its CPU time, for many figures in a row (a sweep's worst cases); the Figure returned is then
    redrawn by the next such call (from one thread at a time, as all of matplotlib).
    """
    heading = title or caption(kind, case)
    ratio, absolute = estimate_groups(res) if kind == "estimates" else ([], [])
    panels = 2 if ratio and absolute else 1
    fig, axes = _figure(panels, reuse)
    data_axes = list(axes[:-1])
    if kind == "estimates":
        _draw_estimates(data_axes, res, ratio, absolute)
    else:
        _draw(kind, data_axes[0], res)
    beside = []
    for ax in data_axes:
        ax.grid(True, alpha=0.3)
        beside += [legend] if (legend := _legend(ax, LEGEND_ROWS[panels])) else []
    if panels == 1:
        data_axes[0].set_title(heading, fontsize=9)
    else:
        fig.suptitle(heading, fontsize=9, y=1 - EDGE / fig.get_figheight(), va="top")
        data_axes[0].set_title("P^ / P (1: the true value)", fontsize=8)
    _stage_strip(axes[-1], res)
    _place(fig, heading, panels, beside, [ax for ax in data_axes if _offset_shown(ax)])
    if path is not None:
        save(fig, path)
    return fig


def save(fig, path: str | Path) -> None:
    """`fig` written to `path` (a .png with zlib's fastest level), then closed (a figure kept for reuse is
    not pyplot's: it stays)."""
    fig.savefig(path, dpi=DPI, **({"pil_kwargs": PNG} if Path(path).suffix.lower() == ".png" else {}))
    plt.close(fig)
