"""`flexjoint-gen simulate`: one closed-loop simulation of a description -> metrics, log and figures.

The description's package comes from the package cache (pipeline.cached_package_dir),
so it is derived once per change of the description or the generator.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..controllers import default_controller
from ..errors import ConfigError, OutputError
from ..estimates import load_estimates
from ..pipeline import cached_package_dir
from ..runtime.cases import FIGURES, case_reference
from ..runtime.package import load_package
from ..runtime.simulate import SimulationDiverged, simulate
from ..runtime.trajectory_file import reference_from_file
from ..runtime.verdict import EXIT_CODES, verdict, verdict_line
from ..toolchain import write_atomically
from .generate import sampling_note, stage_printer

SIMULATION_OUTPUTS = ("metrics.json", "log.csv")


def check_simulation_output(out: Path) -> None:
    """Only an empty directory or a previous simulation output is ever replaced."""
    resolved = out.resolve()
    if resolved in (Path.cwd().resolve(), Path.home().resolve(), Path(resolved.anchor)) or not out.name:
        raise OutputError(f"output: {out} would replace the current, home or root directory; give a new directory")
    if out.exists() and not out.is_dir():
        raise OutputError(f"output: {out} is a file, not a directory")
    if out.is_dir():
        foreign = [p.name for p in out.iterdir() if p.name not in SIMULATION_OUTPUTS and p.suffix != ".png"]
        if foreign:
            names = ", ".join(sorted(foreign)[:3])
            raise OutputError(f"output: {out} holds files that are not simulation outputs ({names}); "
                              "give a new or empty directory")


def write_simulation(res, case: str, out: Path, log_every: int = 1, extra: dict | None = None) -> None:
    """metrics.json (with `extra`: the verdict, conditions, ...), log.csv (every `log_every`-th sample) and
    the case's figures, into `out` atomically."""
    check_simulation_output(out)
    write_atomically(out, lambda staging: _write_outputs(res, case, staging, log_every, extra or {}), directory=True)


def _write_outputs(res, case: str, staging: Path, log_every: int, extra: dict) -> None:
    from ..plotting.figures import plot  # matplotlib: when figures are written, not at the CLI's start

    metrics = dict(res.metrics) | {"controller": res.controller, "switching": res.switching, "case": case} | extra
    (staging / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    res.to_csv(staging / "log.csv", every=log_every)
    for kind in FIGURES[case]:
        if kind == "fig2_4" and "ZZ1" not in res.parameter_names:
            continue
        plot(res, kind, staging / f"{kind}.png", case=case, reuse=True)  # one figure redrawn: the same pixels


def cmd_simulate(args) -> int:
    check_simulation_output(Path(args.output))
    if args.log_every < 1:
        raise OutputError(f"--log-every: must be an integer >= 1, got {args.log_every}")
    if not args.tolerance > 0:
        raise ConfigError([f"--tolerance: must be > 0, got {args.tolerance}"])
    pkg = load_package(cached_package_dir(args.robot, None if args.quiet else stage_printer(False)))
    for note in pkg.MODEL["notes"]:  # the description's warnings, even with --quiet and from the cache
        if note.startswith("warning: "):
            print(note, file=sys.stderr)
    controller = args.controller or default_controller(pkg.MODEL["controller"]["table"])
    case, ref, t_end = _reference(args, pkg)
    kwargs = {"controller": controller, "t_end": t_end, "Ts": args.Ts, "switching": args.switching,
              "engine": args.engine, "progress": False if args.quiet else None, "conditions": args.conditions,
              "payload": args.payload, "seed": args.seed}
    if args.eps is not None:
        kwargs["eps"] = args.eps
    if args.estimates is not None:  # identify's identified.json: P^(0) (and K^(0)) from a log
        kwargs["initial_estimates"] = load_estimates(args.estimates, pkg.BASE_PARAMETER_NAMES, pkg.N_JOINTS)
    if not args.quiet:
        settings = pkg.MODEL["controller"]  # resolved at generate time: Ts, and what was chosen automatically
        note = (f"Ts = {args.Ts:g} s (from --Ts)" if args.Ts is not None
                else sampling_note(settings["table"]["Ts"], settings["automatic"]))
        print(f"simulating {pkg.NAME} {case} {controller} ({args.conditions} conditions"
              f"{f', payload {args.payload:g} kg' if args.payload else ''}): {note}", file=sys.stderr)
    try:
        res = simulate(pkg, ref, **kwargs)
    except SimulationDiverged as exc:
        res = exc.result
    outcome = verdict(res.metrics, args.tolerance)
    extra = {"verdict": outcome, "tolerance": args.tolerance, "conditions": args.conditions, "payload": args.payload,
             "reference": args.reference}
    write_simulation(res, case, Path(args.output), args.log_every, extra)
    m = res.metrics
    print(f"{pkg.NAME} {case} {controller}: {verdict_line(outcome, m, args.tolerance)}; max |tau| "
          f"{m.get('max_abs_torque', float('nan')):.3g} -> {Path(args.output)}/"
          + (f"\n  {res.message}" if res.diverged and res.message else ""), file=sys.stderr)
    return EXIT_CODES[outcome]


def _reference(args, pkg):
    """(case name for the figures, reference, t_end): a built-in case about the home pose, or a file."""
    if args.reference is not None:
        ref = reference_from_file(args.reference, pkg)
        return "reference", ref, args.t_end if args.t_end is not None else float(ref.t[-1])
    t_end = 20.0 if args.t_end is None else args.t_end
    return args.case, case_reference(pkg, args.case, t_end, args.target, args.amplitude), t_end
