"""`flexjoint-gen generate | check | list`: the generator from the shell.

`generate` writes packages (stage lines on stderr unless --quiet); `check`
regenerates in memory and prints a unified diff where a package on disk is
stale (exit 1); `list` shows the bundled robots.
"""

from __future__ import annotations

import difflib
import sys
from pathlib import Path

from ..codegen.writer import SOURCE_FILE, write_package
from ..controllers.registry import markdown_table
from ..description import load_robot
from ..pipeline import generate
from ..resources import robots_dir

BUILD_OUTPUTS = (".so", ".o", ".pyc", ".dylib", ".dll")  # made from a package by building it, never generated


def stage_printer(quiet: bool):
    if quiet:
        return None

    def report(stage: str, seconds: float) -> None:
        print(f"  {stage:<12} {seconds:7.3f} s", file=sys.stderr, flush=True)

    return report


def cmd_generate(args) -> int:
    out = Path(args.output)
    for description in args.robots:
        if not args.quiet:
            print(f"generating {description}", file=sys.stderr)
        package = generate(description, stage_printer(args.quiet), c_export=args.c, strict=args.strict)
        print_warnings(package.robot)
        target = write_package(package.files, out / package.name, package.robot.source, force=args.force,
                               source=Path(description))
        if not args.quiet:
            total = sum(package.timings.values())
            for note in package.robot.notes:
                print(f"  note: {note}", file=sys.stderr)
            print(f"  controller: {sampling_note(package.controller.Ts, package.controller.automatic)}",
                  file=sys.stderr)
            print(f"wrote {target}/ ({_plural(package.robot.n_joints, 'joint')}, {len(package.model.base.names)} base "
                  f"parameters) in {total:.2f} s", file=sys.stderr)
    return 0


def sampling_note(ts: float, automatic) -> str:
    """`Ts = 0.001 s (chosen automatically ...)` or `(from the description)`, and which gains are robot-scaled.

    `automatic`: the settings the description's table left out (ControllerConfig.automatic, model.json)."""
    how = ("chosen automatically: the largest of 10, 5, 2, 1, 0.5 ... ms resolving the fastest spring mode"
           if "Ts" in automatic else "from the description")
    scaled = [g.removeprefix("gains.") for g in automatic if g.startswith("gains.")]
    gains = f"; robot-scaled default gains: {', '.join(scaled)}" if scaled else ""
    return f"Ts = {ts:g} s ({how}){gains}"


def print_warnings(robot) -> None:
    """The description's warnings, one line each, always (even with --quiet): they change nothing but matter."""
    for line in robot.warnings:
        print(f"warning: {line}", file=sys.stderr)


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"


def bundled_robots() -> list[Path]:
    return sorted(robots_dir().glob("*.toml"))


def stale_diff(files: dict[str, str], target: Path) -> list[str]:
    """Unified diff between freshly generated files and the package on disk (empty when equal)."""
    on_disk = {p.relative_to(target).as_posix(): p for p in target.rglob("*")
               if p.is_file() and "__pycache__" not in p.parts and p.suffix not in BUILD_OUTPUTS
               and p.name != SOURCE_FILE} \
        if target.is_dir() else {}
    lines: list[str] = []
    for rel in sorted(set(files) | set(on_disk)):
        if rel not in files:
            lines.append(f"only on disk (not generated): {target.name}/{rel}\n")
            continue
        old_bytes = on_disk[rel].read_bytes() if rel in on_disk else None
        if old_bytes == files[rel].encode("utf-8"):
            continue
        old = old_bytes.decode("utf-8", errors="replace").splitlines(keepends=True) if old_bytes is not None else []
        lines.extend(difflib.unified_diff(old, files[rel].splitlines(keepends=True),
                                          f"a/{target.name}/{rel}", f"b/{target.name}/{rel}"))
        if old_bytes is None:
            lines.append(f"missing on disk: {target.name}/{rel}\n")
    return lines


def cmd_check(args) -> int:
    descriptions = args.robots or bundled_robots()
    stale = 0
    for description in descriptions:
        package = generate(description, strict=args.strict)
        target = Path(args.output) / package.name
        if (target / "c").is_dir():  # a package generated with --c is checked with its C export
            package = generate(description, c_export=True, strict=args.strict)
        diff = stale_diff(package.files, target)
        if diff:
            stale += 1
            sys.stdout.writelines(diff)
            print(f"STALE {package.name}: {target} differs from what {description} generates "
                  f"(run `flexjoint-gen generate {description} -o {Path(args.output)}`)", file=sys.stderr)
        elif not args.quiet:
            print(f"ok    {package.name}", file=sys.stderr)
    return 1 if stale else 0


def cmd_list(args) -> int:
    if getattr(args, "controllers", False):
        print(markdown_table())
        return 0
    from ..identification.observation import derive_model  # sympy: not at the CLI's start

    print(f"{'robot':<17} {'joints':>6} {'base params':>11}  description")
    for description in bundled_robots():
        model = derive_model(load_robot(description))  # the symbolic stage only: a third of generate's time
        print(f"{model.robot.name:<17} {model.robot.n_joints:>6} {len(model.base.names):>11}  {description.name}")
    return 0
