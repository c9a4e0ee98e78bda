"""Size and load cost of a generated package (default: the committed Panda); prints a Markdown table.

For each package: functions.py in lines and bytes, then, each in a fresh Python process
(best of `--repeat`): the time to `import casadi`, to `import <package>` on top of it and to
build every Function of `functions()` (the default, sub-Functions called; it builds each on
first look-up, so all are looked up) and of `functions(inline=True)` (every
call expanded, what the simulation compiles), and the process's peak RSS after it.  The package
is copied to a temporary directory and imported once without and once with its bytecode
cache (`.pyc`, what an installed package has after its first import).

    python bench/bench_package_load.py [PACKAGE_DIR ...] [--repeat 3]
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
from pathlib import Path

import casadi as ca

ROOT = Path(__file__).resolve().parent.parent
CHILD = """
import json, resource, sys, time
start = time.perf_counter()
import casadi
casadi_s = time.perf_counter() - start
casadi_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
sys.path.insert(0, sys.argv[1])
start = time.perf_counter()
package = __import__(sys.argv[2])
import_s = time.perf_counter() - start
start = time.perf_counter()
functions = package.functions(inline=True) if sys.argv[3] == "inline" else package.functions()
built = [functions[name] for name in functions]  # functions() builds lazily: look every one up
build_s = time.perf_counter() - start
print(json.dumps({"casadi": casadi_s, "import": import_s, "build": build_s, "n": len(functions),
                  "casadi_rss": casadi_rss / 1024, "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(folder: Path, name: str, form: str, bytecode: bool, repeat: int) -> dict:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if not bytecode:
        shutil.rmtree(folder / name / "__pycache__", ignore_errors=True)
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    runs = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", CHILD, str(folder), name, form], env=env, check=True,
                             capture_output=True, text=True, cwd=folder).stdout
        runs.append(json.loads(out))
    return {key: min(run[key] for run in runs) for key in runs[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("packages", nargs="*", type=Path, default=[ROOT / "generated" / "panda"])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"# bench_package_load: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, casadi {ca.__version__}, load {os.getloadavg()[0]:.2f}, "
          f"best of {args.repeat}\n")
    print("| package | functions.py lines | bytes | form | .pyc | import casadi s | import package s "
          "| functions() s | package total s | peak RSS MiB (casadi alone) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for package in args.packages:
        source = (package / "functions.py").read_text(encoding="utf-8")
        with tempfile.TemporaryDirectory(prefix="bench_load_") as tmp:
            shutil.copytree(package, Path(tmp) / package.name)
            forms = ("light", "inline") if "def functions(inline" in source else ("light",)  # older packages
            for form in forms:
                for bytecode in (False, True):
                    if bytecode:  # write the .pyc once, then measure with it
                        measure(Path(tmp), package.name, form, True, 1)
                    m = measure(Path(tmp), package.name, form, bytecode, args.repeat)
                    print(f"| {package} | {source.count(chr(10)):,} | {len(source.encode()):,} | {form} | "
                          f"{'yes' if bytecode else 'no'} | {m['casadi']:.3f} | {m['import']:.3f} | "
                          f"{m['build']:.3f} | {m['import'] + m['build']:.3f} | {m['rss']:.0f} "
                          f"({m['casadi_rss']:.0f}) |", flush=True)


if __name__ == "__main__":
    main()
