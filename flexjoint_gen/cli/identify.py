"""`flexjoint-gen identify`: an arm's parameters from its logs (identification/, docs/identify.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..description import load_robot
from ..errors import ConfigError
from .generate import stage_printer


def say(quiet: bool, text: str) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


def cmd_identify(args) -> int:
    from ..identification.identify import identify  # symbolic (sympy): imported only to identify
    from ..identification.outputs import write_outputs

    robot = load_robot(args.robot)
    if args.cutoff is not None and not args.cutoff > 0:
        raise ConfigError(f"identify: --cutoff: must be > 0 Hz, got {args.cutoff:g}")
    say(args.quiet, f"identifying {robot.name} from {args.log}")
    result = identify(robot, args.log, args.validate, consistent=not args.least_squares_only, cutoff=args.cutoff,
                      report=stage_printer(args.quiet))
    paths = write_outputs(result, args.output, Path(args.log).name)
    if not args.quiet:
        report, ls = result.signals.report, result.least_squares
        say(False, f"  log: {report['rows']} rows, {report['duplicates_dropped']} duplicates and "
                    f"{report['stale_dropped']} stale rows dropped; grid {1e3 * report['grid_step']:.3g} ms, "
                    f"Butterworth {report['cutoff_hz']:.3g} Hz zero-phase, decimated 1:{report['decimation']}")
        say(False, f"  condition number {ls.condition_number:.4g}; poorly excited: "
                    f"{', '.join(ls.poorly_excited()) or 'none'}")
        for which, errors in result.errors.items():
            say(False, f"  {which} log RMS: " + ", ".join(f"{fit} {e['rms']:.4g} N m ({100 * e['relative']:.3g} %)"
                                                          for fit, e in errors.items()))
        say(False, f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def add_parser(subparsers) -> None:
    """Register `identify` on the `flexjoint-gen` subcommand parsers."""
    p = subparsers.add_parser("identify", help="identify an arm's parameters from a measurement log (CSV)",
                              epilog="example: flexjoint-gen identify robots/panda.toml --log fit.csv "
                                     "--validate held_out.csv -o identified/   (format: docs/identify.md)")
    p.add_argument("robot", help="robot description TOML")
    p.add_argument("--log", required=True, help="the log to fit (CSV: t, q_<joint>, tau_<joint>, ...)")
    p.add_argument("--validate", help="a held-out log to report the prediction error on")
    p.add_argument("--cutoff", type=float, default=None, help="low-pass cut-off in Hz (default: from the motion)")
    p.add_argument("--least-squares-only", action="store_true", help="skip the physically consistent fit")
    p.add_argument("-o", "--output", required=True, help="output directory")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_identify)
