"""Stage 1 (description), run backwards: a `Robot` as URDF text (bodies merged, flexibility dropped).

For other tools: Pinocchio reads it, so the tests and benchmarks compare the
derived regressor against Pinocchio's on exactly the chain the generator saw.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from .frames import matrix_rpy
from .model import Robot


def _fmt(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _xyz(values) -> str:
    return " ".join(map(_fmt, values))


def to_urdf(robot: Robot) -> str:
    """The chain as URDF text: one revolute or prismatic joint and one body per chain joint, base link "base".

    A massless body keeps its rotational inertia (a rotor on a massless link) in its `<inertial>`.
    """
    lines = ['<?xml version="1.0"?>', f'<robot name={quoteattr(robot.name)}>', '  <link name="base"/>']
    parent = "base"
    for i, j in enumerate(robot.joints):
        child = f"body{i + 1}"
        b = j.body
        inertial = ""
        if b.mass > 0 or np.any(b.inertia != 0):
            ii = b.inertia
            inertial = (f'\n    <inertial>\n      <origin xyz="{_xyz(b.com)}" rpy="0 0 0"/>\n'
                        f'      <mass value="{_fmt(b.mass)}"/>\n'
                        f'      <inertia ixx="{_fmt(ii[0, 0])}" iyy="{_fmt(ii[1, 1])}" izz="{_fmt(ii[2, 2])}" '
                        f'ixy="{_fmt(ii[0, 1])}" ixz="{_fmt(ii[0, 2])}" iyz="{_fmt(ii[1, 2])}"/>\n    </inertial>\n  ')
        lines.append(f'  <link name="{child}">{inertial}</link>')
        rpy = matrix_rpy(j.rotation)
        span = 2 * math.pi if j.kind == "revolute" else 10.0
        lower, upper = j.limits or (-span, span)
        effort = _fmt(j.torque_limit) if j.torque_limit is not None else "0"
        # revolute (not continuous) so that other tools use one angle per joint
        lines.append(f'  <joint name={quoteattr(j.name)} type="{j.kind}">\n'
                     f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                     f'    <origin xyz="{_xyz(j.translation)}" rpy="{_xyz(rpy)}"/>\n'
                     f'    <axis xyz="{_xyz(j.axis)}"/>\n'
                     f'    <limit lower="{_fmt(lower)}" upper="{_fmt(upper)}" effort="{effort}" velocity="0"/>\n'
                     '  </joint>')
        parent = child
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
