"""Stage 1 (description): starting descriptions for `flexjoint-gen new` and `inspect --write`.

Stage 1 (description), run backwards: it takes a robot name, a convention
and a joint count and gives the text of a `[[links]]` table description with
every field of the link schema (`LINK_FIELDS`), its unit and frame in a
comment.  The numbers are placeholders of a planar N-link arm (rods of 0.3 m
and 1 kg swinging in the x-y plane, gravity along -y), valid as they are: the
file loads and generates before it is edited.
"""

from __future__ import annotations

import keyword
from pathlib import Path

from ..errors import DescriptionError, OutputError
from ..toolchain import write_atomically
from . import load_robot
from .model import LINK_FIELDS

LINK_LENGTH = 0.3  # m, each placeholder rod
LINK_MASS = 1.0  # kg
FLEX_PLACEHOLDERS = {"stiffness": 100.0, "motor_inertia": 0.05, "motor_damping": 0.05, "link_damping": 0.1}
FLEX_COMMENTS = {  # unit, meaning (ERRATA section 1) and rule of each flexibility field
    "stiffness": "N m/rad, joint spring K between motor and link (> 0)",
    "motor_inertia": "kg m^2, rotor inertia reflected to the link side, D_m (> 0)",
    "motor_damping": "N m s/rad, motor-side viscous friction B_m (>= 0)",
    "link_damping": "N m s/rad, link-side viscous friction F_l (>= 0)",
}
PRISMATIC_UNITS = {  # the same fields for a prismatic joint (q in m)
    "stiffness": "N/m", "motor_inertia": "kg", "motor_damping": "N s/m", "link_damping": "N s/m",
    "torque_limit": "N",
}
TORQUE_LIMIT_COMMENT = "N m (N for a prismatic joint), |tau| limit (> 0, optional)"
CONTROLLER_EXAMPLE = [
    "",
    "# Controller defaults of this robot (`flexjoint-gen simulate`, Controller() and the C init read them).",
    "# default: the controller a run uses when none is named. backstepping tracked on the Panda, the iiwa and the",
    "# SCARA under realistic sensors, delay and an unknown payload; where it diverges (the PUMAs at 0.1 ms) use",
    "# \"singular_perturbation\" (docs/real-arm.md). The paper's two-stage law is \"adaptive\".",
    "[controller]",
    'default = "backstepping"',
    '# known = ["motor_inertia", "motor_damping"]',
    "# Ts = 0.001                     # s; default: the largest of 10, 5, 2, 1, 0.5 ... ms with omega_max Ts <= 0.4",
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


def _link_lines(i: int, convention: str) -> list[str]:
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
    fields = {
        "type": comment_line('type = "revolute"', '"revolute" (theta = q + theta_offset) or "prismatic" (d = q + d)'
                             if first else '"revolute" or "prismatic"'),
        "a": comment_line(f"a = {a!r}", a_note),
        "alpha": comment_line("alpha = 0.0", alpha_note),
        "d": comment_line("d = 0.0", d_note),
        "theta_offset": comment_line("theta_offset = 0.0", theta_note),
        "mass": comment_line(f"mass = {mass!r}", "kg (>= 0; a massless link may carry rotor inertia)"),
        "com": comment_line(f"com = [{com_x!r}, 0.0, 0.0]", com_note),
        "inertia": comment_line(f"inertia = [{ixx!r}, {izz!r}, {izz!r}, 0.0, 0.0, 0.0]",
                                f"kg m^2, about the COM, axes of link frame {i}"),
    }
    fields |= {key: comment_line(f"{key} = {value!r}", FLEX_COMMENTS[key]) for key, value in FLEX_PLACEHOLDERS.items()}
    fields["torque_limit"] = comment_line("# torque_limit = 50.0", TORQUE_LIMIT_COMMENT)
    fields["coulomb_friction"] = comment_line("# coulomb_friction = 0.3", COULOMB_COMMENT)
    fields["friction_velocity_scale"] = comment_line("# friction_velocity_scale = 0.05", VELOCITY_SCALE_COMMENT)
    fields["range"] = comment_line("# range = [-2.9, 2.9]", RANGE_COMMENT)
    if first:
        fields["inertia"] += ("\n#   [ixx, iyy, izz, ixy, ixz, iyz]: no negative principal moment (a zero one,"
                              "\n#   or a miss of the triangle inequality, is a warning)"
                              "\n#   (here a slender rod, iyy = izz = m L^2 / 12)")
        fields["stiffness"] += ("\n# A prismatic row's fields are in N/m (stiffness), kg (motor_inertia), N s/m"
                                "\n# (dampings) and N (torque_limit); its q is in m.")
    return ["", comment_line("[[links]]", f"link {i}, moved by joint {i}"),
            comment_line(f'name = "joint{i}"', "joint name, any unique string (default joint<i>)"),
            *(fields[key] for key in LINK_FIELDS)]  # the schema's order; a new field fails here


COULOMB_COMMENT = "N m, link-side Coulomb friction F_c tanh(q' / v_s) (>= 0; estimated as FC<i>)"
VELOCITY_SCALE_COMMENT = "rad/s, v_s of the smooth Coulomb term (default 0.05)"
RANGE_COMMENT = "rad, position limits [lower, upper] (the built-in cases stay inside)"


def description_toml(name: str, convention: str, joints: int) -> str:
    """The text of a valid `convention` table description of a planar arm with `joints` links."""
    _check(name, joints, convention)
    lines = [
        (f"# Flexible-joint robot description for flexjoint_gen: {name}, {joints} revolute joint"
         f"{'s' if joints > 1 else ''}, {convention} table."),
        f"# (written by `flexjoint-gen new {name} --{convention} --joints {joints}`; edit it freely).",
        "#",
        (f"# The numbers are PLACEHOLDERS of a planar arm: {joints} rod{'s' if joints > 1 else ''} of "
         f"{LINK_LENGTH} m and {LINK_MASS} kg in the x-y plane,"),
        "# all joint axes along z, gravity along -y. Replace them with your robot's data.",
        "# Units: SI (m, rad, kg, kg m^2, N m/rad, N m s/rad).",
        *SKETCH.strip("\n").splitlines(),
        "",
        comment_line(f'name = "{name}"', "Python identifier: the generated package's name"),
        comment_line(f'description = "{name}: {joints}-link flexible-joint arm (placeholder data)"', "free text"),
        comment_line(f'convention = "{convention}"', '"dh" (standard) or "mdh" (modified, Craig); see above'),
        comment_line("gravity = [0.0, -9.81, 0.0]", "m/s^2, gravitational acceleration in the base frame"),
        comment_line("# zero_parameters = []", 'raw parameters 0 by symmetry (e.g. ["MY1"]): not estimated'),
    ]
    for i in range(1, joints + 1):
        lines += _link_lines(i, convention)
    lines += CONTROLLER_EXAMPLE
    return "\n".join(lines) + "\n"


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
