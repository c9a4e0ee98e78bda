"""Stage 2 (symbolic): the spatial algebra of the O(n) recursions (articulated.py, recursive.py), entry by entry.

Spatial vectors are pairs of 3-vectors (Pluecker coordinates at the frame origin O): motion
(omega, v_O), force (n_O, f); a body inertia is [[A, B], [B^T, M]] with, for a rigid body,
A = Ibar (about O), B = S(h), M = m 1, h = m c, S(a) b = a x b (R. Featherstone, *Rigid Body
Dynamics Algorithms*, Springer 2008, chapter 2).  Each joint frame is re-oriented by a constant
rotation Q with Q e_z = axis, so every joint moves along its local z: S = (e_z, 0) for a revolute
joint (R = R0 Rz(q), constant origin p), S = (0, e_z) for a prismatic one (R = R0, origin
p + R0 e_z q), as in kinematics.py.  Transforms from the parent to frame i:

    motion, parent -> i:   omega_i = R^T omega,      v_i = R^T (v - p x omega)
    force,  i -> parent:   f_p = R f,                n_p = R n + p x f_p

Entries are Python numbers where the geometry makes them constant, so zero and unit factors
(frames at multiples of pi/2, after `kinematics.SNAP`) cost no instruction; SX stays symbolic
(the entry algebra is vectors.py's, shared with the SymPy regressor).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..description import Robot
from .kinematics import SNAP
from .vectors import add, congruence, mm, mul, mv, skew


def number(x: float) -> float:
    for target in (0.0, 1.0, -1.0):
        if abs(x - target) < SNAP:
            return target
    return float(x)


def numbers(a: np.ndarray) -> list:
    a = np.asarray(a, dtype=float)
    return [number(x) for x in a] if a.ndim == 1 else [[number(x) for x in row] for row in a]


# ------------------------------------------------------------------ the chain in aligned frames


def align(axis: np.ndarray) -> np.ndarray:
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


class Link:
    """One joint's constant geometry in aligned frames (module docstring)."""

    def __init__(self, kind: str, rotation: np.ndarray, translation: np.ndarray, q_align: np.ndarray):
        self.prismatic = kind == "prismatic"
        self.r0 = numbers(rotation)  # aligned frame i in the aligned parent frame, at q = 0
        self.p0 = numbers(translation)  # its origin in the aligned parent frame, at q = 0
        self.slide = numbers(rotation[:, 2])  # R0 e_z: where a prismatic joint moves the origin
        self.q_align = q_align  # aligned frame i in the description's joint frame i


def chain_links(robot: Robot) -> list[Link]:
    links, q_parent = [], np.eye(3)
    for joint in robot.joints:
        q = align(joint.axis)
        r0 = q_parent.T @ np.asarray(joint.rotation, dtype=float) @ q
        links.append(Link(joint.kind, r0, q_parent.T @ np.asarray(joint.translation, dtype=float), q))
        q_parent = q
    return links


def transform(link: Link, q):
    """(R, p) of frame i in its parent (aligned frames) at joint position q."""
    if link.prismatic:
        return link.r0, [add(p, mul(s, q)) for p, s in zip(link.p0, link.slide)]
    c, s = ca.cos(q), ca.sin(q)
    return mm(link.r0, [[c, -s, 0], [s, c, 0], [0, 0, 1]]), link.p0


def body_inertia(inertial, j: int, q_align: np.ndarray):
    """(A, B, M) of body j from its 10 inertial parameters (INERTIAL_PARAMETERS order), in its aligned frame."""
    xx, xy, xz, yy, yz, zz, mx, my, mz, m = (inertial[10 * j + k] for k in range(10))
    ibar, h = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], [mx, my, mz]
    qt = numbers(q_align.T)
    ibar, h = congruence(qt, ibar), mv(qt, h)
    return [ibar, skew(h), [[m, 0, 0], [0, m, 0], [0, 0, m]]]
