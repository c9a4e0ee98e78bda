"""The plant's integrators (runtime/step.py): Tsitouras' fifth-order pair and classical RK4.

Checked against scipy's DOP853 (rtol 1e-12, atol 1e-14) over one held-torque sample from seeded
random states (planar 2R, Ts = 0.01 s): the error of m substeps falls as h^p (p = 5 and 4: halving h divides it
by at least 2^p / 1.5); and at the count the runtime chooses (substeps.py) every sample of a Panda run at
1 kHz is within LOCAL_TOL of DOP853 started from the logged state.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import generated
from scipy.integrate import solve_ivp
from support.ivp import plant_rhs

from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import case_reference
from flexjoint_gen.runtime.step import ORDER, runge_kutta

SEED = 20261219
LOCAL_TOL = 1e-8  # rad per sample (the runtime bounds the whole run by ERROR_TOL = 1e-7)
SUBSTEPS = {"tsit5": (2, 4), "rk4": (4, 8)}  # in the asymptotic range, above DOP853's own error


def _case(pkg, rng):
    """A state near the home pose with spring deflection and velocities, a held torque, the true plant."""
    n = pkg.N_JOINTS
    home = np.asarray(pkg.MODEL.get("home", np.zeros(n)), dtype=float)
    q = home + 0.2 * rng.normal(size=n)
    x = np.concatenate([q, 0.5 * rng.normal(size=n), q + 0.005 * rng.normal(size=n), 0.5 * rng.normal(size=n)])
    tau = 5.0 * rng.normal(size=n)
    truth = {"P": pkg.BASE_PARAMETER_VALUES, "K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    return x, tau, truth


def _dop853(plant, x, tau, truth, ts):
    return solve_ivp(plant_rhs(plant, tau, truth), (0.0, ts), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]


@pytest.mark.parametrize("integrator", ["tsit5", "rk4"])
def test_error_falls_with_the_order_of_the_method(integrator):
    pkg = generated("planar_2r")
    plant, n, ts = pkg.functions()["planar_2r_plant"], pkg.N_JOINTS, 0.01
    rng = np.random.default_rng(SEED)
    for trial in range(3):
        x, tau, truth = _case(pkg, rng)
        exact = _dop853(plant, x, tau, truth, ts)
        errors = [float(np.max(np.abs(np.array(runge_kutta(plant, x, tau, truth, ts / m, m, integrator)).ravel()
                                      - exact)[:n])) for m in SUBSTEPS[integrator]]
        assert errors[0] / errors[1] >= 2 ** ORDER[integrator] / 1.5, \
            f"{integrator}: errors {errors} for {SUBSTEPS[integrator]} substeps (trial {trial}, seed={SEED})"


@pytest.mark.parametrize("controller", ["pd_gravity", "adaptive"])
def test_panda_samples_at_the_chosen_substeps_match_dop853(controller):
    """Each sample of a Panda run (sines, 1 kHz, 0.2 s) re-integrated from its logged state under its held torque."""
    pkg = generated("panda")
    plant, n = pkg.functions()["panda_plant"], pkg.N_JOINTS
    truth = {"P": pkg.BASE_PARAMETER_VALUES, "K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    res = simulate(pkg, case_reference(pkg, "sines", 0.2), controller=controller, t_end=0.2, progress=False)
    logged = np.column_stack([res.q, res.dq, res.qm, res.dqm])
    worst = max(float(np.max(np.abs(_dop853(plant, logged[k], res.tau[k], truth, res.Ts) - logged[k + 1])[:n]))
                for k in range(res.nsamples - 1))
    assert worst <= LOCAL_TOL, f"{controller}: a sample differs from DOP853 by {worst:.2e} rad"


def _amplification(integrator: str, h_omega: float) -> float:
    """Spectral radius of one runge_kutta step on the undamped oscillator q'' = -omega^2 q (h = 1, omega = h_omega):
    the method's |R(i h omega)|, computed through the runtime's own tableau and combination Functions."""
    import casadi as ca

    x, tau, p, k, dm, bm = (ca.SX.sym(name, size) for name, size in
                            (("x", 2), ("tau", 1), ("P", 1), ("K", 1), ("Dm", 1), ("Bm", 1)))
    plant = ca.Function("oscillator", [x, tau, p, k, dm, bm], [ca.vertcat(x[1], -h_omega**2 * x[0])],
                        ["x", "tau", "P", "K", "Dm", "Bm"], ["dx"])
    truth = {"P": 0.0, "K": 0.0, "Dm": 0.0, "Bm": 0.0}
    z = ca.SX.sym("z", 2)
    step = ca.Function("step", [z], [ca.jacobian(runge_kutta(plant, z, 0.0, truth, 1.0, 1, integrator), z)])
    return float(np.max(np.abs(np.linalg.eigvals(np.array(step(np.zeros(2)))))))


@pytest.mark.parametrize("integrator, beyond", [("tsit5", 0.6), ("rk4", 2.9)])
def test_stability_floor_does_not_amplify_an_undamped_oscillation(integrator, beyond):
    """substeps.STABLE: h omega up to it never amplifies (|R(i y)| <= 1, 40 points), and just past the
    method's stretch of the imaginary axis (0.478 for Tsit5, 2 sqrt 2 for RK4) it does, so the bound is tight."""
    from flexjoint_gen.runtime.substeps import STABLE

    radii = [_amplification(integrator, y) for y in np.linspace(0.01, STABLE[integrator], 40)]
    assert max(radii) <= 1.0 + 1e-13, f"{integrator}: |R| - 1 = {max(radii) - 1:.2e} within h omega <= STABLE"
    assert _amplification(integrator, beyond) > 1.0 + 1e-9, f"{integrator}: h omega = {beyond} should amplify"
