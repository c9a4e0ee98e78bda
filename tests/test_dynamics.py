"""Symbolic dynamics and regressor against Pinocchio (RNEA, CRBA, regressor) and closed forms.

Tolerance: 1e-9 relative to max(1, |reference|) unless stated.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import BUNDLED, ROBOTS, assert_close, generated, link_friction
from support.symbolic import derive_regressor

from flexjoint_gen.description import load_robot
from flexjoint_gen.description.export import to_urdf
from flexjoint_gen.symbolic.base_parameters import random_states

RTOL = 1e-9
N_STATES = 20


def pinocchio_model(robot):
    model = pin.buildModelFromXML(to_urdf(robot))
    model.gravity.linear = np.asarray(robot.gravity)
    return model, model.createData()


@pytest.fixture(scope="module", params=BUNDLED)
def case(request):
    robot = load_robot(ROBOTS / f"{request.param}.toml")
    return robot, generated(request.param)


def test_generated_dynamics_match_pinocchio(case, seed):
    robot, pkg = case
    f = pkg.functions()
    name, n = robot.name, robot.n_joints
    model, data = pinocchio_model(robot)
    p = pkg.BASE_PARAMETER_VALUES
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q, v, a = rng.uniform(-math.pi, math.pi, n), rng.normal(size=n), rng.normal(size=n)
        d = np.array(f[f"{name}_inertia"](q=q, P=p)["D"])
        assert_close(d, pin.crba(model, data, q), RTOL, "D vs crba", seed)
        g = np.array(f[f"{name}_gravity"](q=q, P=p)["G"]).ravel()
        assert_close(g, pin.computeGeneralizedGravity(model, data, q), RTOL, "G vs gravity", seed)
        c = np.array(f[f"{name}_coriolis"](q=q, dq=v, P=p)["C"]).reshape(n, n)
        assert_close(c, pin.computeCoriolisMatrix(model, data, q, v), RTOL, "C vs Christoffel C", seed)
        cv = c @ v
        nle = pin.nonLinearEffects(model, data, q, v)
        assert_close(cv, nle - g, RTOL, "C q' vs nle - G", seed)
        h = np.array(f[f"{name}_bias"](q=q, dq=v, P=p)["h"]).ravel()
        assert_close(h, nle, RTOL, "h = C q' + G vs nonLinearEffects", seed)
        y = np.array(f[f"{name}_regressor"](q=q, dq=v, dq_ref=v, ddq_ref=a)["Y"])
        assert_close(y @ p, pin.rnea(model, data, q, v, a) + link_friction(robot, v), RTOL,
                     "Y P vs rnea + F_l q' + F_c tanh(q' / v_s)", seed)


def test_sympy_regressor_matches_pinocchio_regressor(case, seed):
    """Raw and base regressors from SymPy, and Pinocchio's own joint-torque regressor."""
    robot, _ = case
    model_s = derive_regressor(robot)
    model, data = pinocchio_model(robot)
    n = robot.n_joints
    rng = np.random.default_rng(seed)
    q, v, vr, a = random_states(n, N_STATES, rng)
    raw = model_s.numeric(model_s.raw_columns)(q, v, v, a)
    base = model_s.numeric(model_s.base_columns())(q, v, v, a)
    for k in range(N_STATES):
        tau = pin.rnea(model, data, q[k], v[k], a[k]) + link_friction(robot, v[k])
        assert_close(raw[k] @ model_s.raw_values, tau, RTOL, "Y_raw P_raw vs rnea", seed)
        assert_close(base[k] @ model_s.base.values, raw[k] @ model_s.raw_values, RTOL, "Y_base P_base", seed)
        y_pin = pin.computeJointTorqueRegressor(model, data, q[k], v[k], a[k])
        pi_pin = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        assert_close(y_pin @ pi_pin, tau - link_friction(robot, v[k]), RTOL, "pinocchio regressor sanity", seed)


def test_base_parameter_count_is_regressor_rank(case):
    """Count = numerical rank of our stacked raw regressor = rank of Pinocchio's (+ one viscous friction per
    joint, + one Coulomb friction per joint where the description gives Coulomb friction)."""
    robot, _ = case
    model_s = derive_regressor(robot)
    model, data = pinocchio_model(robot)
    n = robot.n_joints
    rng = np.random.default_rng(7)
    q, v, vr, a = random_states(n, 60, rng)
    stacked = model_s.numeric(model_s.raw_columns)(q, v, v, a).reshape(-1, len(model_s.raw_names))
    r = len(model_s.base.names)
    assert np.linalg.matrix_rank(stacked, tol=1e-8 * np.linalg.norm(stacked, 2)) == r
    y_pin = np.vstack([pin.computeJointTorqueRegressor(model, data, q[k], v[k], a[k]) for k in range(60)])
    pin_rank = np.linalg.matrix_rank(y_pin, tol=1e-8 * np.linalg.norm(y_pin, 2))
    assert pin_rank + n * (2 if robot.has_coulomb else 1) - _symmetry_zeros_with_rank(robot) == r


def _symmetry_zeros_with_rank(robot) -> int:
    """Declared zero parameters remove identifiable columns (the single link's MY1)."""
    return len(robot.zero_parameters)


def test_inertia_spd_and_p2_skew(case, seed):
    """D symmetric positive definite; x^T (D' - 2C) x = 0 with D' = dD/dq q' by CasADi AD."""
    import casadi as ca

    robot, pkg = case
    f = pkg.functions()
    n = robot.n_joints
    q_sym, dq_sym = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    p = pkg.BASE_PARAMETER_VALUES
    d_sym = f[f"{robot.name}_inertia"](q=q_sym, P=p)["D"]
    d_dot = ca.Function("d_dot", [q_sym, dq_sym], [ca.jtimes(d_sym, q_sym, dq_sym)])
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q, v, x = rng.uniform(-math.pi, math.pi, n), rng.normal(size=n), rng.normal(size=n)
        d = np.array(f[f"{robot.name}_inertia"](q=q, P=p)["D"])
        assert_close(d, d.T, 1e-14, "D symmetric", seed)
        assert np.linalg.eigvalsh(d).min() > 0, f"D not positive definite (seed={seed})"
        n_mat = np.array(d_dot(q, v)) - 2 * np.array(f[f"{robot.name}_coriolis"](q=q, dq=v, P=p)["C"])
        assert_close(n_mat + n_mat.T, np.zeros((n, n)), RTOL, "D' - 2C skew", seed)
        assert abs(x @ n_mat @ x) <= RTOL * max(1.0, np.abs(n_mat).max()) * (x @ x)


def test_single_link_closed_form(seed):
    """J_l q'' + C_l q' + h sin q (eq 57) with J_l = 0.2, C_l = 0.5, h = m g L / 2 = 6.125."""
    pkg = generated("single_link")
    f = pkg.functions()
    assert pkg.BASE_PARAMETER_NAMES == ("ZZ1", "MX1", "FV1")
    assert_close(pkg.BASE_PARAMETER_VALUES, [0.2, 0.625, 0.5], 1e-15, "base values")
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q, v, a = rng.normal(size=3)
        y = np.array(f["single_link_regressor"](q=q, dq=v, dq_ref=v, ddq_ref=a)["Y"])
        assert_close(y, [[a, 9.8 * math.sin(q), v]], 1e-14, "Y", seed)
        g = float(f["single_link_gravity"](q=q, P=pkg.BASE_PARAMETER_VALUES)["G"])
        assert_close(g, 6.125 * math.sin(q), 1e-14, "G = h sin q", seed)


def test_planar_2r_closed_form(seed):
    """Textbook planar 2R: D, C (Christoffel), G with COMs on the link axes, gravity -y."""
    pkg = generated("planar_2r")
    f = pkg.functions()
    robot = load_robot(ROBOTS / "planar_2r.toml")
    (l1, m1, c1, i1), (m2, c2, i2) = _planar_data(robot)
    g = -robot.gravity[1]
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q, v = rng.uniform(-3, 3, 2), rng.normal(size=2)
        cos2, sin2 = math.cos(q[1]), math.sin(q[1])
        d11 = i1 + i2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2)
        d12 = i2 + m2 * (c2**2 + l1 * c2 * cos2)
        d = [[d11, d12], [d12, i2 + m2 * c2**2]]
        h = -m2 * l1 * c2 * sin2
        c = [[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]]
        grav = [(m1 * c1 + m2 * l1) * g * math.cos(q[0]) + m2 * c2 * g * math.cos(q[0] + q[1]),
                m2 * c2 * g * math.cos(q[0] + q[1])]
        p = pkg.BASE_PARAMETER_VALUES
        assert_close(np.array(f["planar_2r_inertia"](q=q, P=p)["D"]), d, 1e-12, "D", seed)
        assert_close(np.array(f["planar_2r_coriolis"](q=q, dq=v, P=p)["C"]), c, 1e-12, "C (Christoffel)", seed)
        assert_close(np.array(f["planar_2r_gravity"](q=q, P=p)["G"]).ravel(), grav, 1e-12, "G", seed)


def _planar_data(robot):
    j1, j2 = robot.joints
    l1 = float(j2.translation[0])
    return ((l1, j1.body.mass, float(j1.body.com[0]), float(j1.body.inertia[2, 2])),
            (j2.body.mass, float(j2.body.com[0]), float(j2.body.inertia[2, 2])))


def test_panda_urdf_merging_matches_pinocchio_reduced_model(seed):
    """The original URDF with the fingers locked by Pinocchio equals our merged chain."""
    robot = load_robot(ROBOTS / "panda.toml")
    full = pin.buildModelFromUrdf(str(ROBOTS / "panda.urdf"))
    locked = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    model.gravity.linear = np.asarray(robot.gravity)
    data = model.createData()
    pkg = generated("panda")
    f = pkg.functions()
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q, v, a = rng.uniform(-2.5, 2.5, 7), rng.normal(size=7), rng.normal(size=7)
        tau = pin.rnea(model, data, q, v, a) + link_friction(robot, v)
        y = np.array(f["panda_regressor"](q, v, v, a))
        assert_close(y @ pkg.BASE_PARAMETER_VALUES, tau, RTOL, "panda Y P vs reduced-model rnea", seed)
