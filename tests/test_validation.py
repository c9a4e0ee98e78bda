"""Every validation rule of a robot description, end to end through the CLI.

Each bad file must make `flexjoint-gen generate` exit with status 2, print one
`error: <file>: <field>: <rule>` line per problem (no traceback) and write
nothing.  The bad files are the bundled descriptions with one value edited.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from conftest import ROBOTS

from flexjoint_gen.cli import main
from flexjoint_gen.description import load_robot

# the link table without its [controller] table, so that cases can declare their own
PLANAR = (ROBOTS / "planar_2r.toml").read_text(encoding="utf-8").split("\n[controller]")[0] + "\n"
PANDA_TOML = (ROBOTS / "panda.toml").read_text(encoding="utf-8")
PANDA_URDF = (ROBOTS / "panda.urdf").read_text(encoding="utf-8")


def edit(text: str, old: str, new: str) -> str:
    """Replace the first `old` (which must be there, so that a changed example fails loudly)."""
    assert old in text, f"{old!r} is not in the example description any more"
    return text.replace(old, new, 1)


def generate(path: Path, out: Path) -> int:
    return main(["generate", str(path), "-o", str(out), "--quiet"])


def error_lines(err: str) -> list[str]:
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines, "no error message on stderr"
    assert all(line.startswith("error: ") for line in lines), err
    return lines


def assert_reported(err: str, *words: str) -> str:
    """One `error:` line holds every word (file name, field, rule); returns it."""
    lines = error_lines(err)
    hits = [line for line in lines if all(w.lower() in line.lower() for w in words)]
    assert hits, f"no error line mentions all of {words!r}:\n{err}"
    return hits[0]


def assert_rejected(capsys, path: Path, out: Path, name: str, *words: str) -> str:
    rc = generate(path, out)
    err = capsys.readouterr().err
    assert rc == 2, err
    line = assert_reported(err, path.name, *words)
    assert not (out / name).exists(), "a package was written for a bad description"
    assert not out.exists(), "the output directory was created for a bad description"
    return line


# ------------------------------------------------------------- DH/MDH tables

LINK1_MASS = "mass = 2.0 "
TABLE_CASES = [
    # id, old text, new text, words that the error line must contain
    ("toml_syntax", LINK1_MASS, "mass = = 2.0 ", ["not valid TOML"]),
    ("unknown_top_field", 'name = "planar_2r"', 'name = "planar_2r"\ncolour = "red"',
     ["colour", "unknown field"]),
    ("unknown_link_field", LINK1_MASS, "mass = 2.0\nmas = 2.0 ", ["links[0].mas", "unknown field"]),
    ("missing_mass", LINK1_MASS, "", ["links[0].mass", "missing"]),
    ("missing_inertia", "inertia = [2.0e-05", "inertial = [2.0e-05", ["links[1].inertia", "missing"]),
    ("nan_mass", LINK1_MASS, "mass = nan ", ["links[0].mass", "finite"]),
    ("inf_stiffness", "stiffness = 100.0", "stiffness = inf", ["links[0].stiffness", "finite"]),
    ("neg_inf_com", "com = [0.25, 0.0, 0.0]", "com = [0.25, -inf, 0.0]", ["links[0].com", "finite"]),
    ("nan_gravity", "gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, nan, 0.0]", ["gravity", "finite"]),
    ("string_mass", LINK1_MASS, 'mass = "2.0" ', ["links[0].mass", "must be a number", "'2.0'"]),
    ("bool_stiffness", "stiffness = 100.0", "stiffness = true", ["links[0].stiffness", "must be a number"]),
    ("string_in_com", "com = [0.25, 0.0, 0.0]", 'com = [0.25, "0", 0.0]', ["links[0].com", "list of 3 numbers"]),
    ("negative_mass", "mass = 1.5", "mass = -1.5", ["links[1].mass", "must be >= 0", "-1.5"]),
    ("inertia_negative_off_diagonal", "inertia = [4.1666666666666665e-05, 0.041666666666666664, "
     "0.041666666666666664, 0.0, 0.0, 0.0]", "inertia = [0.01, 0.01, 0.01, 0.02, 0.0, 0.0]",
     ["links[0].inertia", "negative principal moment"]),
    ("inertia_negative_moment", "inertia = [2.0e-05,", "inertia = [-2.0e-05,",
     ["links[1].inertia", "negative principal moment"]),
    ("link_massless_and_no_inertia", "mass = 1.5\ncom = [0.2, 0.0, 0.0]              # m, middle of link 2\n"
     "inertia = [2.0e-05, 0.02, 0.02,", "mass = 0.0\ncom = [0.2, 0.0, 0.0]\ninertia = [0.0, 0.0, 0.0,",
     ["joint 'joint2'", "D(q) is singular", "moves no mass"]),
    ("bad_joint_type", LINK1_MASS, 'type = "helical"\nmass = 2.0 ', ["links[0].type", "helical"]),
    ("torque_limit_zero", LINK1_MASS, "torque_limit = 0.0\nmass = 2.0 ", ["links[0].torque_limit", "must be > 0"]),
    ("strict_not_a_bool", 'name = "planar_2r"', 'name = "planar_2r"\nstrict = "yes"', ["strict", "true or false"]),
    ("inertia_wrong_length", "inertia = [2.0e-05, 0.02, 0.02, 0.0, 0.0, 0.0]", "inertia = [2.0e-05, 0.02, 0.02]",
     ["links[1].inertia", "list of 6 numbers"]),
    ("zero_stiffness", "stiffness = 100.0", "stiffness = 0.0", ["links[0].stiffness", "must be > 0"]),
    ("negative_stiffness", "stiffness = 80.0", "stiffness = -80.0", ["links[1].stiffness", "must be > 0"]),
    ("zero_motor_inertia", "motor_inertia = 0.05", "motor_inertia = 0.0", ["links[0].motor_inertia", "must be > 0"]),
    ("negative_motor_inertia", "motor_inertia = 0.04", "motor_inertia = -0.04",
     ["links[1].motor_inertia", "must be > 0"]),
    ("negative_motor_damping", "motor_damping = 0.05", "motor_damping = -0.05",
     ["links[0].motor_damping", "must be >= 0"]),
    ("negative_link_damping", "link_damping = 0.1", "link_damping = -0.1", ["links[0].link_damping", "must be >= 0"]),
    ("robot_name_not_identifier", 'name = "planar_2r"', 'name = "my-robot"',
     ["name", "Python identifier", "my-robot"]),
    ("robot_name_keyword", 'name = "planar_2r"', 'name = "class"', ["name", "Python identifier", "class"]),
    ("robot_name_missing", 'name = "planar_2r"', "", ["name", "Python identifier"]),
    ("link_name_not_a_string", 'name = "joint1"', 'name = 1', ["links[0].name", "non-empty string"]),
    ("duplicate_joint_name", 'name = "joint2"', 'name = "joint1"', ["joints", "joint1", "used twice"]),
    ("bad_convention", 'convention = "mdh"', 'convention = "craig"', ["convention", '"dh" or "mdh"', "craig"]),
    ("gravity_wrong_length", "gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, -9.81]",
     ["gravity", "list of 3 numbers"]),
    ("gravity_not_a_list", "gravity = [0.0, -9.81, 0.0]", "gravity = 9.81", ["gravity", "list of 3 numbers"]),
    ("zero_parameters_not_a_list", 'name = "planar_2r"', 'name = "planar_2r"\nzero_parameters = "MY1"',
     ["zero_parameters", "must be a list"]),
    ("zero_parameters_unknown_name", 'name = "planar_2r"', 'name = "planar_2r"\nzero_parameters = ["XYZ9"]',
     ["zero_parameters", "XYZ9", "not a raw parameter"]),
    ("zero_parameters_not_zero", 'name = "planar_2r"', 'name = "planar_2r"\nzero_parameters = ["M1"]',
     ["zero_parameters", "M1", "not 0"]),
    ("controller_not_a_table", 'name = "planar_2r"', 'name = "planar_2r"\ncontroller = 3',
     ["controller", "must be a table"]),
    ("controller_non_finite", 'name = "planar_2r"',
     'name = "planar_2r"\ncontroller = { gains = { k_v1 = [1.0, nan] } }',
     ["controller.gains.k_v1[1]", "finite"]),
    ("controller_date", 'name = "planar_2r"', 'name = "planar_2r"\ncontroller = { tuned = 2024-01-01 }',
     ["controller.tuned", "must be a number, string"]),
]


@pytest.mark.parametrize("old, new, words", [c[1:] for c in TABLE_CASES], ids=[c[0] for c in TABLE_CASES])
def test_bad_table_description_is_rejected(tmp_path, capsys, old, new, words):
    bad = tmp_path / "bad_robot.toml"
    bad.write_text(edit(PLANAR, old, new), encoding="utf-8")
    assert_rejected(capsys, bad, tmp_path / "out", "planar_2r", *words)


def test_no_links_is_rejected(tmp_path, capsys):
    bad = tmp_path / "bad_robot.toml"
    bad.write_text(PLANAR.split("[[links]]")[0], encoding="utf-8")
    assert_rejected(capsys, bad, tmp_path / "out", "planar_2r", "links", "non-empty array of tables")


def test_not_utf8_is_rejected(tmp_path, capsys):
    bad = tmp_path / "bad_robot.toml"
    bad.write_bytes(PLANAR.encode("utf-8") + b"\n# \xff\xfe\n")
    assert_rejected(capsys, bad, tmp_path / "out", "planar_2r", "not valid TOML")


def test_missing_description_file_is_rejected(tmp_path, capsys):
    assert_rejected(capsys, tmp_path / "nowhere.toml", tmp_path / "out", "planar_2r", "cannot read file")


def test_a_package_directory_is_not_a_description(tmp_path, capsys):
    package = tmp_path / "planar_2r"
    package.mkdir()
    assert_rejected(capsys, package, tmp_path / "out", "planar_2r", "is a directory", "runtime.simulate")


def test_several_problems_are_all_reported_one_line_each(tmp_path, capsys):
    text = PLANAR
    for old, new in ((LINK1_MASS, "mass = -1.0 "), ("stiffness = 80.0", "stiffness = -1.0"),
                     ('convention = "mdh"', 'convention = "craig"'),
                     ('name = "joint1"', 'name = "joint1"\ncolour = "red"'),
                     ("motor_damping = 0.05", "motor_damping = nan")):
        text = edit(text, old, new)
    bad = tmp_path / "bad_robot.toml"
    bad.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    rc = generate(bad, out)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = error_lines(err)
    expected = [("links[0].mass", ">= 0"), ("links[1].stiffness", "> 0"), ("convention", "craig"),
                ("links[0].colour", "unknown field"), ("links[0].motor_damping", "finite")]
    assert len(lines) == len(expected), err
    for words in expected:
        assert_reported(err, "bad_robot.toml", *words)
    assert not out.exists()


def test_zero_parameter_that_is_zero_is_accepted(tmp_path, capsys):
    """The rule only rejects wrong declarations: MY1 is 0 (COM on the x axis) and may be declared."""
    good = tmp_path / "planar_2r.toml"
    good.write_text(edit(PLANAR, 'name = "planar_2r"', 'name = "planar_2r"\nzero_parameters = ["MY1"]'),
                    encoding="utf-8")
    assert generate(good, tmp_path / "out") == 0, capsys.readouterr().err
    assert (tmp_path / "out" / "planar_2r" / "MANIFEST.json").is_file()


# ------------------------------------------------------------- URDF

def small_urdf(links: str = "", joints: str = "", *, visual: str = "") -> str:
    """Two revolute joints in a plane, a massless tool frame on a fixed joint; extra links/joints appended."""
    inertial = ('<inertial><origin xyz="{c} 0 0"/><mass value="{m}"/>'
                '<inertia ixx="0.0001" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')
    return f"""<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="upper">{inertial.format(c=0.25, m=2.0, i=0.04)}{visual}</link>
  <link name="fore">{inertial.format(c=0.2, m=1.5, i=0.02)}{visual}</link>
  <link name="tool"/>
  {links}
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper"/><child link="fore"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="fore"/><child link="tool"/><origin xyz="0.4 0 0"/>
  </joint>
  {joints}
</robot>
"""


SMALL_TOML = """name = "two_link"
urdf = "two_link.urdf"
base_link = "base"
tip_link = "tool"
gravity = [0.0, -9.81, 0.0]

[flexibility]
stiffness = 100.0
motor_inertia = 0.05
motor_damping = 0.05
link_damping = 0.1
"""


def write_small(tmp_path: Path, toml: str = SMALL_TOML, urdf: str | None = None) -> Path:
    (tmp_path / "two_link.urdf").write_text(small_urdf() if urdf is None else urdf, encoding="utf-8")
    path = tmp_path / "two_link.toml"
    path.write_text(toml, encoding="utf-8")
    return path


def write_panda(tmp_path: Path, toml: str = PANDA_TOML, urdf: str = PANDA_URDF) -> Path:
    (tmp_path / "panda.urdf").write_text(urdf, encoding="utf-8")
    path = tmp_path / "panda.toml"
    path.write_text(toml, encoding="utf-8")
    return path


PANDA_CASES = [
    # id, (toml old, toml new) or None, (urdf old, urdf new) or None, words
    ("urdf_missing", ('urdf = "panda.urdf"', 'urdf = "missing.urdf"'), None,
     ["missing.urdf", "cannot read file"]),
    ("urdf_key_missing", ('urdf = "panda.urdf"', 'urdf = 3'), None, ["urdf", "missing (a string)"]),
    ("base_link_missing", ('base_link = "panda_link0"', ""), None, ["base_link", "missing"]),
    ("tip_not_below_base", ('base_link = "panda_link0"\ntip_link = "panda_hand"',
                            'base_link = "panda_link4"\ntip_link = "panda_link2"'),
     None, ["panda.urdf", "tip_link", "not below base_link", "panda_link5, panda_link6"]),
    ("base_link_not_in_urdf", ('base_link = "panda_link0"', 'base_link = "panda_link00"'), None,
     ["panda.urdf", "base_link", "panda_link00", "no link named"]),
    ("tip_link_not_in_urdf", ('tip_link = "panda_hand"', 'tip_link = "panda_gripper"'), None,
     ["panda.urdf", "tip_link", "panda_gripper", "no link named"]),
    ("override_joint_off_chain", ("[joints.panda_joint5]", "[joints.panda_finger_joint1]\nstiffness = 1.0\n\n"
                                                           "[joints.panda_joint5]"), None,
     ["joints.panda_finger_joint1", "not a movable joint on the base-to-tip path", "panda_joint7"]),
    ("override_joint_not_in_urdf", ("[joints.panda_joint5]", "[joints.panda_joint9]\nstiffness = 1.0\n\n"
                                                             "[joints.panda_joint5]"), None,
     ["joints.panda_joint9", "not a movable joint on the base-to-tip path"]),
    ("override_not_a_table", ("[joints.panda_joint1]", "[joints]\nextra_joint = 3000.0\n\n[joints.panda_joint1]"),
     None, ["joints.extra_joint", "must be a table"]),
    ("override_unknown_field", ("stiffness = 3000.0", "stifness = 3000.0"), None,
     ["joints.panda_joint5.stifness", "unknown field"]),
    ("override_zero_stiffness", ("stiffness = 3000.0", "stiffness = 0.0"), None,
     ["joints.panda_joint5.stiffness", "must be > 0"]),
    ("flexibility_unknown_field", ("link_damping = 0.1", "link_damping = 0.1\nlink_dampning = 0.1"), None,
     ["flexibility.link_dampning", "unknown field"]),
    ("flexibility_missing_field", ("link_damping = 0.1 ", ""), None,
     ["joints.panda_joint1.link_damping", "missing"]),
    ("flexibility_negative_damping", ("motor_damping = 0.5", "motor_damping = -0.5"), None,
     ["joints.panda_joint1.motor_damping", "must be >= 0"]),
    ("flexibility_not_a_table", ("[flexibility]", "flexibility = 1.0\n[unused]"), None,
     ["flexibility", "must be a table"]),
    ("unknown_top_field_urdf", ('tip_link = "panda_hand"', 'tip_link = "panda_hand"\nconvention = "mdh"'), None,
     ["convention", "unknown field"]),
    ("negative_link_mass", None, ('<mass value="4.970684"/>', '<mass value="-4.970684"/>'),
     ["panda.urdf", "panda_link1", "mass", "must be >= 0"]),
    ("nan_link_mass", None, ('<mass value="4.970684"/>', '<mass value="nan"/>'),
     ["panda.urdf", "panda_link1", "mass", "finite"]),
    ("inertial_without_mass", None, ('<mass value="4.970684"/>', ""),
     ["panda.urdf", "panda_link1", "mass", "missing"]),
    ("link_inertia_negative_moment", None, ('ixx="0.70337"', 'ixx="-0.70337"'),
     ["panda.urdf", "panda_link1", "inertia", "negative principal moment"]),
    ("merged_link_negative_mass", None, ('<mass value="0.015"/>', '<mass value="-0.015"/>'),
     ["panda.urdf", "panda_leftfinger", "mass", "must be >= 0"]),
    ("mimic_on_path", ('tip_link = "panda_hand"', 'tip_link = "panda_rightfinger"'),
     ('<axis xyz="0 -1 0"/>', '<axis xyz="0 -1 0"/><mimic joint="panda_finger_joint1"/>'),
     ["panda.urdf", "panda_finger_joint2", "mimic", "not supported"]),
    ("dynamics_damping_negative", None, ('<limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>',
                                         '<limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>'
                                         '<dynamics damping="-1"/>'),
     ["panda.urdf", "panda_joint1", "dynamics damping", "must be >= 0"]),
    ("torque_limit_negative", ("stiffness = 3000.0", "stiffness = 3000.0\ntorque_limit = -5.0"), None,
     ["joints.panda_joint5.torque_limit", "must be > 0"]),
    ("joint_origin_not_numbers", None, ('<origin xyz="0 0 0.333" rpy="0 0 0"/>', '<origin xyz="0 0" rpy="0 0 0"/>'),
     ["panda.urdf", "panda_joint1", "origin xyz", "3 finite numbers"]),
    ("joint_limit_not_a_number", None, ('<limit lower="-2.8973"', '<limit lower="low"'),
     ["panda.urdf", "panda_joint1", "limit lower", "finite number"]),
    ("zero_axis", None, ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'),
     ["panda.urdf", "axis", "non-zero vector"]),
]


@pytest.mark.parametrize("toml_edit, urdf_edit, words", [c[1:] for c in PANDA_CASES],
                         ids=[c[0] for c in PANDA_CASES])
def test_bad_urdf_description_is_rejected(tmp_path, capsys, toml_edit, urdf_edit, words):
    toml = edit(PANDA_TOML, *toml_edit) if toml_edit else PANDA_TOML
    urdf = edit(PANDA_URDF, *urdf_edit) if urdf_edit else PANDA_URDF
    assert_rejected(capsys, write_panda(tmp_path, toml, urdf), tmp_path / "out", "panda", "panda.toml", *words)


@pytest.mark.parametrize("text", ["this is not XML <robot", "<robot><link name='a'></robot>", ""],
                         ids=["garbage", "unclosed_tag", "empty"])
def test_urdf_not_xml_is_rejected(tmp_path, capsys, text):
    path = write_panda(tmp_path, urdf=text)
    assert_rejected(capsys, path, tmp_path / "out", "panda", "panda.toml", "panda.urdf", "not valid XML")


def test_urdf_root_must_be_robot(tmp_path, capsys):
    path = write_panda(tmp_path, urdf="<?xml version='1.0'?><sdf/>")
    assert_rejected(capsys, path, tmp_path / "out", "panda", "panda.urdf", "root element must be <robot>")


SMALL_URDF_CASES = [
    # id, extra links, extra joints, words
    ("link_with_two_parents", '<link name="other"/>',
     '<joint name="again" type="fixed"><parent link="other"/><child link="fore"/></joint>',
     ["link 'fore'", "child of two joints", "elbow", "again", "tree"]),
    ("kinematic_loop", '<link name="a"/><link name="b"/>',
     '<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>'
     '<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>',
     ["kinematic loop", "tree"]),
    ("loop_through_base", "",
     '<joint name="back" type="fixed"><parent link="tool"/><child link="base"/></joint>',
     ["kinematic loop", "tree"]),
    ("duplicate_link", '<link name="fore"/>', "", ["link 'fore'", "defined twice"]),
    ("duplicate_joint", '<link name="extra"/>',
     '<joint name="elbow" type="fixed"><parent link="tool"/><child link="extra"/></joint>',
     ["joint 'elbow'", "defined twice"]),
    ("link_without_name", "<link/>", "", ["link", "needs a name"]),
    ("joint_without_child", "", '<joint name="dangling" type="fixed"><parent link="tool"/></joint>',
     ["joint 'dangling'", "<child link"]),
]


@pytest.mark.parametrize("links, joints, words", [c[1:] for c in SMALL_URDF_CASES],
                         ids=[c[0] for c in SMALL_URDF_CASES])
def test_bad_urdf_structure_is_rejected(tmp_path, capsys, links, joints, words):
    path = write_small(tmp_path, urdf=small_urdf(links, joints))
    assert_rejected(capsys, path, tmp_path / "out", "two_link", "two_link.toml", "two_link.urdf", *words)


def test_unsupported_joint_type_on_path_is_rejected(tmp_path, capsys):
    path = write_small(tmp_path, urdf=small_urdf().replace('type="continuous"', 'type="floating"'))
    assert_rejected(capsys, path, tmp_path / "out", "two_link", "two_link.urdf", "joint 'elbow'", "floating",
                    "not supported")


def test_any_urdf_joint_name_is_accepted(tmp_path, capsys):
    """Names stay as they are (JOINT_NAMES, model.json); identifiers are derived, collisions resolved."""
    urdf = small_urdf().replace('name="elbow"', 'name="joint_7.0"').replace('name="shoulder"', 'name="joint_7-0"')
    path = write_small(tmp_path, urdf=urdf)
    out = tmp_path / "out"
    assert generate(path, out) == 0, capsys.readouterr().err
    model = json.loads((out / "two_link" / "model.json").read_text(encoding="utf-8"))
    assert model["joint_names"] == ["joint_7-0", "joint_7.0"]
    assert model["joint_identifiers"] == ["joint_7_0", "joint_7_0_2"]
    init = (out / "two_link" / "__init__.py").read_text(encoding="utf-8")
    assert "JOINT_NAMES = ('joint_7-0', 'joint_7.0',)" in init
    assert model["torque_limit"] == [10.0, None]  # the shoulder's <limit effort="10">


def test_mimic_and_zero_axis_off_the_chain_are_fine(tmp_path, capsys):
    """A mimic joint off the path is locked like any other; a fixed joint's axis is never read."""
    extra_links = ('<link name="finger"><inertial><mass value="0.1"/>'
                   '<inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    extra_joints = ('<joint name="grip" type="prismatic"><parent link="fore"/><child link="finger"/>'
                    '<axis xyz="0 1 0"/><mimic joint="elbow"/><limit lower="0" upper="0.1" effort="5" velocity="1"/>'
                    '</joint>')
    urdf = small_urdf(extra_links, extra_joints).replace('<origin xyz="0.4 0 0"/>',
                                                         '<origin xyz="0.4 0 0"/><axis xyz="0 0 0"/>')
    robot = load_robot(write_small(tmp_path, urdf=urdf))
    assert [j.name for j in robot.joints] == ["shoulder", "elbow"]
    assert any("grip (prismatic, mimic)" in note for note in robot.notes)


def test_bodies_above_or_on_the_base_are_ignored(tmp_path, capsys):
    """Whatever the links above base_link, or merged into it, hold: they do not move, they are not read."""
    extra_links = ('<link name="world"><inertial><mass value="nan"/></inertial></link>'
                   '<link name="plate"><inertial><mass value="-3"/>'
                   '<inertia ixx="-1" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    extra_joints = ('<joint name="to_base" type="fixed"><parent link="world"/><child link="base"/>'
                    '<axis xyz="0 0 0"/></joint>'
                    '<joint name="to_plate" type="fixed"><parent link="base"/><child link="plate"/>'
                    '<origin xyz="a b c"/></joint>')
    path = write_small(tmp_path, urdf=small_urdf(extra_links, extra_joints))
    assert generate(path, tmp_path / "out") == 0, capsys.readouterr().err


def test_urdf_where_a_toml_is_expected(tmp_path, capsys):
    path = tmp_path / "arm.urdf"
    path.write_text(small_urdf(), encoding="utf-8")
    rc = generate(path, tmp_path / "out")
    line = assert_reported(capsys.readouterr().err, "arm.urdf", "looks like a URDF", "flexjoint-gen inspect",
                           "--tip tool --write two.toml")  # a command that works (tests/test_edges.py runs one)
    assert rc == 2 and len(error_lines(line)) == 1 and not (tmp_path / "out").exists()


def test_missing_urdf_names_the_path_it_looked_in(tmp_path, capsys):
    path = write_small(tmp_path, toml=SMALL_TOML.replace('"two_link.urdf"', '"sub/none.urdf"'))
    assert generate(path, tmp_path / "out") == 2
    assert_reported(capsys.readouterr().err, "none.urdf", "cannot read file", str(tmp_path / "sub" / "none.urdf"))


# ------------------------------------------------------------- warnings and --strict

WARNING_CASES = [
    # id, table edit (old, new), words of the one warning line
    ("triangle_inequality", ("inertia = [2.0e-05, 0.02, 0.02,", "inertia = [1.0e-05, 0.01, 0.05,"),
     ["links[1] (joint2)", "triangle inequality"]),
    ("massless_with_inertia", (LINK1_MASS, "mass = 0.0 "), ["links[0] (joint1)", "massless body with rotational"]),
    ("zero_principal_moment", ("inertia = [2.0e-05, 0.02, 0.02,", "inertia = [0.0, 0.02, 0.02,"),
     ["links[1] (joint2)", "zero principal moment"]),
]


@pytest.mark.parametrize("toml_edit, words", [c[1:] for c in WARNING_CASES], ids=[c[0] for c in WARNING_CASES])
def test_warnings_never_block_and_strict_makes_them_errors(tmp_path, capsys, toml_edit, words):
    text = edit(PLANAR, *toml_edit)
    path = tmp_path / "odd_robot.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert generate(path, out) == 0  # --quiet, and still the warning
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("warning: odd_robot.toml: "), err
    assert all(w.lower() in lines[0].lower() for w in words), err
    notes = json.loads((out / "planar_2r" / "model.json").read_text(encoding="utf-8"))["notes"]
    assert notes == [lines[0]]
    strict_out = tmp_path / "strict_out"
    assert main(["generate", str(path), "-o", str(strict_out), "--quiet", "--strict"]) == 2
    assert_reported(capsys.readouterr().err, "odd_robot.toml", *words, "--strict")
    assert not strict_out.exists()
    path.write_text(edit(text, 'name = "planar_2r"', 'name = "planar_2r"\nstrict = true'), encoding="utf-8")
    assert_rejected(capsys, path, strict_out, "planar_2r", *words)


def test_every_body_massless_is_an_error(tmp_path, capsys):
    text = PLANAR.replace("mass = 2.0", "mass = 0.0").replace("mass = 1.5", "mass = 0.0")
    text = text.replace("inertia = [4.1666666666666665e-05, 0.041666666666666664, 0.041666666666666664,",
                        "inertia = [0.0, 0.0, 0.0,")
    text = edit(text, "inertia = [2.0e-05, 0.02, 0.02,", "inertia = [0.0, 0.0, 0.0,")
    path = tmp_path / "bad_robot.toml"
    path.write_text(text, encoding="utf-8")
    assert_rejected(capsys, path, tmp_path / "out", "planar_2r", "D(q) is zero", "massless")


def test_panda_links_without_inertial_are_accepted():
    """panda_link8 and panda_hand_tcp have no <inertial>: massless, merged, not an error."""
    robot = load_robot(ROBOTS / "panda.toml")
    assert robot.n_joints == 7
    assert "<link name=\"panda_link8\"/>" in PANDA_URDF


def test_missing_inertial_and_visual_mesh_are_accepted(tmp_path, capsys):
    """No <inertial> means massless; a <visual> mesh is never read, so a missing file is irrelevant."""
    mesh = '<visual><geometry><mesh filename="does/not/exist.stl"/></geometry></visual>'
    urdf = small_urdf(visual=mesh)
    assert "<link name=\"tool\"/>" in urdf and "<link name=\"base\"/>" in urdf
    path = write_small(tmp_path, urdf=urdf)
    out = tmp_path / "out"
    rc = generate(path, out)
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "Traceback" not in err
    assert (out / "two_link" / "MANIFEST.json").is_file()
    assert (out / "two_link" / "functions.py").is_file()


# ------------------------------------------------------------- output problems

def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_output_is_an_existing_file(tmp_path, capsys):
    good = tmp_path / "planar_2r.toml"
    good.write_text(PLANAR, encoding="utf-8")
    out = tmp_path / "out"
    out.write_text("not a directory\n", encoding="utf-8")
    rc = generate(good, out)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert_reported(err, "output", str(out), "is a file, not a directory")
    assert out.read_text(encoding="utf-8") == "not a directory\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "planar_2r.toml"]


def test_existing_directory_that_is_not_a_package_is_not_overwritten(tmp_path, capsys):
    good = tmp_path / "planar_2r.toml"
    good.write_text(PLANAR, encoding="utf-8")
    out = tmp_path / "out"
    (out / "planar_2r").mkdir(parents=True)
    (out / "planar_2r" / "notes.txt").write_text("mine\n", encoding="utf-8")
    rc = generate(good, out)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert_reported(err, "output", "not a generated package", "MANIFEST.json")
    assert snapshot(out / "planar_2r") == {"notes.txt": b"mine\n"}
    assert sorted(p.name for p in out.iterdir()) == ["planar_2r"]


def test_same_robot_name_from_another_description_is_not_overwritten(tmp_path, capsys):
    first = tmp_path / "planar_2r.toml"
    first.write_text(PLANAR, encoding="utf-8")
    second = tmp_path / "planar_2r_stiff.toml"
    second.write_text(edit(PLANAR, "stiffness = 100.0", "stiffness = 500.0"), encoding="utf-8")
    out = tmp_path / "out"
    assert generate(first, out) == 0, capsys.readouterr().err
    capsys.readouterr()
    before = snapshot(out / "planar_2r")
    assert "MANIFEST.json" in before

    rc = generate(second, out)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert_reported(err, "output", "planar_2r", "generated from ../planar_2r.toml", "planar_2r_stiff.toml", "--force")
    assert snapshot(out / "planar_2r") == before
    assert sorted(p.name for p in out.iterdir()) == ["planar_2r"], "staging directory left behind"

    # regenerating from the same description is allowed
    assert generate(first, out) == 0, capsys.readouterr().err
    assert snapshot(out / "planar_2r") == before


def test_same_file_name_in_another_directory_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first, second = tmp_path / "a" / "robot.toml", tmp_path / "b" / "robot.toml"
    first.write_text(PLANAR, encoding="utf-8")
    second.write_text(edit(PLANAR, "stiffness = 100.0", "stiffness = 500.0"), encoding="utf-8")
    out = tmp_path / "out"
    assert generate(first, out) == 0, capsys.readouterr().err
    before = snapshot(out / "planar_2r")
    rc = generate(second, out)
    capsys.readouterr()
    assert rc == 2
    assert snapshot(out / "planar_2r") == before


def test_copied_example_files_still_generate(tmp_path):
    """Guard for the cases above: the unedited copies are valid, so each failure is the edit's."""
    shutil.copy(ROBOTS / "planar_2r.toml", tmp_path / "planar_2r.toml")
    assert load_robot(tmp_path / "planar_2r.toml").n_joints == 2
    assert load_robot(write_panda(tmp_path)).n_joints == 7
    assert load_robot(write_small(tmp_path)).n_joints == 2
