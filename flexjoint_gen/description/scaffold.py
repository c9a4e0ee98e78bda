"""Stage 1 (description): starting descriptions for `flexjoint-gen new` and `inspect --write`.

Stage 1 (description), run backwards.  `description_toml(head, top, tables)` is the one writer of
both commands: comment lines, top-level entries and tables (`Entry`, `Table`), every entry with
its unit in a comment, and the [controller] example; the flexibility placeholders and their
comments (`joint_entries`) are the same in both.  `dh_description(name, convention, joints)`
(`new`) gives a `[[links]]` table with every field of the link schema (`LINK_FIELDS`): the
numbers are placeholders of a planar N-link arm (rods of 0.3 m and 1 kg swinging in the x-y
plane, gravity along -y), valid as they are: the file loads and generates before it is edited.
cli/inspect.py builds a URDF or MJCF chain's tables (`inspect --write`).
"""

from __future__ import annotations

import keyword
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import DescriptionError, OutputError
from ..toolchain import write_atomically
from . import load_robot
from .model import FLEX_FIELDS, LINK_FIELDS

LINK_LENGTH = 0.3  # m, each placeholder rod
LINK_MASS = 1.0  # kg
# one set of placeholders for both commands (`new`, `inspect --write`): a geared joint of a small arm
PLACEHOLDERS = {"stiffness": 1000.0, "motor_inertia": 0.1, "motor_damping": 0.1, "link_damping": 0.1,
                "torque_limit": 100.0}
JOINT_COMMENTS = {  # unit, meaning (eqs 1-2) and rule of each flexibility field and of the torque limit
    "stiffness": "N m/rad, joint spring K between motor and link (> 0)",
    "motor_inertia": "kg m^2, rotor inertia reflected to the link side, D_m (> 0)",
    "motor_damping": "N m s/rad, motor-side viscous friction B_m (>= 0)",
    "link_damping": "N m s/rad, link-side viscous friction F_l (>= 0)",
    "torque_limit": "N m (N for a prismatic joint), |tau| limit (> 0, optional)",
}
UNITS = {  # the units alone, of a revolute and of a prismatic joint (q in m)
    "revolute": {"stiffness": "N m/rad", "motor_inertia": "kg m^2", "motor_damping": "N m s/rad",
                 "link_damping": "N m s/rad", "torque_limit": "N m"},
    "prismatic": {"stiffness": "N/m", "motor_inertia": "kg", "motor_damping": "N s/m", "link_damping": "N s/m",
                  "torque_limit": "N"},
}
COULOMB_COMMENT = "N m, link-side Coulomb friction F_c tanh(q' / v_s) (>= 0; estimated as FC<i>)"
VELOCITY_SCALE_COMMENT = "rad/s, v_s of the smooth Coulomb term (default 0.05)"
RANGE_COMMENT = "rad, position limits [lower, upper] (the built-in cases stay inside)"
CONTROLLER_EXAMPLE = [
    "",
    "# Controller defaults of this robot (`flexjoint-gen simulate`, Controller() and the C init read them).",
    "# default: the controller a run uses when none is named. backstepping tracked on the Panda, the iiwa and the",
    "# SCARA under realistic sensors, delay and an unknown payload; where it diverges (the PUMAs at 0.1 ms) use",
    "# \"singular_perturbation\" (docs/real-arm.md). The paper's two-stage law is \"adaptive\".",
    "[controller]",
    'default = "backstepping"',
    '# known = ["motor_inertia", "motor_damping"]',
    "# Ts = 0.001                     # s; left out: the largest of 10, 5, 2, 1, 0.5 ... ms with omega_max Ts <= 0.4",
    "#                                 # for the fastest spring mode (`generate` prints the one it chose)",
    "# gains = { kv1 = 30.0, kv2 = 100.0 }   # default: scaled to the robot and Ts (docs/robot-description.md)",
]

SKETCH = r"""
# The two conventions (theta = q + theta_offset for a revolute row; a row with type = "prismatic"
# slides instead: d_i = q_i + d, theta_i = theta_offset fixed):
#
#   convention = "dh"  (standard, Denavit-Hartenberg / Spong)
#       T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
#       joint i turns about z_{i-1}; link frame i sits at the FAR end of link i.
#
#          z_{i-1}                       z_i
#            ^                            ^
#            |          link i            |
#     . . . -O============================O---> x_i
#         joint i                     joint i+1
#       (frame i-1)                   (frame i)
#            |<----------- a_i ---------->|     row i: a_i, alpha_i (z_{i-1} -> z_i about x_i), d_i
#
#   convention = "mdh"  (modified, Craig)
#       T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)
#       joint i turns about z_i; link frame i sits at the NEAR end of link i.
#
#            z_i                          z_{i+1}
#            ^                            ^
#            |          link i            |
#     . . . -O---> x_i ===================O- . . .
#         joint i                     joint i+1
#        (frame i)                   (frame i+1)
#            |<----------- a ------------>|     row i+1: a, alpha (z_i -> z_{i+1} about x_i), d_{i+1}
#
#   So row i of an mdh table holds Craig's a_{i-1} and alpha_{i-1}: the FIRST row's a and alpha
#   place joint 1 in the base frame, and the last link's length appears in no row (only in its COM).
#   mass, com and inertia of row i are always those of link i, in link frame i.
"""


def _check(name: str, joints: int, convention: str) -> None:
    problems = []
    if not name.isidentifier() or keyword.iskeyword(name):
        problems.append(f"new: NAME must be a Python identifier (it names the generated package), got {name!r}")
    if joints < 1:
        problems.append(f"new: --joints must be >= 1, got {joints}")
    if convention not in ("dh", "mdh"):
        problems.append(f"new: convention must be \"dh\" or \"mdh\", got {convention!r}")
    if problems:
        raise DescriptionError(problems)


def comment_line(code: str, comment: str) -> str:
    """`code` and its comment, the comments of a file in one column."""
    return f"{code:<34} # {comment}"


@dataclass(frozen=True)
class Entry:
    """One `key = value` of a description and its comment; `off`: written commented out (a suggestion)."""

    key: str
    value: str  # TOML text
    comment: str
    off: bool = False
    notes: tuple[str, ...] = ()  # comment lines under it

    def lines(self, off: bool = False) -> list[str]:
        code = f"{'# ' if off or self.off else ''}{self.key} = {self.value}"
        return [comment_line(code, self.comment), *self.notes]


@dataclass(frozen=True)
class Table:
    """A `[header]` and its entries; `off`: the whole table commented out; `intro`: comment lines above it."""

    header: str
    comment: str
    entries: tuple[Entry, ...]
    off: bool = False
    intro: tuple[str, ...] = ()


def description_toml(head: list[str], top: list[Entry], tables: list[Table]) -> str:
    """The text of a description: `head` (comment lines), the top-level entries, each table, and the
    [controller] example.  The one writer of `new` (a DH table) and `inspect --write` (a URDF/MJCF chain)."""
    lines = [*head, "", *(line for entry in top for line in entry.lines())]
    for table in tables:
        if table.intro:
            lines += ["", *table.intro]
        lines += ["", comment_line(f"{'# ' if table.off else ''}{table.header}", table.comment)]
        lines += [line for entry in table.entries for line in entry.lines(table.off)]
    lines += CONTROLLER_EXAMPLE
    return "\n".join(lines) + "\n"


def joint_entries(comments: dict[str, str], values: dict[str, float] | None = None) -> list[Entry]:
    """The four flexibility fields (the placeholders, or `values`: a file's own data) and a commented-out
    torque limit, in the schema's order, each with its comment from `comments`."""
    values = PLACEHOLDERS | (values or {})
    return [Entry(key, repr(values[key]), comments[key], off=key == "torque_limit")
            for key in (*FLEX_FIELDS, "torque_limit")]


def _link_table(i: int, convention: str) -> Table:
    """Row i (1-based) of the placeholder planar arm: rod i of LINK_LENGTH along x of its frame.

    Every comment names the frames of this row; the first row also says what the rules are.
    """
    length, mass, first, prev = LINK_LENGTH, LINK_MASS, i == 1, i - 1
    if convention == "dh":
        a, com_x = length, -length / 2  # frame i at the far end of rod i
        a_note = f"m, along x_{i}: from z_{prev} to z_{i}" + (" (here the length of link 1)" if first else "")
        alpha_note = f"rad, about x_{i}: from z_{prev} to z_{i}"
        d_note = f"m, along z_{prev}: from x_{prev} to x_{i}"
        com_where = "behind"
    else:
        a, com_x = (0.0 if first else length), length / 2  # frame i at joint i, the near end of rod i
        a_note = f"m, along x_{prev}: from z_{prev} to z_{i}" + (
            " (Craig's a_0: 0 puts joint 1 on the base z axis)" if first else f" (the length of link {prev})")
        alpha_note = f"rad, about x_{prev}: from z_{prev} to z_{i}"
        d_note = f"m, along z_{i}: from x_{prev} to x_{i}"
        com_where = "ahead of"
    izz = mass * length**2 / 12  # slender rod about its middle
    ixx = 1e-3 * izz  # a little, so that the inertia is positive definite
    theta_note = f"rad, theta_{i} = q_{i} + theta_offset" + (" (q = 0 is the pose of this table)" if first else "")
    com_note = f"m, centre of mass in link frame {i}" + (f" (mid-rod, {com_where} the frame)" if first else "")
    entries = [
        Entry("type", '"revolute"', '"revolute" (theta = q + theta_offset) or "prismatic" (d = q + d)'
              if first else '"revolute" or "prismatic"'),
        Entry("a", repr(a), a_note),
        Entry("alpha", "0.0", alpha_note),
        Entry("d", "0.0", d_note),
        Entry("theta_offset", "0.0", theta_note),
        Entry("mass", repr(mass), "kg (>= 0; a massless link may carry rotor inertia)"),
        Entry("com", f"[{com_x!r}, 0.0, 0.0]", com_note),
        Entry("inertia", f"[{ixx!r}, {izz!r}, {izz!r}, 0.0, 0.0, 0.0]",
              f"kg m^2, about the COM, axes of link frame {i}",
              notes=("#   [ixx, iyy, izz, ixy, ixz, iyz]: no negative principal moment (a zero one,",
                     "#   or a miss of the triangle inequality, is a warning)",
                     "#   (here a slender rod, iyy = izz = m L^2 / 12)") if first else ()),
        *joint_entries(JOINT_COMMENTS),
        Entry("coulomb_friction", "0.3", COULOMB_COMMENT, off=True),
        Entry("friction_velocity_scale", "0.05", VELOCITY_SCALE_COMMENT, off=True),
        Entry("range", "[-2.9, 2.9]", RANGE_COMMENT, off=True),
    ]
    if first:
        k = next(k for k, entry in enumerate(entries) if entry.key == "stiffness")
        entries[k] = replace(entries[k], notes=("# A prismatic row's fields are in N/m (stiffness), kg (motor_inertia),"
                                                " N s/m", "# (dampings) and N (torque_limit); its q is in m."))
    assert [entry.key for entry in entries] == list(LINK_FIELDS)  # the schema's order; a new field fails here
    name = Entry("name", f'"joint{i}"', "joint name, any unique string (default joint<i>)")
    return Table("[[links]]", f"link {i}, moved by joint {i}", (name, *entries))


def dh_description(name: str, convention: str, joints: int) -> str:
    """The text of a valid `convention` table description of a planar arm with `joints` links (`new`)."""
    _check(name, joints, convention)
    head = [
        (f"# Flexible-joint robot description for flexjoint_gen: {name}, {joints} revolute joint"
         f"{'s' if joints > 1 else ''}, {convention} table."),
        f"# (written by `flexjoint-gen new {name} --{convention} --joints {joints}`; edit it freely).",
        "#",
        (f"# The numbers are PLACEHOLDERS of a planar arm: {joints} rod{'s' if joints > 1 else ''} of "
         f"{LINK_LENGTH} m and {LINK_MASS} kg in the x-y plane,"),
        "# all joint axes along z, gravity along -y. Replace them with your robot's data.",
        "# Units: SI (m, rad, kg, kg m^2, N m/rad, N m s/rad).",
        *SKETCH.strip("\n").splitlines(),
    ]
    top = [
        Entry("name", f'"{name}"', "Python identifier: the generated package's name"),
        Entry("description", f'"{name}: {joints}-link flexible-joint arm (placeholder data)"', "free text"),
        Entry("convention", f'"{convention}"', '"dh" (standard) or "mdh" (modified, Craig); see above'),
        Entry("gravity", "[0.0, -9.81, 0.0]", "m/s^2, gravitational acceleration in the base frame"),
        Entry("zero_parameters", "[]", 'raw parameters 0 by symmetry (e.g. ["MY1"]): not estimated', off=True),
    ]
    return description_toml(head, top, [_link_table(i, convention) for i in range(1, joints + 1)])


def write_description(text: str, target: Path, force: bool) -> None:
    """Write a description to `target` (never over a file unless `force`) once `load_robot` accepts it there.

    It is checked where it will live, so that a relative `urdf` path resolves as it will.
    """
    if target.is_dir():
        raise OutputError(f"{target}: is a directory; give the path of a .toml file to write")
    if target.exists() and not force:
        raise OutputError(f"{target}: already exists; pass --force to overwrite it")

    def build(staging: Path) -> None:
        staging.write_text(text, encoding="utf-8")
        load_robot(staging)

    write_atomically(target, build)
