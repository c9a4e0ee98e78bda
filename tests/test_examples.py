"""The user-facing example scripts run (short horizons)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT

pytestmark = pytest.mark.slow  # make test-fast skips this module (docs/architecture.md)


def _run(*args):
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_embed_controller_example_runs_without_flexjoint_gen():
    code = ("import sys, runpy; sys.modules['flexjoint_gen'] = None; sys.modules['sympy'] = None; "
            "sys.argv = ['embed_controller.py', 'generated/single_link', '--t-end', '5']; "
            "runpy.run_path('examples/embed_controller.py', run_name='__main__')")
    proc = _run("-c", code)
    assert proc.returncode == 0, proc.stderr
    assert "final link error" in proc.stdout


def test_simulate_and_plot_example(tmp_path):
    proc = _run("examples/simulate_and_plot.py", "generated/planar_2r", "--out", str(tmp_path), "--t-end", "2")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "fig2_1.png").exists() and (tmp_path / "log.csv").exists()


def test_mujoco_payload_example():
    proc = _run("examples/mujoco_payload.py", "generated/planar_2r", "--t-end", "1")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.startswith("payload ")]
    assert len(lines) == 2 and "payload 0.5 kg" in lines[1], proc.stdout
