"""The vendor-URDF corpus (tests/data/urdf/, origins in its README.md) and its check against Pinocchio.

`CHAINS` lists base-to-tip chains of real URDFs; `compare_chain` loads one through
flexjoint_gen (a TOML naming the URDF, placeholder flexibility) and compares D, C q', G,
Y P and the skew property of D' - 2C with Pinocchio's model of the same URDF, the joints off
the path locked at 0 (pin.buildReducedModel), at seeded random states.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexjoint_gen.description import load_robot

from .symbolic import derive_regressor

DATA = Path(__file__).resolve().parent.parent / "data" / "urdf"
ROBOTS = Path(__file__).resolve().parent.parent.parent / "robots"
PYB, ERD, RTB = "pybullet", "example-robot-data", "rtb-data"


@dataclass(frozen=True)
class Chain:
    id: str
    package: str  # folder under tests/data/urdf (the PyPI package), or "" for robots/
    rel: str
    base: str
    tip: str
    why: str

    @property
    def urdf(self) -> Path:
        return ROBOTS / self.rel if not self.package else DATA / self.package / self.rel


CHAINS = [
    Chain("panda_hand", "", "panda.urdf", "panda_link0", "panda_hand", "7R, two prismatic fingers locked"),
    Chain("panda_finger", "", "panda.urdf", "panda_link0", "panda_leftfinger", "7R + a prismatic finger on the path"),
    Chain("pyb_cartpole", PYB, "cartpole.urdf", "slideBar", "pole", "P + continuous"),
    Chain("pyb_pendulum5", PYB, "pendulum5.urdf", "world", "link4", "5 continuous"),
    Chain("pyb_a1_leg", PYB, "a1/a1.urdf", "trunk", "FR_toe", "quadruped leg, 3 legs locked"),
    Chain("pyb_mini_cheetah_leg", PYB, "mini_cheetah/mini_cheetah.urdf", "body", "toe_fr",
          "leg, vendor inertias miss the triangle inequality (warnings)"),
    Chain("pyb_laikago_leg", PYB, "laikago/laikago_toes.urdf", "chassis", "toeFR", "leg, zero inertias merged"),
    Chain("pyb_iiwa", PYB, "kuka_iiwa/model.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7", "industrial 7R"),
    Chain("pyb_xarm6", PYB, "xarm/xarm6_robot.urdf", "world", "link6", "6R, triangle misses (warnings)"),
    Chain("erd_go2_leg", ERD, "go2_description/urdf/go2.urdf", "base", "FL_foot", "leg, zero axes on fixed joints"),
    Chain("erd_solo12_leg", ERD, "solo_description/robots/solo12.urdf", "base_link", "FL_FOOT", "leg"),
    Chain("erd_double_pendulum", ERD, "double_pendulum_description/urdf/double_pendulum.urdf", "base_link", "link2",
          "2R"),
    Chain("erd_allegro_finger", ERD, "allegro_hand_description/urdf/allegro_right_hand.urdf", "palm_link",
          "link_3.0_tip", "4R finger, joint names like joint_0.0, 3 fingers locked"),
    Chain("erd_ur5", ERD, "ur_description/urdf/ur5_robot.urdf", "base_link", "tool0", "6R"),
    Chain("erd_z1", ERD, "z1_description/urdf/z1.urdf", "link00", "link06", "6R, gripper locked"),
    Chain("erd_so101", ERD, "so_arm_description/urdf/so101.urdf", "base_link", "gripper_frame_link",
          "5R, zero inertia, zero axis on a fixed joint"),
    Chain("erd_tiago_torso_arm", ERD, "tiago_description/robots/tiago.urdf", "torso_fixed_link", "arm_7_link",
          "P + 7R from a mid-tree base, head and base locked or above"),
    Chain("erd_tiago_arm", ERD, "tiago_description/robots/tiago.urdf", "torso_lift_link", "arm_7_link",
          "7R from a mid-tree base"),
    Chain("rtb_kr16", RTB, "xacro/kuka_description/kuka_kr16/urdf/kr16_2.urdf", "base_link", "tool0", "6R"),
    Chain("rtb_kr210", RTB, "xacro/kuka_description/kuka_kr210/urdf/kr210l150.urdf", "base_link", "tool0", "6R"),
]
# chains the math refuses (exit 2), with a word of the message
REFUSED = [
    (Chain("rtb_al5d", RTB, "xacro/lynxmotion_al5d_description/urdf/al5d_robot.urdf", "base", "link4",
           "point masses on the axes"), "D(q) is singular"),
    (Chain("rtb_puma560", RTB, "xacro/unimation_puma560_description/urdf/puma560_robot.urdf", "link1", "link7",
           "no <inertial> at all"), "every body of the chain is massless"),
]


def write_toml(chain: Chain, directory: Path) -> Path:
    """A description of the chain with placeholder flexibility, next to nothing: `urdf` is relative."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{chain.id}.toml"
    urdf = Path(os.path.relpath(chain.urdf, directory)).as_posix()
    path.write_text(f'name = "{chain.id}"\nurdf = "{urdf}"\nbase_link = "{chain.base}"\ntip_link = "{chain.tip}"\n'
                    "[flexibility]\nstiffness = 1000.0\nmotor_inertia = 0.1\nmotor_damping = 0.1\n"
                    "link_damping = 0.1\n", encoding="utf-8")
    return path


def _renamed_links(path: Path) -> tuple[str, dict[str, str]]:
    """URDF text with each link that shares a joint's name renamed: Pinocchio 4.1's buildReducedModel
    raises "Several frames match the filter" otherwise (ANYmal, Minitaur)."""
    root = ET.fromstring(path.read_bytes().rstrip(b"\x00"))
    joints = {j.get("name") for j in root.findall("joint")}
    renamed = {lk.get("name"): lk.get("name") + "__link" for lk in root.findall("link") if lk.get("name") in joints}
    for lk in root.findall("link"):
        lk.set("name", renamed.get(lk.get("name"), lk.get("name")))
    for j in root.findall("joint"):
        for tag in ("parent", "child"):
            e = j.find(tag)
            e.set("link", renamed.get(e.get("link"), e.get("link")))
    return ET.tostring(root, encoding="unicode"), renamed


def pinocchio_chain(chain: Chain, joint_names: list[str], gravity: np.ndarray):
    """Pinocchio's model of the URDF with every joint off the path locked at 0, gravity given in the base frame."""
    text, renamed = _renamed_links(chain.urdf)
    full = pin.buildModelFromXML(text)
    locked = [i for i in range(1, full.njoints) if full.names[i] not in set(joint_names)]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = model.getFrameId(renamed.get(chain.base, chain.base), pin.FrameType.BODY)
    model.gravity.linear = data.oMf[base].rotation @ gravity  # Pinocchio's world is the URDF root
    assert list(model.names[1:]) == joint_names, (list(model.names[1:]), joint_names)
    return model, model.createData()


def to_pin_q(model, q: np.ndarray) -> np.ndarray:
    """Angles -> Pinocchio's q (a continuous joint is (cos, sin))."""
    out = np.zeros(model.nq)
    for i in range(1, model.njoints):
        j = model.joints[i]
        if j.nq == 2:
            out[j.idx_q:j.idx_q + 2] = np.cos(q[j.idx_v]), np.sin(q[j.idx_v])
        else:
            out[j.idx_q] = q[j.idx_v]
    return out


def our_dynamics(robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> list[tuple[np.ndarray, ...]]:
    """Per state (rows of q, v, a): G, D, C (link friction taken out) and Y P (F_l q' in), read off the
    derived regressor at (q, 0, 0, 0), (q, 0, 0, e_k), (q, v, e_k, 0) and (q, v, v, a)."""
    model_s = derive_regressor(robot)
    evaluate = model_s.numeric(model_s.base_columns())
    p, fl, n = model_s.base.values, robot.flexibility("link_damping"), robot.n_joints
    count = q.shape[0]
    eye, zero = np.eye(n), np.zeros((n, n))
    rows = [(np.tile(q[s], (2 * n + 2, 1)), np.vstack([np.zeros((n + 1, n)), np.tile(v[s], (n + 1, 1))]),
             np.vstack([np.zeros((n + 1, n)), eye, v[s][None]]), np.vstack([np.zeros((1, n)), eye, zero, a[s][None]]))
            for s in range(count)]
    args = [np.vstack([r[k] for r in rows]) for k in range(4)]
    tau = (evaluate(*args) @ p).reshape(count, 2 * n + 2, n)
    out = []
    for s in range(count):
        g = tau[s, 0]
        out.append((g, (tau[s, 1:n + 1] - g).T, (tau[s, n + 1:2 * n + 1] - g - fl[None, :] * eye).T, tau[s, -1]))
    return out


def compare_chain(chain: Chain, directory: Path, seed: int, count: int = 20) -> dict[str, float]:
    """Worst error of D, C q', G, Y P and D' - 2C + (D' - 2C)^T over `count` seeded states,
    each max |ours - Pinocchio| / max(1, max |Pinocchio|) (tests/conftest.py assert_close's scale;
    for the skew check, relative to max(1, max |D'|))."""
    robot = load_robot(write_toml(chain, directory))
    fl, n = robot.flexibility("link_damping"), robot.n_joints
    model, data = pinocchio_chain(chain, [j.name for j in robot.joints], robot.gravity)
    rng = np.random.default_rng(seed)
    q, v, a = rng.uniform(-np.pi, np.pi, (count, n)), rng.normal(size=(count, n)), rng.normal(size=(count, n))
    ours = our_dynamics(robot, q, v, a)
    worst = dict.fromkeys(("D", "Cv", "G", "YP", "skew"), 0.0)

    def update(key, ours, ref, scale=None):
        scale = float(np.max(np.abs(ref))) if scale is None else scale
        worst[key] = max(worst[key], float(np.max(np.abs(ours - ref))) / max(1.0, scale))

    for s in range(count):
        qp = to_pin_q(model, q[s])
        g, d, c, yp = ours[s]
        d_pin = pin.crba(model, data, qp)
        d_pin = np.triu(d_pin) + np.triu(d_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(model, data, qp)
        update("D", d, d_pin)
        update("G", g, g_pin)
        update("Cv", c @ v[s], pin.nonLinearEffects(model, data, qp, v[s]) - g_pin)
        update("YP", yp, pin.rnea(model, data, qp, v[s], a[s]) + fl * v[s])
        c_pin = pin.computeCoriolisMatrix(model, data, qp, v[s])
        d_dot = c_pin + c_pin.T  # D' from Pinocchio (its C has D' = C + C^T)
        skew = d_dot - 2 * c
        update("skew", skew + skew.T, np.zeros((n, n)), float(np.max(np.abs(d_dot))))
    return worst | {"n": n, "kinds": "".join("P" if j.kind == "prismatic" else "R" for j in robot.joints),
                    "n_base": len(derive_regressor(robot).base.values), "warnings": len(robot.warnings)}
