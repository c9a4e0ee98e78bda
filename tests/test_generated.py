"""The committed generated packages: printer round trip, regressor, determinism, contract, atomic writes.

Tolerance: 1e-12 relative to max(1, |reference|) (the round trip rebuilds the very same SX graph).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from functools import lru_cache

import casadi as ca
import numpy as np
import pytest
from conftest import BUNDLED, GENERATED, ROBOTS, ROOT, assert_close, generated

from flexjoint_gen.codegen.writer import SOURCE_FILE, write_package
from flexjoint_gen.laws import build_functions
from flexjoint_gen.pipeline import generate, law_context
from flexjoint_gen.symbolic.base_parameters import random_states

RTOL = 1e-12
N_INPUTS = 20
ROUND_TRIP = ("single_link", "planar_2r", "puma560")

QUANTITIES = ("inertia", "coriolis", "gravity", "bias", "regressor", "plant", "motor_reference", "stage1_control",
              "stage1_adaptation", "stage2_control", "stage2_adaptation", "known_control", "adaptive_step",
              "known_step", "pd_gravity_step", "singular_perturbation_step", "backstepping_step")
_STEP = (("y", "ref", "z", "theta"), ("tau", "z_next", "stage", "qmd", "s", "sm"))
_REF = ("qd", "dqd", "ddqd", "d3qd", "d4qd")
_STAGE1 = ("x", "xi", *_REF, "P_hat", "Kl_hat", "Km_hat", "Dm", "Bm", "kv1", "kv2", "kd1", "kd2")
_STAGE2 = ("x", *_REF, "P_hat", "Kl_hat", "Dm", "Bm", "kv1", "kv2", "kD", "mu_min", "mu_max")
CONTRACT = {
    "inertia": (("q", "P"), ("D",)),
    "coriolis": (("q", "dq", "P"), ("C",)),
    "gravity": (("q", "P"), ("G",)),
    "bias": (("q", "dq", "P"), ("h",)),
    "regressor": (("q", "dq", "dq_ref", "ddq_ref"), ("Y",)),
    "plant": (("x", "tau", "P", "K", "Dm", "Bm"), ("dx",)),
    "motor_reference": ((*_REF, "P_hat", "Kl_hat"), ("qmd", "dqmd", "ddqmd")),
    "stage1_control": (_STAGE1, ("tau", "s", "sm")),
    "stage1_adaptation": ((*_STAGE1, "Gamma"), ("dPE_hat",)),
    "stage2_control": (_STAGE2, ("tau", "s", "sm")),
    "stage2_adaptation": ((*_STAGE2, "Lambda"), ("dP_hat",)),
    "known_control": (("x", "xi", *_REF, "P", "K", "Dm", "Bm", "kv1", "kv2", "kd1", "kd2", "kD", "mu_min",
                       "mu_max", "eps"), ("tau", "s", "sm")),
    "adaptive_step": _STEP,
    "known_step": _STEP,
    "pd_gravity_step": _STEP,
    "singular_perturbation_step": _STEP,
    "backstepping_step": _STEP,
}


def state_size(n: int, r: int, quantity: str = "adaptive_step") -> int:
    filters = n * r + 3 * n  # identification filters: Yw_f (n x r), dqm_f, tau_f, w_f
    return {"singular_perturbation_step": r + n + filters,  # P^, K^
            "backstepping_step": r + 4 * n + 1 + filters,  # P^, theta^, K_m^, d_c, v_c, started
            }.get(quantity, r + 3 * n + 1)  # xi, P^, K_l^, K_m^, stage


def setting_size(n: int, r: int, quantity: str = "adaptive_step") -> int:
    # switching-free: Dm, Bm, D0, tau_ref, torque limit, K^(0), the K part of the adaptation mask (7 n),
    # P^(0), P_scale and the P part of the mask (3 r), Ts, and 11 (sp) or 10 (bs) rules
    rules = {"singular_perturbation_step": 11, "backstepping_step": 10}
    if quantity in rules:
        return 7 * n + 3 * r + 1 + rules[quantity]
    # 12 joint vectors, K floor, torque limit, K^(0) and Gamma's 2n; Gamma's r, Lambda, P^(0) and
    # scale; 8 scalars (eps, eps_hi, Ts, rule, xi_freeze, box, gain_cap, sigma)
    return 16 * n + 4 * r + 8


def input_size(name: str, n: int, r: int, quantity: str = "") -> int:
    return {"x": 4 * n, "P": r, "P_hat": r, "Gamma": r + 2 * n, "Lambda": r, "eps": 1, "y": 4 * n, "ref": 5 * n,
            "z": state_size(n, r, quantity), "theta": setting_size(n, r, quantity)}.get(name, n)


def output_shape(quantity: str, name: str, n: int, r: int) -> tuple[int, int]:
    return {"D": (n, n), "C": (n, n), "Y": (n, r), "dx": (4 * n, 1), "dPE_hat": (r + 2 * n, 1),
            "dP_hat": (r, 1), "z_next": (state_size(n, r, quantity), 1), "stage": (1, 1)}.get(name, (n, 1))


@lru_cache(maxsize=None)
def generated_in_memory(name: str):
    return generate(ROBOTS / f"{name}.toml")


@lru_cache(maxsize=None)
def in_memory_functions(name: str) -> dict[str, ca.Function]:
    return build_functions(law_context(generated_in_memory(name).model))


def package_files(directory) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts and p.name != SOURCE_FILE}


def random_input(name: str, size: int, pkg, rng: np.random.Generator) -> np.ndarray:
    """Physically sensible values where a law divides by them; everything else generic."""
    spread = rng.uniform(0.5, 1.5, size)
    if name in ("P", "P_hat"):
        return pkg.BASE_PARAMETER_VALUES * spread
    if name in ("K", "Kl_hat", "Km_hat"):
        return pkg.STIFFNESS * spread
    if name == "Dm":
        return pkg.MOTOR_INERTIA * spread
    if name == "Bm":
        return pkg.MOTOR_DAMPING * spread
    if name in ("kv1", "kv2", "kd1", "kd2", "kD", "Gamma", "Lambda"):
        return rng.uniform(0.5, 3.0, size)
    if name == "mu_min":
        return rng.uniform(0.0, 0.5, size)
    if name == "mu_max":
        return rng.uniform(0.5, 1.0, size)
    if name == "eps":  # both branches of the switch
        return 10.0 ** rng.uniform(-4, 2, size)
    if name in ("x", "q", "qd"):
        return rng.uniform(-2.0, 2.0, size)
    return rng.normal(size=size)


# ------------------------------------------------------------- 1. SX -> Python printer round trip


@pytest.mark.parametrize("name", ROUND_TRIP)
def test_committed_functions_equal_in_memory_functions(name, seed):
    committed = generated(name).functions()
    fresh = in_memory_functions(name)
    assert set(committed) == set(fresh)
    pkg = generated(name)
    rng = np.random.default_rng(seed)
    for key, f in fresh.items():
        g = committed[key]
        assert g.name_in() == f.name_in() and g.name_out() == f.name_out(), key
        for k in range(f.n_in()):
            assert g.size_in(k) == f.size_in(k), (key, f.name_in(k))
        for k in range(f.n_out()):
            assert g.size_out(k) == f.size_out(k), (key, f.name_out(k))
        for _ in range(N_INPUTS):
            args = [random_input(f.name_in(k), f.size_in(k)[0], pkg, rng).reshape(f.size_in(k))
                    for k in range(f.n_in())]
            expected, actual = f.call(args), g.call(args)
            for k in range(f.n_out()):
                e, a = expected[k].full(), actual[k].full()
                assert np.all(np.isfinite(e)), f"{key}.{f.name_out(k)} not finite (seed={seed})"
                assert_close(a, e, RTOL, f"{key}.{f.name_out(k)} committed vs in-memory", seed)


@pytest.mark.parametrize("name", ROUND_TRIP)
def test_inline_functions_equal_the_light_ones(name, seed):
    """functions(inline=True): the same Functions with every sub-Function call expanded."""
    pkg = generated(name)
    light, flat = pkg.functions(), pkg.functions(inline=True)
    assert list(light) == list(flat)
    rng = np.random.default_rng(seed)
    for key, f in light.items():
        g = flat[key]
        assert g.name_in() == f.name_in() and g.name_out() == f.name_out(), key
        assert not g.find_functions(), f"{key}: the inline form still calls {[h.name() for h in g.find_functions()]}"
        args = [random_input(f.name_in(k), f.size_in(k)[0], pkg, rng) for k in range(f.n_in())]
        for k, (e, a) in enumerate(zip(f.call(args), g.call(args))):
            assert_close(a.full(), e.full(), RTOL, f"{key}.{f.name_out(k)} inline vs light", seed)


def test_panda_package_is_light():
    """Issue 10: the laws call the shared sub-Functions, each printed once (was 99,205 lines).

    Issue 21: inputs and call outputs used in place, Y P and Y^T s one shared sub-Function, the blocks
    repeated entry by entry (the identification filters' n r entries, the estimates' projections) printed
    as loops and eq 34 from the inverse dynamics (1,100 lines of Newton-Euler): 11,435 lines (was 42,362);
    a value used once nested in its user: 4,274 lines.
    """
    source = (GENERATED / "panda" / "functions.py").read_text(encoding="utf-8")
    assert source.count("\n") < 5_000
    switching_free = ("singular_perturbation_step", "backstepping_step", "identification", "split_regressor")
    bodies = re.split(r"^def _build_panda_", source, flags=re.M)[1:]
    paper = [b for b in bodies if not b.startswith(switching_free)]
    assert sum(b.count("\n") for b in paper) < 20_000
    builders = re.findall(r"^def (_build_\w+)\(", source, re.M)
    assert len(builders) == len(set(builders))
    assert "_build_panda_bias" in builders and '"fwd7_panda_bias": ("panda_bias", "forward", 7)' in source


# ------------------------------------------------------------- 2. generated regressor vs SymPy


@pytest.mark.parametrize("name", BUNDLED)
def test_generated_regressor_equals_sympy_expression(name, seed):
    model = generated_in_memory(name).model
    evaluate = model.numeric(model.base_columns())
    f = generated(name).functions()[f"{name}_regressor"]
    rng = np.random.default_rng(seed)
    q, dq, dq_ref, ddq_ref = random_states(model.n_joints, N_INPUTS, rng)
    expected = evaluate(q, dq, dq_ref, ddq_ref)
    assert expected.shape == (N_INPUTS, model.n_joints, len(model.base.names))
    for i in range(N_INPUTS):
        y = np.array(f(q[i], dq[i], dq_ref[i], ddq_ref[i]))
        assert_close(y, expected[i], RTOL, f"{name} regressor at state {i} vs SymPy", seed)


# ------------------------------------------------------------- 3. determinism

DUMP = textwrap.dedent("""
    import json, sys
    from flexjoint_gen.pipeline import generate
    names = ("puma560", "planar_2r", "scara_rrpr", "gantry_pppr", "puma560_textbook")
    out = {name: generate(sys.argv[2] + "/" + name + ".toml").files for name in names}
    with open(sys.argv[1], "w", encoding="utf-8") as fh:
        json.dump(out, fh)
""")


@pytest.mark.slow
def test_generation_is_deterministic_across_hash_seeds(tmp_path):
    runs = {}
    for hashseed in ("0", "1"):
        env = dict(os.environ, PYTHONHASHSEED=hashseed)
        out = tmp_path / f"files-{hashseed}.json"
        runs[hashseed] = (out, subprocess.Popen([sys.executable, "-c", DUMP, str(out), str(ROBOTS)], cwd=tmp_path,
                                                env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    for hashseed, (out, proc) in runs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"PYTHONHASHSEED={hashseed}: {stderr}"
    first, second = (runs[s][0].read_bytes() for s in ("0", "1"))
    assert first == second, "generate differs between PYTHONHASHSEED=0 and 1"
    dumped = json.loads(first)
    for name, files in dumped.items():
        on_disk = package_files(GENERATED / name)
        assert set(files) == set(on_disk), name
        for rel, text in files.items():
            assert text.encode("utf-8") == on_disk[rel], f"generated/{name}/{rel} differs from generate()"


TIMESTAMP = re.compile(r"\d{4}-\d{2}-\d{2}|\d{2}:\d{2}:\d{2}")


@pytest.mark.parametrize("name", BUNDLED)
def test_no_absolute_paths_or_timestamps(name):
    for rel, data in package_files(GENERATED / name).items():
        text = data.decode("utf-8")
        for needle in (str(ROOT), "/tmp", "/home", "/root"):
            assert needle not in text, f"generated/{name}/{rel} contains {needle!r}"
        found = TIMESTAMP.search(text)
        assert found is None, f"generated/{name}/{rel} contains a timestamp-like {found.group()!r}"


# ------------------------------------------------------------- 4. import without sympy

NO_SYMPY = textwrap.dedent("""
    import importlib.abc, importlib.util, sys
    from pathlib import Path

    class RefuseSympy(importlib.abc.MetaPathFinder):
        def find_spec(self, fullname, path=None, target=None):
            if fullname == "sympy" or fullname.startswith("sympy."):
                raise ImportError("sympy is refused in this test")
            return None

    sys.meta_path.insert(0, RefuseSympy())
    import numpy as np
    for directory in sys.argv[1:]:
        path = Path(directory)
        name = "nosympy_" + path.name
        spec = importlib.util.spec_from_file_location(name, path / "__init__.py",
                                                      submodule_search_locations=[str(path)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        f = module.functions()[module.NAME + "_regressor"]
        n = module.N_JOINTS
        y = np.array(f(np.full(n, 0.3), np.full(n, -0.2), np.full(n, 0.1), np.full(n, 0.7)))
        assert y.shape == (n, len(module.BASE_PARAMETER_NAMES)), y.shape
        assert np.all(np.isfinite(y))
    assert "sympy" not in sys.modules, "sympy was imported"
    assert not any(m.startswith("flexjoint_gen") for m in sys.modules), "flexjoint_gen was imported"
    print("OK")
""")


def test_generated_package_imports_without_sympy():
    dirs = [str(GENERATED / name) for name in ("single_link", "planar_2r")]
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-c", NO_SYMPY, *dirs], cwd="/", env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "OK"


# ------------------------------------------------------------- 5. the contract


@pytest.mark.parametrize("name", BUNDLED)
def test_package_contract(name):
    pkg = generated(name)
    n = pkg.N_JOINTS
    assert isinstance(n, int) and n == generated_in_memory(name).robot.n_joints
    names = pkg.BASE_PARAMETER_NAMES
    assert isinstance(names, tuple) and all(isinstance(s, str) for s in names)
    assert len(set(names)) == len(names)
    r = len(names)
    assert isinstance(pkg.BASE_PARAMETER_VALUES, np.ndarray) and pkg.BASE_PARAMETER_VALUES.shape == (r,)
    for attr in ("STIFFNESS", "MOTOR_INERTIA", "MOTOR_DAMPING", "LINK_DAMPING"):
        value = getattr(pkg, attr)
        assert isinstance(value, np.ndarray) and value.shape == (n,), attr

    functions = pkg.functions()
    assert set(functions) == {f"{name}_{q}" for q in QUANTITIES}
    description = json.loads((GENERATED / name / "model.json").read_text())
    assert description["n_joints"] == n
    assert [p["name"] for p in description["base_parameters"]] == list(names)
    assert set(description["functions"]) == set(functions)
    for quantity, (inputs, outputs) in CONTRACT.items():
        key = f"{name}_{quantity}"
        f = functions[key]
        assert f.name() == key
        assert tuple(f.name_in()) == inputs, key
        assert tuple(f.name_out()) == outputs, key
        sizes_in = [f.size_in(k) for k in range(f.n_in())]
        sizes_out = [f.size_out(k) for k in range(f.n_out())]
        assert sizes_in == [(input_size(i, n, r, quantity), 1) for i in inputs], key
        assert sizes_out == [output_shape(quantity, o, n, r) for o in outputs], key
        listed = description["functions"][key]
        assert [i["name"] for i in listed["inputs"]] == list(inputs), key
        assert [tuple(i["shape"]) for i in listed["inputs"]] == sizes_in, key
        assert [o["name"] for o in listed["outputs"]] == list(outputs), key
        assert [tuple(o["shape"]) for o in listed["outputs"]] == sizes_out, key


@pytest.mark.parametrize("name", BUNDLED)
def test_manifest_hashes_match_files(name):
    directory = GENERATED / name
    manifest = json.loads((directory / "MANIFEST.json").read_text())
    on_disk = package_files(directory)
    assert set(manifest["files"]) == set(on_disk) - {"MANIFEST.json"}
    for rel, digest in manifest["files"].items():
        assert hashlib.sha256(on_disk[rel]).hexdigest() == digest, f"generated/{name}/{rel}"
    assert manifest["description"] == f"{name}.toml"
    assert manifest["description_sha256"] == hashlib.sha256((ROBOTS / f"{name}.toml").read_bytes()).hexdigest()


# ------------------------------------------------------------- 6. atomic writes


class ExplodingFiles(dict):
    """A files mapping whose iteration writes two files, then is interrupted."""

    def items(self):
        for k, item in enumerate(super().items()):
            if k == 2:
                raise KeyboardInterrupt
            yield item


def test_write_package_is_atomic(tmp_path):
    package = generated_in_memory("planar_2r")
    target = tmp_path / "planar_2r"
    assert write_package(package.files, target, package.robot.source) == target
    before = package_files(target)
    assert set(before) == set(package.files)
    assert [p.name for p in tmp_path.iterdir()] == ["planar_2r"]

    changed = {rel: text + "# changed\n" for rel, text in package.files.items()}
    with pytest.raises(KeyboardInterrupt):
        write_package(ExplodingFiles(changed), target, package.robot.source)
    assert package_files(target) == before
    assert [p.name for p in tmp_path.iterdir()] == ["planar_2r"], "staging directories left behind"

    # a complete rewrite replaces the package and leaves nothing else behind either
    write_package(changed, target, package.robot.source)
    assert package_files(target) == {rel: text.encode() for rel, text in changed.items()}
    assert [p.name for p in tmp_path.iterdir()] == ["planar_2r"]


def test_write_package_interrupted_during_swap(tmp_path, monkeypatch):
    import flexjoint_gen.toolchain as emit

    package = generated_in_memory("planar_2r")
    target = tmp_path / "planar_2r"
    write_package(package.files, target, package.robot.source)
    before = package_files(target)
    real_replace, calls = os.replace, []

    def interrupted_second_replace(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:  # old package moved aside; the new one not yet in place
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(emit.os, "replace", interrupted_second_replace)
    with pytest.raises(KeyboardInterrupt):
        write_package(package.files, target, package.robot.source, force=True)
    monkeypatch.setattr(emit.os, "replace", real_replace)
    assert target.is_dir() and package_files(target) == before
    assert [p.name for p in tmp_path.iterdir()] == ["planar_2r"]



class OtherWriterFirst(dict):
    """Package files whose writing lets another process's package land at `target` first."""

    def __init__(self, files, target, other):
        super().__init__(files)
        self.target, self.other = target, other

    def items(self):
        write_package(self.other, self.target, "another process")
        return super().items()


def test_a_package_written_meanwhile_is_kept(tmp_path, monkeypatch):
    """keep_existing (the package cache): a package another process renamed into place while this one was being
    written stays, unmoved, whether it landed before the check or between the check and the rename."""
    import flexjoint_gen.toolchain as emit

    package = generated_in_memory("planar_2r")
    other = {rel: text + "# the other process\n" for rel, text in package.files.items()}
    target = tmp_path / "planar_2r"
    assert write_package(OtherWriterFirst(package.files, target, other), target, "this process",
                         keep_existing=True) == target
    assert package_files(target) == {rel: text.encode() for rel, text in other.items()}
    assert [p.name for p in tmp_path.iterdir()] == ["planar_2r"], "staging directory left behind"

    shutil.rmtree(target)
    real_replace, calls = os.replace, []

    def other_rename_first(src, dst):  # after the check: the other process's rename lands just before ours
        if not calls:
            calls.append(src)
            write_package(other, target, "another process")
        return real_replace(src, dst)

    monkeypatch.setattr(emit.os, "replace", other_rename_first)
    assert write_package(package.files, target, "this process", keep_existing=True) == target
    monkeypatch.setattr(emit.os, "replace", real_replace)
    assert package_files(target) == {rel: text.encode() for rel, text in other.items()}
    assert [p.name for p in tmp_path.iterdir()] == ["planar_2r"], "staging directory left behind"


def test_package_cache_skips_a_package_still_being_written(tmp_path, monkeypatch):
    """A dot-named staging directory in the package cache (another process writing) is not a cached package."""
    from flexjoint_gen.pipeline import cached_package_dir

    monkeypatch.setenv("FLEXJOINT_GEN_CACHE", str(tmp_path))
    target = cached_package_dir(ROBOTS / "planar_2r.toml")
    shutil.rmtree(target)
    staging = target.parent / ".planar_2r.new-other"
    staging.mkdir()
    (staging / "MANIFEST.json").write_text("{}", encoding="utf-8")
    assert cached_package_dir(ROBOTS / "planar_2r.toml") == target
    assert package_files(target) == package_files(GENERATED / "planar_2r")
