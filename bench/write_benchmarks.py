"""`make bench`: run every benchmark script and write docs/benchmarks.md from what they print.

Each script runs in a fresh process; its table goes into the page under a heading with the command
that reproduces it, the machine line (processor, cores, Python, load and the host's speed when it
started: `host_speed`) and its wall time.  A script that fails is reported on the page and makes this
command exit 1 (the page is still written, atomically, so a failed run never leaves half a page).
`--only` reruns some scripts and replaces their sections in the existing page, keeping every other
section as it was.

    python bench/write_benchmarks.py [--only bench_runtime.py ...] [-o docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

from flexjoint_gen.toolchain import write_atomically

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = ("bench_derivation.py", "bench_functions.py", "bench_package_load.py", "bench_runtime.py",
           "design_ld7.py", "bench_sweep.py", "bench_figures.py", "bench_c_export.py", "bench_compiled.py",
           "bench_mujoco.py", "identification.py", "bench_dynamics_peers.py")
# the peers' Pinocchio clashes with the test extra's: that script runs in the bench venv `make bench` makes
INTERPRETER = {"bench_dynamics_peers.py": ROOT / ".venv-bench" / "bin" / "python"}
# the excitation search: 10 iterations, not 40; the integrator's derivation without its per-start lines
ARGUMENTS = {"identification.py": ["--iterations", "10"], "design_ld7.py": ["--quiet"]}
INTRO = """# Benchmarks

Written by `make bench` (`bench/write_benchmarks.py`): every script under `bench/` that measures speed
or memory, run in a fresh process on this machine, its output as it printed it. The numbers carry tens
of percent with the machine's load, and a shared host's speed drifts by 2-3x over hours: each section's
machine line has the load average and the seconds a pure-Python loop of 10^7 additions took when it
started (about 0.4 s on a fast spell of this machine class, over 1 s on a slow one). The real-arm
gauntlet is in [real-arm.md](real-arm.md), the controller comparisons in [evidence.md](evidence.md).
"""


SPEED_LOOP = 10_000_000  # additions of a pure-Python loop: the host's speed when a section starts


def host_speed() -> float:
    """Seconds of SPEED_LOOP additions in this process: a shared host's speed drifts by 2-3x over hours (0.4 s
    on a quiet fast spell of this machine class, over 1 s on a slow one), so each section says what it ran on."""
    start, total = time.perf_counter(), 0
    for i in range(SPEED_LOOP):
        total += i
    return time.perf_counter() - start


def machine_line() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}, load {load:.1f}, Python loop of 10^7 additions {host_speed():.2f} s")


def run(script: str) -> tuple[str, bool]:
    """The page section of one script, and whether it succeeded."""
    machine = machine_line()
    start = time.perf_counter()
    python = INTERPRETER.get(script, Path(sys.executable))
    if not python.exists():
        return f"## `python bench/{script}`\n\nnot run: {python} is missing (`make bench` makes it).\n", False
    command = [str(ROOT / "bench" / script), *ARGUMENTS.get(script, [])]
    proc = subprocess.run([str(python), *command], cwd=ROOT, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    ok = proc.returncode == 0
    body = proc.stdout.strip() if ok else f"FAILED (exit {proc.returncode}):\n\n```text\n{proc.stderr[-3000:]}\n```"
    shown = " ".join([f"bench/{script}", *ARGUMENTS.get(script, [])])
    return (f"## `python {shown}`\n\n{machine}; {seconds:.0f} s.\n\n{body}\n", ok)


def previous_sections(page: Path) -> dict[str, str]:
    """The sections of an existing page, by script (what `--only` keeps)."""
    if not page.exists():
        return {}
    found = {}
    for section in re.split(r"(?m)^(?=## `python bench/)", page.read_text(encoding="utf-8"))[1:]:
        script = re.match(r"## `python bench/(\S+?)[` ]", section).group(1)
        found[script] = section.rstrip("\n") + "\n"
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", default=list(SCRIPTS), choices=SCRIPTS)
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "benchmarks.md"))
    args = parser.parse_args()
    output = Path(args.output)
    sections = previous_sections(output) if set(args.only) != set(SCRIPTS) else {}
    failed = []
    for script in args.only:
        print(f"running bench/{script}", file=sys.stderr, flush=True)
        sections[script], ok = run(script)
        failed += [] if ok else [script]
    text = INTRO + "\n" + "\n".join(sections[script] for script in SCRIPTS if script in sections)
    write_atomically(output, lambda target: target.write_text(text))
    for script in failed:
        print(f"error: bench/{script} failed (see {args.output})", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
