"""Stage 2 (symbolic): `Robot` + base parameters -> the forward dynamics q'' of the rigid chain, O(n), as CasADi SX.

    D(q) q'' + C(q, q') q' + G(q) + F_l q' + F_c tanh(q' / v_s) = tau              (eq 1, rigid part)

solved for q'' by Featherstone's Articulated-Body Algorithm (R. Featherstone, *Rigid Body
Dynamics Algorithms*, Springer 2008, section 7.3, Table 7.1) on the description's own joint
frames and bodies, instead of forming D(q) from the regressor and solving with it: the cost
grows like n, not n^3 (the Panda: ~2,000 SX instructions against ~8,200).  Gravity enters as a
fictitious base acceleration a_0 = -g (RBDA section 5.3).  The plant of laws/rigid.py adds the
springs and the motors (eqs 1-2).

The spatial algebra and the aligned joint frames are spatial.py's; the articulated inertias
move to the parent as

    inertia, i -> parent:  rotate A, B, M by R, then  A + S(p) B^T - B S(p) - S(p) M S(p),  B + S(p) M,  M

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
from .newton_euler import FRICTION_PARAMETER, INERTIAL_PARAMETERS, inertial_parameter_values
from .spatial import body_inertia, chain_links, number, transform
from .vectors import (
    add,
    congruence,
    cross,
    dot,
    is_num,
    madd,
    mm,
    mul,
    mv,
    skew,
    sub,
    symmetric,
    tr,
    vadd,
    vsub,
)

SX = ca.SX
RAW_PER_JOINT = len(INERTIAL_PARAMETERS) + 1  # + FV


def articulated_body_algorithm(robot: Robot, q, dq, tau, inertial) -> list:
    """q'' (list of SX) of the rigid chain under joint forces tau, by the ABA (RBDA Table 7.1).

    `inertial` holds 10 raw inertial parameters per body (symbolic/newton_euler.py's order).
    Pass 1, base to tip: velocities, velocity-product accelerations c_i, bias forces p_i.
    Pass 2, tip to base: articulated inertias and bias forces, U_i = I^A_i S_i, D_i, u_i.
    Pass 3, base to tip: accelerations from a_0 = -g, q''_i = (u_i - U_i^T a'_i) / D_i.
    """
    n = robot.n_joints
    links = chain_links(robot)
    frames = [transform(links[i], q[i]) for i in range(n)]
    zero = [0, 0, 0]

    vel, c, bias, inertia = [], [], [], []
    w, v = zero, zero
    for i in range(n):
        r, p = frames[i]
        w, v = mv(tr(r), w), mv(tr(r), vsub(v, cross(p, w)))
        # c_i = v_i x (S q'_i): e_z x (a0, a1, a2) = (-a1, a0, 0), so v x e_z = (v1, -v0, 0)
        if links[i].prismatic:
            v = [v[0], v[1], add(v[2], dq[i])]
            c.append((zero, [mul(w[1], dq[i]), mul(-1, mul(w[0], dq[i])), 0]))
        else:
            w = [w[0], w[1], add(w[2], dq[i])]
            c.append(([mul(w[1], dq[i]), mul(-1, mul(w[0], dq[i])), 0],
                      [mul(v[1], dq[i]), mul(-1, mul(v[0], dq[i])), 0]))
        a_blk, b_blk, m_blk = body_inertia(inertial, i, links[i].q_align)
        # I V = (A w + B v, B^T w + M v);  p_i = V x* I V = (w x n + v x f, w x f)
        moment = vadd(mv(a_blk, w), mv(b_blk, v))
        force = vadd(mv(tr(b_blk), w), mv(m_blk, v))
        bias.append([vadd(cross(w, moment), cross(v, force)), cross(w, force)])
        inertia.append([a_blk, b_blk, m_blk])
        vel.append((w, v))

    subspace, pivot, rest = [None] * n, [None] * n, [None] * n
    for i in range(n - 1, -1, -1):
        a_blk, b_blk, m_blk = inertia[i]
        if links[i].prismatic:  # S = (0, e_z): U = (B e_z, M e_z), D = M_zz
            ua, ul, d, u = [row[2] for row in b_blk], [row[2] for row in m_blk], m_blk[2][2], \
                sub(tau[i], bias[i][1][2])
        else:  # S = (e_z, 0): U = (A e_z, B^T e_z), D = A_zz
            ua, ul, d, u = [row[2] for row in a_blk], list(b_blk[2]), a_blk[2][2], sub(tau[i], bias[i][0][2])
        subspace[i], pivot[i], rest[i] = (ua, ul), d, u
        if i == 0:
            break
        inv = 1 / d
        ua_d, ul_d = [mul(inv, x) for x in ua], [mul(inv, x) for x in ul]
        # I^a = I^A - U U^T / D;  p^a = p^A + I^a c + U u / D
        a_a = symmetric(lambda r_, s_: sub(a_blk[r_][s_], mul(ua[r_], ua_d[s_])))
        b_a = [[sub(b_blk[r_][s_], mul(ua[r_], ul_d[s_])) for s_ in range(3)] for r_ in range(3)]
        m_a = symmetric(lambda r_, s_: sub(m_blk[r_][s_], mul(ul[r_], ul_d[s_])))
        c_ang, c_lin = c[i]
        moment = [add(add(bias[i][0][k], add(dot(a_a[k], c_ang), dot(b_a[k], c_lin))), mul(ua_d[k], u))
                  for k in range(3)]
        b_t = tr(b_a)
        force = [add(add(bias[i][1][k], add(dot(b_t[k], c_ang), dot(m_a[k], c_lin))), mul(ul_d[k], u))
                 for k in range(3)]
        r, p = frames[i]
        a_p, m_p, b_p = congruence(r, a_a), congruence(r, m_a), mm(mm(r, b_a), tr(r))
        force, moment = mv(r, force), mv(r, moment)
        if any(not (is_num(x) and x == 0) for x in p):
            sp_ = skew(p)
            spm = mm(sp_, m_p)  # S(p) M
            spb = mm(sp_, tr(b_p))  # S(p) B^T
            spmsp = mm(spm, sp_)  # S(p) M S(p)
            a_p = symmetric(lambda r_, s_: sub(add(add(a_p[r_][s_], spb[r_][s_]), spb[s_][r_]), spmsp[r_][s_]))
            b_p = madd(b_p, spm)
            moment = vadd(moment, cross(p, force))
        parent = inertia[i - 1]
        inertia[i - 1] = [symmetric(lambda r_, s_: add(parent[0][r_][s_], a_p[r_][s_])), madd(parent[1], b_p),
                          symmetric(lambda r_, s_: add(parent[2][r_][s_], m_p[r_][s_]))]
        bias[i - 1] = [vadd(bias[i - 1][0], moment), vadd(bias[i - 1][1], force)]

    ddq = [None] * n
    ang, lin = zero, [mul(-1, number(g)) for g in robot.gravity]
    for i in range(n):
        r, p = frames[i]
        ang, lin = mv(tr(r), ang), mv(tr(r), vsub(lin, cross(p, ang)))
        ang, lin = vadd(ang, c[i][0]), vadd(lin, c[i][1])
        ua, ul = subspace[i]
        ddq[i] = sub(rest[i], add(dot(ua, ang), dot(ul, lin))) / pivot[i]
        if links[i].prismatic:
            lin = [lin[0], lin[1], add(lin[2], ddq[i])]
        else:
            ang = [ang[0], ang[1], add(ang[2], ddq[i])]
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


def lifted_parameters(robot: Robot, raw_names: tuple[str, ...], base: BaseParameters, p: SX) -> SX:
    """P_raw = P_raw0 + L (P - P0) (module docstring), in `raw_parameter_names` order."""
    lift = base_lift(robot, raw_names, base)
    return SX(raw_parameter_values(robot)) + ca.mtimes(ca.sparsify(ca.DM(lift)), p - SX(base.values))


def inertial_parameters(raw: SX, n: int) -> list:
    """The 10 inertial parameters of every body (INERTIAL_PARAMETERS order, body after body) out of P_raw."""
    return [raw[RAW_PER_JOINT * j + k] for j in range(n) for k in range(len(INERTIAL_PARAMETERS))]


def smooth_sign(v):
    """tanh(v) as 1 - 2 / (e^(2 v) + 1): one exp, about half the instructions of libm's tanh in the compiled
    loop, where the plant runs six times a substep; within 4e-16 of tanh (absolute), and +-1 in the limits
    (e^(2 v) overflows to inf: 1)."""
    return 1 - 2 / (ca.exp(2 * v) + 1)


def forward_dynamics_function(robot: Robot, raw_names: tuple[str, ...], base: BaseParameters) -> ca.Function:
    """`forward_dynamics(q, dq, tau, P) -> ddq`: eq 1's rigid part solved for q'' (ABA), F_l and F_c from P.

    `raw_names` are the regressor's kept raw columns (base.independent indexes them).
    """
    n, r = robot.n_joints, len(base.names)
    q, dq, tau, p = SX.sym("q", n), SX.sym("dq", n), SX.sym("tau", n), SX.sym("P", r)
    raw = lifted_parameters(robot, raw_names, base, p)
    inertial = inertial_parameters(raw, n)
    viscous = [raw[RAW_PER_JOINT * j + len(INERTIAL_PARAMETERS)] for j in range(n)]
    if robot.has_coulomb:
        joint_force = [tau[j] - friction_torque(dq[j], viscous[j], raw[RAW_PER_JOINT * n + j],
                                                robot.joints[j].friction_velocity_scale, smooth_sign) for j in range(n)]
    else:
        joint_force = [tau[j] - viscous[j] * dq[j] for j in range(n)]
    ddq = articulated_body_algorithm(robot, [q[j] for j in range(n)], [dq[j] for j in range(n)], joint_force,
                                     inertial)
    return ca.Function("forward_dynamics", [q, dq, tau, p], [ca.cse(ca.vertcat(*ddq))],
                       ["q", "dq", "tau", "P"], ["ddq"])
