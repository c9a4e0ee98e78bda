"""Safeguards of the paper's law (`[controller.safeguards]`): xi anti-windup in stage 2, the projection
of P^, K^ onto a box around the initial estimates, the cap on stage 1's 1/||s_m||^2 factor and
sigma-modification. The box and the cap are on by default; the paper's single link turns them off.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close, generated

from flexjoint_gen.controllers import safeguard_set
from flexjoint_gen.errors import ConfigError
from flexjoint_gen.runtime import SimulationDiverged, simulate
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.references import as_reference


def run(table: dict, stiffness_scale: float = 1.0, t_end: float = 6.0, gains: dict | None = None):
    """The single link with `table`'s safeguards on top of none (the paper's law), or the defaults'."""
    pkg = generated("single_link")
    if "safeguards" in table and table["safeguards"] != "default":
        table = table | {"safeguards": safeguard_set("paper") | table["safeguards"]}
    elif "safeguards" in table:
        table = table | {"safeguards": safeguard_set("default")}
    cfg = controller_config(pkg, pkg.MODEL["controller"]["table"] | table
                            | ({"gains": pkg.MODEL["controller"]["table"]["gains"] | gains} if gains else {}))
    try:
        res = simulate(pkg, reference("tracking", 1, t_end), config=cfg, t_end=t_end, progress=False,
                       plant={"K": stiffness_scale * pkg.STIFFNESS})
    except SimulationDiverged as exc:
        res = exc.result
    return pkg, res


def test_xi_is_frozen_in_stage_2_only_when_asked():
    _, res = run({"safeguards": {"xi_in_stage2": "freeze"}})
    stage2 = np.flatnonzero(res.stage[:-1] == 2)
    stage1 = np.flatnonzero(res.stage[:-1] == 1)
    assert stage2.size > 50 and stage1.size > 50
    np.testing.assert_array_equal(res.xi[stage2 + 1], res.xi[stage2])
    assert np.any(res.xi[stage1 + 1] != res.xi[stage1])
    _, paper = run({})
    moved = np.flatnonzero(paper.stage[:-1] == 2)
    assert np.any(paper.xi[moved + 1] != paper.xi[moved])  # the paper's law integrates xi in stage 2 too


def test_estimates_stay_in_the_box():
    """Fast adaptation drives P^ and K^ away (the paper's law then diverges); a box of factor 0.5 holds them."""
    fast = {"gamma": 5.0, "lambda": 5.0}
    pkg, free = run({}, gains=fast)
    _, boxed = run({"safeguards": {"estimate_box": 0.5}}, gains=fast)
    assert free.diverged and not boxed.diverged
    p, k = boxed.P_hat[0], boxed.Kl_hat[0]  # the box is around the initial estimates
    truth = pkg.BASE_PARAMETER_VALUES
    scale = np.maximum(np.abs(truth), 1e-2 * np.abs(truth).max())
    assert np.any(np.abs(free.P_hat - p) > 0.5 * scale + 1e-12), "the test needs drift without the box"
    assert np.all(np.abs(boxed.P_hat - p) <= 0.5 * scale + 1e-12)
    assert np.all(boxed.Kl_hat >= k / 1.5 - 1e-12) and np.all(boxed.Kl_hat <= 1.5 * k + 1e-12)


def test_gain_cap_and_sigma_change_the_law_only_when_on():
    """The cap acts on stage 1 only when s^T W / ||s_m||^2 exceeds it; sigma pulls P^ towards P^(0)."""
    _, paper = run({}, t_end=3.0)
    _, loose = run({"safeguards": {"gain_cap": 1e9}}, t_end=3.0)
    np.testing.assert_array_equal(loose.tau, paper.tau)
    _, capped = run({"safeguards": {"gain_cap": 0.05}}, t_end=3.0)
    assert not np.allclose(capped.tau, paper.tau)
    _, pulled = run({"safeguards": {"sigma": 2.0}}, t_end=3.0)
    p0 = paper.P_hat[0]
    assert np.max(np.abs(pulled.P_hat[-1] - p0)) < np.max(np.abs(paper.P_hat[-1] - p0))


def test_controller_runs_the_same_safeguards():
    table = {"safeguards": {"xi_in_stage2": "freeze", "estimate_box": 0.5, "gain_cap": 0.3, "sigma": 0.1}}
    pkg, res = run(table, gains={"gamma": 5.0, "lambda": 5.0}, t_end=3.0)
    refs = as_reference(reference("tracking", 1, 3.0), 1)(res.t)
    ctl = pkg.Controller(xi_in_stage2="freeze", estimate_box=0.5, gain_cap=0.3, sigma=0.1, gamma=5.0,
                         **{"lambda": 5.0})
    for k in range(res.nsamples):
        tau = ctl.step(res.q[k], res.dq[k], res.qm[k], res.dqm[k], refs[:, k])
        assert_close(tau, res.tau[k], 1e-9, f"tau at sample {k}")


def test_defaults_hold_the_nominal_point():
    """The default safeguards (box 1, gain cap 2) keep the paper's single-link results within the targets of
    issue 11 (regulation < 1e-2 rad, tracking < 2e-2 rad at 20 s; measured 7.1e-3 and 8.1e-3)."""
    pkg = generated("single_link")
    cfg = controller_config(pkg, pkg.MODEL["controller"]["table"] | {"safeguards": safeguard_set("default")})
    assert cfg.estimate_box == 1.0 and cfg.gain_cap == 2.0 and cfg.sigma == 0.0
    for case, bound in (("regulation", 1e-2), ("tracking", 2e-2)):
        res = simulate(pkg, reference(case, 1, 20.0), config=cfg, t_end=20.0, progress=False)
        assert res.metrics["final_error"] < bound, case


@pytest.mark.parametrize("safeguards, words", [
    ({"xi_in_stage2": "sometimes"}, ["xi_in_stage2", "freeze"]),
    ({"estimate_box": -1.0}, ["estimate_box", ">= 0"]),
    ({"gain_cap": float("nan")}, ["gain_cap", ">= 0"]),
    ({"sigma": -0.1}, ["sigma", ">= 0"]),
    ({"projection": 1.0}, ["safeguards.projection", "unknown field"]),
])
def test_bad_safeguards_are_config_errors(safeguards, words):
    pkg = generated("single_link")
    with pytest.raises(ConfigError) as info:
        controller_config(pkg, {"safeguards": safeguards})
    for word in words:
        assert word in str(info.value)
