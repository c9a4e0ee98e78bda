"""The plant (eqs 1-2) by the Articulated-Body Algorithm against Pinocchio's ABA and against Y P.

The generated `<robot>_plant(x, tau, P, K, Dm, Bm)` (symbolic/articulated.py through laws/rigid.py)
against pin.aba on the same chain (export.to_urdf, and the bundled panda.urdf with the fingers
locked) and against the regressor form q'' = D^-1 (-Y(q, q', q', 0) P - K (q - q_m)), the plant
before the ABA, at the description's P and at perturbed P (sweeps perturb the plant).
Tolerance 1e-9 relative to max(1, |reference|), 20 seeded states per seed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import BUNDLED, ROBOTS, assert_close, generated, link_friction

from flexjoint_gen.description import load_robot
from flexjoint_gen.description.export import to_urdf

RTOL = 1e-9
N_STATES = 20


@pytest.fixture(scope="module", params=BUNDLED)
def case(request):
    return load_robot(ROBOTS / f"{request.param}.toml"), generated(request.param)


def _states(rng, n):
    q = rng.uniform(-np.pi, np.pi, n)
    x = np.concatenate([q, 2 * rng.normal(size=n), q + 0.01 * rng.normal(size=n), 2 * rng.normal(size=n)])
    return x, 20 * rng.normal(size=n)


def _plant(pkg, x, tau, p):
    f = pkg.functions()[f"{pkg.NAME}_plant"]
    return np.array(f(x=x, tau=tau, P=p, K=pkg.STIFFNESS, Dm=pkg.MOTOR_INERTIA, Bm=pkg.MOTOR_DAMPING)["dx"]).ravel()


def _regressor_ddq(pkg, x, p):
    """The link side the way the package computed it before the ABA: D from Y P, solved."""
    n, f = pkg.N_JOINTS, pkg.functions()
    q, dq, qm = x[:n], x[n:2 * n], x[2 * n:3 * n]
    d = np.array(f[f"{pkg.NAME}_inertia"](q=q, P=p)["D"])
    h = np.array(f[f"{pkg.NAME}_regressor"](q=q, dq=dq, dq_ref=dq, ddq_ref=np.zeros(n))["Y"]) @ p
    return np.linalg.solve(d, -h - pkg.STIFFNESS * (q - qm))


def _pinocchio_dx(model, robot, x, tau):
    n = robot.n_joints
    q, dq, qm, dqm = np.split(x, 4)
    k, dm, bm = (robot.flexibility(key) for key in ("stiffness", "motor_inertia", "motor_damping"))
    ddq = pin.aba(model, model.createData(), q, dq, -link_friction(robot, dq) - k * (q - qm))
    return np.concatenate([dq, ddq, dqm, (tau - bm * dqm + k * (q - qm)) / dm])[:4 * n]


def test_plant_matches_pinocchio_aba(case, seed):
    robot, pkg = case
    model = pin.buildModelFromXML(to_urdf(robot))
    model.gravity.linear = np.asarray(robot.gravity)
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        x, tau = _states(rng, robot.n_joints)
        assert_close(_plant(pkg, x, tau, pkg.BASE_PARAMETER_VALUES), _pinocchio_dx(model, robot, x, tau), RTOL,
                     f"{robot.name} plant vs pin.aba", seed)


def test_plant_matches_regressor_form(case, seed):
    """At the description's P and at P perturbed by +-10 % (the lift P -> P_raw is exact)."""
    robot, pkg = case
    n = robot.n_joints
    rng = np.random.default_rng(seed)
    for k in range(N_STATES):
        x, tau = _states(rng, n)
        p = pkg.BASE_PARAMETER_VALUES * (1.0 if k % 2 == 0 else rng.uniform(0.9, 1.1, len(pkg.BASE_PARAMETER_VALUES)))
        dx = _plant(pkg, x, tau, p)
        assert_close(dx[n:2 * n], _regressor_ddq(pkg, x, p), RTOL, f"{robot.name} ABA q'' vs D^-1 (-Y P - K e)", seed)


def test_panda_plant_matches_pinocchio_on_the_bundled_urdf(seed):
    robot, pkg = load_robot(ROBOTS / "panda.toml"), generated("panda")
    full = pin.buildModelFromUrdf(str(ROBOTS / "panda.urdf"))
    locked = [full.getJointId(name) for name in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    model.gravity.linear = np.asarray(robot.gravity)
    model.armature[:] = 0.0
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        x, tau = _states(rng, 7)
        assert_close(_plant(pkg, x, tau, pkg.BASE_PARAMETER_VALUES), _pinocchio_dx(model, robot, x, tau), RTOL,
                     "panda plant vs pin.aba (panda.urdf)", seed)


def test_plant_cost_grows_like_n():
    """The ABA plant: a few hundred instructions per joint, not the n^3 of forming and solving D."""
    for name in ("single_link", "planar_2r", "panda"):
        pkg = generated(name)
        count = pkg.MODEL["functions"][f"{name}_plant"]["n_instructions"]
        assert count <= 320 * pkg.N_JOINTS, (name, count)
