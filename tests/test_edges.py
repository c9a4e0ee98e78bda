"""What a new user hits at the edges of a URDF: vendor namespaces, links without <inertial>, the hints.

Each test builds a small URDF of its own; the dynamics of a URDF with vendor extensions must be
exactly those of the same URDF without them (the extensions are not dynamics).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from flexjoint_gen.cli import main
from flexjoint_gen.description import load_robot
from flexjoint_gen.description.urdf import read_urdf
from flexjoint_gen.errors import DescriptionError

ARM = """<?xml version="1.0"?>
<robot name="edge_arm"{xmlns}>
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
      <inertia ixx="0.001" iyy="0.012" izz="0.012" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.8"/>
      <inertia ixx="0.0005" iyy="0.003" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  {hand}
  <joint name="shoulder" type="revolute"{extra}>
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="40" velocity="2"/>
    {element}
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="2"/>
  </joint>
  {hand_joint}
</robot>
"""
HAND = '<link name="hand"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>'
HAND_JOINT = '<joint name="tool" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.2 0 0"/></joint>'
DESCRIPTION = """name = "edge_arm"
urdf = "arm.urdf"
base_link = "base"
tip_link = "{tip}"
[flexibility]
stiffness = 100.0
motor_inertia = 0.01
motor_damping = 0.0
link_damping = 0.0
"""


def write(tmp_path, tip="fore", xmlns="", extra="", element="", hand=False):
    (tmp_path / "arm.urdf").write_text(ARM.format(xmlns=xmlns, extra=extra, element=element,
                                                  hand=HAND if hand else "", hand_joint=HAND_JOINT if hand else ""))
    (tmp_path / "arm.toml").write_text(DESCRIPTION.format(tip=tip))
    return tmp_path / "arm.toml"


def _dynamics(robot):
    return [(j.name, j.body.mass, j.body.com.tolist(), j.body.inertia.tolist(), j.translation.tolist(),
             j.rotation.tolist(), j.axis.tolist()) for j in robot.joints]


def folder(tmp_path, name):
    (tmp_path / name).mkdir()
    return tmp_path / name


def test_undeclared_vendor_prefix_is_read_and_ignored(tmp_path):
    """`drake:acceleration` (an attribute) and `<drake:rotor_inertia>` (an element), prefix never declared: the
    URDF loads (Pinocchio loads it too) with the dynamics of the same URDF without them."""
    plain = load_robot(write(folder(tmp_path, "plain")))
    path = write(folder(tmp_path, "vendor"), extra=' drake:acceleration="10"',
                 element='<drake:rotor_inertia value="1e-4"/>')
    vendor = load_robot(path)
    assert _dynamics(vendor) == _dynamics(plain)
    pin = pytest.importorskip("pinocchio")  # the independent reader: same masses and joints
    model = pin.buildModelFromUrdf(str(path.parent / "arm.urdf"))
    assert [model.names[i] for i in range(1, model.njoints)] == [j.name for j in vendor.joints]
    assert [model.inertias[i].mass for i in range(1, model.njoints)] == pytest.approx([j.body.mass
                                                                                       for j in vendor.joints])
    tree = read_urdf(path.parent / "arm.urdf")
    assert [j.name for j in tree.joints] == ["shoulder", "elbow"]
    # a declared prefix is left as it is
    declared = write(folder(tmp_path, "declared"), xmlns=' xmlns:drake="http://drake.mit.edu"',
                     extra=' drake:acceleration="10"')
    assert _dynamics(load_robot(declared)) == _dynamics(plain)


def test_bad_xml_is_still_refused(tmp_path):
    path = write(tmp_path)
    (tmp_path / "arm.urdf").write_text((tmp_path / "arm.urdf").read_text().replace("</robot>", ""))
    with pytest.raises(DescriptionError, match="not valid XML"):
        load_robot(path)


def test_a_chain_link_without_inertial_is_warned_about(tmp_path):
    robot = load_robot(write(tmp_path, tip="hand", hand=True))
    assert any("link 'hand': has a <visual> or <collision> but no <inertial>" in w and "massless" in w
               for w in robot.warnings), robot.warnings
    # the base link (fixed to the world) moves with nothing: no warning
    assert not any("link 'base'" in w for w in robot.warnings)
    # a bare frame (no shape, no inertial: a tool point) is massless by intent: no warning
    (tmp_path / "arm.urdf").write_text((tmp_path / "arm.urdf").read_text().replace(HAND, '<link name="hand"/>'))
    assert not any("<inertial>" in w for w in load_robot(tmp_path / "arm.toml").warnings)
    # with every chain link given an <inertial>: no such warning
    assert not any("<inertial>" in w for w in load_robot(write(tmp_path, tip="fore")).warnings)


def test_a_wrong_tip_link_lists_the_leaf_links(tmp_path):
    with pytest.raises(DescriptionError) as err:
        load_robot(write(tmp_path, tip="hnad", hand=True))
    assert "tip_link: no link named 'hnad' in the URDF (leaf links below base: hand)" in str(err.value)


def test_the_hint_for_a_urdf_passed_to_generate_works_when_followed(tmp_path, capsys, monkeypatch):
    """`generate arm.urdf` prints an `inspect ... --tip LEAF --write ...` command; running it writes a description
    that generates."""
    write(tmp_path, hand=True)
    monkeypatch.chdir(tmp_path)
    assert main(["generate", "arm.urdf", "-o", "out", "--quiet"]) == 2
    err = capsys.readouterr().err
    command = re.search(r"`flexjoint-gen (inspect [^`]+)`", err)
    assert command, err
    argv = command.group(1).split()
    assert argv[argv.index("--tip") + 1] == "hand"
    assert main(argv) == 0, capsys.readouterr().err
    written = tmp_path / argv[argv.index("--write") + 1]
    robot = load_robot(written)
    assert [j.name for j in robot.joints] == ["shoulder", "elbow"]
    assert np.isfinite(robot.joints[0].body.mass)
