"""Benchmark of the symbolic derivation and of the whole generator (`make bench`); prints Markdown.

Every robot runs in a fresh Python process, so imports and SymPy caches of one
measurement never help the next. Per robot: the derivation time (stages parsing,
kinematics, dynamics and regressor of `pipeline.generate`: D, C, G, Y, Ybar and the
base parameters all come from that regressor), the full generate time (all stages,
laws and emit included), the peak RSS of the process and the number of base
parameters, from the fastest of --repeat such processes; then, in one more fresh
process, the tracemalloc peak of the derivation (traced separately because
tracing slows SymPy down).

Robots: the bundled planar_2r, puma560, panda and synthetic 1..7-, 10- and 15-joint arms (the
first k links of a Panda-like modified-DH table, repeated past the seventh, valid masses and
inertias).

    python bench/bench_derivation.py [--repeat 3] [--no-tracemalloc] [--joints 1 2 ... 15]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUNDLED = ("planar_2r", "puma560", "panda")
DERIVATION_STAGES = ("description", "kinematics", "newton_euler", "regressor")

# 7-joint modified-DH table like the Panda's (Craig: Rx(alpha) Tx(a) Rz(theta) Tz(d))
MDH_A = (0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088)
MDH_D = (0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0)
MDH_ALPHA = (0.0, -math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, math.pi / 2)
MASSES = (4.0, 4.0, 3.0, 3.0, 2.5, 1.5, 1.0)


# ------------------------------------------------------------- child process


def measure(toml: str, trace: bool) -> dict:
    """Runs in the fresh child: one generate(), its stage timings, memory and size."""
    import resource
    import time
    import tracemalloc

    from flexjoint_gen.pipeline import generate

    rss_imports = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    result: dict = {}
    if trace:
        tracemalloc.start()

        def report(stage: str, _seconds: float) -> None:
            if stage == "regressor":
                result["traced_peak_mib"] = tracemalloc.get_traced_memory()[1] / 2**20
                tracemalloc.stop()

        generate(toml, report=report)
        return result
    start = time.perf_counter()
    package = generate(toml)
    total = time.perf_counter() - start
    return {
        "robot": package.robot.name,
        "joints": package.robot.n_joints,
        "base_params": len(package.model.base.names),
        "derivation_s": sum(package.timings[s] for s in DERIVATION_STAGES),
        "generate_s": total,
        "stages": package.timings,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rss_after_imports_mib": rss_imports,
    }


def run_child(toml: Path, trace: bool) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(toml)] + (["--trace"] if trace else [])
    out = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"benchmark child failed for {toml}:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------- synthetic arms


def _link_toml(i: int) -> str:
    """Link i (0-based) of the synthetic arm: the Panda-like table's row i mod 7, lighter down the chain."""
    m = MASSES[i % 7] * 0.9 ** (i // 7)
    # principal moments 0.008, 0.010, 0.012 (times m) plus small products: positive definite, triangle holds
    inertia = [0.010 * m, 0.012 * m, 0.008 * m, 0.0004 * m, -0.0003 * m, 0.0002 * m]
    com = [0.01 * (i + 1), -0.02, 0.03 + 0.005 * i]
    a, alpha, d = MDH_A[i % 7], MDH_ALPHA[i % 7], MDH_D[i % 7]
    return (f"[[links]]\nname = \"joint{i + 1}\"\na = {a!r}\nalpha = {alpha!r}\nd = {d!r}\n"
            f"theta_offset = 0.0\nmass = {m!r}\ncom = {com!r}\ninertia = {inertia!r}\n"
            "link_damping = 0.1\nstiffness = 5000.0\nmotor_inertia = 0.2\nmotor_damping = 0.5\n")


def synthetic_toml(k: int) -> str:
    """The first k links of the Panda-like MDH table as a flexjoint_gen description."""
    head = (f"# synthetic {k}-joint arm: first {k} links of a Panda-like modified-DH table (bench only)\n"
            f"name = \"synthetic_{k}r\"\nconvention = \"mdh\"\ngravity = [0.0, 0.0, -9.81]\n\n")
    return head + "\n".join(_link_toml(i) for i in range(k))


# ------------------------------------------------------------- report


def machine_info() -> list[str]:
    import casadi
    import sympy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return [f"- nproc: {os.cpu_count()} ({cpu})",
            f"- python: {platform.python_version()} ({platform.system()} {platform.release()})",
            f"- sympy: {sympy.__version__}, casadi: {casadi.__version__}",
            "- load average at start (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg())]


def table(rows: list[dict]) -> list[str]:
    lines = ["| robot | joints | base params | derivation s | generate s | peak RSS MiB "
             "| RSS after imports MiB | derivation tracemalloc peak MiB |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        traced = f"{r['traced_peak_mib']:.1f}" if "traced_peak_mib" in r else "-"
        lines.append(f"| {r['robot']} | {r['joints']} | {r['base_params']} | {r['derivation_s']:.3f} "
                     f"| {r['generate_s']:.3f} | {r['peak_rss_mib']:.0f} | {r['rss_after_imports_mib']:.0f} "
                     f"| {traced} |")
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-tracemalloc", action="store_true", help="skip the traced second run per robot")
    parser.add_argument("--repeat", type=int, default=3, help="fresh processes per robot; the fastest is shown")
    parser.add_argument("--joints", type=int, nargs="*", default=[*range(1, 8), 10, 15],
                        help="the synthetic arms' joint counts")
    parser.add_argument("--no-bundled", action="store_true", help="only the synthetic arms")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--trace", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.child, args.trace)))
        return
    shown = " ".join(["python", "bench/bench_derivation.py", *(argv if argv is not None else sys.argv[1:])])
    print("# flexjoint_gen derivation benchmark\n")
    print(f"Command: `{shown}` (each robot in fresh `{Path(sys.executable).name}` processes, "
          f"the fastest of {args.repeat} shown)\n")
    print("\n".join(machine_info()) + "\n")
    with tempfile.TemporaryDirectory(prefix="flexjoint_bench_") as tmp:
        tomls = [] if args.no_bundled else [ROOT / "robots" / f"{name}.toml" for name in BUNDLED]
        for k in args.joints:
            path = Path(tmp) / f"synthetic_{k}r.toml"
            path.write_text(synthetic_toml(k), encoding="utf-8")
            tomls.append(path)
        rows = []
        for toml in tomls:
            # best of --repeat fresh processes: the machine may be shared, the minimum is the least disturbed
            row = min((run_child(toml, trace=False) for _ in range(args.repeat)), key=lambda r: r["generate_s"])
            if not args.no_tracemalloc:
                row |= run_child(toml, trace=True)
            rows.append(row)
            print(f"measured {row['robot']}", file=sys.stderr, flush=True)
    print("\n".join(table(rows)))
    print("\nderivation = stages parsing + kinematics + dynamics + regressor of `generate` (D, C, G, Y, Ybar "
          "and the base parameters all come from the regressor); generate = every stage incl. laws and emit, "
          "imports excluded; peak RSS = ru_maxrss of the child after generate (imports included); "
          "tracemalloc peak = Python allocations during the derivation, measured in a separate traced run.")
    print()
    for joints, target in ((7, 3.0), (10, 8.0), (15, 20.0)):  # issue 21's targets, every controller, no C
        measured = [r for r in rows if r["joints"] == joints]
        if measured:
            slowest = max(measured, key=lambda r: r["generate_s"])
            print(f"Target: {joints}-joint generate < {target:g} s without C: slowest {joints}-joint arm "
                  f"({slowest['robot']}) {slowest['generate_s']:.2f} s, peak RSS {slowest['peak_rss_mib']:.0f} MiB "
                  f"-> {'met' if slowest['generate_s'] < target else 'MISSED'}")


if __name__ == "__main__":
    main()
