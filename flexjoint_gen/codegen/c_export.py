"""Stage 4 (codegen): CasADi Functions -> C sources and a build recipe (`flexjoint-gen generate --c`).

`c_export_files(functions, robot_name)` returns the optional `c/` directory of a
generated package as `{relative path: text}`:

* `c/<fn>.c`, `c/<fn>.h`: CasADi-generated C of each Function with the CasADi C API
  (`<fn>`, `<fn>_work`, ...); `c/<robot>.h` includes every header;
* `c/<sub>.c`: each sub-Function the Functions call (never_inline call nodes, and CasADi's
  derivative Functions of them), compiled once and called by the `<fn>.c` that need it
  (c_units.py); every file is one translation unit, so that `make -j2` compiles them in parallel;
* `c/Makefile`: builds `lib<robot>.so` (`cc -Og -fPIC -c` per file, largest first, then `-shared`);
* `c/README.md`: how to build it and call a Function from C.

`c_functions(context, functions)` is what the pipeline exports: the package's Functions built
again with each shared sub-Function that no law differentiates (eq 34's motor reference, Y P with
Y^T s, the identification filters, G) kept as one call, and the others (the regressor, the inverse
dynamics and h, whose forward derivatives the split regressor, eq 34 and C need) expanded where
they are used: each shared piece compiled once instead of in every controller (bench/bench_c_export.py).

The text is deterministic (no timestamps, no absolute paths; CasADi 3.8's
output has none, `_normalise` makes sure of it), so `c/` is byte-identical
across runs and can be committed and checked like the rest of the package.
`compile_shared_library(c_dir)` builds the library as the Makefile does (toolchain.py).
"""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca

from ..laws import LawContext, build_functions
from ..toolchain import LIBS, OPTIMISATION, CCompileError, build_shared_library
from .c_controller import controller_files
from .c_units import call_form_sources
from .package_files import render

C_DIR = "c"
OPT = OPTIMISATION  # the one C build policy (toolchain.py); `make OPT=...` or $FLEXJOINT_GEN_CFLAGS changes it
# things that must never reach a generated file: dates, clock times
_DERIVATIVE = re.compile(r"^(?:(?:fwd|adj)\d+_|jac_)+")  # CasADi's names of derivative Functions: fwd1_fwd1_<f>
_UNSTABLE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b|\b\d{2}:\d{2}:\d{2}\b")


# ------------------------------------------------------------- sources


def c_functions(context: LawContext, functions: dict[str, ca.Function]) -> dict[str, ca.Function]:
    """The Functions to export as C: `functions` (the package's, with their sub-Function calls) rebuilt with
    calls kept only of the sub-Functions that no Function differentiates.

    A call of a differentiated sub-Function (the regressor, the inverse dynamics, h) goes through
    CasADi's derivative Functions of all of it, 3-20 times slower in C than the expanded graph, where
    CasADi keeps only what the law uses; a sub-Function only called (eq 34's motor reference, Y P
    with Y^T s) costs one call and is compiled once instead of in every controller.
    """
    called = {g.name() for f in functions.values() for g in f.find_functions()}
    derived = {_DERIVATIVE.sub("", name) for name in called if _DERIVATIVE.match(name)}
    prefix = f"{context.name}_"
    calls = frozenset(name[len(prefix):] for name in called - derived if name.startswith(prefix))
    return build_functions(context.with_inline(True, calls))


def c_export_files(functions: dict[str, ca.Function], robot_name: str,
                   controller: dict | None = None, plant: dict | None = None) -> dict[str, str]:
    """The files of `c/` for these Functions, keyed by path relative to the package directory.

    With `controller` (model.json's "controller": resolved settings and the step layout) also
    `c/<robot>_controller.{h,c}`, the whole sampled controller as a C struct (c_controller.py), with
    `plant` (the description's true P and K) for its `<robot>_plant_parameters`.
    """
    files = {f"{C_DIR}/{name}": text for name, text in casadi_sources(functions, robot_name).items()}
    if controller is not None:
        step = functions[f"{robot_name}_{controller['step']['controllers'][0]}_step"]
        truth = {"P": [float(v) for v in plant["P"]], "K": [float(v) for v in plant["K"]],
                 "Dm": controller["settings"]["Dm"], "Bm": controller["settings"]["Bm"]}
        files |= controller_files(robot_name, step.size1_in("y") // 4, controller, truth, step, C_DIR, render)
    sources = sorted((path for path in files if path.endswith(".c")), key=lambda path: (-len(files[path]), path))
    files[f"{C_DIR}/Makefile"] = makefile(robot_name, [Path(path).name for path in sources])
    files[f"{C_DIR}/README.md"] = readme(functions, robot_name)
    return dict(sorted(files.items()))


def casadi_sources(functions: dict[str, ca.Function], robot_name: str) -> dict[str, str]:
    """`<fn>.c`/`<fn>.h` per Function, `<sub>.c` per sub-Function they call, the umbrella header `<robot>.h`.

    One casadi.CodeGenerator for all of them (each sub-Function printed once), cut into
    translation units by c_units.py; every unit prefixes its internal symbols with its own
    name, so the objects link into one library.
    """
    if not functions:
        raise ValueError("c_export_files: no Functions to export")
    units = call_form_sources(functions, reserved={robot_name, f"{robot_name}_controller"})
    sources = {name: _normalise(text) for name, text in sorted(units.items())}
    includes = "".join(f'#include "{name}.h"\n' for name in functions)
    sources[f"{robot_name}.h"] = (f"/* Every Function of {robot_name} (flexjoint_gen C export; do not edit). */\n"
                                  f"#ifndef {robot_name.upper()}_H\n#define {robot_name.upper()}_H\n"
                                  f"{includes}#endif\n")
    return sources


def _normalise(text: str) -> str:
    """Unix newlines, no trailing blanks; refuse anything that looks like a timestamp."""
    text = text.replace("\r\n", "\n")
    text = "\n".join(line.rstrip() for line in text.split("\n")).rstrip("\n") + "\n"
    found = _UNSTABLE.search(text)
    if found:
        raise RuntimeError(f"CasADi's generated C contains {found.group(0)!r}, which would make c/ "
                           "differ between runs; extend cexport._normalise for this CasADi version")
    return text


def makefile(robot_name: str, sources: list[str]) -> str:
    """`sources`: the .c files, largest first, so that `make -j2` starts the longest compiles first."""
    lib = f"lib{robot_name}.so"
    listed = " \\\n  ".join(sources)
    return (f"# Builds {lib} from the CasADi-generated C (written by flexjoint_gen; do not edit).\n"
            f"# make -j2        -> {OPT} (the default), one object per file, in parallel\n"
            "# make OPT=-O2    -> slower to compile, usually a little faster to run\n"
            "CC ?= cc\n"
            f"OPT ?= {OPT}\n"
            f"SOURCES := {listed}\n"
            "OBJECTS := $(SOURCES:.c=.o)\n\n"
            ".PHONY: all clean\n\n"
            f"all: {lib}\n\n"
            f"{lib}: $(OBJECTS)\n"
            f"\t$(CC) -shared $(OBJECTS) -o $@ {' '.join(LIBS)}\n\n"
            "%.o: %.c\n"
            "\t$(CC) $(OPT) -fPIC -c $< -o $@\n\n"
            "clean:\n"
            f"\trm -f {lib} $(OBJECTS)\n")


def _shape(name: str, sparsity: ca.Sparsity) -> str:
    text = f"{name}[{sparsity.size1()}x{sparsity.size2()}]"
    return text if sparsity.is_dense() else f"{text} (sparse, {sparsity.nnz()} nonzeros)"


def _signature(f: ca.Function) -> str:
    inputs = ", ".join(_shape(f.name_in(k), f.sparsity_in(k)) for k in range(f.n_in()))
    outputs = ", ".join(_shape(f.name_out(k), f.sparsity_out(k)) for k in range(f.n_out()))
    return f"| `{f.name()}` | {inputs} | {outputs} |"


def readme(functions: dict[str, ca.Function], robot_name: str) -> str:
    """How to compile `lib<robot>.so` and call one Function through the CasADi C API."""
    example = functions.get(f"{robot_name}_regressor", next(iter(functions.values())))
    fn = example.name()
    args = ", ".join(example.name_in())
    rows = "\n".join(_signature(f) for f in functions.values())
    return f"""# C export of `{robot_name}`

CasADi-generated C of every Function of this package (`<fn>.c` and `<fn>.h` per
Function, `{robot_name}.h` includes them all), written by `flexjoint-gen generate --c`.
A sub-Function that several Functions call (CasADi call nodes) is compiled once, in the
`<fn>.c` of its own Function or in a `<sub>.c` of its own, and only called elsewhere.
Do not edit: regenerate.

## Build

    make -j2             # cc {OPT} -fPIC -c per file (largest first), then cc -shared *.o -o lib{robot_name}.so -lm
    make OPT=-O2         # optional: slower to compile, usually a little faster to run

From Python, `flexjoint_gen.codegen.c_export.compile_shared_library(Path("c"))` does the
same, and `casadi.external("{fn}", "c/lib{robot_name}.so")` loads one Function
back as a `casadi.Function` with the same inputs and outputs.

## Call from C

Every Function `<fn>` has the CasADi C API (declared in `{robot_name}.h`):

    int <fn>(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
    int <fn>_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);

`casadi_real` is `double`. `arg[i]` points to input i, `res[i]` to output i
(NULL skips that output; arrays of n_in and n_out pointers suffice); `iw` and `w` are work arrays of at least the sizes
`<fn>_work` reports (also the macros `<fn>_SZ_IW`, `<fn>_SZ_W`); `mem` is 0.
Vectors are plain arrays; a matrix output is stored column by column as the
nonzeros of its pattern (`<fn>_sparsity_out(i)`, CasADi's compressed column
format; dense unless the table below says otherwise). The call returns 0 on success.

```c
#include "{robot_name}.h"

/* {fn}({args}) */
int call_{fn}(const casadi_real** arg, casadi_real** res) {{
  casadi_int iw[{fn}_SZ_IW + 1];
  casadi_real w[{fn}_SZ_W + 1];
  return {fn}(arg, res, iw, w, 0);
}}
```

    cc {OPT} my_program.c -L. -l{robot_name} -Wl,-rpath,. -lm

## Functions

| function | inputs | outputs |
|---|---|---|
{rows}
"""


# ------------------------------------------------------------- compiling


def compile_shared_library(c_dir: Path) -> Path:
    """Build `lib<robot>.so` in `c_dir` as the Makefile does (objects in parallel, largest first); returns its path."""
    c_dir = Path(c_dir)
    headers = [h for h in sorted(c_dir.glob("*.h")) if not (c_dir / f"{h.stem}.c").exists()]
    sources = sorted(c_dir.glob("*.c"), key=lambda path: (-path.stat().st_size, path.name))
    if len(headers) != 1 or not sources:
        raise CCompileError(f"{c_dir}: expected generated <fn>.c files and one umbrella header")
    return build_shared_library(sources, c_dir / f"lib{headers[0].stem}.so")
