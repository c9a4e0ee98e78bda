"""Identification from messy synthetic logs of the generated plant, against the description's own values.

The logs (tests/support/identification.py): an optimised exciting trajectory (20 s, |q'| <= 2 rad/s,
|q''| <= 6 rad/s^2), the planar 2R's generated plant along it at 1 kHz, then 6 % duplicated rows,
5 % skipped ticks (gaps of 2-8 ms), +-0.15 ms time-stamp jitter (steps 0.7-8.3 ms), torque offsets
up to 0.4 N m (the same sensors in both logs), Gaussian torque noise 0.3 N m, encoder noise 1e-5 rad
and a 3 ms velocity delay.  Tolerances: every base parameter the fit calls well excited (relative
std < 1 %) within 2 % of the description, every parameter within 5 standard deviations, K within
1 %, the consistent fit's validation RMS within 10 % of least squares'; pseudo-inertias PSD by
numpy's eigvalsh (-1e-9 relative).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from support.identification import observation_of, write_messy_log

from flexjoint_gen.description.export import to_urdf
from flexjoint_gen.description.friction import friction_torque
from flexjoint_gen.identification import excite
from flexjoint_gen.identification.consistent import body_of, consistent_fit, pseudo_inertia
from flexjoint_gen.identification.identify import identify
from flexjoint_gen.identification.least_squares import fit as least_squares_fit
from flexjoint_gen.identification.log import LogError, read_log
from flexjoint_gen.identification.signals import prepare

ROBOT = "planar_2r"
FIT = excite.Excitation(duration=20.0, iterations=15, max_velocity=2.0, max_acceleration=6.0, seed=0)
VALIDATION = excite.Excitation(duration=20.0, iterations=15, max_velocity=2.0, max_acceleration=6.0, seed=1)
JOINTS = ("joint1", "joint2")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    offsets = write_messy_log(folder / "fit.csv", ROBOT, FIT, seed=11)
    write_messy_log(folder / "validation.csv", ROBOT, VALIDATION, seed=12, offsets=offsets)  # the same sensors
    return folder / "fit.csv", folder / "validation.csv", offsets


@pytest.fixture(scope="module")
def result(logs):
    fit_log, validation_log, _ = logs
    obs = observation_of(ROBOT)
    return identify(obs.model.robot, fit_log, validation_log, observation=obs)


def test_signal_processing_reports_what_it_dropped(logs, result):
    raw = read_log(logs[0], JOINTS)
    repeated = int(np.count_nonzero(np.diff(raw.t) == 0))
    report = result.signals.report
    assert report["duplicates_dropped"] == repeated and 0.04 < repeated / raw.n_samples < 0.08
    assert abs(report["grid_step"] - 1e-3) < 2e-5
    assert abs(report["velocity_lag_s"] - 3e-3) <= 1.1e-3, report  # the logged velocity's 3 ms delay
    assert report["largest_gap_s"] > 2e-3


def test_well_excited_base_parameters_within_2_percent(logs, result):
    obs, ls = result.observation, result.least_squares
    truth = obs.description_values()
    truth[-obs.n:] = logs[2]  # the logger's offsets
    well = np.flatnonzero(ls.relative_std < 0.01)
    assert {"ZZ1R", "MX1R", "MX2"} <= {obs.names[k] for k in well}
    error = np.abs(ls.values - truth) / np.maximum(np.abs(truth), 1e-12)
    base = set(range(len(obs.names) - obs.n))  # the offsets are the sensors', not base parameters: 5 std below
    bad = [f"{obs.names[k]}: {ls.values[k]:.5g} vs {truth[k]:.5g}" for k in well if k in base and error[k] > 0.02]
    assert not bad, bad
    # every parameter, well excited or not, within 5 of its standard deviations (noise 0.3 N m)
    z = np.abs(ls.values - truth) / ls.std
    assert np.all(z < 5), dict(zip(obs.names, np.round(z, 2)))
    assert 1 < ls.condition_number < 100


def test_stiffness_within_1_percent(result):
    k = np.array([100.0, 80.0])
    motor = result.motor
    assert np.all(np.abs(motor.stiffness / k - 1) < 0.01), motor.stiffness
    for value, std, truth in ((motor.motor_inertia, motor.motor_inertia_std, [0.05, 0.04]),
                              (motor.motor_damping, motor.motor_damping_std, [0.05, 0.05]),
                              (motor.motor_coulomb, motor.motor_coulomb_std, [0.0, 0.0])):
        assert np.all(np.abs(value - truth) < 5 * std), (value, std, truth)


def test_consistent_fit_is_physical_and_validates(result):
    fit = result.consistent
    for j, body in enumerate(fit.bodies):
        eig = np.linalg.eigvalsh(pseudo_inertia(body))
        assert eig.min() >= -1e-9 * eig.max(), f"body {j + 1}: pseudo-inertia eigenvalues {eig}"
    assert np.all(fit.viscous >= 0) and np.all(fit.coulomb >= 0)
    val = result.errors["validation"]
    assert val["consistent"]["rms"] <= 1.10 * val["least_squares"]["rms"], val
    assert val["consistent"]["rms"] < 0.15  # N m: noise 0.3 before the 11 Hz filter, 0.05 after


def test_identified_bodies_predict_like_pinocchio(result, seed):
    """W beta from the consistent fit = Pinocchio's rnea with the identified bodies + friction + offsets."""
    robot, fit = result.robot, result.consistent
    joints = tuple(dataclasses.replace(j, body=body_of(b)) for j, b in zip(robot.joints, fit.bodies))
    model = pin.buildModelFromXML(to_urdf(dataclasses.replace(robot, joints=joints)))
    model.gravity.linear = np.asarray(robot.gravity)
    data = model.createData()
    rng = np.random.default_rng(seed)
    q, dq, ddq = (rng.normal(size=(5, robot.n_joints)) for _ in range(3))
    predicted = result.observation.matrix(q, dq, ddq) @ fit.beta
    for k in range(5):
        expected = pin.rnea(model, data, q[k], dq[k], ddq[k]) + friction_torque(
            dq[k], fit.viscous, fit.coulomb, result.observation.velocity_scale, np.tanh) + fit.offsets
        assert np.allclose(predicted[k], expected, rtol=1e-8, atol=1e-8), (seed, predicted[k], expected)


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("text, expected", [
    ("t,q_1,tau_1\n0,0,0\n", ["q_joint2: missing", "tau_joint2: missing"]),
    ("t,q_1,q_2,tau_1,tau_2\n0,0,0,0,0\n0.002,0,0,0,0\n0.001,0,0,0,0\n", ["t: line 4: time goes backwards"]),
    ("t,q_1,q_2,tau_1,tau_2\n0,0,nan,0,0\n", ["q_2: line 2: not finite"]),
    ("t,q_1,q_2,tau_1,tau_2,q_joint9\n0,0,0,0,0,0\n", ["q_joint9: no joint 'joint9'"]),
    ("t,q_1,q_2,tau_1,tau_2\n0,0,x,0,0\n", ["q_2: line 2: not a number"]),
    ("q_1,q_2,tau_1,tau_2\n0,0,0,0\n", ["t: missing"]),
])
def test_bad_logs_are_refused_one_line_per_problem(tmp_path, text, expected):
    with pytest.raises(LogError) as info:
        read_log(_write(tmp_path / "bad.csv", text), JOINTS, need=("tau",))
    lines = info.value.problems
    assert all(line.startswith("bad.csv: ") for line in lines), lines
    for part in expected:
        assert any(part in line for line in lines), (part, lines)


def test_repeated_stamp_with_other_values_is_refused(tmp_path):
    rows = "\n".join(f"{k * 1e-3},{k},{k},0,0" for k in range(20))
    log = read_log(_write(tmp_path / "bad.csv", f"t,q_1,q_2,tau_1,tau_2\n{rows}\n0.019,5,5,0,0\n"), JOINTS)
    with pytest.raises(LogError, match="repeated with other values"):
        prepare(log)


@pytest.mark.slow
def test_consistent_panda_bodies_predict_like_pinocchio(seed):
    """7 bodies in 3D: a consistent fit to noisy torques at random states, checked by Pinocchio and eigvalsh."""
    obs = observation_of("panda")
    robot = obs.model.robot
    rng = np.random.default_rng(seed)
    q, dq, ddq = rng.uniform(-2, 2, (400, 7)), rng.normal(size=(400, 7)), rng.normal(size=(400, 7))
    w = obs.matrix(q, dq, ddq)
    truth = obs.description_values()
    truth[-14:-7] = 0.3  # Coulomb levels
    truth[-7:] = rng.uniform(-0.4, 0.4, 7)  # offsets
    tau = w @ truth + rng.normal(0, 0.3, (400, 7))
    fit = consistent_fit(obs, least_squares_fit(w, tau, obs.names))
    for j, body in enumerate(fit.bodies):
        eig = np.linalg.eigvalsh(pseudo_inertia(body))
        assert eig.min() >= -1e-9 * eig.max(), f"seed {seed}: body {j + 1}: pseudo-inertia eigenvalues {eig}"
    joints = tuple(dataclasses.replace(j, body=body_of(b)) for j, b in zip(robot.joints, fit.bodies))
    model = pin.buildModelFromXML(to_urdf(dataclasses.replace(robot, joints=joints)))
    model.gravity.linear = np.asarray(robot.gravity)
    data = model.createData()
    predicted = w @ fit.beta
    for k in range(0, 400, 80):
        expected = pin.rnea(model, data, q[k], dq[k], ddq[k]) + friction_torque(
            dq[k], fit.viscous, fit.coulomb, obs.velocity_scale, np.tanh) + fit.offsets
        assert np.allclose(predicted[k], expected, rtol=1e-8, atol=1e-7), (seed, predicted[k], expected)
    # the description's arm is consistent, so the consistent fit costs little over least squares
    assert fit.cost <= 1.10 * fit.least_squares_cost, (seed, fit.cost, fit.least_squares_cost)


def test_a_short_row_is_one_line_not_a_nan_per_column(tmp_path):
    """A row with a field missing: "line 3: 4 fields", and no "not finite" line for the columns it left empty."""
    text = "t,q_1,q_2,tau_1,tau_2\n0,0,0,0,0\n0.001,0,0,0\n"
    with pytest.raises(LogError) as info:
        read_log(_write(tmp_path / "bad.csv", text), JOINTS, need=("tau",))
    assert info.value.problems == ["bad.csv: line 3: 4 fields, the header has 5"], info.value.problems


def test_a_pause_in_the_log_is_one_line_not_a_memory_error(tmp_path):
    """2 s at 1 kHz, then one row 1e7 s later: the grid would need 1e10 samples (a MemoryError traceback before)."""
    stamps = [k * 1e-3 for k in range(2000)] + [1e7]
    rows = "\n".join(f"{t!r},{np.sin(t)},{np.cos(t)},0.1,0.2" for t in stamps)
    log = read_log(_write(tmp_path / "pause.csv", f"t,q_1,q_2,tau_1,tau_2\n{rows}\n"), JOINTS, need=("tau",))
    with pytest.raises(LogError, match=r"pause.csv: t: a uniform grid of 0.001 s would hold 10000000000 samples "
                                       r"for 2001 rows \(largest gap 1e\+07 s, after t = 1.999 s\): split the log"):
        prepare(log)
