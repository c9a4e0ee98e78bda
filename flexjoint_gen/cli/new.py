"""`flexjoint-gen new`: write a commented DH or modified-DH robot description to start from."""

from __future__ import annotations

import sys
from pathlib import Path

from ..description.scaffold import dh_description, write_description


def cmd_new(args) -> int:
    text = dh_description(args.name, args.convention, args.joints)
    target = Path(args.output or f"{args.name}.toml")
    write_description(text, target, args.force)
    print(f"wrote {target} ({args.joints} joints, {args.convention}); edit it, then "
          f"`flexjoint-gen generate {target}`", file=sys.stderr)
    return 0


def add_parser(subparsers) -> None:
    """Register `new` on the `flexjoint-gen` subcommand parsers."""
    p = subparsers.add_parser("new", help="write a commented DH/MDH robot description to start from",
                              epilog="example: flexjoint-gen new my_arm --mdh --joints 3 -o robots/my_arm.toml")
    p.add_argument("name", help="robot name (a Python identifier: the generated package's name)")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--dh", dest="convention", action="store_const", const="dh",
                       help="standard Denavit-Hartenberg table")
    group.add_argument("--mdh", dest="convention", action="store_const", const="mdh",
                       help="modified (Craig) Denavit-Hartenberg table")
    p.add_argument("--joints", type=int, required=True, metavar="N", help="number of revolute joints (>= 1)")
    p.add_argument("-o", "--output", metavar="ROBOT.toml", help="file to write (default: NAME.toml)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=cmd_new)
