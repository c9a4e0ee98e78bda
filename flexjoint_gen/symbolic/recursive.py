"""Stage 2 (symbolic): `Robot` + base parameters -> D(q), G(q) and the bias h = C(q, q') q' + G(q) of eq 1, as SX.

    D(q) q'' + C(q, q') q' + G(q) + F_l q' + F_c tanh(q' / v_s) = tau              (eq 1, rigid part)

built by the recursions of R. Featherstone, *Rigid Body Dynamics Algorithms* (Springer 2008) on
the same aligned joint frames, bodies and raw-parameter lift as the articulated-body plant
(spatial.py, articulated.py), instead of differentiating the regressor Y P:

* D by the composite-rigid-body algorithm (RBDA Table 6.2): composite inertias tip to base, then
  F = I^c_i S_i carried down to the base, D_ij = S_j^T F;
* h by the recursive Newton-Euler algorithm (RBDA Table 5.1) at q'' = 0 with gravity as the base
  acceleration -g: f_i = I_i a_i + v_i x* I_i v_i, tau_i = S_i^T (sum of the f of the subtree);
* G from the composite masses and first moments: at rest every body only feels -g, so
  G_i = S_i^T (h^c_i x (-g_i), m^c_i (-g_i))  (the subtree's first moment h^c about O_i);
and C(q, q') = 1/2 dh/dq' (laws/rigid.py): h - G = sum_jk c_ijk q'_j q'_k with the Christoffel
symbols c_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i), symmetric in j and k, so that
d(h - G)/dq'_j = 2 sum_k c_ijk q'_k = 2 C_ij: the Christoffel C, for which D' - 2C is
skew-symmetric (property P2), the same C as the passivity-form (Slotine-Li) Newton-Euler C of
the regressor (newton_euler.py).

A rigid body's (and a composite body's) inertia is kept as (Ibar, h, m): B = S(h), M = m 1, so a
transform to the parent is  Ibar_p = R Ibar R^T - (p h'^T + h' p^T) + 2 (h'.p) 1 - m S(p) S(p),
h_p = h' + m p, m_p = m  with h' = R h, and S(p) S(p) = p p^T - |p|^2 1 is a number for a fixed
origin.  Viscous and Coulomb friction are not part of D, C, G or h.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..description import Robot
from ..description.friction import friction_torque
from .articulated import RAW_PER_JOINT, base_lift, raw_parameter_values
from .base_parameters import BaseParameters
from .spatial import chain_links, number, numbers, transform
from .vectors import add, congruence, cross, dot, is_num, mul, mv, sub, symmetric, tr, vadd, vsub

SX = ca.SX
ZERO = [0, 0, 0]


def _body(inertial, j: int, q_align: np.ndarray) -> tuple:
    """(Ibar, h, m) of body j from its 10 inertial parameters, in its aligned frame."""
    xx, xy, xz, yy, yz, zz, mx, my, mz, m = (inertial[10 * j + k] for k in range(10))
    qt = numbers(q_align.T)
    return congruence(qt, [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]), mv(qt, [mx, my, mz]), m


def _to_parent(frame, body) -> tuple:
    """(Ibar, h, m) of a (composite) body in frame i, expressed in frame i's parent (module docstring)."""
    (r, p), (ibar, h, m) = frame, body
    ibar, h = congruence(r, ibar), mv(r, h)
    if all(is_num(x) and x == 0 for x in p):
        return ibar, h, m
    hp = dot(h, p)
    pp = dot(p, p)
    ibar = symmetric(lambda i, j: sub(sub(ibar[i][j], add(mul(p[i], h[j]), mul(h[i], p[j]))),
                                      mul(m, sub(mul(p[i], p[j]), pp if i == j else 0))))
    ibar = [[add(ibar[i][j], mul(2, hp)) if i == j else ibar[i][j] for j in range(3)] for i in range(3)]
    return ibar, vadd(h, [mul(m, x) for x in p]), m


def _plus(a, b) -> tuple:
    return symmetric(lambda i, j: add(a[0][i][j], b[0][i][j])), vadd(a[1], b[1]), add(a[2], b[2])


def _times(body, w, v) -> tuple:
    """I (w, v) = (Ibar w + h x v, m v - h x w)."""
    ibar, h, m = body
    return vadd(mv(ibar, w), cross(h, v)), vsub([mul(m, x) for x in v], cross(h, w))


def _cross_force(w, v, n, f) -> tuple:
    """(w, v) x* (n, f) = (w x n + v x f, w x f)."""
    return vadd(cross(w, n), cross(v, f)), cross(w, f)


def _cross_motion(w, v, w2, v2) -> tuple:
    """(w, v) x (w2, v2) = (w x w2, w x v2 + v x w2)."""
    return cross(w, w2), vadd(cross(w, v2), cross(v, w2))


def _motion_in(frame, w, v) -> tuple:
    r, p = frame
    return mv(tr(r), w), mv(tr(r), vsub(v, cross(p, w)))


def _force_in_parent(frame, n, f) -> tuple:
    r, p = frame
    fp = mv(r, f)
    return vadd(mv(r, n), cross(p, fp)), fp


def _joint(prismatic: bool, n, f):
    """S^T (n, f): the z component of f (prismatic) or of n (revolute)."""
    return f[2] if prismatic else n[2]


def _unit(prismatic: bool, scale=1) -> tuple:
    """S scale: (e_z scale, 0) or (0, e_z scale)."""
    e = [0, 0, scale]
    return (ZERO, e) if prismatic else (e, ZERO)


class Recursions:
    """The chain's aligned frames at q and its bodies' (Ibar, h, m), shared by the four recursions."""

    def __init__(self, robot: Robot, q, inertial):
        self.n = robot.n_joints
        links = chain_links(robot)
        self.prismatic = [link.prismatic for link in links]
        self.frames = [transform(links[i], q[i]) for i in range(self.n)]
        self.bodies = [_body(inertial, i, links[i].q_align) for i in range(self.n)]
        self.gravity = [mul(-1, number(g)) for g in robot.gravity]

    def composites(self) -> list:
        """I^c_i, tip to base: body i and everything it carries, in frame i."""
        out = list(self.bodies)
        for i in range(self.n - 1, 0, -1):
            out[i - 1] = _plus(out[i - 1], _to_parent(self.frames[i], out[i]))
        return out

    def inertia(self) -> list:
        """D(q) by the composite-rigid-body algorithm (RBDA Table 6.2)."""
        d = [[0] * self.n for _ in range(self.n)]
        for i, (ibar, h, m) in enumerate(self.composites()):
            if self.prismatic[i]:  # I^c (0, e_z) = (h x e_z, m e_z)
                n, f = [h[1], mul(-1, h[0]), 0], [0, 0, m]
            else:  # I^c (e_z, 0) = (Ibar e_z, -h x e_z)
                n, f = [row[2] for row in ibar], [mul(-1, h[1]), h[0], 0]
            d[i][i] = _joint(self.prismatic[i], n, f)
            for j in range(i, 0, -1):
                n, f = _force_in_parent(self.frames[j], n, f)
                d[i][j - 1] = d[j - 1][i] = _joint(self.prismatic[j - 1], n, f)
        return d

    def gravity_torque(self) -> list:
        """G(q): S_i^T of the subtree's weight, from its composite m^c and h^c (module docstring)."""
        g, accelerations = self.gravity, []
        for i in range(self.n):
            g = mv(tr(self.frames[i][0]), g)  # -g in frame i (no rotation at rest: the origin does not matter)
            accelerations.append(g)
        out = []
        for i, (_, h, m) in enumerate(self.composites()):
            a = accelerations[i]
            out.append(mul(m, a[2]) if self.prismatic[i] else cross(h, a)[2])
        return out

    def bias(self, dq, gravity: bool = True, ddq=None) -> list:
        """h = C(q, q') q' + G(q) by the recursive Newton-Euler algorithm at q'' = 0 (RBDA Table 5.1); with
        `ddq`, the inverse dynamics D(q) q'' + h."""
        w, v = ZERO, ZERO
        aw, av = ZERO, (self.gravity if gravity else ZERO)
        forces = []
        for i in range(self.n):
            w, v = _motion_in(self.frames[i], w, v)
            aw, av = _motion_in(self.frames[i], aw, av)
            sw, sv = _unit(self.prismatic[i], dq[i])
            cw, cv = _cross_motion(w, v, sw, sv)  # v_parent x S q'_i = v_i x S q'_i
            w, v = vadd(w, sw), vadd(v, sv)
            aw, av = vadd(aw, cw), vadd(av, cv)
            if ddq is not None:  # + S q''_i
                uw, uv = _unit(self.prismatic[i], ddq[i])
                aw, av = vadd(aw, uw), vadd(av, uv)
            n, f = _times(self.bodies[i], aw, av)
            mn, mf = _times(self.bodies[i], w, v)
            bn, bf = _cross_force(w, v, mn, mf)
            forces.append([vadd(n, bn), vadd(f, bf)])
        return self._backward(forces)

    def _backward(self, forces) -> list:
        tau = [0] * self.n
        for i in range(self.n - 1, -1, -1):
            n, f = forces[i]
            tau[i] = _joint(self.prismatic[i], n, f)
            if i > 0:
                pn, pf = _force_in_parent(self.frames[i], n, f)
                forces[i - 1] = [vadd(forces[i - 1][0], pn), vadd(forces[i - 1][1], pf)]
        return tau


def _raw(robot: Robot, raw_names: tuple[str, ...], base: BaseParameters, p: SX) -> list:
    """Every raw parameter (articulated.py's `raw_parameter_names` order) from P, lifted as the plant's:
    P_raw = P_raw0 + L (P - P0), written P_k + (P_raw0 - P0)_k on an independent column (no
    instruction where the two values agree) and the description's number elsewhere."""
    lift, values = base_lift(robot, raw_names, base), raw_parameter_values(robot)
    out = []
    for row in range(len(values)):
        columns = np.flatnonzero(lift[row])
        if len(columns) == 0:
            out.append(float(values[row]))
        else:
            offset = float(values[row] - base.values[columns[0]])
            out.append(p[int(columns[0])] if offset == 0.0 else p[int(columns[0])] + offset)
    return out


def _raw_inertial(raw: list, n: int) -> list:
    """The 10 inertial parameters of every body, body after body."""
    return [raw[RAW_PER_JOINT * j + k] for j in range(n) for k in range(RAW_PER_JOINT - 1)]


def _friction(robot: Robot, raw: list, dq: SX) -> SX:
    """F_l q' + F_c tanh(q' / v_s) of eq 1 (F_l, F_c from the lifted raw parameters)."""
    n = robot.n_joints
    viscous = [raw[RAW_PER_JOINT * j + RAW_PER_JOINT - 1] for j in range(n)]
    if not robot.has_coulomb:
        return vector([mul(viscous[j], dq[j]) for j in range(n)])
    return vector([friction_torque(dq[j], viscous[j], raw[RAW_PER_JOINT * n + j],
                                   robot.joints[j].friction_velocity_scale, ca.tanh) for j in range(n)])


def rigid_body_functions(robot: Robot, raw_names: tuple[str, ...], base: BaseParameters) -> dict[str, ca.Function]:
    """`inertia(q, P) -> D`, `gravity(q, P) -> G`, `bias(q, dq, P) -> h` (C = 1/2 dh/dq', module docstring) and
    `inverse_dynamics(q, dq, ddq, P) -> tau`, eq 1's rigid part with friction: D q'' + h + F_l q' + F_c tanh(q' / v_s)
    (the value of Y(q, q', q', q'') P at a fraction of its instructions).

    `raw_names` are the regressor's kept raw columns (base.independent indexes them).
    """
    n, r = robot.n_joints, len(base.names)
    q, dq, ddq, p = SX.sym("q", n), SX.sym("dq", n), SX.sym("ddq", n), SX.sym("P", r)
    raw = _raw(robot, raw_names, base, p)
    chain = Recursions(robot, [q[j] for j in range(n)], _raw_inertial(raw, n))
    dqs = [dq[j] for j in range(n)]
    tau = vector(chain.bias(dqs, ddq=[ddq[j] for j in range(n)])) + _friction(robot, raw, dq)

    return {
        "inertia": ca.Function("inertia", [q, p], [ca.cse(matrix(chain.inertia()))], ["q", "P"], ["D"]),
        "gravity": ca.Function("gravity", [q, p], [ca.cse(vector(chain.gravity_torque()))], ["q", "P"], ["G"]),
        "bias": ca.Function("bias", [q, dq, p], [ca.cse(vector(chain.bias(dqs)))], ["q", "dq", "P"], ["h"]),
        "inverse_dynamics": ca.Function("inverse_dynamics", [q, dq, ddq, p], [ca.cse(tau)], ["q", "dq", "ddq", "P"],
                                        ["tau"]),
    }


def matrix(rows) -> SX:
    return ca.vertcat(*[ca.horzcat(*[SX(x) for x in row]) for row in rows])


def vector(xs) -> SX:
    return ca.vertcat(*[SX(x) for x in xs])
