"""Shared test helpers: seeded random states, one tolerance helper, generated packages (each derived once)."""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

import flexjoint_gen.pipeline as pipeline
from flexjoint_gen.controllers import registry_digest
from flexjoint_gen.description import description_digest
from flexjoint_gen.runtime.package import load_package

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
GENERATED = ROOT / "generated"
BUNDLED = ("single_link", "planar_2r", "puma560", "panda", "puma560_textbook", "scara_rrpr", "gantry_pppr")


_OWN_CACHE: list[str] = []  # the cache folder this process made (pytest-xdist's workers inherit the main one's)


def pytest_configure(config):
    """One temporary package and compiled-chunk cache for the whole session (subprocesses and pytest-xdist's
    workers inherit it), so a run never depends on, or fills, the user's real cache."""
    if "FLEXJOINT_GEN_TEST_CACHE" not in os.environ:
        os.environ["FLEXJOINT_GEN_TEST_CACHE"] = tempfile.mkdtemp(prefix="flexjoint_gen_test_cache_")
        _OWN_CACHE.append(os.environ["FLEXJOINT_GEN_TEST_CACHE"])
    os.environ["FLEXJOINT_GEN_CACHE"] = os.environ["FLEXJOINT_GEN_TEST_CACHE"]


_GENERATE = pipeline.generate
_GENERATED: dict[tuple, pipeline.GeneratedPackage] = {}


def _generate_once(path, report=None, c_export=False, strict=False):
    """`pipeline.generate`, derived once per session for each description content, path, options and set of
    registered controllers (many test modules generate the same bundled robots).  A call that asks for the
    stage reports runs the stages; each caller gets its own dict of files."""
    if report is not None:
        return _GENERATE(path, report, c_export, strict)
    key = (str(path), description_digest(path), registry_digest(), c_export, strict)
    if key not in _GENERATED:
        _GENERATED[key] = _GENERATE(path, None, c_export, strict)
    package = _GENERATED[key]
    return dataclasses.replace(package, files=dict(package.files), timings=dict(package.timings))


pipeline.generate = _generate_once  # before the test modules import it


def pytest_unconfigure(config):
    """The maker removes the cache, after its workers have stopped (a worker that ends first leaves it)."""
    for folder in _OWN_CACHE:
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop("FLEXJOINT_GEN_TEST_CACHE", None)


def assert_close(actual, expected, rtol: float, what: str, seed: int | None = None, atol_scale: float = 1.0):
    """|actual - expected| <= rtol * max(1, |expected|_inf) elementwise, with a readable message."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    scale = atol_scale * max(1.0, float(np.max(np.abs(expected))) if expected.size else 1.0)
    err = float(np.max(np.abs(actual - expected))) if expected.size else 0.0
    assert err <= rtol * scale, (f"{what}: max error {err:.3e} > {rtol:.1e} * {scale:.3e}"
                                 + (f" (seed={seed}; replay with numpy.random.default_rng({seed}))"
                                    if seed is not None else ""))


def link_friction(robot, v):
    """The description's link friction at velocity v, written out here as the oracle's side of it:
    viscous F_l v plus Coulomb F_c tanh(v / v_s) (zero where the description gives none)."""
    fl = robot.flexibility("link_damping")
    fc = np.array([j.coulomb_friction or 0.0 for j in robot.joints])
    vs = np.array([j.friction_velocity_scale for j in robot.joints])
    return fl * v + fc * np.tanh(v / vs)


def package_friction(pkg, v):
    """The same for a generated package, read off its model.json (eq 1's friction in the true plant)."""
    fc = np.array(pkg.MODEL["coulomb_friction"] or [0.0] * pkg.N_JOINTS, dtype=float)
    vs = np.array(pkg.MODEL["friction_velocity_scale"], dtype=float)
    return np.asarray(pkg.LINK_DAMPING) * v + fc * np.tanh(v / vs)


@pytest.fixture(params=[0, 1, 2], ids=lambda s: f"seed{s}")
def seed(request) -> int:
    return request.param


def generated(name: str):
    return load_package(GENERATED / name)


TORQUE_LIMIT = 5.0  # N m: below the 5.15 N m that holds the paper's link at 1 rad


def limited_single_link(folder: Path, limit: float = TORQUE_LIMIT) -> Path:
    """robots/single_link.toml with a torque limit on its joint, written into `folder`."""
    text = (ROBOTS / "single_link.toml").read_text()
    marker = "motor_damping = 0.05"
    assert marker in text
    path = folder / "single_link.toml"
    path.write_text(text.replace(marker, f"torque_limit = {limit}\n{marker}", 1))
    return path
