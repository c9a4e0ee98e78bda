"""The controller registry: a controller registered from a module outside flexjoint_gen reaches every user.

A toy motor PD without gravity compensation (tau = kp (q_d - q_m) + kd (q_d' - q_m'), its gains
the rules of `[controller.toy_pd]`) lives in a temporary module; registering it touches no file of
the repository, and `generate`, `simulate`, the generated `Controller`, the C struct and a sweep
must all accept it.  The torque is checked against the closed form above, computed here.
"""

from __future__ import annotations

import importlib
import shutil
import sys
import textwrap

import numpy as np
import pytest
from conftest import ROBOTS

from flexjoint_gen import controllers
from flexjoint_gen.codegen.writer import write_package
from flexjoint_gen.errors import ConfigError
from flexjoint_gen.pipeline import generate
from flexjoint_gen.runtime import load_package, simulate

TOY = "toy_pd"
KP, KD = 40.0, 3.0
TOY_MODULE = f'''
"""A toy controller registered from outside flexjoint_gen (tests/test_registry.py)."""
from flexjoint_gen.controllers import ControllerSpec, register


def state_fields(n, r):
    return (("P_hat", r), ("K_hat", n))


def setting_fields(n, r):
    return (("Dm", n), ("Bm", n), ("Ts", 1), ("torque_limit", n), ("toy_kp", 1), ("toy_kd", 1))


def toy_step(ctx, spec):
    import casadi as ca
    from flexjoint_gen.laws.sample import Sample, saturate

    s = Sample(ctx, spec.state_fields(ctx.n, ctx.r), spec.setting_fields(ctx.n, ctx.r))
    n, y, th = ctx.n, s.inputs["y"], s.theta
    q, dq, qm, dqm = y[:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:]
    qd, dqd = s.ref["qd"], s.ref["dqd"]
    tau = th["toy_kp"] * (qd - qm) + th["toy_kd"] * (dqd - dqm)
    return ctx.fn(spec.name + "_step", s.inputs, {{"tau": saturate(tau, th["torque_limit"]), "z_next": s.inputs["z"],
                                          "stage": ca.SX(0), "qmd": qd, "s": (dqd - dq) + (qd - q),
                                          "sm": (dqd - dqm) + (qd - qm)}})


SPEC = register(ControllerSpec(
    name="{TOY}", law=__name__ + ":toy_step", state_fields=state_fields, setting_fields=setting_fields,
    adapts=False, rules={{"kp": ({KP}, False, "motor stiffness"), "kd": ({KD}, False, "motor damping")}},
    prefix="toy", summary="a toy motor PD (tests)"))
'''


@pytest.fixture
def toy(tmp_path, monkeypatch):
    """The toy module on sys.path and in FLEXJOINT_GEN_CONTROLLERS (subprocesses import it), registered."""
    (tmp_path / "toy_controller.py").write_text(textwrap.dedent(TOY_MODULE))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    monkeypatch.setenv(controllers.PLUGINS, "toy_controller")
    module = importlib.import_module("toy_controller")
    yield module
    controllers.unregister(TOY)
    sys.modules.pop("toy_controller", None)


@pytest.fixture
def robot(tmp_path):
    path = tmp_path / "single_link.toml"
    shutil.copy(ROBOTS / "single_link.toml", path)
    return path


def test_a_registered_controller_is_generated_simulated_and_run(toy, robot, tmp_path):
    assert TOY in controllers.names()
    package = generate(robot, c_export=True)
    assert f"single_link_{TOY}_step" in package.files["functions.py"]
    pkg = load_package(write_package(package.files, tmp_path / "out" / "single_link", package.robot.source))
    step = pkg.MODEL["controller"]["step"]
    assert TOY in step["controllers"] and step["prefixes"][TOY] == "toy"
    assert pkg.MODEL["controller"]["table"][TOY] == {"kp": KP, "kd": KD}

    # simulate: at rest, 0.5 rad away: the first torque is kp * 0.5 (closed form), and it runs to the end
    res = simulate(pkg, np.array([0.5]), TOY, t_end=1.0, engine="vm", progress=False)
    assert res.tau[0, 0] == pytest.approx(KP * 0.5, rel=1e-12)
    assert res.switching == "none" and not res.diverged
    # the true plant in z (adapts=False): P_hat stays the description's
    np.testing.assert_allclose(res.P_hat[-1], pkg.BASE_PARAMETER_VALUES, rtol=0, atol=0)

    # the generated Controller: its rules by their own names, checked like every other setting
    rng = np.random.default_rng(7)
    q, dq, qm, dqm = rng.normal(size=(4, 1))
    ref = rng.normal(size=(5, 1))
    ctl = pkg.Controller(TOY, kp=10.0)
    tau = ctl.step(q, dq, qm, dqm, ref)
    expected = 10.0 * (ref[0] - qm) + KD * (ref[1] - dqm)
    np.testing.assert_allclose(tau, expected, rtol=1e-12, err_msg="seed 7")
    assert ctl.stage == 0.0
    with pytest.raises(ValueError, match="toy_kd must be > 0"):
        pkg.Controller(TOY, kd=-1.0)

    # the C struct: its kind, its layout and its step
    header = package.files["c/single_link_controller.h"]
    source = package.files["c/single_link_controller.c"]
    assert f"SINGLE_LINK_{TOY.upper()} = {step['controllers'].index(TOY)}" in header
    assert f"#define SINGLE_LINK_{TOY.upper()}_THETA_TOY_KP" in header
    assert f"fn = single_link_{TOY}_step" in source

    # the description's [controller.toy_pd] table is validated with the rules
    bad = robot.read_text() + f"\n[controller.{TOY}]\nkp = -1.0\n"
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(ConfigError, match=f"controller.{TOY}.kp: must be a finite number > 0"):
        generate(tmp_path / "bad.toml")


def test_unknown_controllers_list_the_registered_ones(toy):
    with pytest.raises(ConfigError, match=f"must be one of adaptive, .*backstepping, {TOY}, got 'nope'"):
        controllers.spec("nope")
    assert controllers.default_controller({}) == "adaptive"
    assert controllers.default_controller({"default": TOY}) == TOY
    with pytest.raises(ConfigError, match="controller.default: must be one of"):
        controllers.default_controller({"default": "nope"})


def test_the_registry_is_the_cli_choice(toy, robot, tmp_path, capsys):
    """`simulate --controller toy_pd` through the command line (the parser's choices are the registry's)."""
    from flexjoint_gen.cli import main

    code = main(["simulate", str(robot), "--controller", TOY, "--t-end", "0.2", "--engine", "vm",
                 "-o", str(tmp_path / "sim")])
    assert code == 4, capsys.readouterr().err  # it ran (0.2 s of a toy PD does not track: verdict exit 4)
    assert (tmp_path / "sim" / "metrics.json").is_file()
    capsys.readouterr()
    assert main(["list", "--controllers"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| `")]
    assert [row.split("`")[1] for row in rows] == list(controllers.names())
    assert f"| `{TOY}` | no: true values | none | none | `[controller.{TOY}]` | a toy motor PD (tests) |" in rows


@pytest.mark.slow
def test_a_sweep_runs_a_registered_controller(toy, robot, tmp_path):
    """A sweep on a 1-worker LocalCluster: the worker process registers the toy from FLEXJOINT_GEN_CONTROLLERS."""
    from flexjoint_gen import study

    spec = {"samples": 2, "seed": 3, "t_end": 0.5, "batch": 2,
            "axes": {"controller": [TOY, "pd_gravity"], "reference": "regulation"}}
    result = study.sweep(robot, spec, tmp_path / "sweep", workers=1, quiet=True, figures=False)
    table = result.table
    assert set(table.column("controller").to_pylist()) == {TOY, "pd_gravity"}
    assert not any(table.column("diverged").to_pylist())
