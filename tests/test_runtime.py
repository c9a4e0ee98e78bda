"""The runtime: plant integration, zero-order hold, switching, engines, divergence, settings.

Tolerances: integration 1e-6 (absolute, rad and rad/s) against scipy's solve_ivp at rtol 1e-11;
engines agree to 1e-9; the python reference engine is the readable definition of the loop.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import ROBOTS, assert_close, generated
from scipy.integrate import solve_ivp
from support.ivp import plant_rhs

from flexjoint_gen.cli import main
from flexjoint_gen.runtime import ConfigError, SimulationDiverged, simulate
from flexjoint_gen.runtime.references import Septic, cosine
from flexjoint_gen.runtime.step import runge_kutta

STABLE = {"gamma": 0.02, "lambda": 0.05, "kd2": 1.0, "kv2": 3.0, "kv1": 1.0, "kd1": 2.0}  # single link
STABLE_2R = {"kv1": 5.61, "kv2": 8.2561, "kd1": 0.9522, "kd2": 5.662, "kD": 0.4141, "gamma": 0.0015,
             "lambda": 0.0003, "pd_kp": 50.0, "pd_kd": 5.0}  # planar 2R (a small random search)
GAINS = {"single_link": STABLE, "planar_2r": STABLE_2R}


@pytest.fixture(scope="module")
def single():
    return generated("single_link")


@pytest.fixture(scope="module")
def planar():
    return generated("planar_2r")


def _plant_rhs(pkg, tau):
    truth = {"P": pkg.BASE_PARAMETER_VALUES, "K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    return plant_rhs(pkg.functions()[f"{pkg.NAME}_plant"], tau, truth)


def test_rk4_conserves_energy_without_torque_and_damping(planar):
    """tau = 0, B_m = 0, F_l = 0: kinetic + spring + gravity energy constant to 1e-6 (relative) over 5 s, h = 0.5 ms."""
    import pinocchio as pin

    from flexjoint_gen.description import load_robot
    from flexjoint_gen.description.export import to_urdf

    robot = load_robot(ROBOTS / "planar_2r.toml")
    model = pin.buildModelFromXML(to_urdf(robot))
    model.gravity.linear = robot.gravity
    data = model.createData()
    pkg, n = planar, 2
    p = pkg.BASE_PARAMETER_VALUES.copy()
    p[[k for k, name in enumerate(pkg.BASE_PARAMETER_NAMES) if name.startswith("FV")]] = 0.0
    x_sym = ca.MX.sym("x", 4 * n)
    par = {"P": ca.DM(p), "K": ca.DM(pkg.STIFFNESS), "Dm": ca.DM(pkg.MOTOR_INERTIA), "Bm": ca.DM.zeros(n)}
    step = ca.Function("step", [x_sym], [runge_kutta(pkg.functions()["planar_2r_plant"], x_sym, ca.DM.zeros(n),
                                                     par, 5e-4, 20, "rk4")])
    inertia = pkg.functions()["planar_2r_inertia"]

    def energy(x):
        q, dq, qm, dqm = np.split(x, 4)
        d = np.array(inertia(q=q, P=pkg.BASE_PARAMETER_VALUES)["D"])
        kinetic = 0.5 * dq @ d @ dq + 0.5 * pkg.MOTOR_INERTIA @ dqm**2
        return kinetic + 0.5 * pkg.STIFFNESS @ (q - qm) ** 2 + pin.computePotentialEnergy(model, data, q)

    x = np.array([0.4, -0.3, 0.5, 0.2, 0.0, 0.1, 0.0, 0.0])
    e0 = energy(x)
    for _ in range(500):
        x = np.array(step(x)).ravel()
    assert abs(energy(x) - e0) <= 1e-6 * max(1.0, abs(e0)), f"energy drift {energy(x) - e0:.3e}"


@pytest.mark.parametrize("name, controller", [("single_link", "adaptive"), ("single_link", "pd_gravity"),
                                              ("planar_2r", "pd_gravity")])
def test_zero_order_hold_and_integration_match_solve_ivp(name, controller):
    """Re-integrating the plant with the logged tau held over each Ts reproduces the logged states.

    Per sample from the logged state (the local error, what the substep choice bounds: ERROR_TOL
    rad), and open loop over the whole run (no feedback forgets the error there: 1e-5 rad).
    """
    from flexjoint_gen.runtime.substeps import ERROR_TOL

    pkg = generated(name)
    n = pkg.N_JOINTS
    res = simulate(pkg, Septic(np.zeros(n), np.full(n, 0.8), 2.0), controller=controller, gains=GAINS[name],
                   t_end=3.0, engine="compiled", progress=False)
    logged = np.column_stack([res.q, res.dq, res.qm, res.dqm])
    ts = res.t[1] - res.t[0]
    x, local, drift = logged[0], 0.0, 0.0
    for k in range(res.nsamples - 1):
        rhs = _plant_rhs(pkg, res.tau[k])
        x = solve_ivp(rhs, (0, ts), x, method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
        step = solve_ivp(rhs, (0, ts), logged[k], method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
        local = max(local, float(np.max(np.abs(step - logged[k + 1])[:n])))
        drift = max(drift, float(np.max(np.abs(x - logged[k + 1])[:n])))
    assert local < ERROR_TOL, f"one sample differs from solve_ivp by {local:.3e} rad"
    assert drift < 1e-5, f"the logged trajectory differs from solve_ivp by {drift:.3e} rad"


@pytest.mark.parametrize("name", ["single_link", "planar_2r"])
def test_halving_the_internal_step_changes_the_log_by_less_than_1e6(name):
    """The chosen substeps (runtime/substeps.py) against 4x as many, on a smooth path from rest.

    With a continuous control law (the PD baseline): the two-stage rule is discontinuous in the
    sampled state, so there a 1e-9 change can flip one sample's stage and the comparison says nothing
    about the integrator."""
    from flexjoint_gen.runtime.cases import reference
    from flexjoint_gen.runtime.config import controller_config
    from flexjoint_gen.runtime.substeps import default_substeps

    pkg = generated(name)
    n = pkg.N_JOINTS
    ref = reference("sines", n, 5.0)
    a = simulate(pkg, ref, controller="pd_gravity", t_end=5.0, progress=False)
    m = default_substeps(pkg, controller_config(pkg).Ts)
    b = simulate(pkg, ref, controller="pd_gravity", t_end=5.0, substeps=4 * m, progress=False)
    assert_close(b.q, a.q, 1e-6, "q with a quarter of the step")
    assert_close(b.qm, a.qm, 1e-6, "q_m with a quarter of the step")


@pytest.mark.parametrize("controller", ["adaptive", "known", "pd_gravity"])
@pytest.mark.parametrize("switching", ["literal", "hysteresis", "blend"])
def test_engines_agree_with_the_python_reference(single, controller, switching):
    kwargs = dict(controller=controller, gains=STABLE, t_end=3.0, switching=switching, progress=False)
    ref = cosine(1)
    py = simulate(single, ref, engine="python", **kwargs)
    for engine in ("compiled", "vm"):
        other = simulate(single, ref, engine=engine, **kwargs)
        for field in ("q", "qm", "tau", "stage", "P_hat", "Kl_hat", "xi"):
            assert_close(getattr(other, field), getattr(py, field), 1e-9, f"{engine} {field}")


def test_engines_agree_on_two_joints(planar):
    kwargs = dict(gains=STABLE_2R, t_end=2.0, progress=False)
    ref = Septic(np.zeros(2), np.full(2, 0.5), 1.5)
    py, comp = simulate(planar, ref, engine="python", **kwargs), simulate(planar, ref, engine="compiled", **kwargs)
    for field in ("q", "qm", "tau", "stage", "P_hat"):
        assert_close(getattr(comp, field), getattr(py, field), 1e-9, field)


def test_literal_switching_logs_the_stage_at_each_sample(single):
    """stage 1 exactly when ||s_m||^2 > eps at that sample; the run crosses eps both ways."""
    res = simulate(single, cosine(1), gains=STABLE, t_end=10.0, progress=False)
    norm2 = np.sum(res.sm**2, axis=1)
    assert np.array_equal(res.stage, np.where(norm2 > 0.1, 1.0, 2.0))
    assert {1.0, 2.0} <= set(res.stage.tolist()) and res.metrics["stage_switches"] > 0


def test_hysteresis_switching_rule(single):
    res = simulate(single, cosine(1), gains=STABLE, t_end=10.0, switching="hysteresis", eps=0.1, progress=False)
    norm2 = np.sum(res.sm**2, axis=1)
    for k in range(1, res.nsamples):
        threshold = 0.2 if res.stage[k - 1] == 2 else 0.1
        assert res.stage[k] == (1 if norm2[k] > threshold else 2), f"sample {k}"
    assert res.metrics["stage_switches"] > 0


def test_stage_two_at_zero_s_m_is_finite(single):
    """At rest on a gravity-free target s_m = 0 exactly: stage 2, and no 1/||s_m||^2 reaches tau."""
    res = simulate(single, 0.0, gains=STABLE, t_end=0.5, progress=False)
    assert res.stage[0] == 2 and np.all(np.isfinite(res.tau))


def test_known_controller_regulates_the_single_link(single):
    res = simulate(single, 1.0, controller="known", t_end=20.0, progress=False)
    assert res.metrics["final_error"] < 5e-3, res.metrics


def test_unstable_gains_are_reported_as_divergence(single):
    with pytest.raises(SimulationDiverged) as info:
        simulate(single, 1.0, gains={"gamma": 50.0, "kd2": 0.5, "kv2": 10.0}, t_end=20.0, progress=False)
    assert "diverged at t =" in str(info.value) and "stage" in str(info.value)
    partial = info.value.result
    assert partial.diverged and 0 < partial.nsamples < 2000 and np.all(np.isfinite(partial.q))


def test_cli_reports_divergence_with_exit_3(tmp_path, capsys, monkeypatch):
    import flexjoint_gen.cli.simulate as cli

    real = cli.simulate
    monkeypatch.setattr(cli, "simulate", lambda *a, **k: real(*a, **(k | {"gains": {"gamma": 50.0, "kd2": 0.5}})))
    code = main(["simulate", str(ROBOTS / "single_link.toml"), "--case", "regulation", "-o", str(tmp_path / "o"),
                 "--quiet"])
    err = capsys.readouterr().err
    assert code == 3 and "diverged at t =" in err and "Traceback" not in err
    assert (tmp_path / "o" / "metrics.json").exists()


@pytest.mark.parametrize("override, words", [
    ({"gains": {"kv1": [1.0, 2.0]}}, ["gains.kv1", "1 entries"]),
    ({"gains": {"gamma": [1.0, 1.0]}}, ["gains.gamma", "5 entries"]),
    ({"gains": {"kd2": -1.0}}, ["gains.kd2", "> 0"]),
    ({"eps": 0.0}, ["eps", "> 0"]),
    ({"eps": -1.0}, ["eps", "> 0"]),
    ({"gains": {"bogus": 1.0}}, ["gains.bogus", "unknown"]),
    ({"switching": "sometimes"}, ["switching", "literal"]),
], ids=["kv1-length", "gamma-length", "negative-kd2", "eps-zero", "eps-negative", "unknown-gain", "switching"])
def test_bad_settings_are_config_errors(single, override, words):
    from flexjoint_gen.runtime.config import controller_config

    table = dict(single.MODEL["controller"]["table"]) | override
    with pytest.raises(ConfigError) as info:
        controller_config(single, table)
    for word in words:
        assert word in str(info.value)


def test_nan_in_initial_state_is_a_config_error(single):
    with pytest.raises(ConfigError, match="x0"):
        simulate(single, 1.0, x0=[0.0, float("nan"), 0.0, 0.0], progress=False)


def test_cli_bad_eps_exits_2(tmp_path, capsys):
    code = main(["simulate", str(ROBOTS / "single_link.toml"), "--eps", "0", "-o", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "eps" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_septic_reference_derivatives():
    ref = Septic(np.array([0.0, 1.0]), np.array([1.0, -1.0]), duration=2.0)
    t = np.linspace(0.05, 1.95, 40)
    h = 1e-5
    d, plus, minus = ref(t), ref(t + h), ref(t - h)
    for k in range(4):
        assert_close(d[k + 1], (plus[k] - minus[k]) / (2 * h), 1e-5, f"septic derivative {k + 1}")
    ends = ref(np.array([0.0, 2.0, 3.0]))
    assert_close(ends[0], [[0, 1], [1, -1], [1, -1]], 1e-15, "septic end points")
    assert_close(ends[1:4, :, :], np.zeros((3, 3, 2)), 1e-12, "rest at both ends")


def test_user_callable_reference(single):
    fn = lambda t: (np.sin(t), np.cos(t), -np.sin(t), -np.cos(t), np.sin(t))  # noqa: E731
    a = simulate(single, fn, gains=STABLE, t_end=2.0, progress=False)
    b = simulate(single, cosine(1, amplitude=1.0, omega=1.0, phase=-np.pi / 2), gains=STABLE, t_end=2.0,
                 progress=False)
    assert_close(a.q, b.q, 1e-12, "callable reference = equivalent sine")


@pytest.mark.parametrize("name", ["single_link", "planar_2r"])
def test_robot_scaled_defaults_keep_a_new_description_bounded(name):
    """Without a [controller] table the defaults (config.default_gains, default_sampling_time) are stable."""
    from flexjoint_gen.controllers import default_sampling_time
    from flexjoint_gen.runtime.cases import reference
    from flexjoint_gen.runtime.config import arm_data, controller_config

    pkg = generated(name)
    cfg = controller_config(pkg, {})
    assert cfg.Ts == default_sampling_time(arm_data(pkg)) and cfg.gains.kd2[0] * cfg.Ts / pkg.MOTOR_INERTIA[0] < 2
    for case in ("point_to_point", "sines"):
        res = simulate(pkg, reference(case, pkg.N_JOINTS, 6.0, target=0.5), config=cfg, t_end=6.0, progress=False)
        assert not res.metrics["diverged"] and res.metrics["final_error"] < 0.3, (case, res.metrics)


def test_blend_rule_weights_the_stages_between_eps_and_eps_hi(single):
    res = simulate(single, cosine(1), switching="blend", t_end=10.0, progress=False)
    norm2 = np.sum(res.sm**2, axis=1)
    sigma = np.clip((norm2 - 0.1) / (0.2 - 0.1), 0, 1)
    below = norm2 <= 0.1
    assert np.allclose(res.stage[below], 2.0) and np.any((res.stage > 1) & (res.stage < 2))
    # s_m is stage-independent, so the logged stage is 2 - sigma(||s_m||^2) wherever a stage-1 weight applies
    assert np.allclose(res.stage[~below], 2 - sigma[~below])


def test_simulate_never_replaces_a_foreign_directory(tmp_path, capsys, monkeypatch):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    robot = str(ROBOTS / "single_link.toml")
    assert main(["simulate", robot, "--t-end", "0.5", "-o", str(mine), "--quiet"]) == 2
    assert (mine / "notes.txt").read_text() == "precious"
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", robot, "--t-end", "0.5", "-o", ".", "--quiet"]) == 2
    (tmp_path / "afile").write_text("x")
    assert main(["simulate", robot, "--t-end", "0.5", "-o", "afile", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("error: output:") == 3
    assert main(["simulate", robot, "--t-end", "0.5", "-o", "run", "--quiet", "--tolerance", "2"]) == 0
    assert main(["simulate", robot, "--t-end", "0.5", "-o", "run", "--quiet", "--tolerance", "2"]) == 0  # replaced


def test_bad_controller_table_is_rejected_at_generate(tmp_path, capsys):
    text = (ROBOTS / "single_link.toml").read_text().replace("eps = 0.1", 'eps = "a"')
    bad = tmp_path / "single_link.toml"
    bad.write_text(text)
    assert main(["generate", str(bad), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "single_link.toml: controller.eps" in err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("kwargs, words", [
    ({"substeps": 0}, "substeps"), ({"substeps": -3}, "substeps"), ({"Ts": 10.0, "t_end": 20.0}, "Ts"),
    ({"config": "cfg", "eps": 0.5}, "config")], ids=["zero-substeps", "negative-substeps", "coarse-Ts", "both"])
def test_bad_simulation_arguments(single, kwargs, words):
    from flexjoint_gen.runtime.config import controller_config

    if kwargs.get("config") == "cfg":
        kwargs = kwargs | {"config": controller_config(single)}
    with pytest.raises(ConfigError, match=words):
        simulate(single, 1.0, progress=False, **({"t_end": 1.0} | kwargs))


@pytest.mark.parametrize("name, cases", [("scara_rrpr", ("point_to_point", "sines")),
                                         ("gantry_pppr", ("point_to_point",))])
def test_prismatic_arms_stay_bounded_with_robot_scaled_defaults(name, cases):
    """R R P R and P P P R (q in m on the prismatic joints) with no [controller] table: no divergence."""
    from flexjoint_gen.runtime.cases import reference

    pkg = generated(name)
    assert "prismatic" in pkg.JOINT_TYPES
    for case in cases:
        res = simulate(pkg, reference(case, pkg.N_JOINTS, 6.0, target=0.2, amplitude=0.2), t_end=6.0,
                       progress=False)
        assert not res.metrics["diverged"] and res.metrics["final_error"] < 0.02, (case, res.metrics)


def test_first_bad_sample_is_found_past_the_quick_all_clear():
    """_first_bad's one-pass check (every |x| < the angle bound, logs finite, torques in bound) only clears a
    run; a sample that fails it is judged by the full rule: a fast velocity is no failure, each bound is."""
    from flexjoint_gen.runtime.simulate import _first_bad

    rng = np.random.default_rng(7)
    n, steps = 2, 50
    xs, logs = rng.normal(size=(steps, 4 * n)), rng.normal(size=(steps, 5 * n + 1))
    assert _first_bad(xs, logs) is None
    fast = xs.copy()
    fast[10, n] = 5e3  # a link velocity beyond the angle bound, within the velocity bound
    assert _first_bad(fast, logs) is None, "seed 7"
    for row, (array, column, value) in enumerate([(xs, 2 * n, 2e3), (xs, 3 * n, 2e5), (logs, 0, 2e7),
                                                   (logs, 3 * n, np.nan), (xs, 1, np.inf)], start=20):
        bad_xs, bad_logs = xs.copy(), logs.copy()
        (bad_xs if array is xs else bad_logs)[row, column] = value
        assert _first_bad(bad_xs, bad_logs) == row, f"seed 7: {value} at column {column}"


def test_sum_of_sines_derivatives_match_the_shifted_cosines():
    """d^k/dt^k a cos(w t + p) = a w^k cos(w t + p + k pi / 2), summed per joint over the waves (3 waves,
    4 joints, seeded), to 1e-12 relative."""
    from flexjoint_gen.runtime.references import sum_of_sines

    rng = np.random.default_rng(11)
    amplitudes, omegas, phases = rng.uniform(0.1, 1, (3, 4)), rng.uniform(0.5, 3, (3, 4)), rng.uniform(0, 6, (3, 4))
    offset, t = rng.normal(size=4), np.linspace(0.0, 5.0, 101)
    out = sum_of_sines(offset, amplitudes, omegas, phases)(t)
    for k in range(5):
        expected = (k == 0) * offset + sum(amplitudes[i] * omegas[i] ** k
                                           * np.cos(omegas[i] * t[:, None] + phases[i] + k * np.pi / 2)
                                           for i in range(3))
        assert np.allclose(out[k], expected, rtol=1e-12, atol=1e-12 * 3 ** k * 10), f"seed 11, derivative {k}"


def test_runs_in_two_threads_each_get_their_own_result(single):
    """Each thread has its own compiled-chunk buffer (engine._mapped): two runs with different gains at once, with
    a thread switch as often as the interpreter allows, give exactly their results run one after the other."""
    import sys
    import threading

    gains = [STABLE, {**STABLE, "kd1": 4.0, "kv1": 2.0}]
    kwargs = dict(controller="adaptive", t_end=5.0, progress=False)
    serial = [simulate(single, cosine(1), gains=g, **kwargs).q for g in gains]
    results: dict[int, np.ndarray] = {}
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=lambda k=k: results.__setitem__(
            k, simulate(single, cosine(1), gains=gains[k], **kwargs).q)) for k in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    for k in range(2):
        assert np.array_equal(results[k], serial[k]), f"run {k} (gains {gains[k]}) differs from its serial result"
