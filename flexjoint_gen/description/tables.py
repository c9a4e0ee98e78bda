"""Stage 1 (description): a DH or modified-DH `[[links]]` table -> `Robot`.

Each table row becomes one joint in the URDF convention of model.py: the DH
link transform is split as pre * Motion(q) * post, the joint frame is the frame
in which the joint moves, and the body (given in the DH link frame) is moved
into it.  A revolute row turns by theta = q + theta_offset; a prismatic row
(`type = "prismatic"`) slides by d = q + d with theta = theta_offset fixed:
both move along or about z of the joint frame, so pre and post are the same.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .conditions import resolve_conditions
from .frames import homogeneous, rot
from .model import JOINT_KINDS, LINK_FIELDS, Body, Joint, Robot, identifiers
from .physics import check_chain, negative_moment_problem
from .problems import (
    TOP_DH_FIELDS,
    Problems,
    check_unique_names,
    common_top,
    flex_values,
    home_pose,
    inertia_matrix,
    strict_flag,
)


def _dh_frames(convention: str, a: float, alpha: float, d: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """(pre, post) such that the link transform is pre * Motion(q) * post.

    Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha); modified DH (Craig):
    Rx(alpha) Tx(a) Rz(theta) Tz(d); theta = q + offset (revolute) or d + q
    (prismatic).  Rz commutes with Tz.
    """
    tz = homogeneous(np.eye(3), [0, 0, d])
    rz_off = homogeneous(rot("z", offset), [0, 0, 0])
    tx = homogeneous(np.eye(3), [a, 0, 0])
    rx = homogeneous(rot("x", alpha), [0, 0, 0])
    if convention == "dh":
        return tz @ rz_off, tx @ rx
    return rx @ tx @ tz @ rz_off, np.eye(4)


def with_identifiers(joints: list[Joint]) -> tuple[Joint, ...]:
    return tuple(replace(j, identifier=ident) for j, ident in zip(joints, identifiers([j.name for j in joints])))


def _name(problems: Problems, link: dict, i: int, where: str) -> str:
    value = link.get("name", f"joint{i + 1}")
    if not isinstance(value, str) or not value.strip():
        problems.add(f"{where}.name", f"must be a non-empty string, got {value!r}")
        return f"joint{i + 1}"
    return value


def load_table_description(data: dict, label: str, digest: str, strict: bool = False) -> Robot:
    problems = Problems(label)
    problems.strict = strict_flag(problems, data, strict)
    problems.unknown(data, TOP_DH_FIELDS, "")
    name, gravity, zero, controller = common_top(problems, data)
    convention = data.get("convention")
    if convention not in ("dh", "mdh"):
        problems.add("convention", f"must be \"dh\" or \"mdh\", got {convention!r}")
        convention = "mdh"
    links = data.get("links")
    if not isinstance(links, list) or not links or not all(isinstance(x, dict) for x in links):
        problems.add("links", "must be a non-empty array of tables ([[links]])")
        problems.raise_if_any()
    joints = []
    previous_post = np.eye(4)
    for i, link in enumerate(links):
        where = f"links[{i}]"
        problems.unknown(link, LINK_FIELDS + ("name",), where)
        jname = _name(problems, link, i, where)
        kind = link.get("type", "revolute")
        if kind not in JOINT_KINDS:
            problems.add(f"{where}.type", f"must be \"revolute\" or \"prismatic\", got {kind!r}")
            kind = "revolute"
        a, alpha, d, offset = (problems.number(link, k, where, default=0.0)
                               for k in ("a", "alpha", "d", "theta_offset"))
        mass = problems.number(link, "mass", where, nonneg=True)
        com = problems.vector(link, "com", where, 3)
        inertia = inertia_matrix(*problems.vector(link, "inertia", where, 6))
        rule = negative_moment_problem(inertia)
        if rule:
            problems.add(f"{where}.inertia", rule)
        flex = flex_values(problems, link, where, {})
        pre, post = _dh_frames(convention, a, alpha, d, offset)
        origin = previous_post @ pre
        # the body frame is the joint frame; the DH link frame is body * post
        with np.errstate(invalid="ignore"):  # a non-finite value is reported above, not warned about
            body = Body(mass, post[:3, :3] @ com + post[:3, 3], post[:3, :3] @ inertia @ post[:3, :3].T)
        joints.append(Joint(jname, origin[:3, :3], origin[:3, 3], np.array([0.0, 0.0, 1.0]), body, kind=kind,
                            **flex))
        previous_post = post
    check_unique_names(problems, [j.name for j in joints])
    home = home_pose(problems, data, joints)
    if not problems.items:
        check_chain(problems, joints, [f"links[{i}] ({j.name})" for i, j in enumerate(joints)])
    problems.raise_if_any()
    return Robot(name, with_identifiers(joints), gravity, label, digest, controller, zero,
                 warnings=tuple(problems.warnings), conditions=resolve_conditions(data.get("conditions", {}), label),
                 home=home, tip_pose=previous_post)
