"""Stage 1 (description): `KinematicTree`, the links and joints of a robot file, whatever its format.

Both readers produce it: urdf.py from a URDF's XML, mjcf.py from MuJoCo's compiled
model of an MJCF file.  Each link is a frame with its body (None: no inertia), each
joint places its child link's frame in its parent link's frame (the URDF convention:
the child link's frame is the joint frame) and moves it about or along a unit axis
given in that frame.  chain.py cuts a base-to-tip chain from it, `inspect` shows it.
A problem of one link or joint stays with that element (`problems`): it matters only
when the element moves with the chosen chain.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .model import Body, Visual

Found = list[tuple[str, str]]  # (where, rule) problems of one element


@dataclass
class TreeJoint:
    """One joint: type, parent and child links, origin, unit axis, limits and what the file says of its drive."""

    name: str
    kind: str  # revolute, continuous, prismatic, fixed; floating, planar, ball, free: never on a chain
    parent: str
    child: str
    transform: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float] | None  # revolute and prismatic joints
    effort: float | None = None  # torque or force limit > 0: N m or N
    damping: float | None = None  # viscous link damping
    mimic: bool = False
    problems: Found = field(default_factory=list)
    motor_inertia: float | None = None  # reflected rotor inertia (MJCF armature > 0)


@dataclass
class KinematicTree:
    """A robot file's links (None = no inertia), joints, and the tree they form.

    `gravity` is the file's own gravity in the root link's frame (MJCF `<option gravity>`), or
    None when the format has none (URDF); `fmt` names the format in messages; `notes` says
    what reading it left out (an MJCF's missing meshes); `visuals` the primitive shapes of each link
    (an MJCF's geoms), for the MJCF export."""

    name: str
    path: Path
    links: dict[str, Body | None]
    joints: list[TreeJoint]
    root_link: str
    label: str = ""
    link_problems: dict[str, Found] = field(default_factory=dict)
    fmt: str = "URDF"
    gravity: np.ndarray | None = None
    notes: tuple[str, ...] = ()
    visuals: dict[str, list[Visual]] = field(default_factory=dict)  # link -> shapes in its frame (MJCF)

    @property
    def limits(self) -> dict[str, tuple[float, float]]:
        """joint name -> (lower, upper), revolute and prismatic joints."""
        return {j.name: j.limits for j in self.joints if j.limits is not None}

    def children(self, link: str) -> list[TreeJoint]:
        return [j for j in self.joints if j.parent == link]

    def leaves(self, base: str) -> list[str]:
        """Links below `base` (or `base` itself) that have no child joint, depth first in file order."""
        out: list[str] = []
        stack = [base]
        while stack:
            link = stack.pop()
            below = self.children(link)
            if not below:
                out.append(link)
            stack.extend(j.child for j in reversed(below))
        return out

    def joints_between(self, base: str, tip: str) -> list[TreeJoint] | None:
        """Joints from `base` down to `tip`, or None if `tip` is not below `base`."""
        by_child = {j.child: j for j in self.joints}
        joints: list[TreeJoint] = []
        link = tip
        while link != base:
            joint = by_child.get(link)
            if joint is None:
                return None
            joints.append(joint)
            link = joint.parent
        return joints[::-1]

    def base_gravity(self, base: str) -> np.ndarray | None:
        """The file's gravity in `base`'s frame, every joint above it at 0 (None: the format has none)."""
        if self.gravity is None:
            return None
        pose = np.eye(4)
        for j in self.joints_between(self.root_link, base) or []:
            pose = pose @ j.transform
        return pose[:3, :3].T @ self.gravity
