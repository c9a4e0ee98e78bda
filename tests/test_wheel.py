"""The wheel ships templates/ and robots/: `flexjoint-gen` works from a fresh venv, with no checkout.

Builds the wheel from a copy of the checkout (so that a stale build/ cannot hide a
missing file, and scratch files can be planted), installs it with its dependencies
into a new venv (no system site packages; pip downloads or uses its cache, about a
minute the first time) and runs the installed command from a directory outside the
checkout.  Everything lives in one temporary directory, removed at the end.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT

from flexjoint_gen import __version__

pytestmark = [pytest.mark.slow,  # make test-fast skips this module (docs/architecture.md)
              pytest.mark.skipif(importlib.util.find_spec("build") is None,
                                 reason="needs the `build` package (pip install build)")]

COPY_IGNORED = {".git", ".venv", "generated", "build", "dist", "out", ".pytest_cache", "bench", "examples"}
SCRATCH = ("robots/_scratch.toml", "robots/_cache/entry.toml", "robots/__pycache__/stale.pyc",
           "templates/__pycache__/stale.pyc")


def _ignore(directory: str, names: list[str]) -> set[str]:
    top = Path(directory) == ROOT
    return {n for n in names if (top and n in COPY_IGNORED) or n == "__pycache__" or n.endswith(".egg-info")}


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                          check=False)


def _ok(proc: subprocess.CompletedProcess, codes=(0,)) -> subprocess.CompletedProcess:
    assert proc.returncode in codes, (f"{' '.join(proc.args)} exited {proc.returncode}\n"
                                      f"--- stdout\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}")
    return proc


def _bundled(directory: Path) -> set[str]:
    """The files the wheel must carry from a top-level data directory of the checkout (robots/_* are scratch)."""
    files = {p.relative_to(directory).as_posix() for p in directory.rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
    return {f for f in files if not (directory.name == "robots" and f.startswith("_"))}


@pytest.fixture(scope="module")
def installed(request):
    """(tmp, wheel, venv python, env): the wheel built, installed in a fresh venv; all removed afterwards."""
    capture = request.config.pluginmanager.get_plugin("capturemanager")

    def note(text: str) -> None:
        """Timings go to the terminal even when pytest captures output."""
        if capture is None:
            print(f"test_wheel: {text}")
            return
        with capture.global_and_fixture_disabled():
            print(f"\ntest_wheel: {text}", flush=True)

    tmp = Path(tempfile.mkdtemp(prefix="flexjoint-wheel-"))
    try:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
        env |= {"PIP_DISABLE_PIP_VERSION_CHECK": "1", "PIP_NO_INPUT": "1", "MPLBACKEND": "Agg",
                "FLEXJOINT_GEN_CACHE": str(tmp / "cache")}
        src = tmp / "src"
        shutil.copytree(ROOT, src, ignore=_ignore)
        for rel in SCRATCH:
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            (src / rel).write_text("scratch: must not be shipped\n")
        start = time.perf_counter()
        built = _ok(_run([sys.executable, "-m", "build", "--wheel", "--outdir", tmp / "dist", src], tmp, env))
        assert "project.license" not in built.stdout + built.stderr, "setuptools warns about the license format"
        wheel = next((tmp / "dist").glob("flexjoint_gen-*.whl"))
        note(f"built {wheel.name} in {time.perf_counter() - start:.1f} s")
        start = time.perf_counter()
        _ok(_run([sys.executable, "-m", "venv", tmp / "venv"], tmp, env))
        python = tmp / "venv" / ("Scripts" if os.name == "nt" else "bin") / "python"
        _ok(_run([python, "-m", "pip", "install", "--quiet", wheel], tmp, env, timeout=600))
        note(f"installed it with its dependencies in a fresh venv in {time.perf_counter() - start:.1f} s")
        work = tmp / "work"  # not the checkout: nothing may come from there
        work.mkdir()
        yield tmp, wheel, python, env, note
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _command(python: Path) -> Path:
    return python.parent / ("flexjoint-gen.exe" if os.name == "nt" else "flexjoint-gen")


def test_wheel_holds_templates_and_robots(installed):
    _, wheel, _, _, _ = installed
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    for data in ("templates", "robots"):
        shipped = {n.removeprefix(f"flexjoint_gen/_data/{data}/") for n in names
                   if n.startswith(f"flexjoint_gen/_data/{data}/")}
        assert shipped == _bundled(ROOT / data), f"{data}/ in the wheel differs from the checkout's"
    leaked = [n for n in names if "/_data/robots/_" in n or "__pycache__" in n or n.endswith(".pyc")]
    assert not leaked, f"scratch files shipped: {leaked}"


def test_installed_package_uses_its_own_data(installed):
    tmp, _, python, env, _ = installed
    script = ("import flexjoint_gen; from flexjoint_gen.resources import robots_dir, templates_dir; "
              "print(flexjoint_gen.__file__); print(robots_dir()); print(templates_dir())")
    out = _ok(_run([python, "-c", script], tmp / "work", env)).stdout.split()
    site = (tmp / "venv").resolve()
    for path in out:
        assert Path(path).resolve().is_relative_to(site), f"{path} is not inside the fresh venv {site}"
    assert out[1].endswith(os.path.join("_data", "robots")) and out[2].endswith(os.path.join("_data", "templates"))


def test_installed_command_generates_and_simulates(installed):
    tmp, _, python, env, note = installed
    work = tmp / "work"
    robots = Path(_ok(_run([python, "-c", "from flexjoint_gen.resources import robots_dir; print(robots_dir())"],
                           work, env)).stdout.strip())
    command = _command(python)
    version = _ok(_run([command, "--version"], work, env))
    assert version.stdout.strip() == f"flexjoint-gen {__version__}"

    start = time.perf_counter()
    _ok(_run([command, "generate", robots / "single_link.toml", "-o", "out", "--quiet"], work, env))
    assert {"__init__.py", "functions.py", "model.json", "MANIFEST.json"} <= {
        p.name for p in (work / "out" / "single_link").iterdir()}
    note(f"generate single_link from the installed command in {time.perf_counter() - start:.1f} s")

    start = time.perf_counter()
    # 3 = the simulation diverged: still a working install (gains are tuned elsewhere), and metrics are written
    _ok(_run([command, "simulate", robots / "single_link.toml", "--case", "regulation", "-o", "sim", "--quiet"],
             work, env), codes=(0, 3))
    metrics = json.loads((work / "sim" / "metrics.json").read_text())
    assert metrics["case"] == "regulation"
    note(f"simulate single_link regulation from the installed command in {time.perf_counter() - start:.1f} s")

    listing = _ok(_run([command, "list"], work, env)).stdout
    for robot in sorted(p.stem for p in robots.glob("*.toml")):
        assert robot in listing, f"`flexjoint-gen list` does not show the bundled {robot}:\n{listing}"
