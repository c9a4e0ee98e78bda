"""The paper's single-link example (section 4) with the gains of robots/single_link.toml.

Targets (issue "thin runtime"): regulation q_d = 1 with final_error < 1e-2 rad at 20 s; tracking of
cos(pi t / 2) with final_error < 2e-2 at 20 s and < 1e-2 at 60 s, better than the PD baseline;
max |tau| <= 50 N m; no divergence; estimates bounded (within 10x of the true values).
The runs are deterministic (no randomness): the asserted values are those of the fixed gains.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import generated

from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import reference


@pytest.fixture(scope="module")
def pkg():
    return generated("single_link")


def _run(pkg, case, t_end, controller="adaptive"):
    return simulate(pkg, reference(case, 1, t_end), controller=controller, t_end=t_end, progress=False)


def _bounded(res):
    ratio_p = np.abs(res.P_hat) / np.abs(res.true_parameters)
    ratio_k = np.concatenate([res.Kl_hat, res.Km_hat], axis=1) / res.true_stiffness
    return ratio_p.max() < 10 and ratio_k.max() < 10 and ratio_k.min() > 0


@pytest.mark.parametrize("case, t_end, bound", [("regulation", 20.0, 1e-2), ("tracking", 20.0, 2e-2),
                                                ("tracking", 60.0, 1e-2)])
def test_adaptive_controller_meets_the_targets(pkg, case, t_end, bound):
    res = _run(pkg, case, t_end)
    m = res.metrics
    assert not m["diverged"]
    assert m["final_error"] < bound, m
    assert m["max_abs_torque"] <= 50.0, m
    assert _bounded(res), (res.P_hat.max(axis=0), res.Kl_hat.max())
    assert m["stage_switches"] > 0  # the literal rule chatters on ||s_m||^2 = eps (reported, not hidden)


def test_adaptive_tracking_beats_the_pd_baseline(pkg):
    adaptive, pd = _run(pkg, "tracking", 20.0), _run(pkg, "tracking", 20.0, "pd_gravity")
    assert adaptive.metrics["final_error"] < pd.metrics["final_error"]


def test_known_parameter_controller_regulates(pkg):
    assert _run(pkg, "regulation", 20.0, "known").metrics["final_error"] < 5e-3


def test_initial_estimates_are_not_one_common_factor(pkg):
    """P^ at 50 % and K^ at 150 %: a common factor would cancel in eq 34 and hide estimation error."""
    res = _run(pkg, "regulation", 0.1)
    assert np.allclose(res.P_hat[0], 0.5 * res.true_parameters)
    assert np.allclose(res.Kl_hat[0], 1.5 * res.true_stiffness)
