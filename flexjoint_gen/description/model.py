"""Stage 1 (description): the data types every later stage reads.

A `Robot` is a serial chain of revolute and prismatic joints in the URDF
convention: each joint has a fixed origin (rotation + translation) in its
parent body's frame, a unit axis in its own frame (a revolute joint turns about
it by q, a prismatic one slides along it by q), and the body it moves, whose
frame is the joint frame.  DH and modified-DH tables (tables.py) and URDF chains (chain.py) are
converted to that form on load, so the rest of the pipeline sees one
convention.  Each joint also carries the flexible-joint data of ERRATA
section 1: stiffness K, motor inertia D_m, motor damping B_m and link viscous
damping F_l (eqs 1-2), and optionally link-side Coulomb friction (friction.py)
and a position range.
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass, field

import numpy as np

from .friction import DEFAULT_VELOCITY_SCALE

FLEX_FIELDS = ("stiffness", "motor_inertia", "motor_damping", "link_damping")
FRICTION_FIELDS = ("coulomb_friction", "friction_velocity_scale")  # optional, link side (friction.py)
# per joint, in [flexibility], [joints.X] and DH rows; `range` = [lower, upper] position limits (rad or m)
JOINT_FIELDS = FLEX_FIELDS + ("torque_limit",) + FRICTION_FIELDS + ("range",)
LINK_FIELDS = ("type", "a", "alpha", "d", "theta_offset", "mass", "com", "inertia") + JOINT_FIELDS
JOINT_KINDS = ("revolute", "prismatic")


@dataclass(frozen=True)
class Body:
    """Rigid body in its joint frame: mass, COM position, rotational inertia about the COM."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray  # 3x3 about the COM, joint-frame axes

    def origin_inertia(self) -> np.ndarray:
        """Rotational inertia about the frame origin (parallel-axis theorem)."""
        c = self.com
        return self.inertia + self.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


@dataclass(frozen=True)
class Visual:
    """A primitive shape of a body, for viewers only (an MJCF's geoms): MuJoCo's geom type and size,
    its pose in the joint frame, its colour."""

    kind: str  # sphere, capsule, ellipsoid, cylinder, box
    size: tuple[float, float, float]
    rotation: np.ndarray
    translation: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Joint:
    """One joint of the chain (revolute or prismatic) and the body it drives.

    `name` is the description's name, any string; `identifier` is a Python/C
    identifier derived from it (`identifiers`).  For a prismatic joint q is in m,
    the stiffness in N/m, the motor inertia in kg and the dampings in N s/m.
    """

    name: str
    rotation: np.ndarray  # 3x3, joint frame in parent body frame (at q = 0)
    translation: np.ndarray  # joint frame origin in parent body frame
    axis: np.ndarray  # unit vector in the joint frame
    body: Body
    stiffness: float
    motor_inertia: float
    motor_damping: float
    link_damping: float
    limits: tuple[float, float] | None = None
    kind: str = "revolute"
    torque_limit: float | None = None  # N m (revolute) or N (prismatic); None: no limit known
    identifier: str = ""
    coulomb_friction: float | None = None  # link-side F_c (friction.py); None: the description gives none
    friction_velocity_scale: float = DEFAULT_VELOCITY_SCALE  # v_s of tanh(q' / v_s)
    visuals: tuple[Visual, ...] = ()  # the body's shapes in the joint frame (an MJCF's own geometry)


@dataclass(frozen=True)
class Robot:
    """A validated serial flexible-joint arm (ERRATA section 1)."""

    name: str
    joints: tuple[Joint, ...]
    gravity: np.ndarray
    source: str  # display name of the description file
    source_sha256: str
    controller: dict = field(default_factory=dict)
    zero_parameters: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()  # what real data breaks without harm (an error under --strict)
    conditions: dict = field(default_factory=dict)  # resolved run-condition profiles (conditions.py)
    home: np.ndarray | None = None  # the pose the built-in cases move about (problems.home_pose)
    tip_pose: np.ndarray = field(default_factory=lambda: np.eye(4))  # tip frame in the last joint's frame

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def has_coulomb(self) -> bool:
        """Does the description give Coulomb friction (any joint)?  Then every joint has an FC parameter."""
        return any(j.coulomb_friction is not None for j in self.joints)

    def flexibility(self, key: str) -> np.ndarray:
        """Per-joint vector of one of FLEX_FIELDS (K, D_m, B_m, F_l diagonals)."""
        return np.array([getattr(j, key) for j in self.joints], dtype=float)


def identifiers(names: list[str]) -> list[str]:
    """Deterministic Python/C identifiers for any names (`joint_7.0` -> `joint_7_0`, `8` -> `j8`).

    Every run of characters that is not an ASCII letter, digit or `_` becomes `_`;
    a leading digit gets a `j`, a keyword a trailing `_`.  Collisions, in order, get
    `_2`, `_3`, ... so the result is unique and depends only on the names.
    """
    out: list[str] = []
    taken: set[str] = set()
    for name in names:
        base = re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_") or "joint"
        if base[0].isdigit():
            base = f"j{base}"
        if keyword.iskeyword(base):
            base += "_"
        candidate, k = base, 1
        while candidate in taken:
            k += 1
            candidate = f"{base}_{k}"
        taken.add(candidate)
        out.append(candidate)
    return out
