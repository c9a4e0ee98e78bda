"""Figures that read right: titles from the case, estimates as ratios only where a ratio means something,
sweep summaries as scatters and binned rates with the swept gains."""

from __future__ import annotations

import dataclasses
import itertools

import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa
import pytest
from conftest import generated

from flexjoint_gen.plotting import sweep_figures
from flexjoint_gen.plotting.figures import FIGURES as KINDS
from flexjoint_gen.plotting.figures import caption, estimate_groups, plot
from flexjoint_gen.plotting.sweep_figures import _scale_bins, _swept_gains, summary_figure
from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import CASES, FIGURES, case_reference


@pytest.mark.parametrize("case", CASES)
def test_each_case_gets_its_own_title(case):
    titles = {kind: caption(kind, case) for kind in FIGURES[case]}
    assert all(t.startswith({"point_to_point": "Point-to-point", "sines": "Sum of sines"}.get(case, "")) for t in
               titles.values()), titles
    if case in ("point_to_point", "sines"):  # not the paper's Figure 2.1 "Tracking"
        assert not any("Figure" in t or "Tracking" in t for t in titles.values()), titles
    else:
        assert titles[FIGURES[case][0]].startswith("Figure 1.1 Regulation" if case == "regulation"
                                                   else "Figure 2.1 Tracking")


def test_near_zero_parameters_get_their_own_axis(tmp_path):
    """planar_2r's MY1 = MY2 = 0: never divided by; the others as P^ / P, both panels drawn."""
    pkg = generated("planar_2r")
    res = simulate(pkg, np.array([0.5, -0.3]), t_end=1.0, progress=False)
    ratio, absolute = estimate_groups(res)
    assert {"MY1", "MY2"} <= set(absolute) and "ZZ2" in ratio
    assert set(ratio) | set(absolute) == set(pkg.BASE_PARAMETER_NAMES)
    fig = res.plot("estimates", tmp_path / "estimates.png", case="regulation")
    assert len(fig.axes) == 3 and (tmp_path / "estimates.png").stat().st_size > 0
    assert fig.axes[0].get_ylabel() == "P^ / P [-]" and "absolute" in fig.axes[1].get_title()


def _table(rows: int, seed: int = 0, gains: int = 1, errors: tuple[float, float] = (-3, 0)) -> pa.Table:
    """A sweep's table: `gains` swept gains, final errors log-uniform over 10 ** `errors`."""
    rng = np.random.default_rng(seed)
    final = 10 ** rng.uniform(*errors, rows)
    diverged = rng.uniform(size=rows) < 0.1
    swept = {f"gain_kd{k + 1}": (10 ** rng.uniform(0.3, 0.9, rows)).tolist() for k in range(gains)}
    return pa.table({"controller": rng.choice(["adaptive", "pd_gravity"], rows).tolist(),
                     "reference": rng.choice(["regulation", "tracking"], rows).tolist(),
                     "stiffness_scale": (10 ** rng.uniform(-0.5, 0.5, rows)).tolist(),
                     **swept, "gain_kv1": [0.7] * rows,
                     "final_error": [None if d else f for f, d in zip(final, diverged)], "diverged": diverged.tolist(),
                     "converged": ((final < 1e-2) & ~diverged).tolist()})


def _layout_faults(fig) -> list[str]:
    """What the fixed margins (plotting/figures.py) can get wrong: an axes' drawn extent (tick labels, labels,
    title), a legend or the suptitle leaving the figure, or two of them overlapping (an axes and its own
    legend aside: a small one sits inside)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = []  # (name, owner axes, extent)
    for k, ax in enumerate(fig.axes):
        inside = [a for a in ax.get_default_bbox_extra_artists() if a is not ax.get_legend()]
        boxes.append((f"axes {k} ({ax.get_ylabel()})", k, ax.get_tightbbox(renderer, bbox_extra_artists=inside)))
        if ax.get_legend() is not None:
            boxes.append((f"legend of axes {k}", k, ax.get_legend().get_window_extent(renderer)))
    boxes += [("suptitle", None, t.get_window_extent(renderer)) for t in fig.texts if t.get_text()]
    boxes += [("figure legend", None, legend.get_window_extent(renderer)) for legend in fig.legends]
    page = fig.bbox
    faults = [f"{name} leaves the figure" for name, _, box in boxes
              if box.x0 < page.x0 or box.y0 < page.y0 or box.x1 > page.x1 or box.y1 > page.y1]
    return faults + [f"{a} overlaps {b}" for (a, i, p), (b, j, q) in itertools.combinations(boxes, 2)
                     if (i is None or i != j) and p.overlaps(q)]


@pytest.fixture(scope="module")
def runs():
    """A 1-joint and a 7-joint run (the latter's legends beside the axes, two estimate panels)."""
    out = {}
    for robot, t_end in (("single_link", 2.0), ("panda", 0.3)):
        pkg = generated(robot)
        out[robot] = simulate(pkg, case_reference(pkg, "tracking", t_end), "adaptive", t_end=t_end, engine="vm",
                              progress=False)
    return out


WORST = "worst 1: sample 1234 (adaptive, table, K x 0.731): final error 1.00e-03 rad"  # a sweep's second line


@pytest.mark.parametrize("robot", ["single_link", "panda"])
def test_figures_keep_their_text_inside_and_apart(runs, robot):
    """Each kind with a sweep's two-line title: nothing clipped at the figure's edge, no panel over another."""
    res = runs[robot]
    for kind in KINDS:
        if kind == "fig2_4" and "ZZ1" not in res.parameter_names:
            continue
        fig = res.plot(kind, title=f"{caption(kind, 'tracking')}\n{WORST}")
        assert not _layout_faults(fig), (kind, _layout_faults(fig))


def _crowded(res, copies: int = 3):
    """`res` with its estimates `copies` times over (a 15-joint arm's ~150 labels beside the axes)."""
    r = len(res.parameter_names)
    return dataclasses.replace(res, P_hat=np.tile(res.P_hat, copies), true_parameters=np.tile(res.true_parameters,
                               copies), parameter_names=tuple(f"P{k + 1}" for k in range(copies * r)))


def _offset(res):
    """`res` about 1234.5 rad with micro-radian motion: its position axis prints an offset ("1e-6+1.2345e3")
    over its top left, under the title."""
    return dataclasses.replace(res, q=1234.5 + 1e-6 * res.q, qd=1234.5 + 1e-6 * res.qd)


def test_crowded_legends_widen_the_figure_and_offsets_lift_the_title(runs):
    """~150 estimates beside the axes: the figure grows (a legend wider than the figure would leave no axes);
    an offset text over the axes: the title is lifted over it, the heading still inside the figure."""
    crowded = _crowded(runs["panda"]).plot("estimates", title=f"estimates\n{WORST}")
    assert crowded.get_figwidth() > 8.5 and not _layout_faults(crowded), _layout_faults(crowded)
    plt.close(crowded)
    for res in (_offset(runs["single_link"]), _offset(runs["panda"])):
        fig = res.plot("fig2_1", title=f"{caption('fig2_1', 'tracking')}\n{WORST}")
        assert not _layout_faults(fig), _layout_faults(fig)
        renderer, ax = fig.canvas.get_renderer(), fig.axes[0]
        offset = ax.yaxis.get_offset_text()
        assert offset.get_text(), "no offset text drawn: the case tests nothing"
        assert not offset.get_window_extent(renderer).overlaps(ax.title.get_window_extent(renderer))
        plt.close(fig)


def test_a_reused_figure_draws_the_pixels_of_a_new_one(runs, tmp_path):
    """plot(..., reuse=True) after other kinds, runs and structures (1 or 2 data panels, legends inside or beside,
    a widened figure, a lifted title) writes the bytes a new figure writes: a sweep's figures are the same whichever
    process drew which."""
    jobs = [(res, kind) for kind in KINDS for res in runs.values()  # each after another run's, another kind
            if not (kind == "fig2_4" and "ZZ1" not in res.parameter_names)]
    panda = runs["panda"]
    jobs += [(_crowded(panda), "estimates"), (_offset(panda), "fig2_1"), (panda, "estimates"), (panda, "fig2_1")]

    def png(res, kind, reuse):
        plot(res, kind, tmp_path / "figure.png", title=f"{kind}\n{WORST}", reuse=reuse)
        return (tmp_path / "figure.png").read_bytes()

    reused = [png(res, kind, True) for res, kind in jobs]
    assert [png(res, kind, False) for res, kind in jobs] == reused


@pytest.mark.parametrize("gains, errors", [(0, (-3, 0)), (4, (-4, 0)), (1, (-2.7, -1.9))])
def test_sweep_summary_keeps_its_text_inside_and_apart(monkeypatch, tmp_path, gains, errors):
    """Gain panels in rows, and final errors within a decade (whose log axes label their minor ticks too)."""
    drawn = []
    monkeypatch.setattr(sweep_figures, "save", lambda fig, path: drawn.append(fig))
    summary_figure(_table(120, seed=2, gains=gains, errors=errors), tmp_path / "summary.png", 1e-2, "panda")
    assert not _layout_faults(drawn[0]), _layout_faults(drawn[0])


def test_sweep_summary_bins_random_axes_and_shows_swept_gains(tmp_path):
    table = _table(80, seed=4)
    cols = {k: np.array(table.column(k).to_pylist(), dtype=float) for k in ("stiffness_scale", "gain_kd1", "gain_kv1")}
    which, labels = _scale_bins(cols["stiffness_scale"])
    assert len(labels) == 6 and which.min() == 0 and which.max() == 5  # random axis: log bins, not 80 points
    assert _scale_bins(np.array([0.5, 1.0, 0.5, 2.0]))[1] == ["0.5", "1", "2"]  # grid axis: its values
    assert _swept_gains(cols) == (["gain_kd1"], {"kv1": 0.7})
    path = summary_figure(table, tmp_path / "summary.png", 1e-2, "test")
    assert path.stat().st_size > 0
