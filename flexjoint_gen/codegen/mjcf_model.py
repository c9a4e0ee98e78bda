"""Stage 4 (codegen): the flexible-joint arm as an MJCF model, `generated/<robot>/<robot>.xml`.

The model MuJoCo simulates is the plant of eqs 1-2 of Chien & Huang's "Adaptive Control of
Flexible Joint Robot Manipulators" exactly:

* the link chain as the description has it: one body per joint (`<joint>_link`, its frame the
  joint frame, its inertial explicit), each link joint named as the package's JOINT_NAMES with
  the link damping F_l as `damping`, no armature, no limit;
* one rotor per joint: a body on the world with a hinge `<joint>_motor` through its centre of
  mass, rotational inertia D_m about that axis (so its kinetic energy is exactly D_m/2 q_m'^2:
  no gyroscopic coupling with the links, the model's assumption) and the motor damping B_m; a
  prismatic joint's rotor is a slider of mass D_m on an axis normal to gravity;
* one fixed tendon `<joint>_spring` of length q_m - q (coefficients +1 rotor, -1 link joint) and
  stiffness K: its force -K (q_m - q) acts on the rotor and +K (q_m - q) on the link, the spring
  torques of eqs 1 and 2;
* one motor actuator `<joint>_motor` on each rotor hinge (gear 1: its control is u in N m or N,
  clamped to the torque limit where the description has one);
* gravity, RK4, contacts off, every geom without contact; for the viewer the description's own
  shapes where it has them (an MJCF's primitive geoms, description/mjcf.py), else capsules between
  the joint origins.

Every number is written with repr (shortest round-trip), so the file holds the description's
doubles exactly (MuJoCo's own XML writer keeps 6 significant digits).  A description's Coulomb
friction is not written: MuJoCo's `frictionloss` is a constraint-based dry friction, not the
smooth tanh model of description/friction.py (docs/mujoco.md).
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from .. import __version__
from ..description import Robot
from ..description.controller_table import ArmData, fastest_mode
from ..description.physics import mass_matrix

OMEGA_H = 1.0  # timestep h with h omega_max <= 1 (RK4 is stable to 2.8)


def _num(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def matrix_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, the largest pivot)."""
    trace = float(np.trace(r))
    pivots = [trace, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(pivots))
    if k == 0:
        s = 2 * math.sqrt(1 + trace)
        q = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif k == 1:
        s = 2 * math.sqrt(1 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif k == 2:
        s = 2 * math.sqrt(1 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2 * math.sqrt(1 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4]
    return np.array(q)


def export_timestep(robot: Robot, Ts: float) -> float:
    """Ts / m, the fewest substeps m with h omega_max <= OMEGA_H (the stiffest spring mode at q = 0)."""
    arm = ArmData(robot.name, robot.n_joints, (), np.zeros(0), robot.flexibility("stiffness"),
                  robot.flexibility("motor_inertia"), mass_matrix(robot.joints, np.zeros(robot.n_joints)))
    return Ts / max(1, math.ceil(Ts * fastest_mode(arm) / OMEGA_H))


def _normal_to(g: np.ndarray) -> np.ndarray:
    """A unit axis normal to gravity (a prismatic rotor feels no weight along it)."""
    if not np.any(g):
        return np.array([1.0, 0.0, 0.0])
    trial = np.array([1.0, 0.0, 0.0]) if abs(g[0]) < 0.9 * np.linalg.norm(g) else np.array([0.0, 1.0, 0.0])
    axis = np.cross(g, trial)
    return axis / np.linalg.norm(axis)


def mjcf_text(robot: Robot, Ts: float) -> str:
    """The MJCF model of the flexible-joint arm (module docstring), timestep `export_timestep`."""
    joints = robot.joints
    names = [j.name for j in joints]
    reach = sum(float(np.linalg.norm(j.translation)) for j in joints) or 1.0
    radius = _num(0.02 * reach)
    lines = [f"<!-- The flexible-joint arm {robot.name} for MuJoCo: written by flexjoint_gen {__version__} from "
             f"{robot.source}. -->",
             f"<mujoco model={quoteattr(robot.name)}>",
             '  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>',
             f'  <option gravity="{_vec(robot.gravity)}" integrator="RK4" '
             f'timestep="{_num(export_timestep(robot, Ts))}">',
             '    <flag contact="disable"/>',
             "  </option>",
             '  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>',
             "  <worldbody>"]
    indent = "    "
    for k, j in enumerate(joints):
        kind = "slide" if j.kind == "prismatic" else "hinge"
        b = j.body
        lines.append(f'{indent}<body name={quoteattr(j.name + "_link")} pos="{_vec(j.translation)}" '
                     f'quat="{_vec(matrix_quat(j.rotation))}">')
        lines.append(f'{indent}  <joint name={quoteattr(j.name)} type="{kind}" axis="{_vec(j.axis)}" '
                     f'damping="{_num(j.link_damping)}" armature="0" limited="false"/>')
        i = b.inertia
        lines.append(f'{indent}  <inertial pos="{_vec(b.com)}" mass="{_num(b.mass)}" '
                     f'fullinertia="{_vec([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"/>')
        end = joints[k + 1].translation if k + 1 < len(joints) else b.com
        for v in j.visuals:
            lines.append(f'{indent}  <geom type="{v.kind}" size="{_vec(v.size)}" pos="{_vec(v.translation)}" '
                         f'quat="{_vec(matrix_quat(v.rotation))}" rgba="{_vec(v.rgba)}" mass="0"/>')
        if not j.visuals and np.linalg.norm(end) > 1e-9:
            lines.append(f'{indent}  <geom type="capsule" fromto="0 0 0 {_vec(end)}" size="{radius}" mass="0"/>')
        elif not j.visuals:
            lines.append(f'{indent}  <geom type="sphere" size="{radius}" mass="0"/>')
        indent += "  "
    for k in range(len(joints) - 1, -1, -1):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    slide_axis = _normal_to(np.asarray(robot.gravity, dtype=float))
    for j in joints:
        dm = _num(j.motor_inertia)
        kind, axis = ("slide", _vec(slide_axis)) if j.kind == "prismatic" else ("hinge", "0 0 1")
        lines += [f'    <body name={quoteattr(j.name + "_rotor")}>',
                  f'      <joint name={quoteattr(j.name + "_motor")} type="{kind}" axis="{axis}" '
                  f'damping="{_num(j.motor_damping)}" armature="0" limited="false"/>',
                  f'      <inertial pos="0 0 0" mass="{dm if kind == "slide" else "1"}" diaginertia="{dm} {dm} {dm}"/>',
                  "    </body>"]
    lines += ["  </worldbody>", "  <tendon>"]
    for j in joints:
        lines += [f'    <fixed name={quoteattr(j.name + "_spring")} stiffness="{_num(j.stiffness)}" '
                  'springlength="0 0" limited="false">',
                  f'      <joint joint={quoteattr(j.name + "_motor")} coef="1"/>',
                  f"      <joint joint={quoteattr(j.name)} coef=\"-1\"/>",
                  "    </fixed>"]
    lines += ["  </tendon>", "  <actuator>"]
    for j in joints:
        limit = (f' forcelimited="true" forcerange="{_num(-j.torque_limit)} {_num(j.torque_limit)}"'
                 if j.torque_limit is not None else ' forcelimited="false"')
        lines.append(f'    <motor name={quoteattr(j.name + "_motor")} joint={quoteattr(j.name + "_motor")} gear="1" '
                     f'ctrllimited="false"{limit}/>')
    lines += ["  </actuator>", "</mujoco>"]
    coulomb = [n for n, j in zip(names, joints) if j.coulomb_friction]
    if coulomb:
        lines.insert(1, f"<!-- Coulomb friction of {', '.join(coulomb)} not written (MuJoCo's frictionloss is "
                        "another model; docs/mujoco.md) -->")
    return "\n".join(lines) + "\n"
