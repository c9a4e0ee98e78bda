"""The paper's Lyapunov identities (eqs 49 and 54, ERRATA 4-5), checked on the generated code.

Stage 1 applied to the plant eqs 1-2:   V_a'  = -s^T k_d1 s - s_m^T k_d2 s_m - s^T F_l s      (eq 49)
Stage 2 on the reduced model eq 22:      Vbar_a' = -s^T k_D s - s^T (D_m e_m'' - lambda) - s^T F_l s   (eq 54)
V_a' is formed by the chain rule from eq 42 with q_md^'s dependence on P^ frozen, as the paper does.
These fail for any wrong sign, transpose or index in the laws.  Tolerance: 1e-8 relative to the
largest term of the sum.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import assert_close, generated, package_friction

N_STATES = 50
IDENTITY_RTOL = 1e-8


class Laws:
    """Numeric access to one generated package's Functions."""

    def __init__(self, name: str):
        self.pkg = generated(name)
        self.f = self.pkg.functions()
        self.name = name
        self.n = self.pkg.N_JOINTS
        self.r = len(self.pkg.BASE_PARAMETER_NAMES)
        q, dq = ca.SX.sym("q", self.n), ca.SX.sym("dq", self.n)
        d = self.f[f"{name}_inertia"](q=q, P=self.pkg.BASE_PARAMETER_VALUES)["D"]
        self.d_dot = ca.Function("d_dot", [q, dq], [ca.jtimes(d, q, dq)])

    def __call__(self, quantity, *args):
        """Call by input name (args in the contract's order, which test_generated.py asserts);
        numpy outputs in output order: column vectors as 1-D arrays, matrices as 2-D."""
        f = self.f[f"{self.name}_{quantity}"]
        assert len(args) == f.n_in(), f"{f.name()}: {len(args)} arguments for inputs {f.name_in()}"
        out = f(**dict(zip(f.name_in(), args)))
        arrays = [out[k].full() if k in ("D", "C", "Y") else out[k].full().ravel() for k in f.name_out()]
        return arrays if len(arrays) > 1 else arrays[0]


@pytest.fixture(scope="module", params=["single_link", "planar_2r", "panda"])
def laws(request):
    return Laws(request.param)


def random_case(laws: Laws, rng):
    n, r = laws.n, laws.r
    pkg = laws.pkg
    pos = lambda size, lo=0.2, hi=3.0: rng.uniform(lo, hi, size)  # noqa: E731
    return {
        "x": np.concatenate([rng.uniform(-2, 2, n), rng.normal(size=n), rng.uniform(-2, 2, n), rng.normal(size=n)]),
        "xi": rng.normal(size=n) * 0.3,
        "ref": [rng.normal(size=n) for _ in range(5)],
        "P": pkg.BASE_PARAMETER_VALUES, "K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING,
        "P_hat": pkg.BASE_PARAMETER_VALUES * pos(r, 0.3, 1.7) + rng.normal(size=r) * 0.05,
        "Kl_hat": pkg.STIFFNESS * pos(n, 0.5, 1.5), "Km_hat": pkg.STIFFNESS * pos(n, 0.5, 1.5),
        "kv1": pos(n), "kv2": pos(n), "kd1": pos(n), "kd2": pos(n), "kD": pos(n),
        "mu_min": -pos(n), "mu_max": pos(n), "Gamma": pos(r + 2 * n), "Lambda": pos(r),
    }


def test_stage1_lyapunov_identity_eq49(laws, seed):
    rng = np.random.default_rng(seed)
    n = laws.n
    for _ in range(N_STATES):
        c = random_case(laws, rng)
        ins = [c["x"], c["xi"], *c["ref"], c["P_hat"], c["Kl_hat"], c["Km_hat"], c["Dm"], c["Bm"],
               c["kv1"], c["kv2"], c["kd1"], c["kd2"]]
        tau, s, sm = laws("stage1_control", *ins)
        dpe = laws("stage1_adaptation", *ins, c["Gamma"])
        dx = laws("plant", c["x"], tau, c["P"], c["K"], c["Dm"], c["Bm"])
        q, dq, qm, dqm = np.split(c["x"], 4)
        ddq, ddqm = dx[n:2 * n], dx[3 * n:]
        qd, dqd, ddqd = c["ref"][:3]
        _, dqmd, ddqmd = laws("motor_reference", *c["ref"], c["P_hat"], c["Kl_hat"])
        ds = (ddqd - ddq) + c["kv1"] * (dqd - dq)
        dsm = (ddqmd - ddqm) + c["kv2"] * (dqmd - dqm)
        d = laws("inertia", q, laws.pkg.BASE_PARAMETER_VALUES)
        phi = np.concatenate([c["P"], c["K"], c["K"]]) - np.concatenate([c["P_hat"], c["Kl_hat"], c["Km_hat"]])
        terms = [s @ d @ ds, 0.5 * s @ laws.d_dot(q, dq).full() @ s, sm @ (c["Dm"] * dsm),
                 (s - sm) @ (c["K"] * c["xi"]), -dpe @ (phi / c["Gamma"])]
        expected = -s @ (c["kd1"] * s) - sm @ (c["kd2"] * sm) - s @ (laws.pkg.LINK_DAMPING * s)
        scale = max(abs(t) for t in terms + [expected])
        assert abs(sum(terms) - expected) <= IDENTITY_RTOL * scale, (
            f"eq 49 violated: V_a' = {sum(terms):.12g}, expected {expected:.12g} (seed={seed})")


def test_stage2_lyapunov_identity_eq54(laws, seed):
    rng = np.random.default_rng(seed)
    n = laws.n
    for _ in range(N_STATES):
        c = random_case(laws, rng)
        ins = [c["x"], *c["ref"], c["P_hat"], c["Kl_hat"], c["Dm"], c["Bm"], c["kv1"], c["kv2"], c["kD"],
               c["mu_min"], c["mu_max"]]
        tau, s, sm = laws("stage2_control", *ins)
        dp = laws("stage2_adaptation", *ins, c["Lambda"])
        q, dq, qm, dqm = np.split(c["x"], 4)
        ddqm = rng.normal(size=n)
        d = laws("inertia", q, laws.pkg.BASE_PARAMETER_VALUES)
        p = laws.pkg.BASE_PARAMETER_VALUES
        h = laws("coriolis", q, dq, p) @ dq + laws("gravity", q, p) + package_friction(laws.pkg, dq)
        ddq = np.linalg.solve(d, tau - h - c["Dm"] * ddqm - c["Bm"] * dqm)  # eq 22
        _, _, ddqmd = laws("motor_reference", *c["ref"], c["P_hat"], c["Kl_hat"])
        ds = (c["ref"][2] - ddq) + c["kv1"] * (c["ref"][1] - dq)
        psi = c["P"] - c["P_hat"]
        terms = [s @ d @ ds, 0.5 * s @ laws.d_dot(q, dq).full() @ s, -dp @ (psi / c["Lambda"])]
        lam = 0.5 * c["Dm"] * (np.sign(s) * (c["mu_min"] - c["mu_max"]) + c["mu_min"] + c["mu_max"])
        expected = (-s @ (c["kD"] * s) - s @ (c["Dm"] * (ddqmd - ddqm) - lam)
                    - s @ (laws.pkg.LINK_DAMPING * s))
        scale = max(abs(t) for t in terms + [expected])
        assert abs(sum(terms) - expected) <= IDENTITY_RTOL * scale, (
            f"eq 54 violated: Vbar_a' = {sum(terms):.12g}, expected {expected:.12g} (seed={seed})")


def test_known_control_is_stage_laws_with_true_parameters(laws, seed):
    """eq 19/30 = eq 36/40 with P^ = P, K^ = K, switched on ||s_m||^2 > eps."""
    rng = np.random.default_rng(seed)
    for _ in range(10):
        c = random_case(laws, rng)
        tau1, _, sm = laws("stage1_control", c["x"], c["xi"], *c["ref"], c["P"], c["K"], c["K"], c["Dm"],
                           c["Bm"], c["kv1"], c["kv2"], c["kd1"], c["kd2"])
        tau2, _, _ = laws("stage2_control", c["x"], *c["ref"], c["P"], c["K"], c["Dm"], c["Bm"], c["kv1"],
                          c["kv2"], c["kD"], c["mu_min"], c["mu_max"])
        norm2 = float(sm @ sm)
        for eps, expected in ((0.5 * norm2, tau1), (2.0 * norm2, tau2)):
            tau, _, _ = laws("known_control", c["x"], c["xi"], *c["ref"], c["P"], c["K"], c["Dm"], c["Bm"],
                             c["kv1"], c["kv2"], c["kd1"], c["kd2"], c["kD"], c["mu_min"], c["mu_max"], eps)
            assert_close(tau, expected, 1e-12, "known_control", seed)


def test_motor_reference_derivatives_match_finite_differences(laws, seed):
    """eq 34's q_md^' and q_md^'' against central differences along q_d(t) = a sin(w t + p), h = 1e-4."""
    rng = np.random.default_rng(seed)
    n = laws.n
    amp, w, ph = rng.uniform(0.2, 1.0, n), rng.uniform(0.5, 2.0, n), rng.uniform(0, 6, n)
    c = random_case(laws, rng)

    def reference(t):
        return [amp * w**k * np.sin(w * t + ph + k * np.pi / 2) for k in range(5)]

    def motor(t):
        return laws("motor_reference", *reference(t), c["P_hat"], c["Kl_hat"])

    h = 1e-4
    for t in rng.uniform(0, 10, 10):
        qmd, dqmd, ddqmd = motor(t)
        plus, minus = motor(t + h), motor(t - h)
        assert_close(dqmd, (plus[0] - minus[0]) / (2 * h), 1e-6, "q_md^' vs finite difference", seed)
        assert_close(ddqmd, (plus[1] - minus[1]) / (2 * h), 1e-6, "q_md^'' vs finite difference", seed)
        y = laws("regressor", reference(t)[0], reference(t)[1], reference(t)[1], reference(t)[2])
        assert_close(qmd, y @ c["P_hat"] / c["Kl_hat"] + reference(t)[0], 1e-12, "eq 34", seed)
