"""Stage 1 (description): a DH or modified-DH `[[links]]` table -> `Robot`.

Each table row becomes one joint in the URDF convention of model.py: the DH
link transform is split as pre * Rz(q) * post, the joint frame is the frame
in which the joint turns, and the body (given in the DH link frame) is moved
into it.
"""

from __future__ import annotations

import numpy as np

from .frames import homogeneous, rot
from .model import LINK_FIELDS, Body, Joint, Robot
from .problems import (
    TOP_DH_FIELDS,
    Problems,
    check_inertia,
    check_unique_names,
    common_top,
    flex_values,
    inertia_matrix,
)


def _dh_frames(convention: str, a: float, alpha: float, d: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """(pre, post) such that the link transform is pre * Rz(q) * post.

    Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha); modified DH (Craig):
    Rx(alpha) Tx(a) Rz(theta) Tz(d); theta = q + offset.  Rz commutes with Tz.
    """
    tz = homogeneous(np.eye(3), [0, 0, d])
    rz_off = homogeneous(rot("z", offset), [0, 0, 0])
    tx = homogeneous(np.eye(3), [a, 0, 0])
    rx = homogeneous(rot("x", alpha), [0, 0, 0])
    if convention == "dh":
        return tz @ rz_off, tx @ rx
    return rx @ tx @ tz @ rz_off, np.eye(4)


def load_table_description(data: dict, label: str, digest: str) -> Robot:
    problems = Problems(label)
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
        jname = problems.identifier(link.get("name", f"joint{i + 1}"), f"{where}.name")
        a, alpha, d, offset = (problems.number(link, k, where, default=0.0)
                               for k in ("a", "alpha", "d", "theta_offset"))
        mass = problems.number(link, "mass", where, positive=True)
        com = problems.vector(link, "com", where, 3)
        inertia = inertia_matrix(*problems.vector(link, "inertia", where, 6))
        check_inertia(problems, inertia, f"{where}.inertia")
        flex = flex_values(problems, link, where, {})
        pre, post = _dh_frames(convention, a, alpha, d, offset)
        origin = previous_post @ pre
        # the body frame is the joint frame; the DH link frame is body * post
        with np.errstate(invalid="ignore"):  # a non-finite value is reported above, not warned about
            body = Body(mass, post[:3, :3] @ com + post[:3, 3], post[:3, :3] @ inertia @ post[:3, :3].T)
        joints.append(Joint(jname, origin[:3, :3], origin[:3, 3], np.array([0.0, 0.0, 1.0]), body, **flex))
        previous_post = post
    check_unique_names(problems, [j.name for j in joints])
    problems.raise_if_any()
    return Robot(name, tuple(joints), gravity, label, digest, controller, zero)

