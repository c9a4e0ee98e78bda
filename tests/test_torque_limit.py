"""Actuator limits: every controller step clips tau to the description's `torque_limit`.

The paper's single link with `torque_limit = 5` N m cannot hold 1 rad against gravity
(h sin 1 = 5.15 N m), so every controller saturates: max |tau| is exactly 5, the time at
the limit is reported, and `Controller`, `simulate()` and a sweep row agree on it.  JSON has
no inf: an absent limit is null in model.json and +inf wherever theta is packed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import TORQUE_LIMIT as LIMIT
from conftest import assert_close, generated, limited_single_link
from support.symbolic import cached_package

from flexjoint_gen import study as sw
from flexjoint_gen.runtime import SimulationDiverged, simulate
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.references import as_reference
from flexjoint_gen.runtime.step import Layout, pack_parameters


@pytest.fixture(scope="module")
def limited(tmp_path_factory):
    return cached_package(limited_single_link(tmp_path_factory.mktemp("limited")))


@pytest.mark.parametrize("controller", ["adaptive", "known", "pd_gravity"])
def test_saturation_when_the_limit_is_small(limited, controller):
    res = simulate(limited, 1.0, controller, t_end=6.0, progress=False)
    m = res.metrics
    assert m["max_abs_torque"] == LIMIT  # clipped to exactly the limit, never beyond
    assert np.max(np.abs(res.tau)) <= LIMIT
    assert m["torque_limit"] == [LIMIT]
    assert m["time_saturated"] > 0 and m["time_saturated_final"] > 0, m
    unlimited = simulate(generated("single_link"), 1.0, controller, t_end=6.0, progress=False).metrics
    assert unlimited["max_abs_torque"] > LIMIT and unlimited["torque_limit"] == [None]
    assert unlimited["time_saturated"] == 0.0


@pytest.mark.parametrize("controller", ["adaptive", "pd_gravity"])
def test_controller_and_simulate_agree_with_limits(limited, controller):
    ref = reference("tracking", 1, 3.0)
    res = simulate(limited, ref, controller, t_end=3.0, progress=False)
    assert res.metrics["time_saturated"] > 0
    refs = as_reference(ref, 1)(res.t)
    ctl = limited.Controller(controller)
    assert ctl.settings["torque_limit"].tolist() == [LIMIT]
    for k in range(res.nsamples):
        tau = ctl.step(res.q[k], res.dq[k], res.qm[k], res.dqm[k], refs[:, k])
        assert_close(tau, res.tau[k], 1e-9, f"{controller}: tau at sample {k}")


def test_controller_limit_override_and_check():
    pkg = generated("single_link")
    assert np.isinf(pkg.Controller().settings["torque_limit"]).all()  # no limit in the description
    ref = np.zeros((5, 1))
    ref[0] = 1.0
    assert abs(pkg.Controller().step([0.0], [0.0], [0.0], [0.0], ref)[0]) > 0.5
    assert abs(pkg.Controller(torque_limit=0.5).step([0.0], [0.0], [0.0], [0.0], ref)[0]) == 0.5
    with pytest.raises(ValueError, match="torque_limit must be > 0"):
        pkg.Controller(torque_limit=0.0)
    with pytest.raises(ValueError, match="torque_limit must be finite"):
        pkg.Controller(torque_limit=np.nan)


def test_model_json_round_trip(limited, tmp_path):
    """null in model.json (no limit) <-> inf in theta; the robot's limits as given, per joint."""
    for pkg, limits in ((limited, [LIMIT]), (generated("single_link"), [None]), (generated("scara_rrpr"), None)):
        model = json.loads((Path(pkg.__file__).parent / "model.json").read_text())
        limits = limits or model["torque_limit"]
        assert model["torque_limit"] == limits and list(pkg.TORQUE_LIMIT) == limits
        assert model["controller"]["settings"]["torque_limit"] == limits
        layout = Layout.of(pkg)
        theta = Layout.split(pack_parameters(layout, pkg, controller_config(pkg), 0.01)[layout.r + layout.n:],
                             layout.setting_fields)["torque_limit"]
        expected = [np.inf if v is None else v for v in limits]
        assert theta.tolist() == expected and pkg.Controller().settings["torque_limit"].tolist() == expected
    assert all(v is not None for v in generated("scara_rrpr").TORQUE_LIMIT)


def test_sweep_row_does_not_count_saturation_as_converged(limited):
    """Converged needs no saturation in the final-error window, whatever the final error."""
    spec = sw.parse_spec({"t_end": 4.0, "converged_below": 10.0,
                          "axes": {"controller": ["adaptive", "pd_gravity"],
                                   "reference": ["regulation", "tracking"]}}).for_robot(limited)
    samples = sw.sample_inputs(spec, limited)
    rows = [row for job in sw.batch_jobs(spec, str(Path(limited.__file__).parent), samples)
            for row in sw.run_batch(job)]
    for sample, row in zip(samples, sorted(rows, key=lambda r: r["sample"]), strict=True):
        res = sw.replay(limited, spec, sample)
        assert row["time_saturated"] == res.metrics["time_saturated"], sample
        assert row["time_saturated_final"] == res.metrics["time_saturated_final"], sample
        assert row["converged"] == (not row["diverged"] and row["time_saturated_final"] == 0), sample
    assert any(not r["converged"] and r["final_error"] is not None for r in rows)


def test_divergence_message_says_what_to_try():
    with pytest.raises(SimulationDiverged) as info:
        simulate(generated("single_link"), 1.0, gains={"gamma": 50.0, "kd2": 0.5, "kv2": 10.0}, t_end=20.0,
                 progress=False)
    message = str(info.value)
    for words in ("smaller Ts", "lower gains", "point_to_point", "singular_perturbation"):
        assert words in message, message
