"""Stage 1 (description): URDF text -> `KinematicTree` (tree.py), the parsed links and joints of a robot.

Only the XML is read (meshes are never opened).  `read_urdf` gives the tree
that `inspect` shows and that the chain builder (chain.py) cuts a base-to-tip
chain from.  Problems of the tree as a whole (not XML, duplicate names, not a
tree) are raised at once; a problem of one link or joint (a bad number, a
negative mass) stays with that element, because it only matters when the
element moves with the chosen chain (chain.py decides).  The axis of a fixed
joint means nothing and is not read, as in urdfdom.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import DescriptionError
from .frames import homogeneous, rpy_matrix
from .model import Body
from .physics import negative_moment_problem
from .problems import Problems, inertia_matrix
from .tree import Found, KinematicTree, TreeJoint


def _floats(text: str | None, count: int, default: tuple[float, ...], found: Found, where: str) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        found.append((where, f"must be {f'{count} finite numbers' if count > 1 else 'a finite number'}, "
                             f"got {text!r}"))
        return np.array(default, dtype=float)
    return np.array(values)


def _origin(elem, found: Found, where: str) -> np.ndarray:
    origin = elem.find("origin")
    if origin is None:
        return np.eye(4)
    xyz = _floats(origin.get("xyz"), 3, (0, 0, 0), found, f"{where} origin xyz")
    rpy = _floats(origin.get("rpy"), 3, (0, 0, 0), found, f"{where} origin rpy")
    return homogeneous(rpy_matrix(rpy), xyz)


def read_urdf_xml(path: Path, label: str) -> ET.Element:
    """The <robot> element of a URDF file; unreadable or non-XML files are description errors."""
    try:
        root = ET.fromstring(Path(path).read_bytes())
    except OSError as exc:
        raise DescriptionError([f"{label}: cannot read file ({exc.strerror}; looked in {Path(path).absolute()})"]) \
            from None
    except ValueError as exc:  # e.g. a NUL character in the file name
        raise DescriptionError([f"{label}: cannot read file ({exc})"]) from None
    except ET.ParseError as exc:
        raise DescriptionError([f"{label}: not valid XML ({exc})"]) from None
    if root.tag != "robot":
        raise DescriptionError([f"{label}: root element must be <robot>, got <{root.tag}>"])
    return root


def _parse_link(link, where: str, found: Found) -> Body | None:
    inertial = link.find("inertial")
    if inertial is None:
        return None
    frame = _origin(inertial, found, where)
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        found.append((f"{where} mass", "missing (<mass value=...> in <inertial>)"))
    mass = float(_floats(mass_el.get("value") if mass_el is not None else None, 1, (0.0,), found,
                         f"{where} mass")[0])
    if mass < 0:
        found.append((f"{where} mass", f"must be >= 0, got {mass:g}"))
    inertia_el = inertial.find("inertia")
    values = [0.0] * 6
    if inertia_el is not None:
        values = [_floats(inertia_el.get(k, "0"), 1, (0.0,), found, f"{where} inertia {k}")[0]
                  for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
    inertia_com = inertia_matrix(*values)
    rule = negative_moment_problem(inertia_com)
    if rule:
        found.append((f"{where} inertia", rule))
    rot = frame[:3, :3]
    return Body(mass, frame[:3, 3], rot @ inertia_com @ rot.T)


def parse_links(root, problems: Problems) -> tuple[dict[str, Body | None], dict[str, Found]]:
    """Bodies by link name (None: no <inertial>) and each link's own problems."""
    links: dict[str, Body | None] = {}
    found: dict[str, Found] = {}
    for link in root.findall("link"):
        name = link.get("name")
        if name is None:
            problems.add("link", "needs a name attribute")
            continue
        if name in links:
            problems.add(f"link {name!r}", "is defined twice")
        found[name] = []
        links[name] = _parse_link(link, f"link {name!r}", found[name])
    return links, found


def _parse_joint(joint, name: str, kind: str, parent: str, child: str) -> TreeJoint:
    where = f"joint {name!r}"
    found: Found = []
    transform = _origin(joint, found, where)
    axis = np.array([1.0, 0.0, 0.0])
    if kind != "fixed":
        axis_el = joint.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3, (1, 0, 0), found, f"{where} axis")
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            found.append((f"{where} axis", "must be a non-zero vector"))
            axis, norm = np.array([1.0, 0.0, 0.0]), 1.0
        axis = axis / norm
    limit_el = joint.find("limit")
    limits, effort = None, None
    if limit_el is not None and kind in ("revolute", "prismatic"):
        limits = tuple(float(_floats(limit_el.get(k, "0"), 1, (0.0,), found, f"{where} limit {k}")[0])
                       for k in ("lower", "upper"))
    if limit_el is not None and limit_el.get("effort") is not None and kind != "fixed":
        value = float(_floats(limit_el.get("effort"), 1, (0.0,), found, f"{where} limit effort")[0])
        effort = value if value > 0 else None  # effort="0" is the xacro default, not a limit
    damping = None
    dynamics = joint.find("dynamics")
    if dynamics is not None and dynamics.get("damping") is not None and kind != "fixed":
        damping = float(_floats(dynamics.get("damping"), 1, (0.0,), found, f"{where} dynamics damping")[0])
        if damping < 0:
            found.append((f"{where} dynamics damping", f"must be >= 0, got {damping:g}"))
    return TreeJoint(name, kind, parent, child, transform, axis, limits, effort, damping,
                     joint.find("mimic") is not None, found)


def parse_joints(root, problems: Problems) -> list[TreeJoint]:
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
        joints.append(_parse_joint(joint, name, joint.get("type", ""), parent.get("link"), child.get("link")))
    return joints


def read_urdf(path: str | Path, label: str | None = None) -> KinematicTree:
    """Parse a URDF and check that it is a tree with one root (DescriptionError otherwise)."""
    path = Path(path)
    label = label or path.name
    root = read_urdf_xml(path, label)
    problems = Problems(label)
    links, link_problems = parse_links(root, problems)
    joints = parse_joints(root, problems)
    problems.raise_if_any()
    root_link = _tree_root(links, joints, problems)
    problems.raise_if_any()
    return KinematicTree(root.get("name") or path.stem, path, links, joints, root_link, label, link_problems)


def _tree_root(links: dict, joints: list[TreeJoint], problems: Problems) -> str:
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
        if not roots:
            problems.add("joints", "kinematic loop: every link has a parent; a URDF must be a tree")
        else:
            problems.add("robot", f"a URDF tree has one root link, found {len(roots)} ({', '.join(roots)})")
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
        problems.add("joints", f"kinematic loop: links not below the root {roots[0]!r}: {', '.join(unreached)}; "
                               "a URDF must be a tree")
    return roots[0]
