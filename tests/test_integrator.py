"""The plant's integrators (runtime/step.py): ld7 (seven stages, fifth order, e^z's stability polynomial to
z^7), Tsitouras' fifth-order pair and classical RK4.

Each tableau satisfies the order conditions of its order (b . Phi(t) = 1 / gamma(t) over the rooted trees t,
Hairer, Norsett & Wanner, Solving ODEs I, Thm. II.2.13) and no more (a tree of the next order fails);
ld7's stability polynomial is e^z's to z^7; on a nonlinear system with a closed-form solution the error
falls as h^5.  Checked against scipy's DOP853 (rtol 1e-12, atol 1e-14) over one held-torque sample from seeded
random states (planar 2R, Ts = 0.01 s): the error of m substeps falls as h^p (p = 5 and 4: halving h divides it
by at least 2^p / 1.5); and at the count the runtime chooses (substeps.py) every sample of a Panda run at
1 kHz is within LOCAL_TOL of DOP853 started from the logged state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import generated
from scipy.integrate import solve_ivp
from support.ivp import plant_rhs

from flexjoint_gen.runtime import simulate
from flexjoint_gen.runtime.cases import case_reference
from flexjoint_gen.runtime.step import ORDER, butcher_arrays, runge_kutta

SEED = 20261219
LOCAL_TOL = 1e-8  # rad per sample (the runtime bounds the whole run by ERROR_TOL = 1e-7)
SUBSTEPS = {"ld7": (2, 4), "tsit5": (2, 4), "rk4": (4, 8)}  # in the asymptotic range, above DOP853's own error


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


@pytest.mark.parametrize("integrator", ["ld7", "tsit5", "rk4"])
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


@pytest.mark.parametrize("integrator, beyond", [("ld7", 1.8), ("tsit5", 0.6), ("rk4", 2.9)])
def test_stability_floor_does_not_amplify_an_undamped_oscillation(integrator, beyond):
    """substeps.STABLE: h omega up to it never amplifies (|R(i y)| <= 1, 40 points), and just past the
    method's stretch of the imaginary axis (1.764 for ld7, 0.478 for Tsit5, 2 sqrt 2 for RK4) it does, so the
    bound is tight."""
    from flexjoint_gen.runtime.substeps import STABLE

    radii = [_amplification(integrator, y) for y in np.linspace(0.01, STABLE[integrator], 40)]
    assert max(radii) <= 1.0 + 1e-13, f"{integrator}: |R| - 1 = {max(radii) - 1:.2e} within h omega <= STABLE"
    assert _amplification(integrator, beyond) > 1.0 + 1e-9, f"{integrator}: h omega = {beyond} should amplify"


def _trees(order: int) -> list[tuple]:
    """The rooted trees with `order` nodes, each a sorted tuple of its root's subtrees."""
    if order == 1:
        return [()]
    found = set()

    def forests(nodes: int, largest: int):
        if nodes == 0:
            yield ()
        for size in range(min(nodes, largest), 0, -1):
            for tree in _trees(size):
                for rest in forests(nodes - size, size):
                    yield (tree, *rest)

    for children in forests(order - 1, order - 1):
        found.add(tuple(sorted(children)))
    return sorted(found)


def _gamma(tree: tuple) -> int:
    """The density gamma(t): the tree's order times its subtrees' densities."""
    return (1 + sum(_size(c) for c in tree)) * int(np.prod([_gamma(c) for c in tree]))


def _size(tree: tuple) -> int:
    return 1 + sum(_size(c) for c in tree)


def _order_residual(a: np.ndarray, b: np.ndarray, order: int) -> float:
    """max |b . Phi(t) - 1 / gamma(t)| over the trees of `order` (Phi(t) = prod over subtrees of A Phi)."""
    def phi(tree):
        return np.prod([a @ phi(c) for c in tree], axis=0) if tree else np.ones(len(b))
    return max(abs(float(b @ phi(t)) - 1.0 / _gamma(t)) for t in _trees(order))


def test_rooted_trees_are_counted_right():
    assert [len(_trees(k)) for k in range(1, 7)] == [1, 1, 2, 4, 9, 20]  # OEIS A000081


@pytest.mark.parametrize("integrator", ["ld7", "tsit5", "rk4"])
def test_tableau_satisfies_the_order_conditions_of_its_order_only(integrator):
    """To 1e-13 (Tsit5's coefficients reach 13 and are given to 16 digits); the next order fails by > 1e-6."""
    a, b = butcher_arrays(integrator)
    p = ORDER[integrator]
    for k in range(1, p + 1):
        assert _order_residual(a, b, k) < 1e-13, f"{integrator}: order {k} residual {_order_residual(a, b, k):.1e}"
    assert _order_residual(a, b, p + 1) > 1e-6, f"{integrator} is of order {p + 1}, not {p}"


def test_ld7_stability_polynomial_is_the_taylor_polynomial_to_z7():
    """R(z) = 1 + sum_k b A^(k-1) 1 z^k (seven stages: degree 7); its coefficients are 1 / k! up to k = 7."""
    a, b = butcher_arrays("ld7")
    coefficients = [float(b @ np.linalg.matrix_power(a, k - 1) @ np.ones(len(b))) for k in range(1, 8)]
    assert np.allclose([c * math.factorial(k) for k, c in enumerate(coefficients, 1)], 1.0, rtol=0, atol=1e-13), \
        coefficients


def _riccati_plant():
    """y' = y^2, z' = -y z + sin(w), w' = 1 (x = [y, z, w]), as a plant Function: with y(0) = y0, z(0) = 0,
    w(0) = 0, y = y0 / (1 - y0 t), z = (1 - y0 t) int_0^t sin(s) / (1 - y0 s) ds (checked by quadrature)."""
    import casadi as ca

    x, tau, p, k, dm, bm = (ca.SX.sym(name, size) for name, size in
                            (("x", 3), ("tau", 1), ("P", 1), ("K", 1), ("Dm", 1), ("Bm", 1)))
    return ca.Function("riccati", [x, tau, p, k, dm, bm],
                       [ca.vertcat(x[0] ** 2, -x[0] * x[1] + ca.sin(x[2]), 1)],
                       ["x", "tau", "P", "K", "Dm", "Bm"], ["dx"])


@pytest.mark.parametrize("integrator", ["ld7", "tsit5"])
def test_fifth_order_convergence_on_a_nonlinear_system_with_a_closed_form(integrator):
    """Halving h divides the error by more than 2^4.6 (ld7's small order-6 error coefficients: about 2^6 at
    these steps; the order-condition test above shows it is not of order 6)."""
    from scipy.integrate import quad

    y0, t = 0.8, 1.0
    exact_y = y0 / (1 - y0 * t)
    exact_z = (1 - y0 * t) * quad(lambda s: np.sin(s) / (1 - y0 * s), 0.0, t, epsabs=1e-14, epsrel=1e-13)[0]
    plant, truth = _riccati_plant(), {"P": 0.0, "K": 0.0, "Dm": 0.0, "Bm": 0.0}
    errors = []
    for m in (16, 32, 64):
        x = np.array(runge_kutta(plant, np.array([y0, 0.0, 0.0]), 0.0, truth, t / m, m, integrator)).ravel()
        errors.append(max(abs(x[0] - exact_y), abs(x[1] - exact_z)))
    rates = [np.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(r > 4.6 for r in rates), f"{integrator}: errors {errors}, observed orders {rates}"
