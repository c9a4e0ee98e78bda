"""Figures that read right: titles from the case, estimates as ratios only where a ratio means something,
sweep summaries as scatters and binned rates with the swept gains."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest
from conftest import generated

from flexjoint_gen.plotting.figures import caption, estimate_groups
from flexjoint_gen.plotting.sweep_figures import _scale_bins, _swept_gains, summary_figure
from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import CASES, FIGURES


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


def _table(rows: int, seed: int = 0) -> pa.Table:
    rng = np.random.default_rng(seed)
    final = 10 ** rng.uniform(-3, 0, rows)
    diverged = rng.uniform(size=rows) < 0.1
    return pa.table({"controller": rng.choice(["adaptive", "pd_gravity"], rows).tolist(),
                     "reference": rng.choice(["regulation", "tracking"], rows).tolist(),
                     "stiffness_scale": (10 ** rng.uniform(-0.5, 0.5, rows)).tolist(),
                     "gain_kd1": (10 ** rng.uniform(0.3, 0.9, rows)).tolist(), "gain_kv1": [0.7] * rows,
                     "final_error": [None if d else f for f, d in zip(final, diverged)], "diverged": diverged.tolist(),
                     "converged": ((final < 1e-2) & ~diverged).tolist()})


def test_sweep_summary_bins_random_axes_and_shows_swept_gains(tmp_path):
    table = _table(80, seed=4)
    cols = {k: np.array(table.column(k).to_pylist(), dtype=float) for k in ("stiffness_scale", "gain_kd1", "gain_kv1")}
    which, labels = _scale_bins(cols["stiffness_scale"])
    assert len(labels) == 6 and which.min() == 0 and which.max() == 5  # random axis: log bins, not 80 points
    assert _scale_bins(np.array([0.5, 1.0, 0.5, 2.0]))[1] == ["0.5", "1", "2"]  # grid axis: its values
    assert _swept_gains(cols) == (["gain_kd1"], {"kv1": 0.7})
    path = summary_figure(table, tmp_path / "summary.png", 1e-2, "test")
    assert path.stat().st_size > 0
