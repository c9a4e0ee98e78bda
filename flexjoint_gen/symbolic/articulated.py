"""Stage 2 (symbolic): `Robot` + base parameters -> the forward dynamics q'' of the rigid chain, O(n), as CasADi SX.

    D(q) q'' + C(q, q') q' + G(q) + F_l q' + F_c tanh(q' / v_s) = tau              (eq 1, rigid part)

solved for q'' by Featherstone's Articulated-Body Algorithm (R. Featherstone, *Rigid Body
Dynamics Algorithms*, Springer 2008, section 7.3, Table 7.1) on the description's own joint
frames and bodies, instead of forming D(q) from the regressor and solving with it: the cost
grows like n, not n^3 (the Panda: ~2,000 SX instructions against ~8,200).  Gravity enters as a
fictitious base acceleration a_0 = -g (RBDA section 5.3).  The plant of laws/rigid.py adds the
springs and the motors (eqs 1-2).

Spatial vectors are pairs of 3-vectors (Pluecker coordinates at the frame origin O): motion
(omega, v_O), force (n_O, f); a body inertia is [[A, B], [B^T, M]] with, for a rigid body,
A = Ibar (about O), B = S(h), M = m 1, h = m c, S(a) b = a x b.  Each joint frame is re-oriented
by a constant rotation Q with Q e_z = axis, so every joint moves along its local z: S = (e_z, 0)
for a revolute joint (R = R0 Rz(q), constant origin p), S = (0, e_z) for a prismatic one
(R = R0, origin p + R0 e_z q), as in kinematics.py.  Transforms from the parent to frame i:

    motion, parent -> i:   omega_i = R^T omega,      v_i = R^T (v - p x omega)
    force,  i -> parent:   f_p = R f,                n_p = R n + p x f_p
    inertia, i -> parent:  rotate A, B, M by R, then  A + S(p) B^T - B S(p) - S(p) M S(p),  B + S(p) M,  M

Entries are Python numbers where the geometry makes them constant, so zero and unit factors
(frames at multiples of pi/2, after `kinematics.SNAP`) cost no instruction.

Parameters: the package's contract takes the r base parameters P.  The ABA needs every body's
raw inertial parameters; P is lifted to them exactly as  P_raw = P_raw0 + L (P - P0), with L
putting each base parameter's change on its independent raw column.  The grouping is [I beta]
up to column order, so grouping @ P_raw = P: the same D, C, G as Y P for every P.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..description import Robot
from ..description.friction import COULOMB_PARAMETER, friction_torque
from .base_parameters import BaseParameters
from .kinematics import SNAP
from .newton_euler import FRICTION_PARAMETER, INERTIAL_PARAMETERS, inertial_parameter_values

SX = ca.SX
RAW_PER_JOINT = len(INERTIAL_PARAMETERS) + 1  # + FV


# ------------------------------------------------------------------ entries: numbers fold, SX stays symbolic


def _is_num(a) -> bool:
    return isinstance(a, (int, float))


def _mul(a, b):
    if _is_num(a) and _is_num(b):
        return a * b
    if _is_num(b):
        a, b = b, a
    if _is_num(a):
        return 0 if a == 0 else b if a == 1 else -b if a == -1 else a * b
    return a * b


def _add(a, b):
    if _is_num(a) and a == 0:
        return b
    if _is_num(b) and b == 0:
        return a
    return a + b


def _sub(a, b):
    return _add(a, _mul(-1, b))


def _dot(a, b):
    acc = 0
    for x, y in zip(a, b):
        acc = _add(acc, _mul(x, y))
    return acc


def _mv(m, v) -> list:
    return [_dot(row, v) for row in m]


def _tr(m) -> list:
    return [[m[j][i] for j in range(3)] for i in range(3)]


def _mm(a, b) -> list:
    bt = _tr(b)
    return [[_dot(a[i], bt[j]) for j in range(3)] for i in range(3)]


def _vadd(a, b) -> list:
    return [_add(x, y) for x, y in zip(a, b)]


def _vsub(a, b) -> list:
    return [_sub(x, y) for x, y in zip(a, b)]


def _madd(a, b) -> list:
    return [[_add(a[i][j], b[i][j]) for j in range(3)] for i in range(3)]


def _skew(p) -> list:
    return [[0, _mul(-1, p[2]), p[1]], [p[2], 0, _mul(-1, p[0])], [_mul(-1, p[1]), p[0], 0]]


def _cross(a, b) -> list:
    return _mv(_skew(a), b)


def _symmetric(upper) -> list:
    """A symmetric 3x3 from a function of (i, j), evaluated for i <= j only."""
    entries = {(i, j): upper(i, j) for i in range(3) for j in range(i, 3)}
    return [[entries[min(i, j), max(i, j)] for j in range(3)] for i in range(3)]


def _congruence(r, a) -> list:
    """r a r^T for a symmetric a, upper triangle only."""
    ra = _mm(r, a)
    return _symmetric(lambda i, j: _dot(ra[i], r[j]))


def _number(x: float) -> float:
    for target in (0.0, 1.0, -1.0):
        if abs(x - target) < SNAP:
            return target
    return float(x)


def _numbers(a: np.ndarray) -> list:
    a = np.asarray(a, dtype=float)
    return [_number(x) for x in a] if a.ndim == 1 else [[_number(x) for x in row] for row in a]


# ------------------------------------------------------------------ the chain in aligned frames


def _align(axis: np.ndarray) -> np.ndarray:
    """A constant rotation Q with Q e_z = axis (Rodrigues; a half turn about x for -e_z)."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, a), float(z @ a)
    s = float(np.linalg.norm(v))
    if s < 1e-14:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = v / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


class _Link:
    """One joint's constant geometry in aligned frames (module docstring)."""

    def __init__(self, kind: str, rotation: np.ndarray, translation: np.ndarray, q_align: np.ndarray):
        self.prismatic = kind == "prismatic"
        self.r0 = _numbers(rotation)  # aligned frame i in the aligned parent frame, at q = 0
        self.p0 = _numbers(translation)  # its origin in the aligned parent frame, at q = 0
        self.slide = _numbers(rotation[:, 2])  # R0 e_z: where a prismatic joint moves the origin
        self.q_align = q_align  # aligned frame i in the description's joint frame i


def _links(robot: Robot) -> list[_Link]:
    links, q_parent = [], np.eye(3)
    for joint in robot.joints:
        q = _align(joint.axis)
        r0 = q_parent.T @ np.asarray(joint.rotation, dtype=float) @ q
        links.append(_Link(joint.kind, r0, q_parent.T @ np.asarray(joint.translation, dtype=float), q))
        q_parent = q
    return links


def _transform(link: _Link, q):
    """(R, p) of frame i in its parent (aligned frames) at joint position q."""
    if link.prismatic:
        return link.r0, [_add(p, _mul(s, q)) for p, s in zip(link.p0, link.slide)]
    c, s = ca.cos(q), ca.sin(q)
    return _mm(link.r0, [[c, -s, 0], [s, c, 0], [0, 0, 1]]), link.p0


def _body_inertia(inertial, j: int, q_align: np.ndarray):
    """(A, B, M) of body j from its 10 inertial parameters (INERTIAL_PARAMETERS order), in its aligned frame."""
    xx, xy, xz, yy, yz, zz, mx, my, mz, m = (inertial[10 * j + k] for k in range(10))
    ibar, h = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], [mx, my, mz]
    qt = _numbers(q_align.T)
    ibar, h = _congruence(qt, ibar), _mv(qt, h)
    return [ibar, _skew(h), [[m, 0, 0], [0, m, 0], [0, 0, m]]]


def articulated_body_algorithm(robot: Robot, q, dq, tau, inertial) -> list:
    """q'' (list of SX) of the rigid chain under joint forces tau, by the ABA (RBDA Table 7.1).

    `inertial` holds 10 raw inertial parameters per body (symbolic/newton_euler.py's order).
    Pass 1, base to tip: velocities, velocity-product accelerations c_i, bias forces p_i.
    Pass 2, tip to base: articulated inertias and bias forces, U_i = I^A_i S_i, D_i, u_i.
    Pass 3, base to tip: accelerations from a_0 = -g, q''_i = (u_i - U_i^T a'_i) / D_i.
    """
    n = robot.n_joints
    links = _links(robot)
    frames = [_transform(links[i], q[i]) for i in range(n)]
    zero = [0, 0, 0]

    vel, c, bias, inertia = [], [], [], []
    w, v = zero, zero
    for i in range(n):
        r, p = frames[i]
        w, v = _mv(_tr(r), w), _mv(_tr(r), _vsub(v, _cross(p, w)))
        # c_i = v_i x (S q'_i): e_z x (a0, a1, a2) = (-a1, a0, 0), so v x e_z = (v1, -v0, 0)
        if links[i].prismatic:
            v = [v[0], v[1], _add(v[2], dq[i])]
            c.append((zero, [_mul(w[1], dq[i]), _mul(-1, _mul(w[0], dq[i])), 0]))
        else:
            w = [w[0], w[1], _add(w[2], dq[i])]
            c.append(([_mul(w[1], dq[i]), _mul(-1, _mul(w[0], dq[i])), 0],
                      [_mul(v[1], dq[i]), _mul(-1, _mul(v[0], dq[i])), 0]))
        a_blk, b_blk, m_blk = _body_inertia(inertial, i, links[i].q_align)
        # I V = (A w + B v, B^T w + M v);  p_i = V x* I V = (w x n + v x f, w x f)
        moment = _vadd(_mv(a_blk, w), _mv(b_blk, v))
        force = _vadd(_mv(_tr(b_blk), w), _mv(m_blk, v))
        bias.append([_vadd(_cross(w, moment), _cross(v, force)), _cross(w, force)])
        inertia.append([a_blk, b_blk, m_blk])
        vel.append((w, v))

    subspace, pivot, rest = [None] * n, [None] * n, [None] * n
    for i in range(n - 1, -1, -1):
        a_blk, b_blk, m_blk = inertia[i]
        if links[i].prismatic:  # S = (0, e_z): U = (B e_z, M e_z), D = M_zz
            ua, ul, d, u = [row[2] for row in b_blk], [row[2] for row in m_blk], m_blk[2][2], \
                _sub(tau[i], bias[i][1][2])
        else:  # S = (e_z, 0): U = (A e_z, B^T e_z), D = A_zz
            ua, ul, d, u = [row[2] for row in a_blk], list(b_blk[2]), a_blk[2][2], _sub(tau[i], bias[i][0][2])
        subspace[i], pivot[i], rest[i] = (ua, ul), d, u
        if i == 0:
            break
        inv = 1 / d
        ua_d, ul_d = [_mul(inv, x) for x in ua], [_mul(inv, x) for x in ul]
        # I^a = I^A - U U^T / D;  p^a = p^A + I^a c + U u / D
        a_a = _symmetric(lambda r_, s_: _sub(a_blk[r_][s_], _mul(ua[r_], ua_d[s_])))
        b_a = [[_sub(b_blk[r_][s_], _mul(ua[r_], ul_d[s_])) for s_ in range(3)] for r_ in range(3)]
        m_a = _symmetric(lambda r_, s_: _sub(m_blk[r_][s_], _mul(ul[r_], ul_d[s_])))
        c_ang, c_lin = c[i]
        moment = [_add(_add(bias[i][0][k], _add(_dot(a_a[k], c_ang), _dot(b_a[k], c_lin))), _mul(ua_d[k], u))
                  for k in range(3)]
        b_t = _tr(b_a)
        force = [_add(_add(bias[i][1][k], _add(_dot(b_t[k], c_ang), _dot(m_a[k], c_lin))), _mul(ul_d[k], u))
                 for k in range(3)]
        r, p = frames[i]
        a_p, m_p, b_p = _congruence(r, a_a), _congruence(r, m_a), _mm(_mm(r, b_a), _tr(r))
        force, moment = _mv(r, force), _mv(r, moment)
        if any(not (_is_num(x) and x == 0) for x in p):
            sp_ = _skew(p)
            spm = _mm(sp_, m_p)  # S(p) M
            spb = _mm(sp_, _tr(b_p))  # S(p) B^T
            spmsp = _mm(spm, sp_)  # S(p) M S(p)
            a_p = _symmetric(lambda r_, s_: _sub(_add(_add(a_p[r_][s_], spb[r_][s_]), spb[s_][r_]), spmsp[r_][s_]))
            b_p = _madd(b_p, spm)
            moment = _vadd(moment, _cross(p, force))
        parent = inertia[i - 1]
        inertia[i - 1] = [_symmetric(lambda r_, s_: _add(parent[0][r_][s_], a_p[r_][s_])), _madd(parent[1], b_p),
                          _symmetric(lambda r_, s_: _add(parent[2][r_][s_], m_p[r_][s_]))]
        bias[i - 1] = [_vadd(bias[i - 1][0], moment), _vadd(bias[i - 1][1], force)]

    ddq = [None] * n
    ang, lin = zero, [_mul(-1, _number(g)) for g in robot.gravity]
    for i in range(n):
        r, p = frames[i]
        ang, lin = _mv(_tr(r), ang), _mv(_tr(r), _vsub(lin, _cross(p, ang)))
        ang, lin = _vadd(ang, c[i][0]), _vadd(lin, c[i][1])
        ua, ul = subspace[i]
        ddq[i] = _sub(rest[i], _add(_dot(ua, ang), _dot(ul, lin))) / pivot[i]
        if links[i].prismatic:
            lin = [lin[0], lin[1], _add(lin[2], ddq[i])]
        else:
            ang = [ang[0], ang[1], _add(ang[2], ddq[i])]
    return ddq


# ------------------------------------------------------------------ base parameters -> raw parameters


def raw_parameter_names(robot: Robot) -> tuple[str, ...]:
    """XX1 .. M1, FV1, XX2, ...: every raw parameter, none dropped (11 per joint), then FC1..FCn
    when the description gives Coulomb friction (symbolic/regressor.py)."""
    per_joint = INERTIAL_PARAMETERS + (FRICTION_PARAMETER,)
    coulomb = tuple(f"{COULOMB_PARAMETER}{j + 1}" for j in range(robot.n_joints)) if robot.has_coulomb else ()
    return tuple(f"{p}{j + 1}" for j in range(robot.n_joints) for p in per_joint) + coulomb


def raw_parameter_values(robot: Robot) -> np.ndarray:
    """The description's raw parameters in `raw_parameter_names` order."""
    coulomb = [j.coulomb_friction or 0.0 for j in robot.joints] if robot.has_coulomb else []
    return np.concatenate([np.append(inertial_parameter_values(joint.body), joint.link_damping)
                           for joint in robot.joints] + [np.array(coulomb, dtype=float)])


def base_lift(robot: Robot, raw_names: tuple[str, ...], base: BaseParameters) -> np.ndarray:
    """L (11 n x r): column k is 1 at base parameter k's independent raw column (module docstring)."""
    every = raw_parameter_names(robot)
    lift = np.zeros((len(every), len(base.names)))
    for k, column in enumerate(base.independent):
        lift[every.index(raw_names[column]), k] = 1.0
    return lift


def forward_dynamics_function(robot: Robot, raw_names: tuple[str, ...], base: BaseParameters) -> ca.Function:
    """`forward_dynamics(q, dq, tau, P) -> ddq`: eq 1's rigid part solved for q'' (ABA), F_l and F_c from P.

    `raw_names` are the regressor's kept raw columns (base.independent indexes them).
    """
    n, r = robot.n_joints, len(base.names)
    q, dq, tau, p = SX.sym("q", n), SX.sym("dq", n), SX.sym("tau", n), SX.sym("P", r)
    lift = base_lift(robot, raw_names, base)
    raw = SX(raw_parameter_values(robot)) + ca.mtimes(ca.sparsify(ca.DM(lift)), p - SX(base.values))
    inertial = [raw[RAW_PER_JOINT * j + k] for j in range(n) for k in range(len(INERTIAL_PARAMETERS))]
    viscous = [raw[RAW_PER_JOINT * j + len(INERTIAL_PARAMETERS)] for j in range(n)]
    if robot.has_coulomb:
        joint_force = [tau[j] - friction_torque(dq[j], viscous[j], raw[RAW_PER_JOINT * n + j],
                                                robot.joints[j].friction_velocity_scale, ca.tanh) for j in range(n)]
    else:
        joint_force = [tau[j] - viscous[j] * dq[j] for j in range(n)]
    ddq = articulated_body_algorithm(robot, [q[j] for j in range(n)], [dq[j] for j in range(n)], joint_force,
                                     inertial)
    return ca.Function("forward_dynamics", [q, dq, tau, p], [ca.cse(ca.vertcat(*ddq))],
                       ["q", "dq", "tau", "P"], ["ddq"])
