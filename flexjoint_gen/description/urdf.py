"""Stage 1 (description): URDF text -> `UrdfTree`, the parsed links and joints of a robot.

Only the XML is read (meshes are never opened).  `read_urdf` gives the tree
that `inspect` shows and that the chain builder (chain.py) cuts a base-to-tip
chain from; every problem is a `file: field: rule` line.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DescriptionError
from .frames import homogeneous, rpy_matrix
from .model import Body
from .problems import Problems, check_inertia, inertia_matrix


@dataclass
class UrdfJoint:
    """One <joint> of a URDF: its type, parent and child links, origin transform, unit axis and limits."""

    name: str
    kind: str
    parent: str
    child: str
    transform: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float] | None


def floats(text: str | None, count: int, default: tuple[float, ...], problems: Problems, where: str) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        problems.add(where, f"must be {f'{count} finite numbers' if count > 1 else 'a finite number'}, got {text!r}")
        return np.array(default, dtype=float)
    return np.array(values)



def _origin(elem, problems: Problems, where: str) -> np.ndarray:
    origin = elem.find("origin")
    if origin is None:
        return np.eye(4)
    xyz = floats(origin.get("xyz"), 3, (0, 0, 0), problems, f"{where} origin xyz")
    rpy = floats(origin.get("rpy"), 3, (0, 0, 0), problems, f"{where} origin rpy")
    return homogeneous(rpy_matrix(rpy), xyz)


def read_urdf_xml(path: Path, label: str) -> ET.Element:
    """The <robot> element of a URDF file; unreadable or non-XML files are description errors."""
    try:
        root = ET.fromstring(Path(path).read_bytes())
    except OSError as exc:
        raise DescriptionError([f"{label}: cannot read file ({exc.strerror})"]) from None
    except ValueError as exc:  # e.g. a NUL character in the file name
        raise DescriptionError([f"{label}: cannot read file ({exc})"]) from None
    except ET.ParseError as exc:
        raise DescriptionError([f"{label}: not valid XML ({exc})"]) from None
    if root.tag != "robot":
        raise DescriptionError([f"{label}: root element must be <robot>, got <{root.tag}>"])
    return root


def parse_links(root, problems: Problems, label: str) -> dict[str, Body | None]:
    links: dict[str, Body | None] = {}
    for link in root.findall("link"):
        name = link.get("name")
        where = f"link {name!r}"
        if name is None:
            problems.add("link", "needs a name attribute")
        elif name in links:
            problems.add(where, "is defined twice")
        inertial = link.find("inertial")
        if inertial is None:
            links[name] = None
            continue
        frame = _origin(inertial, problems, where)
        mass_el = inertial.find("mass")
        if mass_el is None or mass_el.get("value") is None:
            problems.add(f"{where} mass", "missing (<mass value=...> in <inertial>)")
        mass = floats(mass_el.get("value") if mass_el is not None else None, 1, (0.0,), problems,
                       f"{where} mass")[0]
        if mass < 0:
            problems.add(f"{where} mass", f"must be >= 0, got {mass:g}")
        inertia_el = inertial.find("inertia")
        values = [0.0] * 6
        if inertia_el is not None:
            values = [floats(inertia_el.get(k, "0"), 1, (0.0,), problems, f"{where} inertia {k}")[0]
                      for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
        inertia_com = inertia_matrix(*values)
        if mass > 0:
            check_inertia(problems, inertia_com, f"{where} inertia")
        rot = frame[:3, :3]
        links[name] = Body(float(mass), frame[:3, 3], rot @ inertia_com @ rot.T)
    return links


def parse_joints(root, problems: Problems) -> list[UrdfJoint]:
    joints = []
    names = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        where = f"joint {name!r}"
        if name is None:
            problems.add("joint", "needs a name attribute")
        elif name in names:
            problems.add(where, "is defined twice")
        names.add(name)
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            problems.add(where, "needs <parent link=...> and <child link=...>")
            continue
        axis_el = joint.find("axis")
        axis = floats(axis_el.get("xyz") if axis_el is not None else None, 3, (1, 0, 0), problems,
                       f"{where} axis")
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            problems.add(f"{where} axis", "must be a non-zero vector")
            norm = 1.0
        limit_el = joint.find("limit")
        limits = None
        if limit_el is not None and joint.get("type") == "revolute":
            limits = tuple(float(floats(limit_el.get(k, "0"), 1, (0.0,), problems, f"{where} limit {k}")[0])
                           for k in ("lower", "upper"))
        joints.append(UrdfJoint(name, joint.get("type", ""), parent.get("link"), child.get("link"),
                                 _origin(joint, problems, where), axis / norm, limits))
    return joints


@dataclass
class UrdfTree:
    """A parsed URDF: its links (None = no <inertial>), joints, and the tree they form."""

    name: str
    path: Path
    root: ET.Element
    links: dict[str, Body | None]
    joints: list[UrdfJoint]
    limits: dict[str, tuple[float, float]]  # joint name -> (lower, upper), revolute and prismatic joints
    root_link: str

    def children(self, link: str) -> list[UrdfJoint]:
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

    def joints_between(self, base: str, tip: str) -> list[UrdfJoint] | None:
        """Joints from `base` down to `tip`, or None if `tip` is not below `base`."""
        by_child = {j.child: j for j in self.joints}
        joints: list[UrdfJoint] = []
        link = tip
        while link != base:
            joint = by_child.get(link)
            if joint is None:
                return None
            joints.append(joint)
            link = joint.parent
        return joints[::-1]


def read_urdf(path: str | Path) -> UrdfTree:
    """Parse and check a URDF (a tree with one root); every problem is a DescriptionError line."""
    path = Path(path)
    label = path.name
    root = read_urdf_xml(path, label)
    problems = Problems(label)
    links = parse_links(root, problems, label)
    joints = parse_joints(root, problems)
    problems.raise_if_any()
    # _parse_urdf_joints keeps only revolute limits; a prismatic joint's limits are worth showing too
    limits = {j.name: j.limits for j in joints if j.limits is not None}
    for element, joint in zip(root.findall("joint"), joints):
        limit = element.find("limit")
        if joint.kind == "prismatic" and limit is not None:
            limits[joint.name] = tuple(float(floats(limit.get(k, "0"), 1, (0.0,), problems,
                                                     f"joint {joint.name!r} limit {k}")[0])
                                       for k in ("lower", "upper"))
    root_link = _tree_root(links, joints, problems)
    problems.raise_if_any()
    return UrdfTree(root.get("name") or path.stem, path, root, links, joints, limits, root_link)


def _tree_root(links: dict, joints: list[UrdfJoint], problems: Problems) -> str:
    """The one link that is no joint's child; also checks that every link is reached from it exactly once."""
    if not links:
        problems.add("robot", "has no <link>")
        return ""
    parent_of: dict[str, str] = {}
    for j in joints:
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                problems.add(f"joint {j.name!r}", f"{role} link {link!r} is not defined")
        if j.child in parent_of:
            problems.add(f"link {j.child!r}", f"is the child of two joints ({parent_of[j.child]}, {j.name}); "
                                              "a URDF must be a tree")
        parent_of[j.child] = j.name
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        problems.add("robot", f"a URDF tree has one root link, found {len(roots)}"
                              + (f" ({', '.join(roots)})" if roots else " (every link has a parent: a loop)"))
        return roots[0] if roots else ""
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        link = stack.pop()
        for j in joints:
            if j.parent == link and j.child not in reached:
                reached.add(j.child)
                stack.append(j.child)
    unreached = [name for name in links if name not in reached]
    if unreached:
        problems.add("joints", f"links not below the root {roots[0]!r} (a kinematic loop): {', '.join(unreached)}")
    return roots[0]
