"""The Panda package in one table: its size, load and build cost, and its calls against CasADi and Pinocchio.

Package rows (issue 10's targets): functions.py lines and bytes; `import panda;
panda.functions()` in a fresh process (with and without bytecode cache, beyond `import
casadi`); `flexjoint-gen generate --c` plus `make -j2` in c/.  Call rows: the regressor
called once from Python via `compiled()`, via the CasADi Function (numpy arguments), and
Pinocchio's computeJointTorqueRegressor in the same process; the
regressor on a batch of 1000 samples (per sample: fresh outputs, and `out=` reused); plant and
stage1_control single calls.  Every compiled result is checked against the CasADi Function
(max abs difference shown).  The library is built on first use (into the user's cache, or
`--fresh`: a temporary cache, to time the build) and loaded from the cache afterwards.

    python bench/bench_compiled.py [--fresh]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "generated" / "panda"
TOML = ROOT / "robots" / "panda.toml"
N_BATCH = 1000
TARGET_BATCH_US = 0.5


def best_us(fn, number: int, repeat: int = 5) -> float:
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def pinocchio_regressor():
    import pinocchio

    from flexjoint_gen.description import load_robot
    from flexjoint_gen.description.export import to_urdf

    model = pinocchio.buildModelFromXML(to_urdf(load_robot(TOML)))  # the base->tip chain: fingers are not in it
    data = model.createData()
    return lambda q, v, a: pinocchio.computeJointTorqueRegressor(model, data, q, v, a), pinocchio.__version__


def inputs(f, rng, lead=()):
    return [rng.uniform(0.5, 1.5, (*lead, f.nnz_in(k))) for k in range(f.n_in())]


def max_diff(compiled_out, casadi_out) -> float:
    got = list(compiled_out) if isinstance(compiled_out, tuple) else [compiled_out]
    return max(float(np.max(np.abs(g - np.array(r).reshape(g.shape)))) for g, r in zip(got, casadi_out))


def package_rows(tmp: Path) -> list[tuple]:
    """(what, via, value, unit, note): size, load in fresh processes, generate --c + make -j2."""
    from bench_package_load import measure

    text = (PACKAGE / "functions.py").read_text()
    rows = [("functions.py", "lines / bytes", f"{len(text.splitlines()):,} / {len(text.encode()):,}", "",
             "target < 20,000 lines")]
    copy = tmp / "load"
    shutil.copytree(PACKAGE, copy / "panda")
    for bytecode in (True, False):
        m = measure(copy, "panda", "light", bytecode, repeat=3)
        cache = "with" if bytecode else "no"
        rows.append(("import panda; every Function of panda.functions()", f"fresh process, {cache} .pyc",
                     f"{m['import'] + m['build']:.3f}", "s", f"beyond import casadi ({m['casadi']:.2f} s); "
                     "target < 0.3 s"))
    start = time.perf_counter()
    subprocess.run([str(Path(sys.executable).parent / "flexjoint-gen"), "generate", str(TOML), "-o", str(tmp / "c"),
                    "--c", "--quiet"], check=True, capture_output=True)
    generate_s = time.perf_counter() - start
    subprocess.run(["make", "-j2", "-s"], cwd=tmp / "c" / "panda" / "c", check=True, capture_output=True)
    total = time.perf_counter() - start
    rows.append(("generate --c, then make -j2 in c/", "wall time", f"{total:.1f}", "s",
                 f"generate {generate_s:.1f} s; target < 5 s"))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fresh", action="store_true", help="build into a temporary cache (times the build)")
    args = parser.parse_args(argv)
    if args.fresh:
        os.environ["FLEXJOINT_GEN_CACHE"] = tempfile.mkdtemp(prefix="flexjoint_bench_compiled_")
    from flexjoint_gen.runtime.package import load_package

    pkg = load_package(PACKAGE)
    t0 = time.perf_counter()
    c = pkg.compiled(["regressor", "plant", "stage1_control"])
    first_use = time.perf_counter() - t0
    fs = pkg.functions()
    rng = np.random.default_rng(0)
    shown = " ".join(["python", "bench/bench_compiled.py", *(argv if argv is not None else sys.argv[1:])])
    print(f"# compiled() fast path (7-joint Panda)\n\nCommand: `{shown}`\n")
    print(f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
          f"{os.cpu_count()} cores; library {c.library.name}, first use {first_use:.2f} s "
          f"({'built' if args.fresh else 'built or loaded from the cache'}).\n")

    rows = []  # (what, via, us, diff, note)
    reg = fs["panda_regressor"]
    q, v, vr, a = inputs(reg, rng)
    pin_call, pin_version = pinocchio_regressor()
    pin_us = best_us(lambda: pin_call(q, v, a), 20000)
    reg_us = best_us(lambda: c.regressor(q, v, vr, a), 20000)
    ca_us = best_us(lambda: reg(q, v, vr, a), 2000)
    diff = max_diff(c.regressor(q, v, vr, a), [reg(q, v, vr, a)])
    rows += [("regressor, one call", "compiled()", reg_us, diff,
              f"{reg_us / pin_us:.2f} x Pinocchio (target <= 0.5)"),
             ("regressor, one call", "CasADi Function, numpy args", ca_us, None, ""),
             ("regressor, one call", f"Pinocchio {pin_version} computeJointTorqueRegressor", pin_us, None, "")]

    batch = inputs(reg, rng, (N_BATCH,))
    Y = c.regressor(*batch)
    diff = max(max_diff(Y[i], [reg(*[b[i] for b in batch])]) for i in range(0, N_BATCH, 97))
    per = best_us(lambda: c.regressor(*batch), 50) / N_BATCH
    out = np.empty_like(Y)
    per_out = best_us(lambda: c.regressor(*batch, out=out), 50) / N_BATCH
    mapped = reg.map(N_BATCH)
    columns = [b.T for b in batch]
    per_map = best_us(lambda: mapped(*columns), 5, repeat=3) / N_BATCH
    rows += [(f"regressor, batch {N_BATCH}, per sample", "compiled(), fresh outputs", per, diff,
              f"target <= {TARGET_BATCH_US}"),
             (f"regressor, batch {N_BATCH}, per sample", "compiled(), out= reused", per_out, None,
              f"target <= {TARGET_BATCH_US}"),
             (f"regressor, batch {N_BATCH}, per sample", f"CasADi f.map({N_BATCH}), numpy args", per_map, None, "")]

    for quantity in ("plant", "stage1_control"):
        f = fs[f"panda_{quantity}"]
        xs = inputs(f, rng)
        call = getattr(c, quantity)
        mine = best_us(lambda: call(*xs), 20000)
        theirs = best_us(lambda: f(*xs), 2000)
        diff = max_diff(call(*xs), f.call(xs))
        rows += [(f"{quantity}, one call", "compiled()", mine, diff, f"{theirs / mine:.0f} x faster than CasADi"),
                 (f"{quantity}, one call", "CasADi Function, numpy args", theirs, None, "")]

    with tempfile.TemporaryDirectory(prefix="flexjoint_bench_package_") as tmp:
        packaged = package_rows(Path(tmp))
    print("| quantity | via | value | unit | max abs diff to CasADi | note |\n|---|---|---:|---|---:|---|")
    for what, via, value, unit, note in packaged:
        print(f"| {what} | {via} | {value} | {unit} | | {note} |")
    for what, via, us, diff, note in rows:
        print(f"| {what} | {via} | {us:.3f} | us | {'' if diff is None else f'{diff:.1e}'} | {note} |")
    print("\nBest of 5 repeats. Load average at the end: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()) + ".")


if __name__ == "__main__":
    main()
