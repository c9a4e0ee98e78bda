"""C export (pipeline stage 6b): compiled C equals the CasADi SX Functions, and c/ is deterministic.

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

from flexjoint_gen.codegen.c_export import C_DIR, c_export_files, compile_shared_library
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


def package_functions(robot: str) -> dict[str, ca.Function]:
    package = generate(ROBOTS / f"{robot}.toml")
    return build_functions(law_context(package.model))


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


@pytest.fixture(scope="module", params=FAST_ROBOTS)
def exported(request, tmp_path_factory):
    """(robot, Python Functions, exported files, compiled library) per fast robot."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) on PATH")
    robot = request.param
    functions = package_functions(robot)
    files = c_export_files(functions, robot)
    c_dir = write_files(files, tmp_path_factory.mktemp(robot))
    return robot, functions, files, compile_shared_library(c_dir)


def test_export_lists_sources_header_and_recipe(exported):
    robot, functions, files, so_path = exported
    per_function = {f"c/{name}.{ext}" for name in functions for ext in ("c", "h")}
    assert set(files) == per_function | {f"c/{robot}.h", "c/Makefile", "c/README.md"}
    assert so_path.name == f"lib{robot}.so" and so_path.is_file()
    assert f"lib{robot}.so" in files["c/Makefile"]
    assert "$(OPT) -fPIC -c" in files["c/Makefile"] and "OPT ?= -O1" in files["c/Makefile"]
    for name in functions:
        assert f'#include "{name}.h"' in files[f"c/{robot}.h"]
        assert re.search(rf"\bint {name}\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                         rf"casadi_real\* w, int mem\);", files[f"c/{name}.h"]), name
        assert f"{name}_work" in files[f"c/{name}.h"]
        assert f"`{name}`" in files["c/README.md"]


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


@pytest.mark.parametrize("robot", FAST_ROBOTS)
def test_export_is_deterministic(robot, tmp_path):
    functions = package_functions(robot)
    first, second = c_export_files(functions, robot), c_export_files(functions, robot)
    assert first == second
    assert c_export_files(package_functions(robot), robot) == first  # a fresh derivation, too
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
              "from flexjoint_gen.codegen.c_export import c_export_files\n"
              f"p = generate({str(ROBOTS / 'single_link.toml')!r})\n"
              "files = c_export_files(build_functions(law_context(p.model)), 'single_link')\n"
              "print(json.dumps({k: hashlib.sha256(v.encode()).hexdigest() for k, v in files.items()}))\n")
    here = {k: hashlib.sha256(v.encode()).hexdigest()
            for k, v in c_export_files(package_functions("single_link"), "single_link").items()}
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
