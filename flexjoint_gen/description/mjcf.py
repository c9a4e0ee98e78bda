"""Stage 1 (description): an MJCF file -> `KinematicTree` (tree.py), read through MuJoCo's own compiler.

The file is compiled by MuJoCo (the optional `mujoco` package), never parsed by hand, so
defaults, classes, `childclass`, every orientation form (quat, euler, axisangle, xyaxes,
zaxis), `fullinertia`/`diaginertia`, `autolimits` and `<include>` mean exactly what MuJoCo
means; the tree is read off the compiled `MjModel`.  Each MuJoCo body is a link named as
the body; a body with k joints gets k-1 massless intermediate links `body/joint`.  MuJoCo
moves a body about each joint's anchor `pos` by q - ref; the joint frame here is the body
frame shifted to the anchor and turned by -ref about the axis, so q is MuJoCo's qpos and
the link frame is the body frame shifted to the last anchor.  A body without joints hangs
from a fixed joint `body/weld`.  Hinges are revolute (continuous when unlimited), slides
prismatic; ball and free joints can only be locked (chain.py refuses them on the path).

Per joint: `armature` (> 0) is the default motor inertia D_m (MuJoCo's reflected rotor
inertia), `damping` (> 0) the link damping F_l, `range` the position limits, the joint's
`actuatorfrcrange` or else the force range of an actuator driving it (times its gear) the
torque limit.  Gravity is `<option gravity>` (tree.py expresses it in the base frame).
Passive joint springs (`stiffness`) and `frictionloss` are outside the model: noted.  The
primitive geoms of each link are kept (`visuals`) for the MJCF export's viewer geometry.

Missing meshes: when compiling fails on a mesh file, every mesh geom and mesh asset is
stripped and the model compiled again; that keeps the dynamics only where no body takes its
inertia from a mesh: such a body gets a problem (an error where it moves with the chain), and
a note says what was stripped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DescriptionError
from ..toolchain import mujoco_module
from .frames import homogeneous
from .model import Body, Visual
from .physics import negative_moment_problem
from .tree import Found, KinematicTree, TreeJoint

FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3  # mjtJoint
SHAPES = {2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box"}  # mjtGeom primitives
KINDS = {FREE: "free", BALL: "ball", SLIDE: "prismatic"}
TRN_JOINT = 0  # mjtTrn: an actuator on a joint
UNREAD = {"stiffness": "a passive joint spring (stiffness), not part of the flexible-joint model,",
          "frictionloss": "MuJoCo's dry friction (frictionloss; give coulomb_friction in [joints.NAME] if wanted)"}


def quat_matrix(quat) -> np.ndarray:
    """Rotation of a unit quaternion (w, x, y, z), MuJoCo's order."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by `angle` about the unit `axis` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _translation(v) -> np.ndarray:
    return homogeneous(np.eye(3), v)


def compile_mjcf(path: Path, label: str):
    """(MjModel, notes, bodies): MuJoCo's compiled model of the file, meshes stripped if their files are
    missing, and the bodies whose inertia came from the stripped meshes."""
    mujoco = mujoco_module(f"{label}: reading MJCF")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except (ValueError, OSError) as exc:
        raise DescriptionError([f"{label}: MuJoCo cannot read the file: {_first_line(exc)}"]) from None
    try:
        return spec.compile(), (), ()
    except ValueError as exc:
        message = _first_line(exc)
        if not spec.meshes or "mesh" not in str(exc).lower() and "opening file" not in str(exc).lower():
            raise DescriptionError([f"{label}: MuJoCo does not compile the file: {message}"]) from None
    return _compile_without_meshes(spec, label, message)


def _compile_without_meshes(spec, label: str, message: str):
    from_geoms = spec.compiler.inertiafromgeom == 1  # mjINERTIAFROMGEOM_TRUE: geoms override <inertial>
    uses = [g for g in spec.geoms if g.meshname]
    needy = tuple(sorted({g.parent.name for g in uses if from_geoms or not g.parent.explicitinertial}))
    files = sorted({m.file for m in spec.meshes if m.file})
    for geom in uses:
        spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise DescriptionError([f"{label}: MuJoCo does not compile the file ({message}), nor without its meshes "
                                f"({_first_line(exc)})" + (f"; {', '.join(needy)} take their inertia from the "
                                                           "meshes: provide the mesh files" if needy else "")]) \
            from None
    shown = ", ".join(files[:3]) + (f" and {len(files) - 3} more" if len(files) > 3 else "")
    rest = (f"the inertia of {', '.join(needy)} came from them (refused where it moves with the chain)" if needy
            else "every body's inertia is explicit, so the dynamics are the file's")
    return model, (f"meshes not found ({shown}): {len(uses)} mesh geoms stripped; {rest}",), needy


def _first_line(exc: Exception) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return "; ".join(lines[:2]) if lines else type(exc).__name__


def read_mjcf(path: str | Path, label: str | None = None) -> KinematicTree:
    """The kinematic tree of an MJCF file (DescriptionError if MuJoCo cannot read or compile it)."""
    path = Path(path)
    label = label or path.name
    if not path.is_file():
        raise DescriptionError([f"{label}: cannot read file (no such file; looked in {path.absolute()})"])
    model, notes, needy = compile_mjcf(path, label)
    mujoco = mujoco_module(f"{label}: reading MJCF")
    names = [model.body(i).name or f"body{i}" for i in range(model.nbody)]
    links: dict[str, Body | None] = {}
    link_problems: dict[str, Found] = {}
    joints: list[TreeJoint] = []
    limits = _torque_limits(model)
    anchor_of: dict[int, np.ndarray] = {0: np.zeros(3)}  # body -> its link frame's origin in the body frame
    extra: list[tuple[str, str]] = []  # (attribute, joint) of what the model leaves out
    for b in range(1, model.nbody):
        parent = int(model.body_parentid[b])
        offset = _translation(-anchor_of[parent]) @ homogeneous(quat_matrix(model.body_quat[b]), model.body_pos[b])
        link = names[parent]
        first, count = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        previous = np.zeros(3)
        for k in range(count):
            jid = first + k
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, jid) or f"{names[b]}/joint{k}"
            child = names[b] if k == count - 1 else f"{names[b]}/{jname}"
            joint = _joint(model, jid, jname, link, child, limits, extra)
            anchor = np.array(model.jnt_pos[jid], dtype=float)
            joint.transform = (offset if k == 0 else _translation(-previous)) @ _translation(anchor) @ joint.transform
            joints.append(joint)
            if child != names[b]:
                links[child] = None
            link, previous = child, anchor
        anchor_of[b] = previous
        if count == 0:
            joints.append(TreeJoint(f"{names[b]}/weld", "fixed", link, names[b], offset, np.array([1.0, 0.0, 0.0]),
                                    None))
        links[names[b]], link_problems[names[b]] = _body(model, b, previous, f"body {names[b]!r}")
        if names[b] in needy:
            link_problems[names[b]].append((f"body {names[b]!r} inertia", "taken from a mesh whose file is "
                                            "missing: provide the mesh files or an explicit <inertial>"))
    links = {names[0]: _body(model, 0, np.zeros(3), "world")[0]} | links
    notes = notes + tuple(f"{UNREAD[key]} on joints {', '.join(j for k, j in extra if k == key)}: not read"
                          for key in UNREAD if any(k == key for k, _ in extra))
    gravity = np.array(model.opt.gravity, dtype=float)
    visuals = {names[b]: _shapes(model, b, anchor_of[b]) for b in range(model.nbody)}
    return KinematicTree(_model_name(model, path), path, links, joints,
                         names[0], label, link_problems, "MJCF", gravity, notes, visuals)


def _shapes(model, b: int, anchor: np.ndarray) -> list[Visual]:
    """The primitive geoms of body b in its link frame (meshes, planes and height fields left out)."""
    out = []
    for g in np.flatnonzero(model.geom_bodyid == b):
        kind = SHAPES.get(int(model.geom_type[g]))
        if kind is None:
            continue
        mat = int(model.geom_matid[g])
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
        out.append(Visual(kind, tuple(float(v) for v in model.geom_size[g]), quat_matrix(model.geom_quat[g]),
                          np.array(model.geom_pos[g], dtype=float) - anchor, tuple(float(v) for v in rgba)))
    return out


def _model_name(model, path: Path) -> str:
    name = bytes(model.names).split(b"\0", 1)[0].decode("utf-8", "replace")
    return name or path.stem


def _body(model, b: int, anchor: np.ndarray, where: str) -> tuple[Body | None, Found]:
    """The body in its link frame (the body frame shifted to its last joint's anchor)."""
    found: Found = []
    mass = float(model.body_mass[b])
    rot = quat_matrix(model.body_iquat[b])
    inertia = rot @ np.diag(model.body_inertia[b]) @ rot.T
    rule = negative_moment_problem(inertia)
    if rule:
        found.append((f"{where} inertia", rule))
    if mass == 0 and not np.any(inertia):
        return None, found
    return Body(mass, np.array(model.body_ipos[b], dtype=float) - anchor, inertia), found


def _joint(model, jid: int, name: str, parent: str, child: str, torque_limits: dict,
           notes: list[tuple[str, str]]) -> TreeJoint:
    """One joint; `transform` holds only the -ref turn (the caller puts the body offset and anchor in front)."""
    kind = int(model.jnt_type[jid])
    axis = np.array(model.jnt_axis[jid], dtype=float)
    axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 0 else np.array([0.0, 0.0, 1.0])
    ref = float(model.qpos0[model.jnt_qposadr[jid]]) if kind in (HINGE, SLIDE) else 0.0
    turn = np.eye(4)
    if kind == HINGE:
        turn[:3, :3] = axis_angle(axis, -ref)
    elif kind == SLIDE:
        turn[:3, 3] = -ref * axis
    limited = bool(model.jnt_limited[jid]) and kind in (HINGE, SLIDE)
    dof = int(model.jnt_dofadr[jid])
    label = KINDS.get(kind, "revolute" if limited else "continuous")
    if kind in (HINGE, SLIDE):
        for key, value in (("stiffness", model.jnt_stiffness[jid]), ("frictionloss", model.dof_frictionloss[dof])):
            if float(value) > 0:
                notes.append((key, name))
    armature = float(model.dof_armature[dof])
    damping = float(model.dof_damping[dof])
    return TreeJoint(name, label, parent, child, turn, axis,
                     (float(model.jnt_range[jid][0]), float(model.jnt_range[jid][1])) if limited else None,
                     effort=torque_limits.get(jid), damping=damping if damping > 0 and kind in (HINGE, SLIDE) else None,
                     motor_inertia=armature if armature > 0 and kind in (HINGE, SLIDE) else None)


def _torque_limits(model) -> dict[int, float]:
    """joint id -> |torque| limit: the joint's actuatorfrcrange, else its actuators' force range times the gear."""
    out: dict[int, float] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) != TRN_JOINT or not model.actuator_forcelimited[a]:
            continue
        jid = int(model.actuator_trnid[a][0])
        lo, hi = model.actuator_forcerange[a]
        value = min(abs(float(lo)), abs(float(hi))) * abs(float(model.actuator_gear[a][0]))
        if value > 0:
            out[jid] = min(out.get(jid, value), value)
    for jid in range(model.njnt):
        if model.jnt_actfrclimited[jid]:
            lo, hi = model.jnt_actfrcrange[jid]
            value = min(abs(float(lo)), abs(float(hi)))
            if value > 0:
                out[jid] = value
    return out
