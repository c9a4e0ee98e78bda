"""Stage 4 (codegen): CasADi Functions -> C sources and a build recipe (`flexjoint-gen generate --c`).

`c_export_files(functions, robot_name)` returns the optional `c/` directory of a
generated package as `{relative path: text}`:

* `c/<fn>.c`, `c/<fn>.h`: CasADi-generated C of each Function with the CasADi C API
  (`<fn>`, `<fn>_work`, ...); `c/<robot>.h` includes every header;
* `c/<sub>.c`: each sub-Function the Functions call (never_inline call nodes, and CasADi's
  derivative Functions of them), compiled once and called by the `<fn>.c` that need it
  (c_units.py); every file is one translation unit, so that `make -j2` compiles them in parallel;
* `c/Makefile`: builds `lib<robot>.so` (`cc -Og -fPIC -c` per file, largest first, then `-shared`),
  rendered from templates/c_Makefile.j2;
* `c/README.md`: how to build it and call a Function from C (templates/c_README.md.j2).

`c_functions(context, functions)` is what the pipeline exports: the package's Functions built
again with each shared sub-Function that no law differentiates (eq 34's motor reference, Y P with
Y^T s, the identification filters, G) kept as one call, and the others (the regressor, the inverse
dynamics and h, whose forward derivatives the split regressor, eq 34 and C need) expanded where
they are used: each shared piece compiled once instead of in every controller (bench/bench_c_export.py).
In that form the identification filters and the step Functions of the switching-free controllers are
MX (`LawContext.matrix_vec`): their C is loops over the estimates and the filtered regressor, compiled
several times faster than the straight-line SX of the same law (a line per scalar).  The default
adaptive step stays SX: its MX form compiles a little sooner but runs slower per call.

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
    return render("c_Makefile.j2", {"lib": f"lib{robot_name}.so", "opt": OPT, "libs": LIBS, "sources": sources})


def _shape(name: str, sparsity: ca.Sparsity) -> str:
    text = f"{name}[{sparsity.size1()}x{sparsity.size2()}]"
    return text if sparsity.is_dense() else f"{text} (sparse, {sparsity.nnz()} nonzeros)"


def _signature(f: ca.Function) -> dict[str, str]:
    """A row of the README's table: the Function's name, its inputs and outputs with their shapes."""
    return {"name": f.name(),
            "inputs": ", ".join(_shape(f.name_in(k), f.sparsity_in(k)) for k in range(f.n_in())),
            "outputs": ", ".join(_shape(f.name_out(k), f.sparsity_out(k)) for k in range(f.n_out()))}


def readme(functions: dict[str, ca.Function], robot_name: str) -> str:
    """How to compile `lib<robot>.so` and call one Function through the CasADi C API."""
    example = functions.get(f"{robot_name}_regressor", next(iter(functions.values())))
    return render("c_README.md.j2", {"robot": robot_name, "fn": example.name(), "args": example.name_in(),
                                     "opt": OPT, "libs": LIBS,
                                     "functions": [_signature(f) for f in functions.values()]})


# ------------------------------------------------------------- compiling


def compile_shared_library(c_dir: Path) -> Path:
    """Build `lib<robot>.so` in `c_dir` as the Makefile does (objects in parallel, largest first); returns its path."""
    c_dir = Path(c_dir)
    headers = [h for h in sorted(c_dir.glob("*.h")) if not (c_dir / f"{h.stem}.c").exists()]
    sources = sorted(c_dir.glob("*.c"), key=lambda path: (-path.stat().st_size, path.name))
    if len(headers) != 1 or not sources:
        raise CCompileError(f"{c_dir}: expected generated <fn>.c files and one umbrella header")
    return build_shared_library(sources, c_dir / f"lib{headers[0].stem}.so")
