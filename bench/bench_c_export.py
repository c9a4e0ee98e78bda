"""What the Panda's C export costs to build and what its Functions cost to call, in three forms; prints Markdown.

* export: what `generate --c` writes (`c_export.c_functions`): the sub-Functions that a law
  differentiates (the regressor, Y P) expanded where they are used, eq 34's motor reference
  called, compiled once;
* flat: every call expanded (`LawContext.with_inline(True)`, the export before this form);
* call: the package's Functions as they are (`functions()`), every sub-Function and every
  derivative Function of one compiled once in its own file.

Each form is written by `c_export_files` (one translation unit per Function and per sub-Function)
and built by its Makefile with `make -j2` at -Og (the default) and -O1.  The first row also times
`flexjoint-gen generate --c --quiet` in a fresh process (`generate + make` is the issue's < 5 s
target).  Call times: a C harness (dlopen, the CasADi C API, best of 5 runs of 2000 calls) on each
library.  Every timing is the median of `--repeat` runs (default 3).  Last, the gcc time of each of the
export's largest files alone (`cc -Og -fPIC -c`, one at a time): the longest bounds `make -j2`, the sum / 2
is its floor on two cores.  `--quick`: the export form at -Og only, one run.

    python bench/bench_c_export.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOML = ROOT / "robots" / "panda.toml"
CALLED = ("regressor", "plant", "inertia", "coriolis", "motor_reference", "stage1_control", "adaptive_step",
          "known_step", "pd_gravity_step", "singular_perturbation_step", "backstepping_step")
HARNESS = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef long long int casadi_int;
typedef int (*eval_t)(const double**, double**, casadi_int*, double*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
typedef casadi_int (*count_t)(void);
typedef const casadi_int* (*sparsity_t)(casadi_int);
static void* sym(void* lib, const char* fn, const char* suffix) {
  char name[256];
  snprintf(name, sizeof name, "%s%s", fn, suffix);
  void* p = dlsym(lib, name);
  if (!p) { fprintf(stderr, "no %s\n", name); exit(2); }
  return p;
}
static casadi_int nnz(const casadi_int* sp) { return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]]; }
int main(int argc, char** argv) {  /* LIB N fn... -> "fn us" per line */
  void* lib = dlopen(argv[1], RTLD_NOW);
  if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
  int n = atoi(argv[2]);
  for (int a = 3; a < argc; ++a) {
    const char* fn = argv[a];
    eval_t f = (eval_t) sym(lib, fn, "");
    casadi_int n_in = ((count_t) sym(lib, fn, "_n_in"))(), n_out = ((count_t) sym(lib, fn, "_n_out"))();
    sparsity_t sp_in = (sparsity_t) sym(lib, fn, "_sparsity_in"), sp_out = (sparsity_t) sym(lib, fn, "_sparsity_out");
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    ((work_t) sym(lib, fn, "_work"))(&sz_arg, &sz_res, &sz_iw, &sz_w);
    const double** arg = calloc(sz_arg + 1, sizeof *arg);
    double** res = calloc(sz_res + 1, sizeof *res);
    casadi_int* iw = calloc(sz_iw + 1, sizeof *iw);
    double* w = calloc(sz_w + 1, sizeof *w);
    for (casadi_int i = 0; i < n_in; ++i) {
      casadi_int m = nnz(sp_in(i));
      double* x = malloc((m + 1) * sizeof *x);
      for (casadi_int j = 0; j < m; ++j) x[j] = 0.5 + ((j * 7919 + i * 104729) % 1000) / 1000.0;
      arg[i] = x;
    }
    for (casadi_int i = 0; i < n_out; ++i) res[i] = calloc(nnz(sp_out(i)) + 1, sizeof(double));
    double best = 1e30;
    for (int r = 0; r < 5; ++r) {
      struct timespec t0, t1;
      clock_gettime(CLOCK_MONOTONIC, &t0);
      for (int k = 0; k < n; ++k) if (f(arg, res, iw, w, 0)) { fprintf(stderr, "%s failed\n", fn); return 1; }
      clock_gettime(CLOCK_MONOTONIC, &t1);
      double us = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n / 1e3;
      if (us < best) best = us;
    }
    printf("%s %.3f\n", fn, best);
  }
  return 0;
}
"""


def timed(command: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run(command, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - start


def write(files: dict[str, str], target: Path) -> Path:
    for rel, text in files.items():
        path = target / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8", newline="\n")
    return target / "c"


def per_file(c_dir: Path, top: int = 8) -> list[tuple[str, int, float]]:
    """(file, bytes, seconds of `cc -Og -fPIC -c` alone) for every .c of `c_dir`, slowest first; `top` of them
    and the sum as the last row."""
    rows = []
    for path in sorted(c_dir.glob("*.c")):
        rows.append((path.name, path.stat().st_size, timed(["cc", "-Og", "-fPIC", "-c", path.name, "-o",
                                                             f"{path.stem}.o"], c_dir)))
    rows.sort(key=lambda row: -row[2])
    return [*rows[:top], ("sum of all", sum(row[1] for row in rows), sum(row[2] for row in rows))]


def forms(tmp: Path, quick: bool = False) -> dict[str, tuple[Path, float]]:
    """form -> (its c/ directory, seconds to build its Functions and write their C text in this process)."""
    from flexjoint_gen.codegen.c_export import c_export_files, c_functions
    from flexjoint_gen.laws import build_functions
    from flexjoint_gen.pipeline import generate, law_context

    package = generate(TOML)
    context = law_context(package.model)
    functions = build_functions(context)
    builders = {"export": lambda: c_functions(context, functions), "flat": lambda: build_functions(
        context.with_inline(True)), "call": lambda: functions}
    if quick:
        builders = {"export": builders["export"]}
    out = {}
    for form, build in builders.items():
        start = time.perf_counter()
        files = c_export_files(build(), package.name)
        out[form] = (write(files, tmp / form), time.perf_counter() - start)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per timing (the median is shown)")
    parser.add_argument("--quick", action="store_true", help="the export form at -Og only, one run per timing")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeat = 1
    cli = str(Path(sys.executable).parent / "flexjoint-gen")
    with tempfile.TemporaryDirectory(prefix="flexjoint_bench_c_") as tmp:
        tmp = Path(tmp)
        subprocess.run(["cc", "-O2", "-x", "c", "-", "-o", str(tmp / "harness"), "-ldl"], input=HARNESS.encode(),
                       check=True, capture_output=True)
        dirs = forms(tmp, args.quick)
        generate_s = []
        for k in range(args.repeat):
            generate_s.append(timed([cli, "generate", str(TOML), "-o", str(tmp / f"gen{k}"), "--c", "--quiet"], tmp))
        dirs["export"] = (tmp / "gen0" / "panda" / "c", dirs["export"][1])  # with the controller struct
        rows, calls = [], {}
        for form, (c_dir, text_s) in dirs.items():
            size = sum(p.stat().st_size for p in c_dir.glob("*.c"))
            units = len(list(c_dir.glob("*.c")))
            for opt in ("-Og",) if args.quick else ("-Og", "-O1"):
                make_s = []
                for _ in range(args.repeat):
                    subprocess.run(["make", "-s", "clean"], cwd=c_dir, check=True, capture_output=True)
                    make_s.append(timed(["make", "-j2", "-s", f"OPT={opt}"], c_dir))
                out = subprocess.run([str(tmp / "harness"), str(c_dir / "libpanda.so"), "2000",
                                      *(f"panda_{q}" for q in CALLED)], check=True, capture_output=True, text=True)
                calls[(form, opt)] = dict(line.split() for line in out.stdout.splitlines())
                rows.append((form, opt, size, units, text_s, statistics.median(make_s)))
        files = per_file(dirs["export"][0])
    gen = statistics.median(generate_s)
    print(f"`flexjoint-gen generate robots/panda.toml -o DIR --c --quiet` (fresh process, export form): "
          f"median {gen:.2f} s of {', '.join(f'{s:.2f}' for s in generate_s)}\n")
    print("| form | OPT | bytes of C | files | Functions + C text (s, in process) | make -j2 (s) | "
          "generate + make (s) |\n|---|---|---:|---:|---:|---:|---:|")
    for form, opt, size, units, text_s, make in rows:
        total = f"{gen + make:.1f}" if form == "export" else ""
        print(f"| {form} | {opt} | {size:,} | {units} | {text_s:.2f} | {make:.1f} | {total} |")
    keys = list(calls)
    print("\nCalls in C, us per call (best of 5 x 2000):\n\n| Function | " + " | ".join(f"{f} {o}" for f, o in keys)
          + " |\n|---|" + "---:|" * len(keys))
    for q in CALLED:
        print(f"| {q} | " + " | ".join(calls[k][f"panda_{q}"] for k in keys) + " |")
    print("\nThe export's slowest files, each compiled alone (`cc -Og -fPIC -c`, s):\n\n| file | bytes | gcc -Og (s) |"
          "\n|---|---:|---:|")
    for name, size, seconds in files:
        print(f"| {name} | {size:,} | {seconds:.2f} |")
    print(f"\n{os.cpu_count()} cores, load average at the end {os.getloadavg()[0]:.2f}; median of {args.repeat}.")


if __name__ == "__main__":
    main()
