"""`flexjoint-gen export-mjcf ROBOT.toml -o FILE.xml`: the flexible-joint arm as an MJCF model for MuJoCo.

The file is the package's `<robot>.xml` (codegen/mjcf_model.py: link joints named as the
package's JOINT_NAMES, rotor hinges and motor actuators `<joint>_motor`, spring tendons
`<joint>_spring`), taken from the description's cached package (generated once per change).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..pipeline import cached_package_dir
from ..toolchain import write_text_atomically
from .generate import stage_printer


def cmd_export_mjcf(args) -> int:
    package = cached_package_dir(args.robot, stage_printer(args.quiet))
    source = package / f"{package.name}.xml"
    target = write_text_atomically(Path(args.output), source.read_text(encoding="utf-8"))
    if not args.quiet:
        print(f"wrote {target} (MJCF of {package.name}: rotors <joint>_motor, springs <joint>_spring)",
              file=sys.stderr)
    return 0


def add_parser(subparsers) -> None:
    """Register `export-mjcf` on the `flexjoint-gen` subcommand parsers."""
    p = subparsers.add_parser("export-mjcf", help="write the flexible-joint arm as an MJCF model for MuJoCo",
                              epilog="example: flexjoint-gen export-mjcf robots/panda.toml -o panda.xml")
    p.add_argument("robot", help="robot description TOML")
    p.add_argument("-o", "--output", required=True, metavar="FILE.xml", help="the MJCF file to write")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_export_mjcf)
