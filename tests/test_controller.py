"""The generated `Controller` runs the same sampled controller as `simulate()`.

Fed the measurements and references that `simulate()` logged, `Controller.step` must give
its torques to 1e-9 (relative to max(1, |tau|)) at every sample, for every controller and
switching rule, on 1, 2 and 7 joints; and its settings must be the runtime's.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close, generated

from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.references import as_reference
from flexjoint_gen.runtime.step import Layout, for_controller, initial_controller_state, pack_parameters

RUNS = [("adaptive", "literal"), ("adaptive", "hysteresis"), ("adaptive", "blend"), ("known", None),
        ("pd_gravity", None), ("singular_perturbation", None), ("backstepping", None)]
ROBOTS = {"single_link": ("tracking", 3.0, "compiled"), "planar_2r": ("sines", 2.0, "compiled"),
          "panda": ("sines", 0.15, "vm")}


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("controller, switching", RUNS, ids=[f"{c}-{s}" for c, s in RUNS])
def test_controller_replays_simulate(name, controller, switching):
    pkg = generated(name)
    case, t_end, engine = ROBOTS[name]
    ref = reference(case, pkg.N_JOINTS, t_end, home=pkg.HOME, limits=pkg.POSITION_LIMITS)
    res = simulate(pkg, ref, controller, t_end=t_end, switching=switching, engine=engine, progress=False)
    refs = as_reference(ref, pkg.N_JOINTS)(res.t)  # (5, samples, n)
    ctl = pkg.Controller(controller, **({"switching": switching} if switching else {}))
    for k in range(res.nsamples):
        tau = ctl.step(res.q[k], res.dq[k], res.qm[k], res.dqm[k], refs[:, k])
        assert_close(tau, res.tau[k], 1e-9, f"{name} {controller} {switching}: tau at sample {k}")
        assert ctl.stage == pytest.approx(res.stage[k], abs=1e-12)
        if k + 1 < res.nsamples:  # the log holds z before each sample, the controller z after it
            assert_close(ctl.P_hat, res.P_hat[k + 1], 1e-9, f"{name} {controller}: P_hat after sample {k}")
            assert_close(ctl.Kl_hat, res.Kl_hat[k + 1], 1e-9, f"{name} {controller}: Kl_hat after sample {k}")


@pytest.mark.parametrize("name", ["single_link", "planar_2r"])
@pytest.mark.parametrize("controller", ["adaptive", "known", "pd_gravity", "singular_perturbation", "backstepping"])
def test_controller_settings_are_the_runtimes(name, controller):
    """Controller() packs theta and z exactly as simulate() does from the description's table."""
    pkg = generated(name)
    layout = Layout.of(pkg, controller)
    cfg = for_controller(controller_config(pkg), controller, pkg)
    par = pack_parameters(layout, pkg, cfg, cfg.Ts)
    ctl = pkg.Controller(controller)
    ours = Layout.split(ctl.theta, layout.setting_fields)
    runtime = Layout.split(par[layout.r + layout.n:], layout.setting_fields)
    for field, _ in layout.setting_fields:
        if field not in ("K_floor", "P_initial", "K_initial") or controller == "adaptive":  # baselines never adapt
            np.testing.assert_array_equal(ours[field], runtime[field], err_msg=field)
    np.testing.assert_array_equal(ctl.z, initial_controller_state(layout, cfg))


def test_overrides_and_reset():
    pkg = generated("single_link")
    ctl = pkg.Controller(switching="blend", kv1=2.0, gains={"gamma": 0.5}, eps=0.2, Ts=0.005)
    assert ctl.settings["kv1"][0] == 2.0 and ctl.settings["eps"][0] == 0.2 and ctl.Ts == 0.005
    assert ctl.settings["rule"][0] == 2
    assert np.all(ctl.settings["Gamma"] == 0.5)  # single_link knows D_m, B_m only: every rate adapts
    ref = np.zeros((5, 1))
    ref[0] = 1.0
    first = ctl.step([0.0], [0.0], [0.0], [0.0], ref)
    ctl.step([0.1], [0.2], [0.1], [0.3], ref)
    ctl.reset()
    np.testing.assert_array_equal(ctl.step([0.0], [0.0], [0.0], [0.0], ref), first)


@pytest.mark.parametrize("kwargs, words", [
    ({"kv1": [1.0, 2.0]}, ["kv1", "1 entries"]),
    ({"eps": 0.0}, ["eps", "> 0"]),
    ({"eps": -1.0}, ["eps", "> 0"]),
    ({"gamma": -1.0}, ["Gamma", ">= 0"]),
    ({"bogus": 1.0}, ["unknown setting", "bogus"]),
    ({"switching": "sometimes"}, ["switching", "literal"]),
    ({"Dm": 1.0}, ["unknown setting", "Dm"]),
    ({"initial_estimates": {"K": [0.0]}}, ["initial_estimates.K", "> 0"]),
], ids=["kv1-length", "eps-zero", "eps-negative", "gamma-negative", "unknown", "switching", "fixed", "K-zero"])
def test_bad_settings_are_clear_errors(kwargs, words):
    pkg = generated("single_link")
    with pytest.raises(ValueError) as info:
        pkg.Controller(**kwargs)
    for word in words:
        assert word in str(info.value)


def test_switching_free_overrides_use_their_table_names():
    """Controller("backstepping", bandwidth_max=...) sets bs_bandwidth_max; initial estimates move the boxes."""
    pkg = generated("planar_2r")
    ctl = pkg.Controller("backstepping", bandwidth_max=4.0, initial_estimates={"K": [50.0, 60.0]})
    assert ctl.settings["bs_bandwidth_max"][0] == 4.0
    np.testing.assert_array_equal(ctl.settings["K_initial"], [50.0, 60.0])
    np.testing.assert_allclose(ctl.Kinv_hat, [1 / 50.0, 1 / 60.0], rtol=1e-15)
    sp = pkg.Controller("singular_perturbation", composite=0.0)
    assert sp.settings["sp_composite"][0] == 0.0 and sp.K_hat.shape == (2,) and sp.stage == 0.0
    with pytest.raises(ValueError, match="unknown setting 'kd1'"):
        pkg.Controller("backstepping", kd1=1.0)
    with pytest.raises(ValueError, match="bs_bandwidth_max must be > 0"):
        pkg.Controller("backstepping", bandwidth_max=0.0)
    with pytest.raises(AttributeError, match="no state field 'xi'"):
        _ = sp.xi


def test_nan_measurement_is_a_clear_error():
    ctl = generated("planar_2r").Controller()
    with pytest.raises(ValueError, match="qm must be 2 finite numbers"):
        ctl.step([0, 0], [0, 0], [np.nan, 0], [0, 0], np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"ref must be a finite \(5, 2\) array"):
        ctl.step([0, 0], [0, 0], [0, 0], [0, 0], np.zeros((4, 2)))


def test_setting_rules_are_the_registrys():
    """The Controller's override and sign sets are rendered from flexjoint_gen/controllers, not retyped."""
    import importlib

    from flexjoint_gen.controllers import config, zero_allowed

    module = importlib.import_module(generated("planar_2r").__name__ + ".controller")
    assert module._FIXED == config.FIXED_SETTINGS and module._TABLE_NAMES == config.TABLE_NAMES
    assert module._NONNEGATIVE == config.NONNEGATIVE_SETTINGS + zero_allowed()
    assert module._ANY_SIGN == config.ANY_SIGN_SETTINGS and module._MAY_BE_INF == config.UNBOUNDED_SETTINGS
    with pytest.raises(ValueError) as info:  # the allowed list names a renamed field by its table name
        generated("planar_2r").Controller("adaptive", bogus=1.0)
    assert "estimate_box" in str(info.value) and "gamma" in str(info.value) and " box," not in str(info.value)
