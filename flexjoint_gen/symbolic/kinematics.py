"""Stage 2 (symbolic): `Robot` -> symbolic frames and the motion recursion of every body.

Everything is expressed in body (joint) frames with spatial vectors split into
angular and linear 3-vectors (Featherstone's convention: the linear part is the
velocity of the body point at the frame origin).  Three motion quantities are
propagated from the base to the tip:

* V   = (w, v)     the actual body velocity, from q'
* Vr  = (wr, vr)   the reference velocity, from q'_ref
* Ar  = (alr, alr) the reference acceleration, from q''_ref, including gravity
  as a base acceleration -g (so that G(q) comes out of the same pass)

with  Ar_i = X Ar_parent + S a_i - (S q'_i) x Vr_i,  which is J a + J' v_ref for
the body Jacobian J.  The joint's motion subspace is S = (axis, 0) for a
revolute joint (it turns about the axis by q) and S = (0, axis) for a
prismatic one (it slides along the axis by q, so X depends on q through the
translation instead of the rotation).  This is the passivity-based (Slotine-Li) form of the
recursive Newton-Euler algorithm used by `newton_euler.py`.

Every non-trivial intermediate result gets a name (an `Intermediates` entry),
so that expressions never swell: nothing is expanded or simplified.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..description import Robot
from .vectors import cross, mtv, vadd

SNAP = 1e-12  # numbers this close to 0 or +-1 become exact (rpy = pi/2 gives cos = 6e-17)


def exact(x: float) -> sp.Expr:
    """A description number as a SymPy number, with 0 and +-1 made exact."""
    x = float(x)
    for target in (0.0, 1.0, -1.0):
        if abs(x - target) < SNAP:
            return sp.Integer(int(target))
    return sp.Float(x)


class Intermediates:
    """Ordered named sub-expressions: `name(expr)` returns a symbol standing for expr.

    Numbers, symbols and negated symbols are returned as they are; identical
    expressions share one name.  `definitions` is in evaluation order.
    """

    def __init__(self, prefix: str = "x"):
        self.prefix = prefix
        self.definitions: list[tuple[sp.Symbol, sp.Expr]] = []
        self._by_expr: dict[sp.Expr, sp.Symbol] = {}

    def name(self, expr: sp.Expr) -> sp.Expr:
        if expr.is_Atom or (expr.is_Mul and len(expr.args) == 2 and expr.args[0] == -1 and expr.args[1].is_Atom):
            return expr
        found = self._by_expr.get(expr)
        if found is not None:
            return found
        symbol = sp.Symbol(f"{self.prefix}{len(self.definitions)}", real=True)
        self.definitions.append((symbol, expr))
        self._by_expr[expr] = symbol
        return symbol

    def vector(self, exprs) -> list[sp.Expr]:
        return [self.name(e) for e in exprs]


@dataclass(frozen=True)
class JointSymbols:
    """The symbolic arguments of the regressor Y(q, q', q'_ref, q''_ref)."""

    q: tuple[sp.Symbol, ...]
    dq: tuple[sp.Symbol, ...]
    dq_ref: tuple[sp.Symbol, ...]
    ddq_ref: tuple[sp.Symbol, ...]

    @classmethod
    def make(cls, n: int) -> "JointSymbols":
        def syms(stem):
            return tuple(sp.Symbol(f"{stem}{i + 1}", real=True) for i in range(n))
        return cls(syms("q"), syms("dq"), syms("dqr"), syms("ddqr"))

    def all(self) -> tuple[sp.Symbol, ...]:
        return self.q + self.dq + self.dq_ref + self.ddq_ref


@dataclass
class BodyMotion:
    """Symbolic kinematics of one body in its own frame (see module docstring)."""

    rotation: list[list[sp.Expr]]  # parent -> this frame: R (columns are this frame's axes in the parent)
    translation: list[sp.Expr]  # this frame's origin in the parent frame
    axis: list[sp.Expr]  # joint axis in this frame
    w: list[sp.Expr]
    v: list[sp.Expr]
    wr: list[sp.Expr]
    vr: list[sp.Expr]
    alr: list[sp.Expr]  # angular part of Ar
    alin: list[sp.Expr]  # linear part of Ar
    kind: str = "revolute"  # of the joint that moves this body


def joint_rotation(origin: np.ndarray, axis: np.ndarray, q: sp.Symbol, names: Intermediates) -> list[list[sp.Expr]]:
    """R = R_origin * Rot(axis, q) (Rodrigues), entries named."""
    c, s = names.name(sp.cos(q)), names.name(sp.sin(q))
    u = [exact(a) for a in axis]
    k = [[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]]
    k2 = [[sum(k[i][m] * k[m][j] for m in range(3)) for j in range(3)] for i in range(3)]
    rot = [[(1 if i == j else 0) + s * k[i][j] + (1 - c) * k2[i][j] for j in range(3)] for i in range(3)]
    r0 = [[exact(origin[i, j]) for j in range(3)] for i in range(3)]
    full = [[sum((r0[i][m] * rot[m][j] for m in range(3)), sp.Integer(0)) for j in range(3)] for i in range(3)]
    return [names.vector(sp.expand(e) for e in row) for row in full]


def joint_translation(origin: np.ndarray, translation: np.ndarray, axis: np.ndarray, q: sp.Symbol,
                      names: Intermediates) -> list[sp.Expr]:
    """r = p_origin + R_origin axis q: where a prismatic joint puts its frame's origin."""
    u = [exact(x) for x in origin @ axis]
    return names.vector(exact(p) + c * q for p, c in zip(translation, u))


def _scaled(z: list[sp.Expr], s: sp.Expr) -> list[sp.Expr]:
    return [s * a for a in z]


def motion_recursion(robot: Robot, symbols: JointSymbols, names: Intermediates) -> list[BodyMotion]:
    """Forward pass of the passivity-based Newton-Euler algorithm (module docstring)."""
    zero = [sp.Integer(0)] * 3
    w, v, wr, vr, alr = zero, zero, zero, zero, zero
    alin = [-exact(g) for g in robot.gravity]
    bodies = []
    for i, joint in enumerate(robot.joints):
        z = [exact(a) for a in joint.axis]
        q, dq, dqr, ddqr = symbols.q[i], symbols.dq[i], symbols.dq_ref[i], symbols.ddq_ref[i]
        if joint.kind == "prismatic":
            rot = [[exact(x) for x in row] for row in joint.rotation]
            r = joint_translation(joint.rotation, joint.translation, joint.axis, q, names)
            # S = (0, z): the joint adds z q' to the linear velocity, and -(S q') x Vr = (0, -z q' x wr)
            w_i = names.vector(mtv(rot, w))
            v_i = names.vector(vadd(mtv(rot, vadd(v, cross(w, r))), _scaled(z, dq)))
            wr_i = names.vector(mtv(rot, wr))
            vr_i = names.vector(vadd(mtv(rot, vadd(vr, cross(wr, r))), _scaled(z, dqr)))
            alr_i = names.vector(mtv(rot, alr))
            alin_i = names.vector(vadd(vadd(mtv(rot, vadd(alin, cross(alr, r))), _scaled(z, ddqr)),
                                      [-x for x in cross(_scaled(z, dq), wr_i)]))
        else:
            rot = joint_rotation(joint.rotation, joint.axis, q, names)
            r = [exact(x) for x in joint.translation]
            # S = (z, 0): -(S q') x Vr = (-z q' x wr, -z q' x vr)
            w_i = names.vector(vadd(mtv(rot, w), _scaled(z, dq)))
            v_i = names.vector(mtv(rot, vadd(v, cross(w, r))))
            wr_p = names.vector(mtv(rot, wr))
            wr_i = names.vector(vadd(wr_p, _scaled(z, dqr)))
            vr_i = names.vector(mtv(rot, vadd(vr, cross(wr, r))))
            zq = _scaled(z, dq)
            alr_i = names.vector(vadd(vadd(mtv(rot, alr), _scaled(z, ddqr)), [-x for x in cross(zq, wr_p)]))
            alin_i = names.vector(vadd(mtv(rot, vadd(alin, cross(alr, r))), [-x for x in cross(zq, vr_i)]))
        bodies.append(BodyMotion(rot, r, z, w_i, v_i, wr_i, vr_i, alr_i, alin_i, joint.kind))
        w, v, wr, vr, alr, alin = w_i, v_i, wr_i, vr_i, alr_i, alin_i
    return bodies
