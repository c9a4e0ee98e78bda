"""What the Panda's C export costs to compile, in its two forms; prints Markdown.

The flat form (what `generate --c` writes: every call of a shared sub-Function expanded) as one
translation unit per Function, built by the package's Makefile with `make -j2`; and the call
form (`functions()`: each sub-Function once) as one translation unit, compiled with -O1 and -O0.
Also the largest sub-Functions of the call form, which keep it large.

    python bench/bench_c_export.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

ROOT = Path(__file__).resolve().parent.parent
TOML = ROOT / "robots" / "panda.toml"


def timed(command: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run(command, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    from flexjoint_gen.runtime.package import load_package

    rows = []
    with tempfile.TemporaryDirectory(prefix="flexjoint_bench_c_") as tmp:
        tmp = Path(tmp)
        generate = timed([str(Path(sys.executable).parent / "flexjoint-gen"), "generate", str(TOML), "-o",
                          str(tmp / "flat"), "--c", "--quiet"], tmp)
        c_dir = tmp / "flat" / "panda" / "c"
        size = sum(p.stat().st_size for p in c_dir.glob("*.c"))
        rows.append(("flat, one file per Function (`generate --c`)", size, f"generate {generate:.1f} s",
                     f"make -j2: {timed(['make', '-j2', '-s'], c_dir):.1f} s"))
        fs = load_package(ROOT / "generated" / "panda").functions()
        cg = ca.CodeGenerator("calls.c", {"with_header": False})
        for f in fs.values():
            cg.add(f)
        cg.generate(str(tmp) + os.sep)
        for opt in ("-O1", "-O0"):
            seconds = timed(["cc", opt, "-fPIC", "-c", "calls.c", "-o", f"calls{opt}.o"], tmp)
            rows.append((f"call form, one file, cc {opt}", (tmp / "calls.c").stat().st_size, "", f"{seconds:.1f} s"))
        callees = {g.name(): g.n_instructions() for f in fs.values() for g in f.find_functions()}
    print("| C export | bytes of C | | compile |\n|---|---:|---|---|")
    for what, size, note, seconds in rows:
        print(f"| {what} | {size:,} | {note} | {seconds} |")
    print("\nLargest sub-Functions of the call form (SX instructions): "
          + ", ".join(f"{k} {v:,}" for k, v in sorted(callees.items(), key=lambda kv: -kv[1])[:5]))
    print(f"\n{os.cpu_count()} cores, load average at the end {os.getloadavg()[0]:.2f}.")


if __name__ == "__main__":
    main()
