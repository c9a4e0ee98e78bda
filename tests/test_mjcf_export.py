"""MJCF export (codegen/mjcf_model.py) and the MuJoCo engine (runtime/mujoco_engine.py).

MuJoCo's forward dynamics of the exported arm (mj_forward's qacc of link joints and rotors;
the Panda, the planar 2R, the PUMA 560 and the two arms with prismatic joints, whose rotors are
sliders) equal the generated plant Function at 20 seeded states (torques inside the limits, which the
actuators clamp) to 1e-9 relative; a 1 s open-loop run under held seeded torques with MuJoCo's
RK4 equals the package plant's RK4 at the same step to 1e-9 rad; and the package's pd_gravity
controller driving MuJoCo (engine="mujoco") reproduces the built-in engine to 1e-9 rad over 3 s.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import GENERATED, generated
from support.imports import without_module

from flexjoint_gen.cli import main
from flexjoint_gen.errors import ConfigError
from flexjoint_gen.runtime.cases import reference
from flexjoint_gen.runtime.mujoco_engine import MujocoArm, exported_parameters
from flexjoint_gen.runtime.simulate import simulate
from flexjoint_gen.runtime.step import runge_kutta

RTOL = 1e-9
SEED = 20240620


def _truth(pkg) -> dict:
    """The plant the export is: the package's, without Coulomb friction (MuJoCo's frictionloss is another
    model, so the exported file carries none; docs/mujoco.md)."""
    return {"P": exported_parameters(pkg), "K": np.asarray(pkg.STIFFNESS),
            "Dm": np.asarray(pkg.MOTOR_INERTIA), "Bm": np.asarray(pkg.MOTOR_DAMPING)}


def _torques(pkg, rng, scale=3.0):
    limit = np.array([np.inf if v is None else v for v in pkg.TORQUE_LIMIT], dtype=float)
    return np.minimum(scale, 0.9 * limit) * rng.uniform(-1, 1, pkg.N_JOINTS)


@pytest.mark.parametrize("name", ["planar_2r", "panda", "scara_rrpr", "gantry_pppr", "puma560"])
def test_exported_model_is_the_plant(name):
    pkg = generated(name)
    n, truth = pkg.N_JOINTS, _truth(pkg)
    plant = pkg.functions()[f"{name}_plant"]
    arm = MujocoArm(pkg, 1e-3)
    rng = np.random.default_rng(SEED)
    worst = 0.0
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n)
        x = np.concatenate([q, rng.normal(size=n), q + 0.1 * rng.normal(size=n), rng.normal(size=n)])
        tau = _torques(pkg, rng)
        dx = np.array(plant(x=x, tau=tau, **truth)["dx"]).ravel()
        arm.set_state(x)
        arm.data.ctrl[arm.actuators] = tau
        mujoco.mj_forward(arm.model, arm.data)
        ours = np.concatenate([dx[n:2 * n], dx[3 * n:]])
        ref = arm.data.qacc[arm.qvel]
        worst = max(worst, float(np.max(np.abs(ours - ref))) / max(1.0, float(np.max(np.abs(ref)))))
    assert worst <= RTOL, f"{name}: forward dynamics differ by {worst:.3e} (seed={SEED})"


@pytest.mark.parametrize("name", ["planar_2r", "panda"])
def test_open_loop_rk4_run_matches(name):
    pkg = generated(name)
    n, truth = pkg.N_JOINTS, _truth(pkg)
    plant = pkg.functions()[f"{name}_plant"]
    h, per_sample, samples = 2.5e-4, 4, 250  # 1 s, torques held 1 ms
    arm = MujocoArm(pkg, h)
    rng = np.random.default_rng(SEED)
    x = np.concatenate([0.3 * rng.normal(size=n), np.zeros(n), 0.3 * rng.normal(size=n), np.zeros(n)])
    x[2 * n:3 * n] = x[:n] + 0.01 * rng.normal(size=n)
    arm.set_state(x)
    worst = 0.0
    for _ in range(samples):
        tau = _torques(pkg, rng, 5.0)
        x = np.array(runge_kutta(plant, x, tau, truth, h, per_sample, "rk4")).ravel()
        mine = arm.advance(tau, per_sample)
        angles = np.concatenate([x[:n] - mine[:n], x[2 * n:3 * n] - mine[2 * n:3 * n]])
        worst = max(worst, float(np.max(np.abs(angles))))
    assert worst <= RTOL, f"{name}: open-loop angles differ by {worst:.3e} rad (seed={SEED})"


@pytest.mark.parametrize("name", ["planar_2r", pytest.param("panda", marks=pytest.mark.slow)])
def test_controller_driving_mujoco_reproduces_the_built_in_engine(name):
    pkg = generated(name)
    ref = reference("point_to_point", pkg.N_JOINTS, 3.0, home=pkg.HOME, limits=pkg.POSITION_LIMITS)
    frictionless = {"friction_scale": 0.0}  # the exported model has no Coulomb friction (the Panda's)
    built_in = simulate(pkg, ref, "pd_gravity", t_end=3.0, engine="compiled", progress=False, conditions=frictionless,
                        integrator="rk4")  # MuJoCo's own integrator, so the substeps agree too
    mj = simulate(pkg, ref, "pd_gravity", t_end=3.0, engine="mujoco", progress=False, conditions=frictionless)
    for field in ("q", "qm"):
        err = float(np.max(np.abs(getattr(mj, field) - getattr(built_in, field))))
        assert err <= RTOL, f"{name}: {field} differs by {err:.3e} rad over 3 s"
    numbers = {k: v for k, v in built_in.metrics.items() if isinstance(v, float)}
    assert numbers and all(np.isclose(mj.metrics[k], v, rtol=1e-6, atol=1e-9) for k, v in numbers.items())


def test_names_of_the_exported_model():
    pkg = generated("panda")
    arm = MujocoArm(pkg, 1e-3)
    m = arm.model
    names = list(pkg.JOINT_NAMES)
    joints = {m.joint(i).name for i in range(m.njnt)}
    assert joints == set(names) | {f"{j}_motor" for j in names}
    assert {m.tendon(i).name for i in range(m.ntendon)} == {f"{j}_spring" for j in names}
    assert [m.actuator(i).name for i in range(m.nu)] == [f"{j}_motor" for j in names]
    assert np.allclose(m.tendon_stiffness, pkg.STIFFNESS) and np.all(m.dof_armature == 0)


def test_export_and_simulate_from_the_cli(tmp_path, capsys):
    out = tmp_path / "arm.xml"
    assert main(["export-mjcf", "robots/planar_2r.toml", "-o", str(out), "--quiet"]) == 0
    assert out.read_text() == (GENERATED / "planar_2r" / "planar_2r.xml").read_text()
    mujoco.MjModel.from_xml_path(str(out))
    assert main(["simulate", "robots/planar_2r.toml", "--engine", "mujoco", "--controller", "pd_gravity",
                 "--case", "point_to_point", "--t-end", "1", "--tolerance", "1", "-o", str(tmp_path / "sim"),
                 "--quiet"]) == 0
    assert (tmp_path / "sim" / "metrics.json").is_file()


def test_mujoco_engine_refuses_a_changed_P():
    pkg = generated("planar_2r")
    with pytest.raises(ConfigError, match="cannot change the true P"):
        simulate(pkg, np.zeros(2), "pd_gravity", t_end=0.1, engine="mujoco",
                 plant={"P": 1.1 * np.asarray(pkg.BASE_PARAMETER_VALUES)}, progress=False)


def test_a_robot_described_by_mjcf_exports_with_its_own_geometry(tmp_path):
    """gymnasium's reacher: its capsules (fromto in the file) come back on the exported links."""
    from support.mjcf_corpus import MODELS, write_toml

    from flexjoint_gen.pipeline import cached_package_dir
    from flexjoint_gen.runtime.package import load_package

    reacher = next(m for m in MODELS if m.id == "gym_reacher")
    pkg = load_package(cached_package_dir(write_toml(reacher, tmp_path)))
    arm = MujocoArm(pkg, 1e-3)
    source = mujoco.MjModel.from_xml_path(str(reacher.path))
    capsules = sorted(tuple(source.geom_size[g]) for g in range(source.ngeom)
                      if source.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
                      and source.body(source.geom_bodyid[g]).name in ("body0", "body1"))
    exported = sorted(tuple(arm.model.geom_size[g]) for g in range(arm.model.ngeom))
    assert len(capsules) == 2 and capsules == [e for e in exported if e in capsules]
    assert all(arm.model.geom_contype == 0)
    n, truth, rng = pkg.N_JOINTS, _truth(pkg), np.random.default_rng(SEED)
    x = np.concatenate([rng.uniform(-3, 3, n), rng.normal(size=n), rng.uniform(-3, 3, n), rng.normal(size=n)])
    tau = rng.uniform(-1, 1, n)
    dx = np.array(pkg.functions()[f"{pkg.NAME}_plant"](x=x, tau=tau, **truth)["dx"]).ravel()
    arm.set_state(x)
    arm.data.ctrl[arm.actuators] = tau
    mujoco.mj_forward(arm.model, arm.data)
    ref = arm.data.qacc[arm.qvel]
    err = float(np.max(np.abs(np.concatenate([dx[n:2 * n], dx[3 * n:]]) - ref))) / max(1.0, float(np.max(np.abs(ref))))
    assert err <= RTOL, f"reacher export: {err:.3e} (seed={SEED})"


def test_without_mujoco_the_engine_says_how_to_install(monkeypatch):
    without_module(monkeypatch, "mujoco")
    pkg = generated("planar_2r")
    with pytest.raises(ConfigError, match=r"engine mujoco needs MuJoCo: pip install 'flexjoint_gen\[mujoco\]'"):
        simulate(pkg, np.zeros(2), "pd_gravity", t_end=0.1, engine="mujoco", progress=False)
    assert simulate(pkg, np.zeros(2), "pd_gravity", t_end=0.1, engine="vm", progress=False).q.shape[1] == 2
