"""Stage 1 (description): the data types every later stage reads.

A `Robot` is a serial chain of revolute joints in the URDF convention: each
joint has a fixed origin (rotation + translation) in its parent body's frame,
a unit axis in its own frame, and the body it moves, whose frame is the joint
frame.  DH and modified-DH tables (tables.py) and URDF chains (chain.py) are
converted to that form on load, so the rest of the pipeline sees one
convention.  Each joint also carries the flexible-joint data of ERRATA
section 1: stiffness K, motor inertia D_m, motor damping B_m and link viscous
damping F_l (eqs 1-2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLEX_FIELDS = ("stiffness", "motor_inertia", "motor_damping", "link_damping")
LINK_FIELDS = ("a", "alpha", "d", "theta_offset", "mass", "com", "inertia") + FLEX_FIELDS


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
class Joint:
    """One revolute joint of the chain and the body it drives."""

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

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def flexibility(self, key: str) -> np.ndarray:
        """Per-joint vector of one of FLEX_FIELDS (K, D_m, B_m, F_l diagonals)."""
        return np.array([getattr(j, key) for j in self.joints], dtype=float)
