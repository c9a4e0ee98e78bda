"""`flexjoint-gen inspect` (URDF tree, chains, a robot TOML) and `flexjoint-gen new` (a DH/MDH template).

The subcommands are registered on a parser of the test's own through each module's
`add_parser`, and dispatched as `cli.main` dispatches them (FlexjointError -> 2).
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import ROBOTS, ROOT

from flexjoint_gen.cli import inspect as urdf_inspect
from flexjoint_gen.cli import new as scaffold
from flexjoint_gen.description import FLEX_FIELDS, LINK_FIELDS, load_robot
from flexjoint_gen.description import urdf as urdf_reader
from flexjoint_gen.description.scaffold import PLACEHOLDERS
from flexjoint_gen.errors import DescriptionError, FlexjointError
from flexjoint_gen.pipeline import generate

# Two branches below `torso` (the arm and a pan mast), a fixed joint on the arm (to a massless
# tool flange) and one off it (a camera), a continuous elbow, a massless base link, and a mesh
# file that does not exist (inspect must never open it).
SMALL_URDF = """<?xml version="1.0"?>
<robot name="Bench-Arm 2">
  <link name="world"/>
  <link name="torso">
    <inertial><origin xyz="0 0 0.1"/><mass value="3.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/torso.stl"/></geometry></visual>
  </link>
  <link name="upper">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
      <inertia ixx="0.001" iyy="0.012" izz="0.012" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.8"/>
      <inertia ixx="0.0005" iyy="0.003" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="flange"/>
  <link name="camera">
    <inertial><mass value="0.2"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="mast">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.5"/>
      <inertia ixx="4e-4" iyy="4e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="torso"/><origin xyz="0 0 0.5"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="torso"/><child link="upper"/><origin xyz="0 0 0.2" rpy="1.5707963 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="40" velocity="2"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper"/><child link="fore"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="tool" type="fixed">
    <parent link="fore"/><child link="flange"/><origin xyz="0.2 0 0"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="upper"/><child link="camera"/><origin xyz="0.1 0 0.05"/>
  </joint>
  <joint name="pan" type="revolute">
    <parent link="torso"/><child link="mast"/><origin xyz="0.1 0 0.2"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/>
  </joint>
</robot>
"""


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="flexjoint-gen")
    sub = parser.add_subparsers(dest="command", required=True)
    urdf_inspect.add_parser(sub)
    scaffold.add_parser(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except FlexjointError as exc:
        for line in str(exc).splitlines():
            print(f"error: {line}", file=sys.stderr)
        return 2


@pytest.fixture
def small_urdf(tmp_path):
    path = tmp_path / "urdf" / "bench_arm.urdf"
    path.parent.mkdir()
    path.write_text(SMALL_URDF)
    return path


# ---------------------------------------------------------------- inspect


def test_inspect_panda_lists_tree_and_chains(capsys):
    assert run(["inspect", str(ROBOTS / "panda.urdf")]) == 0
    out = capsys.readouterr().out
    assert "panda_joint4 (revolute, axis [0, 0, 1], limits [-3.0718, -0.0698] rad, effort 87 N m) -> panda_link4" in out
    assert "panda_hand_joint (fixed) -> panda_hand  (0.73 kg)" in out
    assert "panda_finger_joint1 (prismatic, axis [0, 1, 0], limits [0, 0.04] m, effort 100 N)" in out
    assert "-> panda_link8  (massless, no <inertial>)" in out
    assert "panda_link0 -> panda_hand_tcp: 7 revolute (panda_joint1..7)\n    generates\n" in out
    assert ("panda_link0 -> panda_leftfinger: 7 revolute, 1 prismatic (panda_joint1..7, panda_finger_joint1)\n"
            "    generates\n") in out
    assert "[flexibility]" not in out  # no --tip: no description


def test_inspect_small_tree(small_urdf, capsys):
    assert run(["inspect", str(small_urdf)]) == 0
    out = capsys.readouterr().out
    assert "robot 'Bench-Arm 2' (bench_arm.urdf): 7 links, 6 joints (3 fixed, 2 revolute, 1 continuous)" in out
    assert "root link world" in out
    assert "elbow (continuous, axis [0, 1, 0], no limits) -> fore  (0.8 kg)" in out
    assert "-> flange  (massless, no <inertial>)" in out
    chains = out.split("movable-joint chains")[1]
    assert "world -> flange: 1 revolute, 1 continuous (shoulder, elbow)" in chains
    assert "world -> camera: 1 revolute (shoulder)" in chains
    assert "world -> mast: 1 revolute (pan)" in chains


def test_inspect_write_loads_and_generates(small_urdf, tmp_path, capsys):
    target = tmp_path / "descriptions" / "bench.toml"
    assert run(["inspect", str(small_urdf), "--tip", "flange", "--write", str(target)]) == 0
    text = target.read_text()
    data = tomllib.loads(text)
    assert data["name"] == "bench_arm_2"
    assert data["urdf"] == "../urdf/bench_arm.urdf"
    assert (data["base_link"], data["tip_link"], data["gravity"]) == ("world", "flange", [0.0, 0.0, -9.81])
    assert set(data["flexibility"]) == {"stiffness", "motor_inertia", "motor_damping", "link_damping"}
    assert "# [joints.shoulder]" in text and "# [joints.elbow]" in text and "# [joints.pan]" not in text
    assert "limits [-2.5, 2.5] rad" in text and "N m/rad" in text and "kg m^2" in text
    robot = load_robot(target)
    assert [j.name for j in robot.joints] == ["shoulder", "elbow"]
    assert robot.joints[1].limits is None
    package = generate(target)
    assert package.name == "bench_arm_2" and "model.json" in package.files
    # an override block, uncommented and edited, is accepted
    head, block = text.split("# [joints.elbow]")
    block = block.replace("# stiffness = 1000.0", "stiffness = 500.0", 1)
    target.write_text(head + "[joints.elbow]" + block)
    assert [j.stiffness for j in load_robot(target).joints] == [1000.0, 500.0]


def test_inspect_prints_description_with_tip(capsys, monkeypatch):
    monkeypatch.chdir(ROBOTS)
    assert run(["inspect", "panda.urdf", "--tip", "panda_hand"]) == 0
    out = capsys.readouterr().out
    description = out[out.index("# Flexible-joint robot description"):]
    data = tomllib.loads(description)
    assert data["urdf"] == "panda.urdf" and data["tip_link"] == "panda_hand"
    assert [line.split("]")[0] for line in description.splitlines() if line.startswith("# [joints.")] == [
        f"# [joints.panda_joint{i}" for i in range(1, 8)]


def test_inspect_bad_tip_lists_reachable(small_urdf, tmp_path, capsys):
    assert run(["inspect", str(small_urdf), "--base", "upper", "--tip", "mast"]) == 2
    err = capsys.readouterr().err
    assert "'mast' is not below base_link 'upper'" in err
    assert "links below it: camera, flange, fore" in err
    assert run(["inspect", str(small_urdf), "--tip", "nowhere", "--write", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "no link named 'nowhere'" in err and "camera, flange, fore, mast, torso, upper" in err
    assert not (tmp_path / "x.toml").exists()
    assert run(["inspect", str(small_urdf), "--write", str(tmp_path / "x.toml")]) == 2
    assert "--write needs --tip (leaf links below world: flange, camera, mast)" in capsys.readouterr().err


def test_inspect_refuses_to_overwrite(small_urdf, tmp_path, capsys):
    target = tmp_path / "bench.toml"
    target.write_text("keep me\n")
    argv = ["inspect", str(small_urdf), "--tip", "fore", "--write", str(target)]
    assert run(argv) == 2
    assert "already exists; pass --force" in capsys.readouterr().err
    assert target.read_text() == "keep me\n"
    assert run(argv + ["--force"]) == 0
    assert load_robot(target).n_joints == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.toml", "urdf"]  # no staging file left behind


@pytest.mark.parametrize("xml, message", [
    ("<robot name='x'><link name='a'/>", "not valid XML"),
    ("<robots/>", "root element must be <robot>"),
    (("<robot name='x'><link name='a'/><joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint>"
      "</robot>"), "child link 'b' is not defined"),
    (("<robot name='x'><link name='a'/><link name='b'/>"
      "<joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint>"
      "<joint name='k' type='fixed'><parent link='b'/><child link='a'/></joint></robot>"), "every link has a parent"),
], ids=["xml", "root", "undefined-link", "loop"])
def test_inspect_bad_urdf_exits_2(tmp_path, capsys, xml, message):
    path = tmp_path / "bad.urdf"
    path.write_text(xml)
    assert run(["inspect", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("error: bad.urdf")


def test_inspect_shows_tree_and_verdicts_of_inconsistent_bodies(small_urdf, capsys):
    """A bad body does not hide the tree: each chain says whether it generates, and why not."""
    text = small_urdf.read_text()
    text = text.replace('<mass value="0.8"/>', '<mass value="-0.8"/>')  # fore: on the flange chain only
    text = text.replace('ixx="0.02" iyy="0.02" izz="0.01"', 'ixx="0.02" iyy="0.02" izz="0.05"')  # torso: static
    text = text.replace('ixx="4e-4" iyy="4e-4" izz="1e-4"', 'ixx="1e-4" iyy="1e-4" izz="4e-4"')  # mast: triangle
    small_urdf.write_text(text)
    assert run(["inspect", str(small_urdf)]) == 0
    out = capsys.readouterr().out
    assert "-> fore  (-0.8 kg)" in out
    chains = out.split("movable-joint chains")[1]
    flange, camera, mast = chains.split("\n  world -> ")[1:]
    assert "will not generate (1 problem):" in flange and "link 'fore' mass: must be >= 0, got -0.8" in flange
    assert "link 'fore' mass" in camera  # fore hangs from upper, locked: it moves with the camera chain too
    assert "torso" not in flange + camera + mast  # torso is merged into the static base: ignored
    assert "generates with 1 warning" in mast and "body of joint 'pan' (links mast)" in mast
    assert "triangle inequality" in mast


def test_inspect_write_to_a_directory_exits_2(small_urdf, tmp_path, capsys):
    assert run(["inspect", str(small_urdf), "--tip", "fore", "--write", str(tmp_path), "--force"]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_inspect_write_keeps_any_joint_name(tmp_path, capsys):
    """`joint_7.0` and a robot called `my-arm.v2`: a quoted [joints."..."] key and a valid package name."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(SMALL_URDF.replace('"Bench-Arm 2"', '"my-arm.v2"').replace('"elbow"', '"joint_7.0"'))
    target = tmp_path / "arm.toml"
    assert run(["inspect", str(urdf), "--tip", "flange", "--write", str(target)]) == 0
    text = target.read_text()
    assert '# [joints."joint_7.0"]' in text and 'name = "my_arm_v2"' in text
    assert "# torque_limit = 40.0" in text  # the shoulder's <limit effort>
    head, block = text.split('# [joints."joint_7.0"]')
    target.write_text(head + '[joints."joint_7.0"]' + block.replace("# stiffness = 1000.0", "stiffness = 600.0", 1))
    robot = load_robot(target)
    assert [j.name for j in robot.joints] == ["shoulder", "joint_7.0"]
    assert [j.identifier for j in robot.joints] == ["shoulder", "joint_7_0"]
    assert [j.stiffness for j in robot.joints] == [1000.0, 600.0]
    assert [j.torque_limit for j in robot.joints] == [40.0, None]


def test_inspect_read_urdf_raises():
    with pytest.raises(DescriptionError, match="cannot read file"):
        urdf_reader.read_urdf(ROBOTS / "no_such.urdf")


@pytest.mark.parametrize("text, name", [("Bench-Arm 2", "bench_arm_2"), ("2dof", "robot_2dof"), ("class", "class_"),
                                        ("", "robot"), ("panda", "panda"), ("my-arm.v2", "my_arm_v2")])
def test_python_name(text, name):
    assert urdf_inspect.python_name(text) == name


# ---------------------------------------------------------------- new


@pytest.mark.parametrize("convention", ["dh", "mdh"])
def test_new_loads_and_generates(tmp_path, capsys, convention):
    target = tmp_path / f"arm_{convention}.toml"
    assert run(["new", f"arm_{convention}", f"--{convention}", "--joints", "3", "-o", str(target)]) == 0
    text = target.read_text()
    for key in LINK_FIELDS + ("name",):
        # optional, commented out: a placeholder limit would saturate tau, a placeholder range or Coulomb
        # friction would describe another arm
        prefix = "# " if key in ("torque_limit", "coulomb_friction", "friction_velocity_scale", "range") else ""
        assert sum(line.startswith(f"{prefix}{key} = ") for line in text.splitlines()) >= 3, key
    assert "Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)" in text and "Rx(alpha_{i-1}) Tx(a_{i-1})" in text
    robot = load_robot(target)
    assert robot.n_joints == 3 and robot.name == f"arm_{convention}"
    package = generate(target)
    assert len(package.model.base.names) > 0


def _com_positions(robot, q):
    """World positions of the link COMs at joint angles q (URDF-convention chain of `Robot`)."""
    rotation, position, out = np.eye(3), np.zeros(3), []
    for joint, angle in zip(robot.joints, q):
        k = np.array([[0, -joint.axis[2], joint.axis[1]], [joint.axis[2], 0, -joint.axis[0]],
                      [-joint.axis[1], joint.axis[0], 0]])
        position = position + rotation @ joint.translation
        rotation = rotation @ joint.rotation @ (np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k)
        out.append(position + rotation @ joint.body.com)
    return np.array(out)


def test_new_dh_and_mdh_describe_the_same_arm(tmp_path, capsys):
    """The two templates are one planar arm written in two conventions (a check of their frame comments)."""
    for convention in ("dh", "mdh"):
        target = tmp_path / f"{convention}.toml"
        assert run(["new", convention, f"--{convention}", "--joints", "4", "-o", str(target)]) == 0
    dh, mdh = load_robot(tmp_path / "dh.toml"), load_robot(tmp_path / "mdh.toml")
    seed = 7
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, 4)
    np.testing.assert_allclose(_com_positions(dh, q), _com_positions(mdh, q), atol=1e-12,
                               err_msg=f"seed={seed}")


def test_new_default_output_and_overwrite(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run(["new", "one", "--mdh", "--joints", "1"]) == 0
    assert load_robot(tmp_path / "one.toml").n_joints == 1
    (tmp_path / "one.toml").write_text("mine\n")
    assert run(["new", "one", "--dh", "--joints", "2"]) == 2
    assert "one.toml: already exists; pass --force" in capsys.readouterr().err
    assert (tmp_path / "one.toml").read_text() == "mine\n"
    assert run(["new", "one", "--dh", "--joints", "2", "--force"]) == 0
    assert load_robot(tmp_path / "one.toml").n_joints == 2


@pytest.mark.parametrize("argv, message", [
    (["new", "2arm", "--dh", "--joints", "2"], "NAME must be a Python identifier"),
    (["new", "class", "--dh", "--joints", "2"], "NAME must be a Python identifier"),
    (["new", "arm-x", "--mdh", "--joints", "2"], "NAME must be a Python identifier"),
    (["new", "arm", "--mdh", "--joints", "0"], "--joints must be >= 1"),
], ids=["digit", "keyword", "dash", "zero-joints"])
def test_new_bad_arguments_exit_2(tmp_path, capsys, argv, message):
    assert run(argv + ["-o", str(tmp_path / "x.toml")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()


def test_new_needs_a_convention(capsys):
    with pytest.raises(SystemExit) as exc:
        run(["new", "arm", "--joints", "2"])
    assert exc.value.code == 2


# ---------------------------------------------------------------- the one writer of both


SCAFFOLDS = {  # (argv without -o/--write, the robot file inspect reads, or None for `new`)
    "new-dh-1": (["new", "arm", "--dh", "--joints", "1"], None),
    "new-mdh-3": (["new", "arm", "--mdh", "--joints", "3"], None),
    "inspect-panda": (["inspect", "{file}", "--tip", "panda_hand"], ROBOTS / "panda.urdf"),
    "inspect-prismatic": (["inspect", "{file}", "--tip", "pole"], ROOT / "tests/data/urdf/pybullet/cartpole.urdf"),
    "inspect-mjcf": (["inspect", "{file}", "--tip", "fingertip"], ROOT / "tests/data/mjcf/gymnasium/reacher.xml"),
}
SUGGESTION = re.compile(r"^# (?=\w+ = |\[joints\.)")  # a commented-out entry or per-joint table


def _write_scaffold(case: str, tmp_path) -> Path:
    argv, robot_file = SCAFFOLDS[case]
    target = tmp_path / "out" / "robot.toml"
    target.parent.mkdir()
    if robot_file is None:
        argv = [*argv, "-o", str(target)]
    else:
        if robot_file.suffix == ".xml":
            pytest.importorskip("mujoco")
        argv = [a.format(file=robot_file) for a in argv] + ["--write", str(target)]
    assert run(argv) == 0, argv
    return target


@pytest.mark.parametrize("case", SCAFFOLDS)
def test_both_writers_load_back_with_the_same_placeholders(case, tmp_path, capsys):
    """`new` and `inspect --write` write through one writer: the file loads, every joint carries the same
    flexibility placeholders, and uncommenting every suggestion (torque limit, friction, range, the
    per-joint blocks) still gives a description the reader accepts."""
    target = _write_scaffold(case, tmp_path)
    robot = load_robot(target)
    # a URDF's damping and an MJCF's armature replace their placeholders; nothing else does
    own = ("link_damping", "motor_inertia") if SCAFFOLDS[case][1] is not None else ()
    for key in FLEX_FIELDS:
        if key not in own:
            assert np.all(robot.flexibility(key) == PLACEHOLDERS[key]), (case, key, robot.flexibility(key))
    text = target.read_text()
    body, controller = text.split("\n[controller]\n")
    uncommented = "\n".join(SUGGESTION.sub("", line) for line in body.splitlines())
    assert uncommented != body, f"{case}: no suggestion to uncomment"
    target.write_text(uncommented + "\n[controller]\n" + controller)
    tomllib.loads(target.read_text())
    again = load_robot(target)
    assert again.n_joints == robot.n_joints
    limits = [j.torque_limit for j in again.joints]
    assert all(limit is not None and limit > 0 for limit in limits), (case, limits)
