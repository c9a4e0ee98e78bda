"""`flexjoint-gen inspect`: a URDF's or MJCF's kinematic tree, its movable-joint chains, and a starting robot TOML.

It takes a URDF or MJCF file and gives text: the tree (links with mass, joints
with type, axis, limits and what the file says of the drive), one chain per leaf
link, and for a chosen base and tip a robot description that `load_robot` reads
as it is.  The tree is description/tree.py's `KinematicTree` (read by urdf.py or,
through MuJoCo's compiler, mjcf.py) and the chain description/chain.py's
`build_urdf_chain`, so `inspect` accepts exactly what `generate` accepts.
A URDF's meshes are never opened; an MJCF's are stripped when missing.
"""

from __future__ import annotations

import json
import keyword
import os
import re
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

from ..description.chain import DEFAULT_URDF_GRAVITY, build_urdf_chain, chain_report, read_robot_file
from ..description.model import Body
from ..description.problems import Problems
from ..description.scaffold import (
    JOINT_COMMENTS,
    UNITS,
    Entry,
    Table,
    description_toml,
    joint_entries,
    write_description,
)
from ..description.tree import KinematicTree, TreeJoint
from ..errors import DescriptionError

LIMIT_UNITS = {"revolute": "rad", "prismatic": "m"}


# ---------------------------------------------------------------- text


def _number(x: float) -> str:
    return f"{x:.6g}" if x != 0 else "0"


def _vector(v) -> str:
    return "[" + ", ".join(_number(float(x)) for x in v) + "]"


def _mass(body: Body | None) -> str:
    if body is None:
        return "massless, no <inertial>"
    return "massless" if body.mass == 0 else f"{_number(body.mass)} kg"


def joint_summary(tree: KinematicTree, joint: TreeJoint) -> str:
    """`revolute, axis [0, 0, 1], limits [-2.9, 2.9] rad, effort 87 N m` (axis in the joint frame)."""
    if joint.kind == "fixed":
        return "fixed"
    text = f"{joint.kind}{' (mimic)' if joint.mimic else ''}, axis {_vector(joint.axis)}"
    if joint.limits is not None:
        lower, upper = joint.limits
        text += f", limits [{_number(lower)}, {_number(upper)}] {LIMIT_UNITS.get(joint.kind, '')}".rstrip()
    elif joint.kind == "continuous":
        text += ", no limits"
    prismatic = joint.kind == "prismatic"
    if joint.effort is not None:
        text += f", effort {_number(joint.effort)} {'N' if prismatic else 'N m'}"
    if joint.damping is not None:
        text += f", damping {_number(joint.damping)} {'N s/m' if prismatic else 'N m s/rad'}"
    if joint.motor_inertia is not None:
        text += f", armature {_number(joint.motor_inertia)} {'kg' if prismatic else 'kg m^2'}"
    return text


def tree_lines(tree: KinematicTree, base: str) -> list[str]:
    """The links and joints below `base`, one joint per line, indented by depth."""
    lines = [f"{base}  ({_mass(tree.links[base])})"]

    def walk(link: str, prefix: str) -> None:
        below = tree.children(link)
        for k, joint in enumerate(below):
            last = k == len(below) - 1
            lines.append(f"{prefix}{'`-- ' if last else '|-- '}{joint.name} ({joint_summary(tree, joint)}) "
                         f"-> {joint.child}  ({_mass(tree.links[joint.child])})")
            walk(joint.child, prefix + ("    " if last else "|   "))

    walk(base, "  ")
    return lines


def compact_names(names: list[str]) -> str:
    """`panda_joint1..7, gripper`: each run of three or more names numbered one after another is shortened."""
    groups: list[list[tuple[str, int]]] = []
    for name in names:
        match = re.fullmatch(r"(.*?)([1-9]\d*|0)", name)
        key = (match.group(1), int(match.group(2))) if match else (name, -1)
        last = groups[-1][-1] if groups else None
        if match and last is not None and last[1] >= 0 and last[0] == key[0] and last[1] + 1 == key[1]:
            groups[-1].append(key)
        else:
            groups.append([key])
    out = []
    for group in groups:
        if len(group) >= 3:
            out.append(f"{group[0][0]}{group[0][1]}..{group[-1][1]}")
        else:
            out += [prefix if number < 0 else f"{prefix}{number}" for prefix, number in group]
    return ", ".join(out)


def chain_line(tree: KinematicTree, base: str, tip: str) -> str:
    """`base -> tip: 7 revolute (panda_joint1..7)`, and why a chain cannot be a description if so."""
    movable = [j for j in tree.joints_between(base, tip) or [] if j.kind != "fixed"]
    counts: dict[str, int] = {}
    for j in movable:
        counts[j.kind] = counts.get(j.kind, 0) + 1
    kinds = ", ".join(f"{n} {kind}" for kind, n in counts.items()) or "no movable joint"
    line = f"{base} -> {tip}: {kinds}"
    if movable:
        line += f" ({compact_names([j.name for j in movable])})"
    return line


def verdict_lines(tree: KinematicTree, base: str, tip: str) -> list[str]:
    """Whether `generate` accepts the chain, and the errors or warnings it would print (indented)."""
    errors, warnings = chain_report(tree, base, tip)
    label = f"{tree.label or tree.path.name}: "
    if errors:
        head = [f"  will not generate ({len(errors)} problem{'s' if len(errors) > 1 else ''}):"]
        return head + [f"    error: {e.removeprefix(label)}" for e in errors]
    head = [f"  generates{f' with {len(warnings)} warning' + ('s' if len(warnings) > 1 else '') if warnings else ''}"]
    return head + [f"    warning: {w.removeprefix(label)}" for w in warnings]


def inspect_text(tree: KinematicTree, base: str) -> str:
    """What `inspect` prints: a header, the tree below `base` and one chain per leaf."""
    kinds: dict[str, int] = {}
    for j in tree.joints:
        kinds[j.kind] = kinds.get(j.kind, 0) + 1
    total = sum(b.mass for b in tree.links.values() if b is not None)
    lines = [f"robot {tree.name!r} ({tree.path.name}): {len(tree.links)} links, {len(tree.joints)} joints"
             + (f" ({', '.join(f'{n} {k}' for k, n in kinds.items())})" if kinds else "")
             + f", total mass {_number(total)} kg, root link {tree.root_link}",
             "",
             "kinematic tree (mass of each link; joint axis in the joint frame):"]
    lines += ["  " + line for line in tree_lines(tree, base)]
    lines += ["", f"movable-joint chains from {base} to each leaf (use a leaf or any link above it as --tip):"]
    for leaf in tree.leaves(base):
        if leaf != base:
            lines += ["  " + chain_line(tree, base, leaf)] + ["  " + v for v in verdict_lines(tree, base, leaf)]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- robot TOML


def python_name(text: str) -> str:
    """A URDF robot name made a lower-case Python identifier (`Franka-Panda 2` -> `franka_panda_2`)."""
    name = re.sub(r"\W+", "_", text.strip(), flags=re.ASCII).strip("_").lower() or "robot"
    if name[0].isdigit():
        name = f"robot_{name}"
    return f"{name}_" if keyword.iskeyword(name) else name


def _toml_string(text: str) -> str:
    # a JSON string is a TOML basic string, once DEL (which JSON leaves as it is) is escaped
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_key(name: str) -> str:
    """A TOML table key: bare if it can be, else a quoted string (`"joint_7.0"`)."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else _toml_string(name)


def _comment(text: str) -> str:
    return "".join(c if c.isprintable() else "?" for c in text)


def urdf_description(tree: KinematicTree, base: str, tip: str, toml_dir: Path) -> str:
    """A robot description for the base-to-tip chain of `tree`, with `urdf` relative to `toml_dir`."""
    problems = Problems(tree.label or tree.path.name)
    chain = build_urdf_chain(tree, base, tip, problems)
    problems.raise_if_any()
    try:
        robot_file = Path(os.path.relpath(tree.path.resolve(), toml_dir.resolve())).as_posix()
    except ValueError:  # another drive on Windows: no relative path exists
        robot_file = tree.path.resolve().as_posix()
    command = f"flexjoint-gen inspect {tree.path.name} --tip {tip}" + (f" --base {base}" if base != tree.root_link
                                                                       else "")
    head = [
        f"# Flexible-joint robot description for flexjoint_gen, from the {tree.fmt} robot {_comment(repr(tree.name))}",
        f"# (written by `{_comment(command)}`; edit it freely).",
        "#",
        f"# Chain {_comment(chain_line(tree, base, tip))}.",
        f"# The rigid-body data (kinematics, masses, inertias) come from the {tree.fmt}; the joint",
        "# flexibility below is PLACEHOLDER data, not identified for this robot: replace it.",
    ]
    for note in tree.notes + chain.notes:
        head += textwrap.wrap(f"Note: {_comment(note)}.", 96, initial_indent="# ", subsequent_indent="#   ")
    file_gravity = tree.base_gravity(base)
    gravity = ", ".join(repr(float(g)) for g in (DEFAULT_URDF_GRAVITY if file_gravity is None else file_gravity))
    where = f"m/s^2, in the {_comment(base)} frame"
    top = [
        Entry("name", _toml_string(python_name(tree.name)), "a Python identifier: the package's name"),
        Entry(tree.fmt.lower(), _toml_string(robot_file), "relative to this file's directory"),
        Entry("base_link", _toml_string(base), "the fixed base; gravity is given in its frame"),
        Entry("tip_link", _toml_string(tip), "links off the base-to-tip path are locked at 0 and merged"),
        Entry("gravity", f"[{gravity}]", f"{where} (the default: -z is down)") if file_gravity is None else
        Entry("gravity", f"[{gravity}]", f"{where}; the default: the MJCF's <option gravity>", off=True),
    ]
    defaults = joint_entries(JOINT_COMMENTS)
    if any(j.kind == "prismatic" for j in chain.movable):
        defaults[-1] = replace(defaults[-1], notes=(
            "# For a prismatic joint the same fields are in N/m, kg, N s/m and N (q is in m).",))
    tables = [Table("[flexibility]", "defaults for every movable joint on the chain", tuple(defaults))]
    intro = ("# Per-joint overrides: uncomment a block and the values that differ from [flexibility].",
             "# A joint's <dynamics damping> and <limit effort> in the URDF (MJCF: damping, forcerange or",
             "# actuatorfrcrange, armature) are its link_damping and torque_limit (and motor_inertia), shown",
             "# below where there are; [joints.NAME] overrides them.")
    for number, joint in enumerate(chain.movable, 1):
        units = UNITS["prismatic" if joint.kind == "prismatic" else "revolute"]
        found = {"link_damping": (joint.damping, f"from the {tree.fmt} damping"),
                 "motor_inertia": (joint.motor_inertia, "from the MJCF armature"),
                 "torque_limit": (joint.effort, f"from the {tree.fmt}")}
        values = {key: value for key, (value, _) in found.items() if value is not None}
        comments = units | {key: f"{units[key]} ({source})" for key, (value, source) in found.items()
                            if value is not None}
        if joint.effort is None:
            comments["torque_limit"] = f"{units['torque_limit']} (none in the {tree.fmt}; optional)"
        summary = f"joint {number}: {_comment(joint_summary(tree, joint))}"
        tables.append(Table(f"[joints.{_toml_key(joint.name)}]", summary, tuple(joint_entries(comments, values)),
                            off=True, intro=intro if number == 1 else ()))
    return description_toml(head, top, tables)


# ---------------------------------------------------------------- CLI


def cmd_inspect(args) -> int:
    path = Path(args.urdf)
    tree = read_robot_file(path, path.name, "mjcf" if _is_mjcf(path) else "urdf")
    base = args.base or tree.root_link
    if base not in tree.links:
        raise DescriptionError([f"{tree.path.name}: --base: no link named {base!r} in the {tree.fmt}"])
    sys.stdout.write(inspect_text(tree, base))
    if args.tip is None:
        if args.write:
            tips = [leaf for leaf in tree.leaves(base) if leaf != base]
            raise DescriptionError([(f"{tree.path.name}: --write needs --tip (leaf links below {base}: "
                                          f"{', '.join(tips) or 'none'})")])
        return 0
    if args.tip not in tree.links:
        below = sorted(link for link in tree.links if link != base and tree.joints_between(base, link) is not None)
        raise DescriptionError([(f"{tree.path.name}: --tip: no link named {args.tip!r} in the {tree.fmt}; "
                                      f"links below {base}: {', '.join(below) or 'none'}")])
    if args.write:
        target = Path(args.write)
        write_description(urdf_description(tree, base, args.tip, target.parent), target, args.force)
        print(f"wrote {target} ({base} -> {args.tip}); edit its [flexibility] table, then "
              f"`flexjoint-gen generate {target}`", file=sys.stderr)
    else:
        sys.stdout.write("\n" + urdf_description(tree, base, args.tip, Path.cwd()))
    return 0


def _is_mjcf(path: Path) -> bool:
    """An MJCF file: its root element is <mujoco> (a URDF's is <robot>)."""
    try:
        head = path.read_bytes()[:4096]
    except OSError:
        return False  # read_urdf reports it
    return re.search(rb"<mujoco[\s>/]", head) is not None


def add_parser(subparsers) -> None:
    """Register `inspect` on the `flexjoint-gen` subcommand parsers."""
    p = subparsers.add_parser(
        "inspect", help="show a URDF's or MJCF's kinematic tree and chains; write a robot TOML for one chain",
        epilog="example: flexjoint-gen inspect robots/panda.urdf --tip panda_hand --write my_panda.toml")
    p.add_argument("urdf", metavar="FILE", help="URDF or MJCF file (MJCF needs the mujoco extra)")
    p.add_argument("--tip", help="tip link of the chain to describe")
    p.add_argument("--base", help="base link of the chain (default: the URDF's root link)")
    p.add_argument("--write", metavar="ROBOT.toml", help="write the robot description there (needs --tip)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --write file")
    p.set_defaults(func=cmd_inspect)

