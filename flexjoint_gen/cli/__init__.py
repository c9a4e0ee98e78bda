"""`flexjoint-gen`: generate, check, list, simulate, sweep, inspect, new, identify, excite: flexible-joint arms.

Errors the user can fix print one line per problem to stderr and exit 2; a
simulation ends with a verdict line and exits 0 when it tracked, 4 when it finished but did
not track, saturated or left a joint range, 3 when it diverged; a stale `generated/` makes
`check` exit 1.
One module per subcommand group; this one builds the parser and runs it.
"""

from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from ..controllers import SWITCHING_RULES, names
from ..errors import FlexjointError
from ..runtime.cases import CASES
from ..runtime.simulate import ENGINES
from ..runtime.verdict import DEFAULT_TOLERANCE
from . import excite, export_mjcf, identify, inspect, new, sweep
from .generate import cmd_check, cmd_generate, cmd_list
from .simulate import cmd_simulate

EXIT_USER_ERROR = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flexjoint-gen", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"flexjoint-gen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("generate", help="generate controller packages",
                       epilog="example: flexjoint-gen generate robots/single_link.toml -o generated/")
    p.add_argument("robots", nargs="+", help="robot description TOML files")
    p.add_argument("-o", "--output", default="generated", help="output directory (default: generated/)")
    p.add_argument("--c", action="store_true", help="also write c/: CasADi C of every Function and a Makefile")
    p.add_argument("--force", action="store_true", help="overwrite a package generated from another file")
    p.add_argument("--quiet", action="store_true", help="no progress output (warnings are still printed)")
    p.add_argument("--strict", action="store_true", help="make every description warning an error")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("check", help="fail with a diff if generated packages are stale",
                       epilog="example: flexjoint-gen check robots/panda.toml -o generated/")
    p.add_argument("robots", nargs="*", help="descriptions (default: every bundled robot)")
    p.add_argument("-o", "--output", default="generated", help="directory holding the packages")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--strict", action="store_true", help="make every description warning an error")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("simulate", help="simulate a robot's closed loop and write metrics, log and figures",
                       epilog="example: flexjoint-gen simulate robots/single_link.toml --case tracking -o out/tracking")
    p.add_argument("robot", help="robot description TOML")
    p.add_argument("--case", choices=CASES, default="regulation")
    p.add_argument("--reference", metavar="FILE.csv", default=None,
                   help="a trajectory file (t, q_<joint> ...) instead of --case; --t-end defaults to its length")
    p.add_argument("--controller", choices=names(), default=None,
                   help="default: the description's [controller] default")
    p.add_argument("--conditions", default="ideal",
                   help="run conditions: ideal (exact sensors), realistic, or a [conditions.NAME] of the description")
    p.add_argument("--payload", type=float, default=None, metavar="KG",
                   help="an unknown point mass at the tip, in the true plant only")
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                   help=f"final error below which the run tracked (default {DEFAULT_TOLERANCE:g} rad or m)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--switching", choices=SWITCHING_RULES, default=None, help="default: the description's")
    p.add_argument("--t-end", type=float, default=None, help="simulated seconds (default 20, or the --reference's)")
    p.add_argument("--Ts", type=float, default=None, help="sampling time in s (default: description, else 0.01)")
    p.add_argument("--eps", type=float, default=None, help="stage threshold on ||s_m||^2 (default: description)")
    p.add_argument("--target", type=float, default=1.0, help="regulation / point-to-point target in rad")
    p.add_argument("--amplitude", type=float, default=1.0, help="tracking / sines amplitude in rad")
    p.add_argument("--engine", choices=ENGINES, default="compiled")
    p.add_argument("--log-every", type=int, default=1, metavar="N",
                   help="write every N-th sample to log.csv (default 1: every sample)")
    p.add_argument("--estimates", metavar="identified.json", default=None,
                   help="start the adaptation from identified parameters (flexjoint-gen identify's output)")
    p.add_argument("-o", "--output", required=True, help="output directory")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("list", help="list the bundled robots (or the controllers)",
                       epilog="example: flexjoint-gen list --controllers")
    p.add_argument("--controllers", action="store_true", help="list the registered controllers instead")
    p.set_defaults(func=cmd_list)
    sweep.add_parser(sub)
    inspect.add_parser(sub)
    new.add_parser(sub)
    export_mjcf.add_parser(sub)
    identify.add_parser(sub)
    excite.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        status = args.func(args)
        sys.stdout.flush()  # here, where a closed pipe is caught, not at exit
        return status
    except FlexjointError as exc:
        for line in str(exc).splitlines():
            print(f"error: {line}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader stopped reading (`| head`): no traceback, and none at exit's flush
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
