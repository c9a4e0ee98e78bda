"""excite's analytic gradient: the chain rule of `Cost` against central differences of the same cost."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROBOTS

from flexjoint_gen.description import load_robot
from flexjoint_gen.identification import excite
from flexjoint_gen.identification.observation import Observation, derive_model


@pytest.fixture(scope="module")
def cost():
    observation = Observation(derive_model(load_robot(ROBOTS / "planar_2r.toml")))
    return excite.Cost(observation, excite.Excitation(duration=8.0, harmonics=3))


def smooth_value(cost, x):
    """log cond(W) at x / soft peak(x): what `Cost.__call__` differentiates."""
    c = x.reshape(cost.shape)
    peak, _ = cost._peak(c)
    return float(np.log(excite.condition_number(cost.observation, *cost.motion(c / peak))))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_matches_central_differences(cost, seed):
    x = np.random.default_rng(seed).normal(size=cost.shape).ravel()
    value, gradient = cost(x)
    assert value == pytest.approx(smooth_value(cost, x), rel=1e-12), f"seed {seed}"
    h = 1e-4  # smaller steps drown in the rounding of log cond (1e-6: 5e-4 relative on seed 0)
    numeric = np.array([(smooth_value(cost, x + h * e) - smooth_value(cost, x - h * e)) / (2 * h)
                        for e in np.eye(x.size)])
    error = np.max(np.abs(gradient - numeric)) / np.max(np.abs(numeric))
    assert error < 1e-4, f"seed {seed}: relative gradient error {error:.2e}"
    # the cost is invariant to scaling the coefficients (they are scaled to the limits): x is a null direction
    assert abs(gradient @ x) < 1e-8 * np.linalg.norm(gradient) * np.linalg.norm(x), f"seed {seed}"


def test_soft_peak_bounds_the_tightest_limit(cost):
    x = np.random.default_rng(5).normal(size=cost.shape)
    exact = 1.0 / excite.feasible_scale(*cost.motion(x), cost.middle, cost.half, cost.settings)
    soft, _ = cost._peak(x)
    assert exact <= soft <= 1.1 * exact, (exact, soft)


@pytest.mark.parametrize("options, message", [
    (["--duration", "inf"], "excite: duration: must be a finite number > 0, got inf"),
    (["--max-velocity", "nan"], "excite: max_velocity: must be a finite number > 0, got nan"),
    (["--iterations", "-3"], "excite: iterations: must be >= 0, got -3"),
    (["--seed", "-1"], "excite: seed: must be >= 0, got -1"),
    (["--rate", "1e-9"], "excite: --rate: must be a finite number of Hz giving at least two samples"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, capfd, options, message):
    """Before the fix: inf and a negative seed ended in a traceback, a negative count or a 1-row CSV passed."""
    from flexjoint_gen.cli import main

    out = tmp_path / "traj.csv"
    assert main(["excite", str(ROBOTS / "planar_2r.toml"), "-o", str(out), "--quiet", *options]) == 2
    err = capfd.readouterr().err
    assert message in err and "Traceback" not in err, err
    assert not out.exists()
