"""Stage 1 (description): a URDF or MJCF base-to-tip chain -> `Robot` (locking, merging, flexibility).

The revolute, continuous and prismatic joints on the base-to-tip path become
the chain; every other joint below the base is locked at 0 (mimic joints
too) and its body merged into the body it hangs from.  Only what moves with
the chain is read strictly: the path joints, the bodies merged into a chain
body and the joints that place them.  Bodies above the base and bodies merged
into the (static) base are ignored, whatever they hold.  Each chain joint's
K, D_m, B_m, F_l and torque limit come from, last wins: `[flexibility]` (the
defaults of every joint), the robot file's joint (URDF `<dynamics damping>` or
MJCF `damping` as F_l, URDF `<limit effort>` or MJCF `forcerange` as the torque
or force limit, MJCF `armature` as D_m) and `[joints.NAME]`.  Gravity is the
description's `gravity`, else the file's own in the base frame (MJCF), else -z.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import DescriptionError
from .conditions import resolve_conditions
from .model import JOINT_FIELDS, Body, Joint, Robot, Visual
from .physics import check_chain
from .problems import TOP_URDF_FIELDS, Problems, common_top, flex_values, home_pose, strict_flag
from .tables import with_identifiers
from .tree import KinematicTree, TreeJoint
from .urdf import read_urdf

DEFAULT_URDF_GRAVITY = (0.0, 0.0, -9.81)
CHAIN_KINDS = ("revolute", "continuous", "prismatic")


def merge_bodies(parts: list[tuple[np.ndarray, Body]]) -> Body:
    """Composite body of rigidly attached parts, each given with its pose in the target frame.

    A massless part keeps its rotational inertia (a rotor on a massless link).
    """
    mass = sum(b.mass for _, b in parts)
    coms = [t[:3, :3] @ b.com + t[:3, 3] for t, b in parts]
    com = sum(b.mass * c for (_, b), c in zip(parts, coms)) / mass if mass > 0 else np.zeros(3)
    inertia = np.zeros((3, 3))
    for (t, b), c in zip(parts, coms):
        r = t[:3, :3]
        dv = c - com
        inertia += r @ b.inertia @ r.T + b.mass * (float(dv @ dv) * np.eye(3) - np.outer(dv, dv))
    return Body(float(mass), com, inertia)


def _file_defaults(joint: TreeJoint) -> dict:
    values = {}
    if joint.motor_inertia is not None:
        values["motor_inertia"] = joint.motor_inertia
    if joint.damping is not None:
        values["link_damping"] = joint.damping
    if joint.effort is not None:
        values["torque_limit"] = joint.effort
    return values


def _file_range(joint: TreeJoint) -> tuple[float, float] | None:
    """The file's position range (URDF `<limit lower upper>`, MJCF `range`); lower >= upper (a URDF's
    absent "0", "0") is none."""
    if joint.limits is None or joint.limits[0] >= joint.limits[1]:
        return None
    return joint.limits


def load_urdf_description(data: dict, path: Path, label: str, digest: str, strict: bool = False) -> Robot:
    problems = Problems(label)
    problems.strict = strict_flag(problems, data, strict)
    problems.unknown(data, TOP_URDF_FIELDS, "")
    fmt = "mjcf" if "mjcf" in data else "urdf"
    if "mjcf" in data and "urdf" in data:
        problems.add("mjcf", "give either urdf or mjcf, not both")
    name, gravity, zero, controller = common_top(problems, data, DEFAULT_URDF_GRAVITY)
    flex_defaults = data.get("flexibility", {})
    if not isinstance(flex_defaults, dict):
        problems.add("flexibility", "must be a table")
        flex_defaults = {}
    problems.unknown(flex_defaults, JOINT_FIELDS, "flexibility")
    overrides = data.get("joints", {})
    if not isinstance(overrides, dict):
        problems.add("joints", "must be a table of [joints.NAME] tables")
        overrides = {}
    for key in (fmt, "base_link", "tip_link"):
        if not isinstance(data.get(key), str):
            problems.add(key, "missing (a string)")
    problems.raise_if_any()
    file_label = f"{label}: {fmt} {data[fmt]}"
    tree = read_robot_file(path.parent / data[fmt], file_label, fmt)
    chain_problems = Problems(file_label, problems.strict)
    chain = build_urdf_chain(tree, data["base_link"], data["tip_link"], chain_problems)
    if chain_problems.items:
        raise DescriptionError(problems.items + chain_problems.items)
    file_gravity = tree.base_gravity(data["base_link"])
    if "gravity" not in data and file_gravity is not None:
        gravity = file_gravity
    movable_names = [j.name for j in chain.movable]
    for jname, override in overrides.items():
        if not isinstance(override, dict):
            problems.add(f"joints.{jname}", "must be a table ([joints.NAME] of flexibility values)")
        elif jname not in movable_names:
            problems.add(f"joints.{jname}", "is not a movable joint on the base-to-tip path "
                                            f"(movable joints: {', '.join(movable_names)})")
    joints = []
    for uj, body, origin, visuals in zip(chain.movable, chain.bodies, chain.origins, chain.visuals):
        override = overrides.get(uj.name, {})
        if not isinstance(override, dict):
            override = {}
        problems.unknown(override, JOINT_FIELDS, f"joints.{uj.name}")
        table = flex_defaults | _file_defaults(uj) | override
        flex = flex_values(problems, table, f"flexibility/joints.{uj.name}", {})
        kind = "prismatic" if uj.kind == "prismatic" else "revolute"
        joints.append(Joint(uj.name, origin[:3, :3], origin[:3, 3], uj.axis, body, kind=kind, visuals=visuals,
                            **({"limits": _file_range(uj)} | flex)))
    home = home_pose(problems, data, joints)
    problems.raise_if_any()
    check_chain(chain_problems, joints, chain.body_labels)
    chain_problems.raise_if_any()
    return Robot(name, with_identifiers(joints), gravity, label, digest, controller, zero, tree.notes + chain.notes,
                 tuple(problems.warnings + chain_problems.warnings),
                 conditions=resolve_conditions(data.get("conditions", {}), label), home=home,
                 tip_pose=chain.tip_pose)


def read_robot_file(path: Path, label: str, fmt: str) -> KinematicTree:
    """The tree of a URDF (urdf.py) or an MJCF file (mjcf.py, through MuJoCo's compiler)."""
    if fmt == "mjcf":
        from .mjcf import read_mjcf  # needs the optional `mujoco` package

        return read_mjcf(path, label)
    return read_urdf(path, label)


@dataclass
class UrdfChain:
    """The base-to-tip chain of a URDF with every other body merged into it."""

    movable: list[TreeJoint]
    bodies: list[Body]
    origins: list[np.ndarray]  # joint frame in the previous movable joint's frame (or the base)
    notes: tuple[str, ...]
    body_labels: list[str]  # `body of joint 'X' (links a, b)`, for the problems of merged bodies
    tip_pose: np.ndarray  # the tip link's frame in the last movable joint's frame
    visuals: list[tuple[Visual, ...]]  # each chain body's shapes in its joint frame (the tree's, moved)


def _path(tree: KinematicTree, base: str, tip: str, problems: Problems) -> list[TreeJoint]:
    for which, link in (("base_link", base), ("tip_link", tip)):
        if link not in tree.links:
            problems.add(which, f"no {'body' if tree.fmt == 'MJCF' else 'link'} named {link!r} in the {tree.fmt}")
    problems.raise_if_any()
    path = tree.joints_between(base, tip)
    if path is None:
        reachable = sorted(j.child for j in tree.joints if tree.joints_between(base, j.child) is not None)
        problems.add("tip_link", f"{tip!r} is not below base_link {base!r}; links below it: "
                                 f"{', '.join(reachable) or 'none'}")
        problems.raise_if_any()
    for j in path:
        if j.mimic and j.kind != "fixed":
            problems.add(f"joint {j.name!r}", "a mimic joint on the base-to-tip path is not supported (it is not "
                                              "an independent joint); choose a tip before it, or drop <mimic>")
        elif j.kind not in CHAIN_KINDS + ("fixed",):
            problems.add(f"joint {j.name!r}", f"a {j.kind or 'typeless'} joint on the base-to-tip path is not "
                                              "supported (only revolute, continuous, prismatic and fixed; "
                                              "MJCF hinge and slide)")
    return path


def build_urdf_chain(tree: KinematicTree, base: str, tip: str, problems: Problems) -> UrdfChain:
    """Movable joints on the base-to-tip path; everything else below `base` is locked at 0 and merged.

    The problems of every element that moves with the chain go to `problems` (not raised here).
    """
    path = _path(tree, base, tip, problems)
    movable = [j for j in path if j.kind != "fixed"]
    if not movable:
        problems.add("tip_link", "the base-to-tip path has no revolute, continuous or prismatic joint")
        return UrdfChain([], [], [], (), [], np.eye(4), [])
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
        for j in tree.children(parent):
            if j.name in on_path:
                for where, rule in j.problems:
                    problems.add(where, rule)
            elif idx >= 0:  # locked at 0 in a moving body: only where it puts its child matters
                for where, rule in j.problems:
                    if " origin " in f"{where} ":
                        problems.add(where, rule)
            if j.kind != "fixed" and j.name in on_path:
                owner[j.child] = (movable.index(j), np.eye(4))
            else:
                if j.kind != "fixed":
                    notes.append(f"joint {j.name} ({j.kind}{', mimic' if j.mimic else ''}) is not on the "
                                 f"{base}-{tip} path: locked at 0, its body merged into "
                                 f"{_owner_name(idx, movable, base)}")
                owner[j.child] = (idx, pose @ j.transform)
            order.append(j.child)
    parts: list[list[tuple[np.ndarray, Body]]] = [[] for _ in movable]
    members: list[list[str]] = [[] for _ in movable]
    shapes: list[list[Visual]] = [[] for _ in movable]
    for lname, (idx, pose) in owner.items():
        if idx < 0:
            continue
        members[idx].append(lname)
        shapes[idx] += [replace(v, rotation=pose[:3, :3] @ v.rotation, translation=pose[:3, :3] @ v.translation
                                + pose[:3, 3]) for v in tree.visuals.get(lname, [])]
        for where, rule in tree.link_problems.get(lname, []):
            problems.add(where, rule)
        if tree.links.get(lname) is not None:
            parts[idx].append((pose, tree.links[lname]))
    bodies = [merge_bodies(p) for p in parts]
    origins = [owner[m.parent][1] @ m.transform for m in movable]
    labels = [f"body of joint {m.name!r} (links {', '.join(names)})" for m, names in zip(movable, members)]
    return UrdfChain(movable, bodies, origins, tuple(notes), labels, owner[tip][1], [tuple(v) for v in shapes])


def _owner_name(idx: int, movable: list[TreeJoint], base: str) -> str:
    return base if idx < 0 else f"the body of {movable[idx].name}"


PROBE_FLEXIBILITY = {"stiffness": 1.0, "motor_inertia": 1.0, "motor_damping": 0.0, "link_damping": 0.0}


def chain_report(tree: KinematicTree, base: str, tip: str, strict: bool = False) -> tuple[list[str], list[str]]:
    """(errors, warnings) that `generate` would print for this chain (its rigid part: any valid
    flexibility table gives the same), without raising: what `inspect` shows per chain."""
    problems = Problems(tree.label or tree.path.name, strict)
    try:
        chain = build_urdf_chain(tree, base, tip, problems)
    except DescriptionError as exc:
        return list(exc.problems), []
    if not problems.items:
        joints = [Joint(uj.name, o[:3, :3], o[:3, 3], uj.axis, body, kind="prismatic" if uj.kind == "prismatic"
                        else "revolute", torque_limit=None, **PROBE_FLEXIBILITY)
                  for uj, body, o in zip(chain.movable, chain.bodies, chain.origins)]
        check_chain(problems, joints, chain.body_labels)
    return problems.items, problems.warnings
