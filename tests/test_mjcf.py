"""MJCF input (description/mjcf.py): real arm models against MuJoCo's own dynamics of the same file.

Each chain of tests/support/mjcf_corpus.py is loaded as `generate` loads it (through MuJoCo's
compiler, meshes stripped where their files are missing) and its derived regressor compared with
MuJoCo's model of the same file at 20 seeded states: D vs qM (armature out), C q' + G vs
qfrc_bias, G, and Y P + F_l q' vs mj_inverse (armature q'' out), 1e-9 relative.  A hand-written
model covers what the vendor files do not: two joints in one body, joint anchors, `ref`,
`childclass`, euler frames, `fullinertia`, forcerange with a gear and actuatorfrcrange.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.imports import without_module
from support.mjcf_corpus import DATA, MODELS, REFUSED, Model, compare_model, write_toml

from flexjoint_gen.cli import main
from flexjoint_gen.description import load_robot
from flexjoint_gen.errors import ConfigError, DescriptionError

RTOL = 1e-9
SEED = 20240619
FAST = {"gym_reacher", "rs_sawyer_mid", "rs_ur5e"}
PARAMS = [pytest.param(m, id=m.id, marks=() if m.id in FAST else pytest.mark.slow) for m in MODELS]

HANDMADE = """<mujoco model="handmade">
  <compiler angle="degree" autolimits="true"/>
  <option gravity="0.3 -1.2 -9.7"/>
  <default>
    <default class="arm"><joint damping="0.25" armature="0.02"/></default>
  </default>
  <worldbody>
    <body name="base" pos="0.1 0 0.2" euler="10 20 30" childclass="arm">
      <body name="a" pos="0 0.1 0.3" quat="0.9 0.1 0.3 -0.2">
        <joint name="j1" type="hinge" axis="0 0 1" pos="0.05 0 0.01" ref="15" range="-90 120"/>
        <joint name="j2" type="hinge" axis="1 1 0" pos="0 -0.04 0.02" ref="-20"/>
        <inertial pos="0.02 0.03 0.1" mass="1.3" fullinertia="0.02 0.03 0.025 0.001 -0.002 0.003"/>
        <body name="b" pos="0.3 0 0" axisangle="0 1 0 40">
          <joint name="j3" type="slide" axis="0 1 1" pos="0.1 0 0" ref="0.05" damping="0"/>
          <inertial pos="0.1 0 0.02" mass="0.7" diaginertia="0.004 0.005 0.006"/>
          <body name="side" pos="0 0.1 0">
            <joint name="side_hinge" axis="1 0 0"/>
            <inertial pos="0 0.05 0" mass="0.2" diaginertia="0.001 0.001 0.001"/>
          </body>
          <body name="c" pos="0.25 0 0" xyaxes="0 1 0 -1 0 0">
            <joint name="j4" axis="0 0 1" actuatorfrcrange="-7 9"/>
            <inertial pos="0.05 0 0" mass="0.4" diaginertia="0.002 0.002 0.001"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1" gear="2" forcerange="-30 25"/>
  </actuator>
</mujoco>
"""


def handmade(tmp_path) -> Model:
    path = tmp_path / "handmade.xml"
    path.write_text(HANDMADE, encoding="utf-8")
    return Model("handmade", str(path), "base", "c", "hand-written")


def test_corpus_is_large_enough():
    files = {m.path for m in MODELS}
    assert len(files) >= 6 and len(MODELS) >= 8
    licences = (DATA / "LICENSES.md").read_text(encoding="utf-8")
    for f in files | {m.path for m, _ in REFUSED}:
        assert f.relative_to(DATA).as_posix() in licences, f


@pytest.mark.parametrize("model", PARAMS)
def test_mjcf_chain_matches_mujoco(model, tmp_path):
    worst = compare_model(model, tmp_path, SEED)
    bad = {k: v for k, v in worst.items() if k in ("D", "bias", "G", "inverse") and v > RTOL}
    assert not bad, f"{model.id}: {bad} > {RTOL} (seed={SEED}; replay with numpy.random.default_rng({SEED}))"


def test_handmade_model_matches_mujoco(tmp_path):
    """Two joints in one body, anchors, ref, childclass, euler/axisangle/xyaxes, fullinertia, a locked branch."""
    worst = compare_model(handmade(tmp_path), tmp_path, SEED)
    bad = {k: v for k, v in worst.items() if k in ("D", "bias", "G", "inverse") and v > RTOL}
    assert not bad, f"handmade: {bad} > {RTOL} (seed={SEED})"


def test_mjcf_values_become_the_joint_defaults(tmp_path):
    robot = load_robot(write_toml(handmade(tmp_path), tmp_path))
    assert [j.name for j in robot.joints] == ["j1", "j2", "j3", "j4"]
    assert [j.kind for j in robot.joints] == ["revolute", "revolute", "prismatic", "revolute"]
    assert [j.motor_inertia for j in robot.joints] == [0.02, 0.02, 0.02, 0.02]  # armature, by class
    assert [j.link_damping for j in robot.joints] == [0.25, 0.25, 0.0, 0.25]  # damping (0: [flexibility]'s 0)
    assert robot.joints[0].torque_limit == 50.0  # min |forcerange| 25 times gear 2
    assert robot.joints[3].torque_limit == 7.0  # actuatorfrcrange
    assert robot.joints[1].torque_limit is None
    assert robot.joints[0].limits == pytest.approx((-math.pi / 2, 2 * math.pi / 3))  # degrees compiled
    assert any("side_hinge" in note and "locked at 0" in note for note in robot.notes)
    # gravity: the MJCF's, in the base frame (euler 10 20 30 deg, xyz order)
    g = np.array([0.3, -1.2, -9.7])
    assert np.linalg.norm(robot.gravity) == pytest.approx(np.linalg.norm(g))
    assert not np.allclose(robot.gravity, g)
    over = write_toml(handmade(tmp_path), tmp_path, 'gravity = [0.0, 0.0, -9.81]\n[joints.j1]\nmotor_inertia = 0.5\n'
                      "torque_limit = 3.0\nlink_damping = 0.0\n")
    robot = load_robot(over)
    assert robot.gravity.tolist() == [0.0, 0.0, -9.81]
    assert (robot.joints[0].motor_inertia, robot.joints[0].torque_limit, robot.joints[0].link_damping) == (0.5, 3.0, 0)


@pytest.mark.parametrize("model, words", REFUSED, ids=[m.id for m, _ in REFUSED])
def test_mjcf_whose_inertia_is_in_missing_meshes_is_refused(model, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["generate", str(write_toml(model, tmp_path)), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("joint, kind", [('<freejoint name="float"/>', "free"),
                                         ('<joint name="float" type="ball"/>', "ball")])
def test_free_and_ball_joints_on_the_path_are_refused(joint, kind, tmp_path, capsys):
    (tmp_path / "arm.xml").write_text(f"""<mujoco><worldbody><body name="a">{joint}
        <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><body name="b" pos="0 0 1"><joint name="h"/>
        <inertial pos="0 0 0.5" mass="1" diaginertia="1 1 1"/></body></body></worldbody></mujoco>""")
    (tmp_path / "arm.toml").write_text('name = "arm"\nmjcf = "arm.xml"\nbase_link = "world"\ntip_link = "b"\n'
                                       "[flexibility]\nstiffness = 10.0\nmotor_inertia = 0.1\nmotor_damping = 0.1\n"
                                       "link_damping = 0.1\n")
    assert main(["generate", str(tmp_path / "arm.toml"), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and f"a {kind} joint on the base-to-tip path is not supported" in lines[0], err
    # below the free joint it is an arm
    (tmp_path / "arm.toml").write_text((tmp_path / "arm.toml").read_text().replace('"world"', '"a"'))
    assert [j.name for j in load_robot(tmp_path / "arm.toml").joints] == ["h"]


def test_broken_mjcf_is_one_line(tmp_path, capsys):
    (tmp_path / "arm.xml").write_text("<mujoco><worldbody><body name='a'><joint name='h' range='1'/></body>")
    (tmp_path / "arm.toml").write_text('name = "arm"\nmjcf = "arm.xml"\nbase_link = "world"\ntip_link = "a"\n')
    assert main(["generate", str(tmp_path / "arm.toml"), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "arm.toml: mjcf arm.xml: MuJoCo cannot read the file" in err and "Traceback" not in err, err


def test_inspect_reads_mjcf(capsys, tmp_path):
    assert main(["inspect", str(DATA / "robosuite" / "panda" / "robot.xml"), "--tip", "right_hand"]) == 0
    out = capsys.readouterr().out
    assert "joint1 (revolute, axis [0, 0, 1], limits [-2.8973, 2.8973] rad, damping 0.1 N m s/rad)" in out
    assert "meshes not found" in out and 'mjcf = "' in out and "world -> right_hand: 7 revolute" in out
    target = tmp_path / "reacher.toml"
    assert main(["inspect", str(DATA / "gymnasium" / "reacher.xml"), "--tip", "fingertip", "--write", str(target)]) == 0
    assert "armature 1 kg m^2" in capsys.readouterr().out
    robot = load_robot(target)  # the MJCF's armature and damping win over the placeholders
    assert [j.motor_inertia for j in robot.joints] == [1.0, 1.0] and robot.gravity.tolist() == [0.0, 0.0, -9.81]


def test_without_mujoco_the_mjcf_features_say_how_to_install(tmp_path, monkeypatch):
    without_module(monkeypatch, "mujoco")
    with pytest.raises(ConfigError, match=r"pip install 'flexjoint_gen\[mujoco\]'"):
        load_robot(write_toml(MODELS[-1], tmp_path))
    assert isinstance(load_robot(DATA.parent.parent.parent / "robots" / "planar_2r.toml").n_joints, int)
    assert not issubclass(ConfigError, DescriptionError)
