"""Per-call cost of the generated Panda Functions at three levels, against Pinocchio; prints Markdown.

Levels, for panda_regressor, panda_motor_reference and panda_stage1_control:

(a) one Python call with numpy arguments (CasADi SX virtual machine; the
    argument conversion dominates);
(b) inside CasADi, per element of `f.map(10000)`: the SX virtual machine, and
    `casadi.external` of the shared library from `flexjoint_gen.codegen.c_export`
    compiled -O1 (the whole package) and -O2 (the three functions only);
(c) pure C: the CasADi C API called in a loop of 1e5..1e6 iterations by a small
    harness (template bench/c_harness/harness.c.in, built in a temporary
    directory), timed with clock_gettime, best of 3 repeats.

In the same run: Pinocchio's computeJointTorqueRegressor and rnea called from
Python on the Panda model, and, in a fresh process, the Panda generate time
alone and with the C export compiled -O1 (what `generate --c` does).

    python bench/bench_functions.py [--skip-O2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

from bench_c_export import write as write_c_files  # the same files to the same place

ROOT = Path(__file__).resolve().parent.parent
HARNESS = Path(__file__).resolve().parent / "c_harness" / "harness.c.in"
ROBOT = "panda"
TOML = ROOT / "robots" / "panda.toml"
QUANTITIES = ("regressor", "motor_reference", "stage1_control")
TARGETS_US = {"regressor": 0.35, "motor_reference": 6.0, "stage1_control": 10.0}
TARGET_GENERATE_S, TARGET_GENERATE_C_S = 3.0, 10.0
N_MAP = 10000
POSITIVE = {"P", "K", "Dm", "Bm", "Kl_hat", "Km_hat", "kv1", "kv2", "kd1", "kd2", "kD", "mu_min", "mu_max",
            "eps", "Gamma", "Lambda"}



def compile_at(c_dir: Path, level: str) -> Path:
    """The package's C library built at optimisation `level` (the build policy's flags, level replaced)."""
    import os

    from flexjoint_gen.codegen.c_export import compile_shared_library
    from flexjoint_gen.toolchain import CFLAGS_ENV

    previous = os.environ.get(CFLAGS_ENV)
    os.environ[CFLAGS_ENV] = level
    try:
        return compile_shared_library(c_dir)
    finally:
        if previous is None:
            os.environ.pop(CFLAGS_ENV)
        else:
            os.environ[CFLAGS_ENV] = previous

# ------------------------------------------------------------- fresh process: generate --c


def child_generate(target: str, with_c: bool) -> dict:
    """In a fresh process: `flexjoint-gen generate [--c] -o target` and, with C, compile lib<robot>.so -O1."""
    t = {"start": time.perf_counter()}
    from flexjoint_gen.codegen.writer import write_package
    from flexjoint_gen.pipeline import generate

    t["imports"] = time.perf_counter()
    package = generate(TOML, c_export=with_c)
    t["generate"] = time.perf_counter()
    package_dir = write_package(package.files, Path(target) / package.name, package.robot.source, force=True)
    t["write"] = time.perf_counter()
    so_path = compile_at(package_dir / "c", "-O1") if with_c else None
    t["compile"] = time.perf_counter()
    steps = list(t)
    seconds = {b: t[b] - t[a] for a, b in zip(steps, steps[1:])}
    return {"seconds": seconds, "stages": package.timings, "so": str(so_path), "package_dir": str(package_dir),
            "total_after_imports": t["compile"] - t["imports"]}


def run_child(target: Path, with_c: bool) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(target)] + (["--with-c"] if with_c else [])
    out = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"generate child failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------- timing helpers


def inputs(f, rng) -> list:
    return [rng.uniform(0.5, 2.0, f.size1_in(k)) if f.name_in(k) in POSITIVE
            else rng.uniform(-1.0, 1.0, f.size1_in(k)) for k in range(f.n_in())]


def best_per_call(call, number: int, repeat: int = 5) -> float:
    """Best of `repeat` runs of `number` calls, in microseconds per call."""
    return 1e6 * min(timeit.repeat(call, number=number, repeat=repeat)) / number


def python_call_us(f, args) -> float:
    f.call(args)
    return best_per_call(lambda: f.call(args), number=200)


def mapped_us(f, rng) -> float:
    """Per element of one `f.map(N_MAP)` call on N_MAP random points, arguments already casadi.DM.

    No numpy conversion is timed; allocating the N_MAP outputs (a DM each) is.
    """
    import casadi as ca

    mapped = f.map(N_MAP)
    args = [ca.DM(rng.uniform(0.5, 2.0, (f.size1_in(k), N_MAP)) if f.name_in(k) in POSITIVE
                  else rng.uniform(-1.0, 1.0, (f.size1_in(k), N_MAP))) for k in range(f.n_in())]
    mapped.call(args)
    return best_per_call(lambda: mapped.call(args), number=1, repeat=7) / N_MAP


def harness_us(c_dir: Path, names: list[str], work: Path) -> dict[str, float]:
    """Pure C: build the harness against lib<robot>.so in c_dir, run it, microseconds per call."""
    source = HARNESS.read_text().replace("@HEADER@", f"{ROBOT}.h").replace(
        "@ENTRIES@", "\n".join(f"  ENTRY({n})," for n in names))
    work.mkdir(parents=True, exist_ok=True)
    (work / "harness.c").write_text(source)
    exe = work / "harness"
    subprocess.run(["cc", "-O2", "harness.c", f"-I{c_dir}", f"-L{c_dir}", f"-l{ROBOT}",
                    f"-Wl,-rpath,{c_dir}", "-lm", "-o", str(exe)], cwd=work, check=True)
    out = subprocess.run([str(exe), "3"], capture_output=True, text=True, check=True).stdout
    return {line.split()[0]: float(line.split()[2]) for line in out.splitlines()}


def pinocchio_us(rng) -> dict[str, float]:
    import pinocchio

    from flexjoint_gen.description import load_robot
    from flexjoint_gen.description.export import to_urdf

    model = pinocchio.buildModelFromXML(to_urdf(load_robot(TOML)))
    data = model.createData()
    q, v, a = (rng.uniform(-1.0, 1.0, model.nv) for _ in range(3))
    return {"pinocchio.computeJointTorqueRegressor":
            best_per_call(lambda: pinocchio.computeJointTorqueRegressor(model, data, q, v, a), number=2000),
            "pinocchio.rnea": best_per_call(lambda: pinocchio.rnea(model, data, q, v, a), number=2000)}


# ------------------------------------------------------------- report


def row(function: str, level: str, us: float, target: float | None) -> str:
    if target is None:
        return f"| {function} | {level} | {us:.3f} | - | - |"
    return f"| {function} | {level} | {us:.3f} | < {target:g} | {'yes' if us < target else 'NO'} |"


def machine_info() -> list[str]:
    import casadi
    import sympy

    cpu = platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    cc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return [f"- nproc: {os.cpu_count()} ({cpu})", f"- python: {platform.python_version()}",
            f"- sympy: {sympy.__version__}, casadi: {casadi.__version__}", f"- cc: {cc}",
            "- load average at start (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg())]


VM_LEVELS = ("(a) one Python call, numpy args, SX VM", f"(b) inside CasADi, f.map({N_MAP}), SX VM, per element")


def vm_rows(f, rng) -> list[str]:
    """Levels (a) and (b) of the SX virtual machine, no target (the targets are for compiled code)."""
    times = (python_call_us(f, inputs(f, rng)), mapped_us(f, rng))
    return [row(f.name(), level, us, None) for level, us in zip(VM_LEVELS, times)]


def compiled_rows(f, so_path: Path, pure_us: float, opt: str, target: float, rng) -> list[str]:
    """Levels (b) and (c) of the compiled C; checks the library against the SX Function first."""
    import casadi as ca
    import numpy as np

    ext = ca.external(f.name(), str(so_path))
    check = inputs(f, np.random.default_rng(1))
    for a, b in zip(ext.call(check), f.call(check)):
        assert np.allclose(a.full(), b.full(), rtol=1e-12, atol=1e-12), f"{f.name()}: C {opt} differs from SX"
    return [row(f.name(), f"(b) inside CasADi, external(...).map({N_MAP}), compiled C {opt}, per element",
                mapped_us(ext, rng), target),
            row(f.name(), f"(c) pure C loop (CasADi C API, clock_gettime), {opt}", pure_us, target)]


def build_libraries(functions: dict, exported: dict[str, str], names: list[str], gen: dict, tmp: Path,
                    o2: bool) -> tuple[dict, float | None]:
    """-O1: the fresh process's whole library; -O2: the benchmarked Functions only (faster to build).

    `exported`: this process's `generate --c` files of c/, which must be the fresh process's to the byte
    (the same description and options: generated files are deterministic).
    """
    from flexjoint_gen.codegen.c_export import c_export_files

    c_dir = Path(gen["package_dir"]) / "c"
    written = {f"c/{path.name}": path.read_text() for path in sorted(c_dir.iterdir())
               if path.suffix in (".c", ".h", ".md") or path.name == "Makefile"}
    assert exported == written, "the C export of this process differs from the fresh process's: " + ", ".join(
        sorted(k for k in exported.keys() | written.keys() if exported.get(k) != written.get(k)))
    builds, o2_seconds = {"-O1": Path(gen["so"])}, None
    if o2:
        c_dir = write_c_files(c_export_files({n: functions[n] for n in names}, ROBOT), tmp / "O2")
        start = time.perf_counter()
        builds["-O2"] = compile_at(c_dir, "-O2")
        o2_seconds = time.perf_counter() - start
    return builds, o2_seconds


def function_table(functions: dict, builds: dict, tmp: Path) -> list[str]:
    import numpy as np

    rng = np.random.default_rng(0)
    names = [f"{ROBOT}_{q}" for q in QUANTITIES]
    pure = {opt: harness_us(so.parent, names, tmp / f"harness{opt}") for opt, so in builds.items()}
    lines = ["| function | level | us per call | target us (compiled) | met |", "|---|---|---:|---:|---|"]
    for q, name in zip(QUANTITIES, names):
        lines += vm_rows(functions[name], rng)
        for opt, so_path in builds.items():
            lines += compiled_rows(functions[name], so_path, pure[opt][name], opt, TARGETS_US[q], rng)
    lines += [row(name, "(a) one Python call, numpy args, Pinocchio C++", us, None)
              for name, us in pinocchio_us(rng).items()]
    return lines


def generate_table(plain: dict, gen: dict, o2_seconds: float | None) -> list[str]:
    s, with_c = gen["seconds"], gen["total_after_imports"]

    def verdict(value: float, target: float) -> str:
        return f"< {target:g} s: {'met' if value < target else 'MISSED'}"

    no_c = plain["total_after_imports"]
    lines = ["| step (each line a fresh process, panda) | seconds | target |", "|---|---:|---|",
             f"| `generate -o DIR` (all stages + write, no C; imports {plain['seconds']['imports']:.2f} s excluded) "
             f"| {no_c:.2f} | {verdict(no_c, TARGET_GENERATE_S)} |",
             f"| `generate --c -o DIR`: generate incl. C text (codegen stage {gen['stages']['codegen']:.2f} s) "
             f"| {s['generate']:.2f} | - |",
             f"| write package + c/ | {s['write']:.2f} | - |",
             f"| compile lib{ROBOT}.so -O1 (`compile_shared_library`, the whole c/) | {s['compile']:.2f} | - |",
             f"| generate --c + compile -O1 (sum of the 3 lines above) | {with_c:.2f} "
             f"| {verdict(with_c, TARGET_GENERATE_C_S)} |"]
    if o2_seconds is not None:
        lines.append(f"| compile -O2 of the 3 benchmarked Functions only (info, this process) | {o2_seconds:.2f} | - |")
    return lines


NOTES = (f"(a) includes the numpy <-> casadi.DM conversion of every argument and result; (b) is one "
         f"`f.map({N_MAP})` call with DM arguments prepared beforehand, divided by {N_MAP}: it still allocates "
         f"and writes {N_MAP} fresh outputs and dispatches every element through CasADi's Function call; (c) "
         "reuses one set of buffers (hot cache). Targets apply to the compiled rows. Best of 5 (a), 7 (b) or "
         "3 (c) repeats.")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-O2", action="store_true", help="no -O2 build")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--with-c", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child_generate(args.child, args.with_c)))
        return
    if shutil.which("cc") is None:
        raise SystemExit("bench_functions needs a C compiler (cc)")
    from flexjoint_gen.laws import build_functions
    from flexjoint_gen.pipeline import generate, law_context

    shown = " ".join(["python", "bench/bench_functions.py", *(argv if argv is not None else sys.argv[1:])])
    print(f"# flexjoint_gen function benchmark (7-joint Panda)\n\nCommand: `{shown}`\n")
    print("\n".join(machine_info()) + "\n")
    with tempfile.TemporaryDirectory(prefix="flexjoint_bench_fn_") as tmp_name:
        tmp = Path(tmp_name)
        plain = run_child(tmp / "plain", with_c=False)
        gen = run_child(tmp / "O1", with_c=True)  # generate --c in a fresh process; its library is the -O1 build
        package = generate(TOML, c_export=True)  # what the fresh process wrote, here: c/ must be the same
        exported = {path: text for path, text in package.files.items() if path.startswith("c/")}
        # the flat form (sub-Function calls expanded), as the runtime uses (the C export keeps eq 34 a call)
        functions = build_functions(law_context(package.model).with_inline(True))
        names = [f"{ROBOT}_{q}" for q in QUANTITIES]
        builds, o2_seconds = build_libraries(functions, exported, names, gen, tmp, not args.skip_O2)
        table = function_table(functions, builds, tmp)
    print("\n".join(table))
    print(f"\n{NOTES} C equals the SX VM to 1e-12 at a random input (checked). Load average at the end: "
          + ", ".join(f"{x:.2f}" for x in os.getloadavg()) + ".\n")
    print("\n".join(generate_table(plain, gen, o2_seconds)))


if __name__ == "__main__":
    main()
