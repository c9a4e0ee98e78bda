"""The MJCF corpus (tests/data/mjcf/, origins in its LICENSES.md) and its check against MuJoCo.

`MODELS` lists base-to-tip chains of real arm MJCF files; `compare_model` loads one through
flexjoint_gen (a TOML naming the MJCF, placeholder flexibility, no link damping beyond the file's)
and compares D, C q' + G, G and Y P with MuJoCo's own model of the same file: the mass matrix qM
(its armature taken out), the bias forces qfrc_bias and mj_inverse (armature times q'' taken out),
every joint off the path at 0 (ball and free joints at their reference pose), constraints, joint
springs and gravity compensation disabled.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from flexjoint_gen.description import load_robot
from flexjoint_gen.description.mjcf import compile_mjcf

from .corpus import our_dynamics

DATA = Path(__file__).resolve().parent.parent / "data" / "mjcf"


@dataclass(frozen=True)
class Model:
    id: str
    rel: str
    base: str
    tip: str
    why: str

    @property
    def path(self) -> Path:
        return DATA / self.rel


MODELS = [
    Model("rs_panda", "robosuite/panda/robot.xml", "link0", "right_hand", "Franka Panda 7R, meshes missing"),
    Model("rs_iiwa", "robosuite/iiwa/robot.xml", "fixed_base_link", "link_7",
          "KUKA iiwa 7R, static base inertia from a missing mesh"),
    Model("rs_sawyer", "robosuite/sawyer/robot.xml", "right_arm_base_link", "right_l6", "Sawyer 7R, head merged"),
    Model("rs_sawyer_mid", "robosuite/sawyer/robot.xml", "right_l1", "right_l6",
          "Sawyer 5R from a rotated mid-tree base (gravity not -z)"),
    Model("rs_jaco", "robosuite/jaco/robot.xml", "j2s7s300_link_0", "j2s7s300_link_7", "Kinova Jaco 7R"),
    Model("rs_kinova3", "robosuite/kinova3/robot.xml", "fixed_base_link", "Bracelet_Link",
          "Kinova Gen3 7R, continuous joints"),
    Model("rs_ur5e", "robosuite/ur5e/robot.xml", "fixed_base_link", "wrist_3_link", "UR5e 6R"),
    Model("rs_xarm7", "robosuite/xarm7/robot.xml", "base", "link7", "xArm7 7R"),
    Model("gym_pusher", "gymnasium/pusher.xml", "world", "r_wrist_roll_link",
          "PR2 arm 7R, armature and damping, no gravity, object slides locked"),
    Model("gym_reacher", "gymnasium/reacher.xml", "world", "fingertip", "2R, armature, geom-derived inertia"),
]
# refused on reading (exit 2), with a word of the message
REFUSED = [(Model("dm_jaco_arm", "dm_control/kinova/jaco_arm.xml", "b_base", "b_5", "inertia from missing meshes"),
            "take their inertia from the meshes")]


def write_toml(model: Model, directory: Path, extra: str = "") -> Path:
    """A description of the chain with placeholder flexibility (no link damping but the file's)."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{model.id}.toml"
    mjcf = Path(os.path.relpath(model.path, directory)).as_posix()
    path.write_text(f'name = "{model.id}"\nmjcf = "{mjcf}"\nbase_link = "{model.base}"\ntip_link = "{model.tip}"\n'
                    f"{extra}[flexibility]\nstiffness = 1000.0\nmotor_inertia = 0.1\nmotor_damping = 0.1\n"
                    "link_damping = 0.0\n", encoding="utf-8")
    return path


def mujoco_model(model: Model):
    """MuJoCo's model of the file (meshes stripped as the reader does), passive springs and constraints off."""
    mj, _, _ = compile_mjcf(model.path, model.id)
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_SPRING)
    mj.body_gravcomp[:] = 0
    return mj


def compare_model(model: Model, directory: Path, seed: int, count: int = 20) -> dict[str, float]:
    """Worst max |ours - MuJoCo| / max(1, max |MuJoCo|) of D, C q' + G, G and Y P over `count` seeded states."""
    robot = load_robot(write_toml(model, directory))
    n = robot.n_joints
    mj = mujoco_model(model)
    data = mujoco.MjData(mj)
    jids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in robot.joints]
    assert min(jids) >= 0, [j.name for j in robot.joints]
    qadr, dadr = [int(mj.jnt_qposadr[j]) for j in jids], [int(mj.jnt_dofadr[j]) for j in jids]
    armature = mj.dof_armature[dadr]
    base_q = mj.qpos0.copy()
    for j in range(mj.njnt):
        if mj.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            base_q[mj.jnt_qposadr[j]] = 0.0
    rng = np.random.default_rng(seed)
    q, v, a = rng.uniform(-np.pi, np.pi, (count, n)), rng.normal(size=(count, n)), rng.normal(size=(count, n))
    ours = our_dynamics(robot, q, v, a)
    worst = dict.fromkeys(("D", "bias", "G", "inverse"), 0.0)

    def update(key, mine, ref):
        worst[key] = max(worst[key], float(np.max(np.abs(mine - ref))) / max(1.0, float(np.max(np.abs(ref)))))

    full = np.zeros((mj.nv, mj.nv))
    for s in range(count):
        g, d, c, yp = ours[s]
        data.qpos[:] = base_q
        data.qpos[qadr] = q[s]
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        mujoco.mj_forward(mj, data)
        update("G", g, data.qfrc_bias[dadr])
        mujoco.mj_fullM(mj, data, full)
        update("D", d, full[np.ix_(dadr, dadr)] - np.diag(armature))
        data.qvel[dadr] = v[s]
        mujoco.mj_forward(mj, data)
        update("bias", g + c @ v[s], data.qfrc_bias[dadr])
        data.qacc[:] = 0.0  # mj_forward set every dof's
        data.qacc[dadr] = a[s]
        mujoco.mj_inverse(mj, data)
        update("inverse", yp, data.qfrc_inverse[dadr] - armature * a[s])
    return worst | {"n": n, "warnings": len(robot.warnings)}
