"""`flexjoint-gen sweep`: run a parameter sweep (study/) and print its convergence summary."""

from __future__ import annotations

import importlib.util
import sys

from ..errors import SpecError


def add_parser(subparsers) -> None:
    """Register `flexjoint-gen sweep` on an argparse subparsers object."""
    p = subparsers.add_parser("sweep", help="run a parameter sweep and write a Parquet table and figures",
                              epilog="example: flexjoint-gen sweep robots/single_link.toml --spec "
                                     "sweeps/stiffness.toml -o out/sweep/")
    p.add_argument("robot", help="robot description TOML")
    p.add_argument("--spec", required=True, help="sweep spec TOML (axes and settings, docs/sweep.md)")
    p.add_argument("-o", "--output", default="out/sweep", help="output folder; rerun to resume (default out/sweep/)")
    p.add_argument("--scheduler", default=None, help="address of a running dask scheduler (default: the sweep's "
                                                     "own processes)")
    p.add_argument("--workers", type=int, default=2, help="processes that run the batches and draw the figures "
                                                          "(default 2; with --scheduler: its workers run the batches)")
    p.add_argument("--no-figures", action="store_true", help="write the table only")
    p.add_argument("--worst-cases", type=int, default=None, metavar="N",
                   help="worst samples replayed as paper-style figures beside the summary (default: the 5 worst; "
                        "0: the summary alone)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    missing = [m for m in ("distributed", "pyarrow") if importlib.util.find_spec(m) is None]
    if missing:
        raise SpecError(f"sweep: needs {' and '.join(missing)}: pip install 'flexjoint_gen[sweep]' "
                        "(the test extra includes it)")
    from ..study import PoolProcessDied, sweep  # dask and pyarrow only for sweeps

    try:
        result = sweep(args.robot, args.spec, args.output, scheduler=args.scheduler, workers=args.workers,
                       quiet=args.quiet, figures=not args.no_figures, worst_cases=args.worst_cases)
    except PoolProcessDied as exc:  # not an input to fix (exit 2): a run that did not finish
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        rate = f" at {result.computed / result.seconds:.0f}/s" if result.computed else ""
        print(f"{result.table.num_rows} samples ({result.computed} simulated{rate}, {result.skipped} already done) "
              f"-> {result.output}/results.parquet", file=sys.stderr)
        for controller, (ok, bad, total) in result.convergence().items():
            print(f"  {controller:<11} converged {ok}/{total}, diverged {bad}", file=sys.stderr)
    return 0
