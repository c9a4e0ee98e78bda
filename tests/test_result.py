"""`SimulationResult` names its arrays as the step Functions and the log layout name their outputs.

q_md^ (eq 34) is `qmd` everywhere: the step's output, the runtime's log, the result's array and the
CSV columns `qmd[j]`; checked here against the package's own eq 34 Function (`<robot>_motor_reference`).
"""

from __future__ import annotations

import csv

import numpy as np
from conftest import generated

from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.result import ARRAYS
from flexjoint_gen.runtime.step import LOG_FIELDS


def test_every_logged_step_output_is_a_result_array_of_the_same_name():
    assert set(LOG_FIELDS) <= set(ARRAYS), sorted(set(LOG_FIELDS) - set(ARRAYS))


def test_qmd_is_eq_34_of_the_logged_estimates_and_its_csv_columns(tmp_path):
    pkg = generated("single_link")
    qd = 0.4  # a constant reference: its four derivatives are 0
    res = simulate(pkg, qd, controller="adaptive", t_end=0.5, progress=False)
    motor_reference = pkg.functions()[f"{pkg.NAME}_motor_reference"]
    zero = np.zeros(1)
    for k in (0, res.nsamples // 2, res.nsamples - 1):
        expected = motor_reference(qd=res.qd[k], dqd=zero, ddqd=zero, d3qd=zero, d4qd=zero,
                                   P_hat=res.P_hat[k], Kl_hat=res.Kl_hat[k])["qmd"]
        np.testing.assert_allclose(res.qmd[k], np.array(expected).ravel(), rtol=1e-9, atol=1e-12,
                                   err_msg=f"sample {k}")
    np.testing.assert_array_equal(res.em, res.qmd - res.qm)
    res.to_csv(tmp_path / "log.csv")
    with open(tmp_path / "log.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    np.testing.assert_allclose([float(row["qmd[0]"]) for row in rows], res.qmd[:, 0], rtol=1e-15)
