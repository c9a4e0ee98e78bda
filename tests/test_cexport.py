"""C export (pipeline stage 6b): compiled C equals the CasADi SX Functions, and c/ is deterministic.

Both forms: the package's Functions with every sub-Function call (each sub-Function and its
derivative Functions a translation unit of its own) and `c_functions`, what `generate --c` writes.

Tolerance: 1e-12 relative to max(1, |python value|) at 20 seeded random inputs per Function.
Skipped when there is no C compiler (`cc`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import ROBOTS, ROOT, assert_close

from flexjoint_gen.codegen.c_export import C_DIR, c_export_files, c_functions, compile_shared_library
from flexjoint_gen.laws import build_functions
from flexjoint_gen.pipeline import generate, law_context
from flexjoint_gen.toolchain import CCompilerNotFound

RTOL = 1e-12
N_INPUTS = 20
FAST_ROBOTS = ("single_link", "planar_2r")
# inputs that the laws divide by or that are physically positive: sampled in [0.5, 2]
POSITIVE = {"P", "K", "Dm", "Bm", "Kl_hat", "Km_hat", "kv1", "kv2", "kd1", "kd2", "kD", "mu_min", "mu_max",
            "eps", "Gamma", "Lambda"}

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")


def package_functions(robot: str, form: str = "call") -> dict[str, ca.Function]:
    """"call": the package's Functions (sub-Function calls); "export": what `generate --c` exports."""
    package = generate(ROBOTS / f"{robot}.toml")
    context = law_context(package.model)
    functions = build_functions(context)
    return functions if form == "call" else c_functions(context, functions)


def sub_functions(functions: dict[str, ca.Function]) -> set[str]:
    """The Functions called by `functions` that are not among them (a translation unit each)."""
    return {g.name() for f in functions.values() for g in f.find_functions()} - set(functions)


def write_files(files: dict[str, str], target: Path) -> Path:
    for rel, text in files.items():
        path = target / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8", newline="\n")
    return target / C_DIR


def random_inputs(f: ca.Function, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(0.5, 2.0, f.size1_in(k)) if f.name_in(k) in POSITIVE
            else rng.uniform(-1.0, 1.0, f.size1_in(k)) for k in range(f.n_in())]


@pytest.fixture(scope="module", params=[(robot, form) for robot in FAST_ROBOTS for form in ("call", "export")],
                ids=lambda p: "-".join(p))
def exported(request, tmp_path_factory):
    """(robot, Python Functions, exported files, compiled library) per fast robot and form."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) on PATH")
    robot, form = request.param
    functions = package_functions(robot, form)
    files = c_export_files(functions, robot)
    c_dir = write_files(files, tmp_path_factory.mktemp(robot))
    return robot, functions, files, compile_shared_library(c_dir)


def test_export_lists_sources_header_and_recipe(exported):
    robot, functions, files, so_path = exported
    per_function = {f"c/{name}.{ext}" for name in functions for ext in ("c", "h")}
    subs = {f"c/{name}.c" for name in sub_functions(functions)}
    assert set(files) == per_function | subs | {f"c/{robot}.h", "c/Makefile", "c/README.md"}
    assert so_path.name == f"lib{robot}.so" and so_path.is_file()
    assert f"lib{robot}.so" in files["c/Makefile"]
    assert "$(OPT) -fPIC -c" in files["c/Makefile"] and "OPT ?= -Og" in files["c/Makefile"]
    listed = re.search(r"SOURCES := ((?:.*\\\n)*.*)\n", files["c/Makefile"]).group(1).replace("\\\n", " ").split()
    assert set(listed) == {Path(p).name for p in files if p.endswith(".c")}
    assert [len(files[f"c/{name}"]) for name in listed] == sorted((len(files[f"c/{n}"]) for n in listed), reverse=True)
    for name in functions:
        assert f'#include "{name}.h"' in files[f"c/{robot}.h"]
        assert re.search(rf"\bint {name}\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                         rf"casadi_real\* w, int mem\);", files[f"c/{name}.h"]), name
        assert f"{name}_work" in files[f"c/{name}.h"]
        assert f"`{name}`" in files["c/README.md"]
    called = {g.name() for f in functions.values() for g in f.find_functions()}
    for name in called:  # compiled once, in its own file, only declared where it is called
        for path, text in files.items():
            assert (f"/* {name}:(" in text) == (path == f"c/{name}.c"), f"{name}: its body in {path}?"
    for name in called - set(functions):  # a sub-Function that is not in the package: a global symbol
        assert re.search(rf"^#define casadi_f\d+ {name}$", files[f"c/{name}.c"], re.M), name


def test_export_form_calls_only_what_is_not_differentiated():
    """Eq 34's motor reference is one call in every controller; the regressor and Y P, which D, C and eq 34
    differentiate, are expanded: no derivative Function is called."""
    functions = package_functions("planar_2r", "export")
    called = {g.name() for f in functions.values() for g in f.find_functions()}
    assert "planar_2r_motor_reference" in called and "planar_2r_regressor" not in called
    assert not [name for name in called if re.match(r"(fwd|adj)\d+_|jac_", name)], called
    assert "planar_2r_motor_reference" in {g.name() for g in functions["planar_2r_adaptive_step"].find_functions()}
    assert not functions["planar_2r_inertia"].find_functions()


@needs_cc
def test_compiled_functions_equal_python(exported):
    robot, functions, _, so_path = exported
    for name, f in functions.items():
        compiled = ca.external(name, str(so_path))
        assert compiled.name_in() == f.name_in() and compiled.name_out() == f.name_out(), name
        for seed in range(N_INPUTS):
            args = random_inputs(f, seed)
            expected, actual = f.call(args), compiled.call(args)
            for k, (a, e) in enumerate(zip(actual, expected)):
                assert a.sparsity() == e.sparsity(), f"{name} output {f.name_out(k)}: sparsity differs"
                assert_close(a.full(), e.full(), RTOL, f"{name} output {f.name_out(k)} (C vs SX)", seed=seed)


@pytest.mark.parametrize("form", ["call", "export"])
@pytest.mark.parametrize("robot", FAST_ROBOTS)
def test_export_is_deterministic(robot, form, tmp_path):
    functions = package_functions(robot, form)
    first, second = c_export_files(functions, robot), c_export_files(functions, robot)
    assert first == second
    assert c_export_files(package_functions(robot, form), robot) == first  # a fresh derivation, too
    text = "\n".join(first.values())
    for unstable in (str(ROOT), os.getcwd(), str(tmp_path), "/tmp/", str(Path.home()) + "/"):
        assert unstable not in text, f"absolute path {unstable!r} in the C export"
    assert not re.search(r"\d{4}-\d{2}-\d{2}|\d{2}:\d{2}:\d{2}", text), "timestamp in the C export"
    assert not list(Path.cwd().glob(f"{robot}.[ch]")), "c_export_files wrote into the cwd"


@pytest.mark.slow
def test_export_is_identical_under_another_hash_seed():
    script = ("import hashlib, json\n"
              "from flexjoint_gen.pipeline import generate\n"
              "from flexjoint_gen.laws import build_functions\n"
              "from flexjoint_gen.pipeline import law_context\n"
              "from flexjoint_gen.codegen.c_export import c_export_files, c_functions\n"
              f"p = generate({str(ROBOTS / 'planar_2r.toml')!r})\n"
              "ctx = law_context(p.model)\n"
              "files = c_export_files(c_functions(ctx, build_functions(ctx)), 'planar_2r')\n"
              "files |= c_export_files(build_functions(ctx), 'planar_2r')\n"
              "print(json.dumps({k: hashlib.sha256(v.encode()).hexdigest() for k, v in files.items()}))\n")
    files = c_export_files(package_functions("planar_2r", "export"), "planar_2r")
    files |= c_export_files(package_functions("planar_2r", "call"), "planar_2r")
    here = {k: hashlib.sha256(v.encode()).hexdigest() for k, v in files.items()}
    for hash_seed in ("1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed)
        out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
        assert json.loads(out.stdout) == here, f"C export differs under PYTHONHASHSEED={hash_seed}"


@needs_cc
@pytest.mark.skipif(shutil.which("make") is None, reason="no make on PATH")
@pytest.mark.slow
def test_makefile_builds_the_library(tmp_path):
    c_dir = write_files(c_export_files(package_functions("single_link"), "single_link"), tmp_path)
    subprocess.run(["make", "-s", "-C", str(c_dir)], check=True, capture_output=True)
    compiled = ca.external("single_link_gravity", str(c_dir / "libsingle_link.so"))
    p = generate(ROBOTS / "single_link.toml").model.base.values
    expected = package_functions("single_link")["single_link_gravity"](q=0.3, P=p)["G"]
    assert abs(float(compiled(q=0.3, P=p)["G"]) - float(expected)) < 1e-12


def test_missing_compiler_is_a_clear_error(tmp_path, monkeypatch):
    c_dir = write_files(c_export_files(package_functions("single_link"), "single_link"), tmp_path)
    monkeypatch.setenv("CC", "no-such-c-compiler")
    with pytest.raises(CCompilerNotFound, match="no C compiler"):
        compile_shared_library(c_dir)


def test_export_form_builds_the_matrix_laws_as_mx():
    """The C form's identification filters and switching-free steps are MX (their C: loops, not a line per
    scalar); the package's own Functions stay SX (functions.py prints SX)."""
    package = generate(ROBOTS / "planar_2r.toml")
    context = law_context(package.model)
    functions = build_functions(context)
    exported = c_functions(context, functions)
    mx = {name for name, f in exported.items() if f.is_a("MXFunction")}
    steps = {f"planar_2r_{kind}_step" for kind in ("singular_perturbation", "backstepping")}
    assert mx == steps, mx
    called = {g.name(): g for f in exported.values() for g in f.find_functions()}
    assert called["planar_2r_identification"].is_a("MXFunction")
    assert not [name for name, f in functions.items() if f.is_a("MXFunction")]
    assert not [g.name() for f in functions.values() for g in f.find_functions() if g.is_a("MXFunction")]
