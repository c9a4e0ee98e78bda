"""`flexjoint-gen excite` and `flexjoint-gen identify`: files, limits, exit statuses, quiet mode, missing SciPy."""

from __future__ import annotations

import builtins
import csv
import json

import numpy as np
import pytest
from conftest import ROBOTS
from support.identification import write_messy_log

from flexjoint_gen.cli import main
from flexjoint_gen.errors import FlexjointError
from flexjoint_gen.identification import excite
from flexjoint_gen.identification.signals import MISSING_SCIPY, scipy_signal

PLANAR = str(ROBOTS / "planar_2r.toml")
SETTINGS = excite.Excitation(duration=20.0, iterations=15, max_velocity=2.0, max_acceleration=6.0, seed=0)


@pytest.fixture(scope="module")
def messy(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "fit.csv"
    write_messy_log(path, "planar_2r", SETTINGS, seed=11)
    return path


def test_excite_writes_a_feasible_reference(tmp_path, capfd):
    out = tmp_path / "traj.csv"
    assert main(["excite", PLANAR, "-o", str(out), "--duration", "8", "--iterations", "5", "--max-velocity", "0.8",
                 "--max-acceleration", "2.5", "--rate", "200", "--quiet"]) == 0
    assert capfd.readouterr() == ("", "")
    with out.open() as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["t", "q_joint1", "q_joint2", "dq_joint1", "dq_joint2", "ddq_joint1", "ddq_joint2"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (1601, 7) and data[-1, 0] == pytest.approx(8.0)
    q, dq, ddq = data[:, 1:3], data[:, 3:5], data[:, 5:7]
    assert np.abs(dq).max() <= 0.8 + 1e-9 and np.abs(ddq).max() <= 2.5 + 1e-9
    assert np.abs(q).max() <= 0.9 * np.pi / 2 + 1e-9  # no limits in the description: +-pi/2, 90 % used
    assert np.allclose(data[[0, -1], 1:5], 0.0, atol=1e-9)  # starts and ends at rest, in the middle
    # q' and q'' are the derivatives of q (central differences, 5 ms steps)
    assert np.allclose(np.gradient(q, 0.005, axis=0)[1:-1], dq[1:-1], atol=2e-3)
    assert np.allclose(np.gradient(dq, 0.005, axis=0)[1:-1], ddq[1:-1], atol=0.05)  # continuous q'' (ramps)


def test_identify_writes_every_output(messy, tmp_path, capfd):
    out = tmp_path / "identified"
    assert main(["identify", PLANAR, "--log", str(messy), "--validate", str(messy), "-o", str(out)]) == 0
    err = capfd.readouterr().err
    for stage in ("log", "signals", "regressor", "least_squares", "consistent", "motor_side"):
        assert f"  {stage}" in err, err
    assert "condition number" in err and "validation log RMS" in err
    data = json.loads((out / "identified.json").read_text())
    assert data["consistent"] is True and data["fit"] == "consistent"
    assert data["estimates"]["P_names"] == ["ZZ1R", "MX1R", "MY1", "FV1", "ZZ2", "MX2", "MY2", "FV2"]
    assert abs(data["estimates"]["P"][1] / 1.25 - 1) < 0.02  # MX1R, well excited
    assert abs(data["motor"]["stiffness"][0] / 100 - 1) < 0.01
    assert [b["joint"] for b in data["bodies"]] == ["joint1", "joint2"]
    validation = json.loads((out / "validation.json").read_text())
    assert set(validation) == {"fit", "validation"} and validation["fit"]["consistent"]["rms"] < 0.15
    assert '[joints."joint1"]' in (out / "identified.toml").read_text()
    assert (out / "torques.png").read_bytes()[:4] == b"\x89PNG"


def test_identify_quiet(messy, tmp_path, capfd):
    assert main(["identify", PLANAR, "--log", str(messy), "-o", str(tmp_path / "q"), "--quiet",
                 "--least-squares-only"]) == 0
    assert capfd.readouterr() == ("", "")
    assert json.loads((tmp_path / "q" / "identified.json").read_text())["fit"] == "least_squares"


def test_identify_refuses_a_bad_log_with_exit_2(tmp_path, capfd):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q_1,tau_1,tau_2\n0,0,0,0\n0.001,nan,0,0\n", encoding="utf-8")
    assert main(["identify", PLANAR, "--log", str(bad), "-o", str(tmp_path / "out")]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert "error: bad.csv: q_joint2: missing" in err[-2] or any("q_joint2: missing" in line for line in err)
    assert any("q_1: line 3: not finite" in line for line in err), err
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "out").exists()


def test_missing_scipy_says_how_to_install(monkeypatch):
    real = builtins.__import__

    def no_scipy(name, *args, **kwargs):
        if name == "scipy" or name.startswith("scipy."):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_scipy)
    with pytest.raises(FlexjointError, match=r"pip install 'flexjoint_gen\[identify\]'") as info:
        scipy_signal()
    assert str(info.value) == MISSING_SCIPY
