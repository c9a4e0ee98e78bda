"""The C export's controller struct: the closed loop entirely in C (examples/closed_loop.c) matches simulate().

Built with the system C compiler (slow tier). The example program integrates the generated
C plant with RK4 and calls `<robot>_controller_step` once per sample; its torques must equal
simulate()'s (same substeps) to 1e-9 relative at every sample.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from conftest import ROBOTS, ROOT, TORQUE_LIMIT, assert_close, limited_single_link

from flexjoint_gen.codegen.writer import write_package
from flexjoint_gen.pipeline import generate
from flexjoint_gen.runtime import load_package, simulate

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")]
SAMPLES, SUBSTEPS, TARGET = 600, 10, 0.8


@pytest.mark.parametrize("name", ["single_link", "planar_2r"])
def test_closed_loop_in_c_matches_simulate(name, tmp_path):
    closed_loop_in_c(ROBOTS / f"{name}.toml", name, TARGET, tmp_path,
                     ("adaptive", "known", "pd_gravity", "singular_perturbation", "backstepping"))


def test_c_controller_clips_to_the_torque_limit(tmp_path):
    """single_link with torque_limit = 5 N m held at 1 rad (h sin 1 = 5.15 N m): the C struct saturates
    exactly as simulate() does (no limit: HUGE_VAL in theta, the test above)."""
    description = limited_single_link(tmp_path)
    tau_c = closed_loop_in_c(description, "single_link", 1.0, tmp_path / "out")
    assert np.max(np.abs(tau_c)) == TORQUE_LIMIT


def closed_loop_in_c(description, name: str, target_angle: float, tmp_path,
                     controllers: tuple[str, ...] = ("adaptive",)) -> np.ndarray:
    """examples/closed_loop.c built against the description's C export, checked against simulate(); its taus."""
    package = generate(description, c_export=True)
    target = write_package(package.files, tmp_path / name, package.robot.source)
    c_dir = target / "c"
    for header in (f"{name}_controller.h", f"{name}_controller.c"):
        assert (c_dir / header).is_file(), header
    subprocess.run(["make", "-j2", "-s"], cwd=c_dir, check=True, capture_output=True)
    subprocess.run(["cc", "-O1", "-Wall", "-Werror", f"-DROBOT={name}", f"-DROBOT_UP={name.upper()}", "-I.",
                    str(ROOT / "examples" / "closed_loop.c"), "-L.", f"-l{name}", "-Wl,-rpath,.", "-lm",
                    "-o", "closed_loop"], cwd=c_dir, check=True, capture_output=True, text=True)
    pkg = load_package(target)
    for controller in controllers:
        kind = pkg.MODEL["controller"]["step"]["controllers"].index(controller)
        out = subprocess.run(["./closed_loop", str(SAMPLES), str(SUBSTEPS), str(target_angle), str(kind)],
                             cwd=c_dir, check=True, capture_output=True, text=True).stdout
        tau_c = np.array([[float(v) for v in line.split()[1:]] for line in out.splitlines()])
        res = simulate(pkg, np.full(pkg.N_JOINTS, target_angle), controller, t_end=SAMPLES * package.controller.Ts,
                       substeps=SUBSTEPS, integrator="rk4", progress=False)
        assert tau_c.shape == res.tau.shape
        for k in range(SAMPLES):
            assert_close(tau_c[k], res.tau[k], 1e-9, f"{name} {controller}: C closed loop vs simulate, tau at {k}")
    return tau_c


def test_two_controllers_side_by_side(tmp_path):
    """No global state: two structs, one stepped, leave each other alone (checked through the library)."""
    import ctypes

    package = generate(ROBOTS / "single_link.toml", c_export=True)
    c_dir = write_package(package.files, tmp_path / "single_link", package.robot.source) / "c"
    subprocess.run(["make", "-j2", "-s"], cwd=c_dir, check=True, capture_output=True)
    lib = ctypes.CDLL(str(c_dir / "libsingle_link.so"))
    size = 4096  # larger than the struct for one joint
    a, b = ctypes.create_string_buffer(size), ctypes.create_string_buffer(size)
    lib.single_link_controller_init(a)
    lib.single_link_controller_init(b)
    before = b.raw
    y, ref, tau = (ctypes.c_double * 4)(0.1, 0.0, 0.0, 0.0), (ctypes.c_double * 5)(1.0), (ctypes.c_double * 1)()
    assert lib.single_link_controller_step(a, y, ref, tau) == 0 and tau[0] != 0.0
    assert b.raw == before and a.raw != before
