"""`pkg.compiled()`: the package's Functions as C-backed callables on numpy arrays (compiled.py).

Every quantity equals its CasADi Function to 1e-12 (one sample, a batch, a batch with shared
1-D inputs); shapes are validated by input name; a missing compiler is a clear error; the
cached library is reused without a compiler.  single_link runs in the fast tier (its whole
library compiles in about a second); planar_2r and the Panda regressor are slow.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import GENERATED, assert_close, generated

TOL = 1e-12


@pytest.fixture(scope="module")
def single_link():
    pkg = generated("single_link")
    return pkg, pkg.compiled()


def random_inputs(f, rng, lead=()):
    # positive, away from 0: masses, stiffnesses and mu bounds stay meaningful
    return [rng.uniform(0.5, 1.5, (*lead, f.nnz_in(k))) for k in range(f.n_in())]


def casadi_outputs(f, args):
    """The Function's outputs as numpy arrays shaped like one compiled sample ((k, 1) vectors -> (k,))."""
    return [np.array(y) for y in f.call([np.asarray(a) for a in args])]


def as_list(result):
    return list(result) if isinstance(result, tuple) else [result]


def check_quantity(pkg, c, quantity, seed, n_batch=6):
    f = pkg.functions()[f"{pkg.NAME}_{quantity}"]
    call = getattr(c, quantity)
    rng = np.random.default_rng(seed)
    what = f"{pkg.NAME}.compiled().{quantity}"

    args = random_inputs(f, rng)
    got = as_list(call(*args))
    assert len(got) == f.n_out()
    for k, (g, ref) in enumerate(zip(got, casadi_outputs(f, args))):
        assert g.shape == (ref.shape if ref.shape[1] > 1 or quantity in ("inertia", "coriolis") else ref.shape[:1])
        assert_close(g, ref.reshape(g.shape), TOL, f"{what} output {f.name_out(k)}", seed)

    batch = random_inputs(f, rng, (n_batch,))
    shared = [b[0] if k % 2 else b for k, b in enumerate(batch)] if f.n_in() > 1 else batch
    for inputs in (batch, shared):
        got = as_list(call(*inputs))
        for i in range(n_batch):
            refs = casadi_outputs(f, [x[i] if x.ndim == 2 else x for x in inputs])
            for k, (g, ref) in enumerate(zip(got, refs)):
                assert g.shape[0] == n_batch
                assert_close(g[i], ref.reshape(g.shape[1:]), TOL, f"{what} batch sample {i} output {f.name_out(k)}",
                             seed)


def test_every_single_link_function_equals_casadi(single_link, seed):
    pkg, c = single_link
    assert set(c.quantities) == {name[len(pkg.NAME) + 1:] for name in pkg.functions()}
    for quantity in c.quantities:
        check_quantity(pkg, c, quantity, seed)


@pytest.mark.slow
def test_every_planar_2r_function_equals_casadi(seed):
    pkg = generated("planar_2r")
    c = pkg.compiled()
    for quantity in c.quantities:
        check_quantity(pkg, c, quantity, seed)


@pytest.mark.slow
def test_panda_regressor_equals_casadi(seed):
    pkg = generated("panda")
    c = pkg.compiled("regressor")
    assert c.quantities == ("regressor",)
    check_quantity(pkg, c, "regressor", seed, n_batch=20)


def test_keywords_named_outputs_lists_and_out(single_link):
    pkg, c = single_link
    f = pkg.functions()["single_link_stage1_control"]
    rng = np.random.default_rng(7)
    args = random_inputs(f, rng)
    by_name = dict(zip(f.name_in(), args))
    positional = c.stage1_control(*args)
    keywords = c.stage1_control(**by_name)
    assert positional._fields == ("tau", "s", "sm")
    for a, b in zip(positional, keywords):
        np.testing.assert_array_equal(a, b)
    as_lists = c.stage1_control(*[list(a) for a in args])
    np.testing.assert_array_equal(as_lists.tau, positional.tau)
    # results are fresh arrays, not views of the callable's buffers
    kept = positional.tau.copy()
    c.stage1_control(*random_inputs(f, rng))
    np.testing.assert_array_equal(positional.tau, kept)
    # a scalar is one sample of a size-1 input
    P = pkg.BASE_PARAMETER_VALUES
    np.testing.assert_array_equal(c.gravity(0.3, P), c.gravity(np.array([0.3]), P))

    batch = random_inputs(f, rng, (4,))
    out = tuple(np.empty((4, 1)) for _ in range(3))
    result = c.stage1_control(*batch, out=out)
    assert all(r is o for r, o in zip(result, out))
    np.testing.assert_array_equal(result.tau, c.stage1_control(*batch).tau)
    Y = np.empty((4, 1, 3))
    assert c.regressor(*random_inputs(pkg.functions()["single_link_regressor"], rng, (4,)), out=Y) is Y
    empty = c.gravity(np.empty((0, 1)), P)
    assert empty.shape == (0, 1)


def test_shapes_are_validated_by_input_name(single_link):
    pkg, c = single_link
    ok = np.array([0.1])
    with pytest.raises(ValueError, match=r"regressor: input 'dq_ref' has shape \(2,\)"):
        c.regressor(ok, ok, np.zeros(2), ok)
    with pytest.raises(ValueError, match=r"input 'ddq_ref' has shape \(3, 2\)"):
        c.regressor(ok, ok, ok, np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"input 'dq' has shape \(4, 1\).*N=3"):
        c.regressor(np.zeros((3, 1)), np.zeros((4, 1)), ok, ok)
    with pytest.raises(ValueError, match="input 'q' is not numeric"):
        c.gravity("abc", pkg.BASE_PARAMETER_VALUES)
    with pytest.raises(ValueError, match="out= array for 'Y'"):
        c.regressor(np.zeros((3, 1)), ok, ok, ok, out=np.empty((3, 3)))
    with pytest.raises(ValueError, match="out= needs 3 arrays"):
        c.stage1_control(*[np.zeros(n) for n in (4, 1, 1, 1, 1, 1, 1, 3, 1, 1, 1, 1, 1, 1, 1, 1)], out=[])
    with pytest.raises(TypeError):
        c.regressor(ok, ok, ok)
    with pytest.raises(ValueError, match="unknown quantities"):
        pkg.compiled(["regressor", "nope"])


def test_missing_compiler_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("FLEXJOINT_GEN_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent")
    with pytest.raises(RuntimeError, match=r"needs a C compiler.*CC='/nonexistent' is not on PATH"):
        generated("single_link").compiled("gravity")
    assert not list((tmp_path / "compiled").glob("*.so"))


def test_cached_library_is_reused_without_a_compiler(monkeypatch, tmp_path):
    monkeypatch.setenv("FLEXJOINT_GEN_CACHE", str(tmp_path))
    pkg = generated("single_link")
    first = pkg.compiled("gravity")
    assert first.library.parent == tmp_path / "compiled"
    assert [p.name for p in (tmp_path / "compiled").iterdir()] == [first.library.name]  # no build leftovers
    stat = first.library.stat()
    monkeypatch.setenv("CC", "/nonexistent")  # a rebuild would fail
    second = pkg.compiled("gravity")
    assert second.library == first.library
    assert (second.library.stat().st_mtime_ns, second.library.stat().st_ino) == (stat.st_mtime_ns, stat.st_ino)
    P = pkg.BASE_PARAMETER_VALUES
    np.testing.assert_array_equal(second.gravity(np.array([0.4]), P), first.gravity(np.array([0.4]), P))
    assert second.gravity is not first.gravity  # each object has its own buffers
    monkeypatch.delenv("CC")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("FLEXJOINT_GEN_CACHE")
    assert pkg.compiled("gravity").library.parent == tmp_path / "xdg" / "flexjoint_gen" / "compiled"
    module = sys.modules[pkg.compiled.__module__]
    monkeypatch.setenv("FLEXJOINT_GEN_CFLAGS", "-O3")
    assert module.library_path(("gravity",)) != first.library  # other flags, another library


STANDALONE = textwrap.dedent("""
    import importlib.util, sys
    import numpy as np
    path = sys.argv[1]
    spec = importlib.util.spec_from_file_location("sl", path + "/__init__.py", submodule_search_locations=[path])
    pkg = importlib.util.module_from_spec(spec); sys.modules["sl"] = pkg; spec.loader.exec_module(pkg)
    c = pkg.compiled(["gravity", "regressor"])
    print(float(c.gravity(np.array([0.2]), pkg.BASE_PARAMETER_VALUES)[0]))
    assert not any(m.startswith(("flexjoint_gen", "sympy")) for m in sys.modules), "flexjoint_gen or sympy imported"
""")


def test_compiled_needs_only_the_package(single_link):
    pkg, c = single_link
    proc = subprocess.run([sys.executable, "-c", STANDALONE, str(GENERATED / "single_link")], cwd="/",
                          env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout) == float(c.gravity(np.array([0.2]), pkg.BASE_PARAMETER_VALUES)[0])
