"""The textbook PUMA 560 (robots/puma560_textbook.toml) against Peter Corke's Robotics Toolbox.

The numbers are roboticstoolbox-python 1.5.0's `rtb.models.DH.Puma560()`, rigid body
only (`nofriction(coulomb=True, viscous=True)` and every Jm = 0), at its states qz and qn with
qd = [0.1 .. 0.6] and qdd = [0.5 .. 1.0]: rne (tau), inertia (M), gravload (g) and
coriolis(q, qd) @ qd.  tests/support/puma_oracle.py printed them; it needs roboticstoolbox-python
(not a dependency of flexjoint_gen), so they are embedded here.  Entries below 1e-18 are the
toolbox's round-off, written as 0.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROBOTS, assert_close, generated

from flexjoint_gen.description import load_robot

QD = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
QDD = np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1])
STATES = {"qz": np.zeros(6),
          "qn": np.array([0.0, 0.785398163397448, -3.14159265358979, 0.0, 0.785398163397448, 0.0])}
TOOLBOX = {
    "qz": {
        "tau": [1.325424905035, 38.86601498813, 0.67743184993, 0.002172, 0.00289071904, 9.2e-05],
        "g": [0.0, 37.48366665, 0.24892875, 0.0, 0.0, 0.0],
        "Cqd": [-0.0692476795275, -0.07801620297, 0.01937546253, 0.0, 7.737984e-05, 0.0],
        "M": [
            [3.177096135625, -0.1626648105, -0.1389138105, 0.00164, -0.000432144, 4e-05],
            [-0.1626648105, 2.1318072505, 0.3727363235, 0.0, 0.001885744, 0.0],
            [-0.1389138105, 0.3727363235, 0.3617793985, 0.0, 0.001885744, 0.0],
            [0.00164, 0.0, 0.0, 0.00164, 0.0, 4e-05],
            [-0.000432144, 0.001885744, 0.001885744, 0.0, 0.00064216, 0.0],
            [4e-05, 0.0, 0.0, 4e-05, 0.0, 4e-05],
        ],
    },
    "qn": {
        "tau": [1.216527585913, 33.02586158309, 6.530111340115, 0.0002199199941045, 0.03145333653383,
                6.662741699797e-05],
        "g": [-1.615329767262e-15, 31.63988037836, 6.035138023011, 8.347612576539e-18, 0.0282528, 0.0],
        "Cqd": [-0.04694437700101, 0.08705854733855, -0.01987782580262, 5.724963687237e-05, 0.0001707682211331, 4e-06],
        "M": [
            [2.875345443511, -0.4043612460415, 0.1006136477798, -0.002516955828031, 0.0, 0.0],
            [-0.4043612460415, 2.088927088636, 0.3508906649564, 0.0, 0.002359513067895, 0.0],
            [0.1006136477798, 0.3508906649564, 0.360968243277, 0.0, 0.00148016638852, 0.0],
            [-0.002516955828031, 0.0, 0.0, 0.00174108, 0.0, 2.828427124746e-05],
            [0.0, 0.002359513067895, 0.00148016638852, 0.0, 0.00064216, 0.0],
            [0.0, 0.0, 0.0, 2.828427124746e-05, 0.0, 4e-05],
        ],
    },
}
RTOL = 1e-10


def test_textbook_puma_loads_with_two_warnings():
    robot = load_robot(ROBOTS / "puma560_textbook.toml")
    assert robot.joints[0].body.mass == 0.0
    assert [w.split(": ")[1] for w in robot.warnings] == ["links[0] (joint1)", "links[2] (joint3)"]
    assert "massless body with rotational inertia" in robot.warnings[0]
    assert "triangle inequality" in robot.warnings[1]


@pytest.mark.parametrize("state", ["qz", "qn"])
def test_textbook_puma_matches_the_toolbox(state):
    pkg = generated("puma560_textbook")
    f = pkg.functions()
    q, ref, p = STATES[state], TOOLBOX[state], pkg.BASE_PARAMETER_VALUES
    assert_close(np.array(f["puma560_textbook_inertia"](q=q, P=p)["D"]), ref["M"], RTOL, f"M at {state}")
    assert_close(np.array(f["puma560_textbook_gravity"](q=q, P=p)["G"]).ravel(), ref["g"], RTOL, f"g at {state}")
    cqd = np.array(f["puma560_textbook_coriolis"](q=q, dq=QD, P=p)["C"]) @ QD
    assert_close(cqd, ref["Cqd"], RTOL, f"C qd at {state}")
    assert np.all(pkg.LINK_DAMPING == 0)
    tau = np.array(f["puma560_textbook_regressor"](q=q, dq=QD, dq_ref=QD, ddq_ref=QDD)["Y"]) @ p
    assert_close(tau, ref["tau"], RTOL, f"rne tau at {state}")
