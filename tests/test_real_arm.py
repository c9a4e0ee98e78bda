"""The real arm's loop: sensors and delay, payload, CSV references, joint ranges, verdicts and exit codes.

Each sensor stage against a hand computation on a short signal; the whole loop's wiring against a
re-integration of the generated plant with the torques delayed by hand; the payload's base
parameters against a description whose last body carries the same point mass (merged by the
description stage and derived from scratch); CSV references round-trip exactly at their samples.
Tolerances: 1e-12 for the hand computations, 1e-9 relative for the payload, 1e-9 rad for replays.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROBOTS, assert_close, generated, limited_single_link
from support.symbolic import cached_package

from flexjoint_gen.cli import main
from flexjoint_gen.description import load_robot
from flexjoint_gen.description.chain import merge_bodies
from flexjoint_gen.description.conditions import REALISTIC
from flexjoint_gen.description.model import Body
from flexjoint_gen.errors import ConfigError, DescriptionError
from flexjoint_gen.runtime import SimulationDiverged, simulate
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.payload import payload_parameters
from flexjoint_gen.runtime.sensors import SensorModel, delay_line, filtered_difference, noise_rows, quantize
from flexjoint_gen.runtime.step import Layout, runge_kutta
from flexjoint_gen.runtime.trajectory_file import read_reference
from flexjoint_gen.runtime.verdict import EXIT_CODES, verdict

# ---------------------------------------------------------------- sensor stages by hand


def test_quantizer_rounds_to_the_nearest_count():
    res = 2 * math.pi / 8  # 8 counts per revolution: 45 degrees
    p = np.array([0.1, 0.5, -0.5, 3.0, 1.0])
    expected = np.array([0.0, res, -res, 4 * res, res])  # 0.5 / 0.785 = 0.64 -> 1, 3.0 / 0.785 = 3.82 -> 4
    assert_close(quantize(p, [res, res, res, res, 0.0][:4] + [res], np.floor), expected, 1e-12, "quantize")
    assert_close(quantize(p, [0.0] * 5, np.floor), p, 0.0, "exact (0 counts)")
    mixed = quantize(np.array([0.1, 0.1]), [res, 0.0], np.floor)
    assert mixed[0] == 0.0 and mixed[1] == 0.1


def test_filtered_difference_by_hand():
    ts, alpha = 0.01, 0.5
    positions = [0.0, 0.01, 0.03, 0.03]
    v, out = 0.0, []
    for prev, p in zip(positions, positions[1:]):
        v = filtered_difference(np.array([p]), np.array([prev]), np.array([v]), alpha, ts)[0]
        out.append(v)
    # v1 = 0.5 * 0 + 0.5 * 1 = 0.5; v2 = 0.25 + 0.5 * 2 = 1.25; v3 = 0.625 + 0 = 0.625
    assert_close(out, [0.5, 1.25, 0.625], 1e-12, "filtered difference")


def test_delay_line_applies_each_torque_d_samples_late():
    model = SensorModel((0.0,) * 2, 0.0, 0.0, True, 2, 0.001)
    n, w = 1, np.zeros(4 + 2)
    applied = []
    for tau in (1.0, 2.0, 3.0, 4.0):
        out, buffer = delay_line(model, w, np.array([tau]), n)
        applied.append(float(out[0]))
        w = np.concatenate([w[:4], buffer])
    assert applied == [0.0, 0.0, 1.0, 2.0]


def test_noise_is_seeded_and_scaled():
    model = SensorModel.of(REALISTIC, ["revolute"] * 2, 0.001)
    a, b = noise_rows(model, 20000, 2, seed=3), noise_rows(model, 20000, 2, seed=3)
    assert np.array_equal(a, b) and a.shape == (20000, 4)
    assert abs(a.std() / REALISTIC["position_noise"] - 1) < 0.02
    assert not np.array_equal(a, noise_rows(model, 20000, 2, seed=4))


# ---------------------------------------------------------------- the loop's wiring


@pytest.mark.parametrize("engine", ["vm", "python"])
def test_delayed_loop_equals_the_plant_driven_by_the_shifted_torques(engine):
    """Exact sensors and one sample of delay: x_(k+1) = RK4(x_k, tau_(k-1)), tau_(-1) = 0."""
    pkg = generated("planar_2r")
    profile = {"delay": 1}
    res = simulate(pkg, reference("point_to_point", 2, 1.0), "pd_gravity", t_end=0.3, engine=engine,
                   conditions=profile, substeps=4, integrator="rk4", progress=False)
    fns = pkg.functions()
    truth = {"P": pkg.BASE_PARAMETER_VALUES, "K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    x = np.concatenate([res.q[0], res.dq[0], res.qm[0], res.dqm[0]])
    previous = np.zeros(2)
    for k in range(res.nsamples - 1):
        x = np.array(runge_kutta(fns["planar_2r_plant"], x, previous, truth, res.Ts / 4, 4, "rk4")).ravel()
        previous = res.tau[k]
        assert_close(x[:2], res.q[k + 1], 1e-9, f"q at sample {k + 1}")


def test_realistic_engines_agree_and_the_controller_sees_quantized_positions():
    pkg = generated("planar_2r")
    kwargs = dict(controller="pd_gravity", t_end=0.15, conditions={"encoder_counts": 4096, "position_noise": 1e-4,
                                                                   "velocity_cutoff": 20.0}, progress=False, seed=5)
    ref = reference("point_to_point", 2, 1.0)
    vm, py = simulate(pkg, ref, engine="vm", **kwargs), simulate(pkg, ref, engine="python", **kwargs)
    assert_close(vm.tau, py.tau, 1e-9, "tau vm vs python")
    ideal = simulate(pkg, ref, engine="vm", controller="pd_gravity", t_end=0.15, progress=False)
    assert np.max(np.abs(vm.tau - ideal.tau)) > 1e-3  # the sensors change what the controller does


# ---------------------------------------------------------------- payload


def test_payload_equals_a_description_carrying_the_mass(tmp_path):
    """planar_2r (MDH: the tip frame is joint 2's) with 1.5 kg at 0.4 m along x of link 2."""
    mass, point = 1.5, np.array([0.4, 0.0, 0.0])
    robot = load_robot(ROBOTS / "planar_2r.toml")
    body = robot.joints[1].body
    merged = merge_bodies([(np.eye(4), body), (np.eye(4), Body(mass, point, np.zeros((3, 3))))])
    text = (ROBOTS / "planar_2r.toml").read_text()
    i, c = (np.vectorize(float)(a).tolist() for a in (merged.inertia, merged.com))
    new = (f"mass = {float(merged.mass)!r}\ncom = {c!r}\n"
           f"inertia = {[i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]]!r}")
    old = ("mass = 1.5\ncom = [0.2, 0.0, 0.0]              # m, middle of link 2\n"
           "inertia = [2.0e-05, 0.02, 0.02, 0.0, 0.0, 0.0]  # 1.5*0.4^2/12")
    assert old in text
    path = tmp_path / "planar_2r.toml"
    path.write_text(text.replace(old, new))
    heavy = cached_package(path)
    pkg = generated("planar_2r")
    expected = np.asarray(heavy.BASE_PARAMETER_VALUES)
    assert_close(np.asarray(pkg.BASE_PARAMETER_VALUES) + payload_parameters(pkg, mass, point), expected, 1e-9,
                 "P + dP(payload) vs the description with the mass")


def test_payload_changes_only_the_true_plant():
    pkg = generated("planar_2r")
    ref = reference("regulation", 2, 2.0)
    for controller in ("adaptive", "pd_gravity"):  # start from / keep the description's model
        base = simulate(pkg, ref, controller, t_end=1.0, progress=False)
        heavy = simulate(pkg, ref, controller, t_end=1.0, progress=False, payload=2.0)
        assert np.max(np.abs(heavy.q - base.q)) > 1e-3
        assert np.array_equal(base.P_hat[0], heavy.P_hat[0]), controller
    known = simulate(pkg, ref, "known", t_end=0.1, progress=False, payload=2.0)  # the oracle knows the truth
    assert_close(known.P_hat[0], pkg.BASE_PARAMETER_VALUES + payload_parameters(pkg, 2.0), 1e-12, "known P")
    with pytest.raises(ConfigError, match="payload"):
        simulate(pkg, ref, "known", t_end=0.1, progress=False, payload=-1.0)


# ---------------------------------------------------------------- CSV references


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows))
    return path


def test_csv_reference_round_trips_at_its_samples(tmp_path):
    rng = np.random.default_rng(11)
    t = np.cumsum(rng.uniform(0.01, 0.03, 40))
    q = np.column_stack([np.sin(t), 0.3 * np.cos(2 * t)]) + 0.01 * rng.normal(size=(40, 2))
    path = _write(tmp_path / "ref.csv", ["t", "q_joint1", "q_2"],
                  [[float(a), float(b), float(c)] for a, b, c in zip(t, *q.T)])
    ref, warnings = read_reference(path, ["joint1", "joint2"])
    values = ref(t)
    assert_close(values[0], q, 1e-12, "q_d at the samples (seed=11)")
    assert values.shape == (5, 40, 2) and np.all(np.isfinite(values))
    after = ref(np.array([t[-1] + 1.0]))
    assert_close(after[0, 0], q[-1], 1e-12, "held after the last sample") and np.all(after[1:] == 0)


def test_csv_reference_drops_exact_duplicates_and_refuses_what_breaks_the_math(tmp_path):
    rows = [[0.01 * k, 0.1 * k] for k in range(8)]
    ref, warnings = read_reference(_write(tmp_path / "dup.csv", ["t", "q_1"], rows[:3] + rows[2:]), ["a"])
    assert ref.t.shape == (8,) and "1 exact duplicate rows dropped" in warnings[0]
    cases = {"back.csv": (["t", "q_1"], [rows[1], rows[0], *rows[2:]], "must increase"),
             "missing.csv": (["t", "q_x"], rows, "joint a: no column q_a"),
             "short.csv": (["t", "q_1"], rows[:4], "at least 6 samples")}
    for name, (header, body, rule) in cases.items():
        with pytest.raises(ConfigError, match=rule):
            read_reference(_write(tmp_path / name, header, body), ["a"])
    (tmp_path / "nan.csv").write_text("t,q_1\n0,0\n0.1,nan\n")
    with pytest.raises(ConfigError, match=r"row 3, column q_1: not a finite number"):
        read_reference(tmp_path / "nan.csv", ["a"])


# ---------------------------------------------------------------- ranges


def test_ranges_reach_model_json_and_the_cases_stay_inside():
    pkg = generated("panda")
    limits = pkg.MODEL["position_limits"]
    assert limits[3] == [-3.0718, -0.0698] and pkg.HOME[3] == pytest.approx(-2.356194)
    t = np.linspace(0, 10, 1001)
    for case in ("regulation", "tracking", "point_to_point", "sines"):
        qd = np.asarray(reference(case, 7, 10.0, home=pkg.HOME, limits=limits)(t)[0]) if case != "regulation" \
            else np.broadcast_to(reference(case, 7, 10.0, home=pkg.HOME, limits=limits), (1001, 7))
        low, high = np.array(limits).T
        assert np.all(qd >= low) and np.all(qd <= high), case


def test_dh_range_is_read_and_a_reference_outside_is_refused(tmp_path):
    text = (ROBOTS / "planar_2r.toml").read_text().replace("stiffness = 80.0", "stiffness = 80.0\nrange = [-0.5, 0.5]")
    path = tmp_path / "planar_2r.toml"
    path.write_text(text)
    assert load_robot(path).joints[1].limits == (-0.5, 0.5)
    pkg = cached_package(path)
    with pytest.raises(ConfigError, match=r"joint joint2: q_d = 1 at t = 0.000 s is outside its range"):
        simulate(pkg, 1.0, "pd_gravity", t_end=0.5, progress=False)
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("range = [-0.5, 0.5]", "range = [0.5, -0.5]"))
    with pytest.raises(DescriptionError, match=r"links\[1\].range: must be \[lower, upper\]"):
        load_robot(bad)


# ---------------------------------------------------------------- verdicts and exit codes


def test_verdict_order():
    ok = {"diverged": False, "position_limit_violated": False, "time_saturated_final": 0.0, "final_error": 1e-3}
    assert verdict(ok) == "tracked"
    assert verdict(ok | {"final_error": 0.1}) == "did not track"
    assert verdict(ok | {"final_error": 0.1, "time_saturated_final": 0.5}) == "saturated"
    assert verdict(ok | {"time_saturated_final": 0.5, "position_limit_violated": True}) == "left a joint range"
    assert verdict(ok | {"position_limit_violated": True, "diverged": True}) == "diverged"
    assert [EXIT_CODES[v] for v in ("tracked", "did not track", "saturated", "left a joint range", "diverged")] \
        == [0, 4, 4, 4, 3]


def test_simulate_exit_codes(tmp_path, capsys):
    single = str(ROBOTS / "single_link.toml")
    assert main(["simulate", single, "--case", "tracking", "-o", str(tmp_path / "a"), "--quiet"]) == 0
    assert "tracked: final error 7.61e-03" in capsys.readouterr().err  # ld7 (integrator-sensitive)
    assert main(["simulate", single, "--case", "tracking", "--tolerance", "1e-3", "-o", str(tmp_path / "b"),
                 "--quiet"]) == 4
    assert "did not track" in capsys.readouterr().err
    limited = str(limited_single_link(tmp_path))
    assert main(["simulate", limited, "--t-end", "6", "-o", str(tmp_path / "c"), "--quiet"]) == 4
    assert "saturated" in capsys.readouterr().err
    planar = str(ROBOTS / "planar_2r.toml")  # a 10 ms delay at the paper's Ts: PD's damping turns unstable
    assert main(["simulate", planar, "--controller", "pd_gravity", "--conditions", "realistic", "--t-end", "3",
                 "-o", str(tmp_path / "d"), "--quiet"]) == 3
    assert "diverged" in capsys.readouterr().err
    assert main(["simulate", planar, "--conditions", "nowhere", "-o", str(tmp_path / "e"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "conditions: must be one of ideal, realistic" in err[0]
    assert not (tmp_path / "e").exists()


def test_divergence_keeps_the_partial_result():
    with pytest.raises(SimulationDiverged) as exc:
        simulate(generated("planar_2r"), reference("point_to_point", 2, 3.0), "pd_gravity", t_end=3.0,
                 conditions="realistic", progress=False)
    assert exc.value.result.diverged and exc.value.result.nsamples > 0


def test_layout_of_default_controller_is_the_description_default():
    pkg = generated("single_link")
    assert pkg.MODEL["controller"]["table"]["default"] == "adaptive"
    res = simulate(pkg, 1.0, t_end=0.2, progress=False)
    assert res.controller == "adaptive" and Layout.of(pkg, "adaptive").n == 1


def test_one_joint_with_every_sensor_stage_and_delay():
    """n = 1: the delay line's buffer of one torque (an empty slice in CasADi) builds and runs on both engines."""
    pkg = generated("single_link")
    vm, py = (simulate(pkg, 1.0, "adaptive", t_end=0.2, conditions="realistic", engine=e, progress=False, seed=2)
              for e in ("vm", "python"))
    assert_close(vm.tau, py.tau, 1e-9, "single link realistic, vm vs python")
