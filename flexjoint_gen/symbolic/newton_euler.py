"""Stage 2 (symbolic): body motions -> the rigid-link dynamics, linear in the inertial parameters.

For every body the passivity-based (Slotine-Li / Niemeyer-Slotine) Newton-Euler
wrench in its own frame is

    F_i = I_i Ar_i + B_i(V_i) Vr_i,
    B_i(V) = 1/2 [ V x* I + I (V x) + (I V) xbar* ],   (I V) xbar* Vr = Vr x* (I V)

B_i is skew-symmetric and B_i(V) V = V x* I V, so summing J_i^T F_i over the
bodies gives D(q) q''_ref + C(q, q') q'_ref + G(q) with a C for which
D' - 2C is skew-symmetric (property P2); at q'_ref = q'
it is the ordinary Newton-Euler result.  F_i is linear in the 10 inertial
parameters of body i (ordered as `INERTIAL_PARAMETERS`, about the joint-frame
origin), so each body yields 10 wrench columns; the backward pass projects
them onto every joint axis between the body and the base.  Adding the link
viscous friction F_l q'_ref (one parameter FV per joint) completes eq 1's
rigid part:  tau = D q''_ref + C q'_ref + G + F_l q'_ref = Y(q, q', q'_ref, q''_ref) P.

D, C and G themselves are read off that linear map (`laws/rigid.py`):
D = d(YP)/dq''_ref, C = d(YP)/dq'_ref - F_l, G = YP at zero velocities
and accelerations; exact, since YP is linear in q''_ref and q'_ref.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..description import Body
from .kinematics import BodyMotion, Intermediates
from .vectors import cross, mv, vadd

INERTIAL_PARAMETERS = ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M")
FRICTION_PARAMETER = "FV"

Vec = list[sp.Expr]
Wrench = tuple[Vec, Vec]  # (moment, force)


def inertial_parameter_values(body: Body) -> np.ndarray:
    """[XX..ZZ about the frame origin, m c, m] of one body, in INERTIAL_PARAMETERS order."""
    i = body.origin_inertia()
    h = body.mass * body.com
    return np.array([i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2], h[0], h[1], h[2], body.mass])


def _inertia_times(w: Vec, u: Vec) -> list[Wrench]:
    """Coefficient of each inertial parameter in I (w, u) = (Ibar w + h x u, m u - h x w)."""
    z = sp.Integer(0)
    return [
        ([w[0], z, z], [z, z, z]),  # XX
        ([w[1], w[0], z], [z, z, z]),  # XY
        ([w[2], z, w[0]], [z, z, z]),  # XZ
        ([z, w[1], z], [z, z, z]),  # YY
        ([z, w[2], w[1]], [z, z, z]),  # YZ
        ([z, z, w[2]], [z, z, z]),  # ZZ
        ([z, -u[2], u[1]], [z, w[2], -w[1]]),  # MX
        ([u[2], z, -u[0]], [-w[2], z, w[0]]),  # MY
        ([-u[1], u[0], z], [w[1], -w[0], z]),  # MZ
        ([z, z, z], [u[0], u[1], u[2]]),  # M
    ]


def _cross_force(w: Vec, v: Vec, wrench: Wrench) -> Wrench:
    """(w, v) x* (n, f) = (w x n + v x f, w x f)."""
    n, f = wrench
    return vadd(cross(w, n), cross(v, f)), cross(w, f)


def body_wrench_columns(m: BodyMotion, names: Intermediates) -> list[Wrench]:
    """The 10 columns of F_i (module docstring), each named component-wise."""
    half = sp.Rational(1, 2)
    # U = Ar + 1/2 V x Vr  (spatial motion cross product)
    uw = vadd(m.alr, [half * c for c in cross(m.w, m.wr)])
    uv = vadd(m.alin, [half * c for c in vadd(cross(m.w, m.vr), cross(m.v, m.wr))])
    uw, uv = names.vector(uw), names.vector(uv)
    columns = []
    for i_u, i_vr, i_v in zip(_inertia_times(uw, uv), _inertia_times(m.wr, m.vr), _inertia_times(m.w, m.v)):
        a = _cross_force(m.w, m.v, i_vr)
        b = _cross_force(m.wr, m.vr, i_v)
        n = [i_u[0][k] + half * (a[0][k] + b[0][k]) for k in range(3)]
        f = [i_u[1][k] + half * (a[1][k] + b[1][k]) for k in range(3)]
        columns.append((names.vector(n), names.vector(f)))
    return columns


def to_parent(m: BodyMotion, wrench: Wrench, names: Intermediates) -> Wrench:
    """Express a wrench about the parent frame's origin: f_p = R f, n_p = R n + r x f_p."""
    n, f = wrench
    fp = names.vector(mv(m.rotation, f))
    n_rot = mv(m.rotation, n)
    np_ = names.vector(vadd(n_rot, cross(m.translation, fp)))
    return np_, fp


def joint_torque_columns(motions: list[BodyMotion], names: Intermediates) -> list[list[list[sp.Expr]]]:
    """columns[j][c][k]: torque at joint k from column c of body j (zero for k > j).

    Backward pass of Newton-Euler: tau_k = axis_k . n_k (revolute) or
    axis_k . f_k (prismatic: the generalized force is the force along the
    axis), with the wrench of body j carried from frame j down to frame k.
    """
    n = len(motions)
    out = []
    for j, motion in enumerate(motions):
        body_cols = []
        for wrench in body_wrench_columns(motion, names):
            torques = [sp.Integer(0)] * n
            for k in range(j, -1, -1):
                axis = motions[k].axis
                part = wrench[1] if motions[k].kind == "prismatic" else wrench[0]
                torques[k] = names.name(sum((a * c for a, c in zip(axis, part)), sp.Integer(0)))
                if k > 0 and any(c != 0 for c in wrench[0] + wrench[1]):
                    wrench = to_parent(motions[k], wrench, names)
            body_cols.append(torques)
        out.append(body_cols)
    return out
