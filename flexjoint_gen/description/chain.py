"""Stage 1 (description): a URDF base-to-tip chain -> `Robot` (locking, merging, flexibility).

The movable joints on the base-to-tip path become the chain; every other
joint below the base is locked at 0 and its body merged into the body it
hangs from; the `[flexibility]` defaults and `[joints.NAME]` overrides give
each chain joint its K, D_m, B_m and F_l.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .model import FLEX_FIELDS, Body, Joint, Robot
from .problems import TOP_URDF_FIELDS, Problems, common_top, flex_values
from .urdf import UrdfJoint, parse_joints, parse_links, read_urdf_xml

DEFAULT_URDF_GRAVITY = (0.0, 0.0, -9.81)


def _merge_bodies(parts: list[tuple[np.ndarray, Body]]) -> Body:
    """Composite body of rigidly attached parts, each given with its pose in the target frame."""
    mass = sum(b.mass for _, b in parts)
    if mass <= 0:
        return Body(0.0, np.zeros(3), np.zeros((3, 3)))
    coms = [t[:3, :3] @ b.com + t[:3, 3] for t, b in parts]
    com = sum(b.mass * c for (_, b), c in zip(parts, coms)) / mass
    inertia = np.zeros((3, 3))
    for (t, b), c in zip(parts, coms):
        r = t[:3, :3]
        dv = c - com
        inertia += r @ b.inertia @ r.T + b.mass * (float(dv @ dv) * np.eye(3) - np.outer(dv, dv))
    return Body(float(mass), com, inertia)


def load_urdf_description(data: dict, path: Path, label: str, digest: str) -> Robot:
    problems = Problems(label)
    problems.unknown(data, TOP_URDF_FIELDS, "")
    name, gravity, zero, controller = common_top(problems, data, DEFAULT_URDF_GRAVITY)
    flex_defaults = data.get("flexibility", {})
    if not isinstance(flex_defaults, dict):
        problems.add("flexibility", "must be a table")
        flex_defaults = {}
    problems.unknown(flex_defaults, FLEX_FIELDS, "flexibility")
    overrides = data.get("joints", {})
    if not isinstance(overrides, dict):
        problems.add("joints", "must be a table of [joints.NAME] tables")
        overrides = {}
    for key in ("urdf", "base_link", "tip_link"):
        if not isinstance(data.get(key), str):
            problems.add(key, "missing (a string)")
    problems.raise_if_any()
    urdf_label = f"{label}: urdf {data['urdf']}"
    root = read_urdf_xml(path.parent / data["urdf"], urdf_label)
    chain = build_urdf_chain(root, data["base_link"], data["tip_link"], Problems(urdf_label))
    for jname, override in overrides.items():
        if not isinstance(override, dict):
            problems.add(f"joints.{jname}", "must be a table ([joints.NAME] of flexibility values)")
        elif jname not in [j.name for j in chain.movable]:
            problems.add(f"joints.{jname}", "is not a movable joint on the base-to-tip path "
                                            f"(movable joints: {', '.join(j.name for j in chain.movable)})")
    joints = []
    for uj, body, origin in zip(chain.movable, chain.bodies, chain.origins):
        table = dict(flex_defaults)
        override = overrides.get(uj.name, {})
        if not isinstance(override, dict):
            override = {}
        problems.unknown(override, FLEX_FIELDS, f"joints.{uj.name}")
        table.update(override)
        flex = flex_values(problems, table, f"flexibility/joints.{uj.name}", {})
        problems.identifier(uj.name, f"urdf joint name {uj.name!r}")
        joints.append(Joint(uj.name, origin[:3, :3], origin[:3, 3], uj.axis, body, limits=uj.limits, **flex))
    problems.raise_if_any()
    return Robot(name, tuple(joints), gravity, label, digest, controller, zero, chain.notes)




@dataclass
class UrdfChain:
    """The base-to-tip chain of a URDF with every other body merged into it."""

    movable: list[UrdfJoint]
    bodies: list[Body]
    origins: list[np.ndarray]  # joint frame in the previous movable joint's frame (or the base)
    notes: tuple[str, ...]


def build_urdf_chain(root, base: str, tip: str, problems: Problems) -> UrdfChain:
    """Movable joints on the base-to-tip path; everything else below `base` is locked at 0 and merged."""
    links = parse_links(root, problems, problems.label)
    joints = parse_joints(root, problems)
    problems.raise_if_any()
    by_child: dict[str, UrdfJoint] = {}
    for j in joints:
        if j.child in by_child:
            problems.add(f"link {j.child!r}", f"is the child of two joints ({by_child[j.child].name}, {j.name}); "
                                              "a URDF must be a tree")
        by_child[j.child] = j
    for start in by_child:
        link, seen = start, set()
        while link in by_child and link not in seen:
            seen.add(link)
            link = by_child[link].parent
        if link in seen:
            problems.add("joints", f"kinematic loop through link {link!r}; a URDF must be a tree")
            break
    problems.raise_if_any()
    children: dict[str, list[UrdfJoint]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    for which, link in (("base_link", base), ("tip_link", tip)):
        if link not in links:
            problems.add(which, f"no link named {link!r} in the URDF")
    problems.raise_if_any()
    path = []
    link = tip
    while link != base:
        joint = by_child.get(link)
        if joint is None:
            reachable = sorted(_descendants(base, children))
            problems.add("tip_link", f"{tip!r} is not below base_link {base!r}; links below it: "
                                     f"{', '.join(reachable) or 'none'}")
            problems.raise_if_any()
        path.append(joint)
        link = joint.parent
    path.reverse()
    for j in path:
        if j.kind == "prismatic":
            problems.add(f"joint {j.name!r}", "prismatic joints on the base-to-tip path are not supported yet")
        elif j.kind not in ("revolute", "continuous", "fixed"):
            problems.add(f"joint {j.name!r}", f"joint type {j.kind!r} is not supported on the chain")
    problems.raise_if_any()
    movable = [j for j in path if j.kind != "fixed"]
    if not movable:
        problems.add("tip_link", "the base-to-tip path has no revolute joint")
        problems.raise_if_any()
    on_path = {j.name for j in path}
    notes: list[str] = []
    # owner frame of each link: (index of movable joint or -1 for base, pose of link in that frame)
    owner: dict[str, tuple[int, np.ndarray]] = {base: (-1, np.eye(4))}
    order = [base]
    k = 0
    while k < len(order):
        parent = order[k]
        k += 1
        idx, pose = owner[parent]
        for j in children.get(parent, []):
            if j.kind != "fixed" and j.name in on_path:
                owner[j.child] = (movable.index(j), np.eye(4))
            else:
                if j.kind != "fixed":
                    notes.append(f"joint {j.name} ({j.kind}) is not on the {base}-{tip} path: locked at 0, "
                                 f"its body merged into {_owner_name(idx, movable, base)}")
                owner[j.child] = (idx, pose @ j.transform)
            order.append(j.child)
    parts: list[list[tuple[np.ndarray, Body]]] = [[] for _ in movable]
    for lname, (idx, pose) in owner.items():
        if idx >= 0 and links.get(lname) is not None:
            parts[idx].append((pose, links[lname]))
    bodies = [_merge_bodies(p) for p in parts]
    origins = []
    for m in movable:
        _, ppose = owner[m.parent]
        origins.append(ppose @ m.transform)
    return UrdfChain(movable, bodies, origins, tuple(notes))


def _owner_name(idx: int, movable: list[UrdfJoint], base: str) -> str:
    return base if idx < 0 else f"the body of {movable[idx].name}"


def _descendants(link: str, children: dict[str, list[UrdfJoint]]) -> set[str]:
    out = set()
    stack = [link]
    while stack:
        for j in children.get(stack.pop(), []):
            out.add(j.child)
            stack.append(j.child)
    return out

