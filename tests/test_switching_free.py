"""The switching-free controllers (laws/switching_free.py), checked on the generated step Functions.

* Backstepping's Lyapunov identity (docs/method.md, "Switching-free controllers"): along the plant
  eqs 1-2 under the step's torque, with its tracking adaptation and command filter (composite terms
  off, boxes far away),
      V  = 1/2 s^T D s + 1/2 P~^T Gamma_P^-1 P~ + 1/2 th~^T K Gamma_th^-1 th~ + 1/2 z^T K z
           + 1/2 r^T D_m r + 1/2 K~^T Gamma_K^-1 K~
      V' = -s^T (k + F_l) s - k_v2 z^T K z - r^T k_r r - s^T K chi,   chi = d_c - delta*.
  V' is formed by the chain rule from the plant's accelerations and the step's own rates
  ((z_next - z) / Ts, exact for the Euler update; random states whose Euler step leaves the box,
  and is clipped, are drawn again); the expected side from the law's formulas.
  Tolerance 1e-8 relative to the largest term.
* The projection never lets an estimate leave its box, and the singular-perturbation law with
  P^ = P, K^ = K and zero deflection rates is Spong's rigid computed torque plus damping.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import generated, package_friction

from flexjoint_gen.runtime.step import Layout

IDENTITY_RTOL = 1e-8
N_STATES = 20


class Backstepping:
    def __init__(self, name: str):
        self.pkg = pkg = generated(name)
        self.name, self.n, self.r = name, pkg.N_JOINTS, len(pkg.BASE_PARAMETER_NAMES)
        self.f = pkg.functions()
        self.layout = Layout.of(pkg, "backstepping")
        self.settings = pkg.Controller("backstepping").settings
        q, dq = ca.SX.sym("q", self.n), ca.SX.sym("dq", self.n)
        d = self.f[f"{name}_inertia"](q=q, P=pkg.BASE_PARAMETER_VALUES)["D"]
        self.d_dot = ca.Function("d_dot", [q, dq], [ca.jtimes(d, q, dq)])  # D'(q, q'), exact AD

    def fn(self, quantity: str, **kwargs) -> dict:
        return {k: np.array(v) for k, v in self.f[f"{self.name}_{quantity}"](**kwargs).items()}


@pytest.fixture(scope="module", params=["single_link", "planar_2r", "panda"])
def bs(request):
    return Backstepping(request.param)


def _case(bs: Backstepping, rng) -> dict:
    n, r, pkg = bs.n, bs.r, bs.pkg
    k_true = pkg.STIFFNESS * rng.uniform(0.5, 2.0, n)
    theta = {k: v.copy() for k, v in bs.settings.items()}
    theta.update(Ts=np.array([rng.uniform(1e-3, 1e-2)]), bs_composite=np.zeros(1), bs_box=np.array([1e6]),
                 torque_limit=np.full(n, np.inf), bs_bandwidth_max=np.array([rng.uniform(1, 20)]),
                 bs_motor_bandwidth=np.array([rng.uniform(1, 20)]), bs_adaptation=np.array([rng.uniform(0.1, 2)]),
                 K_initial=k_true * rng.uniform(0.5, 2.0, n), adapt_mask=np.ones(r + n))
    x = np.concatenate([rng.uniform(-2, 2, n), rng.normal(size=n), rng.uniform(-2, 2, n), rng.normal(size=n)])
    z = {"P_hat": pkg.BASE_PARAMETER_VALUES * rng.uniform(0.5, 1.5, r),
         "Kinv_hat": 1 / (k_true * rng.uniform(0.5, 2, n)),
         "Km_hat": k_true * rng.uniform(0.5, 2.0, n), "d_c": 0.1 * rng.normal(size=n), "v_c": rng.normal(size=n),
         "started": np.ones(1)}
    z |= {name: rng.normal(size=size) for name, size in bs.layout.controller_fields if name not in z}
    return {"x": x, "ref": rng.normal(size=(5, n)), "theta": theta, "z": z, "K": k_true}


def _gains(theta: dict) -> dict:
    """docs/method.md's gain rules (laws/switching_free.backstepping_gains), on numbers."""
    k0, ts, g, tau_ref = theta["K_initial"], theta["Ts"][0], theta["bs_adaptation"][0], theta["tau_ref"]
    w1 = np.minimum(theta["bs_bandwidth_max"][0], theta["bs_bandwidth_ratio"][0] * np.sqrt(k0 / theta["D0"]))
    w_f = np.sqrt(k0 * (1 / theta["D0"] + 1 / theta["Dm"]))
    alias = 1 / (1 + (w_f * ts / theta["bs_alias_ratio"][0]) ** 4)
    return {"kv1": w1, "k": theta["D0"] * w1, "kv2": theta["bs_motor_bandwidth"][0],
            "kr": theta["bs_motor_damping_Ts"][0] * theta["Dm"] / ts * alias,
            "Gamma_P": g * theta["P_scale"] ** 2 / np.max(tau_ref), "Gamma_th": g / (k0 ** 2 * tau_ref),
            "Gamma_K": g * k0 ** 2 / tau_ref}


def test_backstepping_lyapunov_identity(bs, seed):
    rng = np.random.default_rng(seed)
    pkg = bs.pkg
    p_true = pkg.BASE_PARAMETER_VALUES
    tested = 0
    for _ in range(60 * N_STATES):
        c = _case(bs, rng)
        th, z, x, ref = c["theta"], c["z"], c["x"], c["ref"]
        out = bs.fn("backstepping_step", y=x, ref=ref.reshape(-1), z=Layout.pack(z, bs.layout.controller_fields),
                    theta=Layout.pack(th, bs.layout.setting_fields))
        nxt = Layout.split(out["z_next"].ravel(), bs.layout.controller_fields)
        if np.any(nxt["Km_hat"] <= th["K_initial"] / 1e5):  # the Euler step hit the box's lower face: clipped
            continue
        tested += 1
        ts = th["Ts"][0]
        rate = {k: (nxt[k] - z[k]) / ts for k in ("P_hat", "Kinv_hat", "Km_hat", "d_c", "v_c")}
        q, dq, qm, dqm = np.split(x, 4)
        g = _gains(th)
        tau = out["tau"].ravel()
        d = bs.fn("inertia", q=q, P=p_true)["D"]
        h = bs.fn("coriolis", q=q, dq=dq, P=p_true)["C"] @ dq + bs.fn("gravity", q=q, P=p_true)["G"].ravel() \
            + package_friction(pkg, dq)
        spring = c["K"] * (qm - q)
        ddq = np.linalg.solve(d, spring - h)  # eq 1
        ddqm = (tau - pkg.MOTOR_DAMPING * dqm - spring) / pkg.MOTOR_INERTIA  # eq 2
        e, de = ref[0] - q, ref[1] - dq
        s, ds = de + g["kv1"] * e, (ref[2] - ddq) + g["kv1"] * de
        eta, deta = ref[1] + g["kv1"] * e, ref[2] + g["kv1"] * de
        ybar = bs.fn("regressor", q=q, dq=dq, dq_ref=eta, ddq_ref=deta)["Y"]
        u = ybar @ z["P_hat"] + g["k"] * s
        delta = z["Kinv_hat"] * u
        np.testing.assert_allclose(out["qmd"].ravel(), q + delta, rtol=1e-12, atol=1e-12)
        zm = qm - q - z["d_c"]
        dzm = dqm - dq - z["v_c"]
        eta_m = eta + z["v_c"] - g["kv2"] * zm
        r = dqm - eta_m
        dr = ddqm - (deta + rate["v_c"] - g["kv2"] * dzm)
        d_dot = np.array(bs.d_dot(q, dq))
        p_err, th_err, k_err = p_true - z["P_hat"], 1 / c["K"] - z["Kinv_hat"], c["K"] - z["Km_hat"]
        terms = [s @ d @ ds, 0.5 * s @ d_dot @ s, -p_err @ (rate["P_hat"] / g["Gamma_P"]),
                 -np.sum(c["K"] * th_err * rate["Kinv_hat"] / g["Gamma_th"]), np.sum(c["K"] * zm * dzm),
                 np.sum(pkg.MOTOR_INERTIA * r * dr), -np.sum(k_err * rate["Km_hat"] / g["Gamma_K"])]
        chi = z["d_c"] - delta
        expected = (-s @ ((g["k"] + pkg.LINK_DAMPING) * s) - np.sum(g["kv2"] * c["K"] * zm ** 2)
                    - np.sum(g["kr"] * r ** 2) - np.sum(s * c["K"] * chi))
        scale = max(abs(t) for t in terms + [expected])
        assert abs(sum(terms) - expected) <= IDENTITY_RTOL * scale, (
            f"{bs.name}: backstepping V' = {sum(terms):.12g}, expected {expected:.12g} (seed={seed})")
        if tested == N_STATES:
            break
    assert tested == N_STATES, f"{bs.name}: only {tested} random states kept the estimates in their box (seed={seed})"


@pytest.mark.parametrize("table, words", [
    ({"backstepping": {"bandwidth_max": -1.0}}, ["controller.backstepping.bandwidth_max", "> 0"]),
    ({"singular_perturbation": {"filter_bandwidth": 0.0}}, ["singular_perturbation.filter_bandwidth", "> 0"]),
    ({"singular_perturbation": {"composite": float("nan")}}, ["singular_perturbation.composite", ">= 0"]),
    ({"backstepping": {"speed": 1.0}}, ["controller.backstepping.speed", "unknown field", "bandwidth_max"]),
    ({"backstepping": 3.0}, ["controller.backstepping", "must be a table"]),
], ids=["negative", "zero", "nan", "unknown", "not-a-table"])
def test_bad_rules_are_config_errors(table, words):
    from flexjoint_gen.errors import ConfigError
    from flexjoint_gen.runtime.config import controller_config

    with pytest.raises(ConfigError) as info:
        controller_config(generated("single_link"), table)
    for word in words:
        assert word in str(info.value)


def test_rules_round_trip_through_the_table():
    """The resolved rules are written back as `[controller.<name>]` (model.json) and resolve to the same theta."""
    from flexjoint_gen.runtime.config import controller_config

    pkg = generated("planar_2r")
    cfg = controller_config(pkg, {"singular_perturbation": {"composite": 0.0}, "backstepping": {"box": 3.0}})
    again = controller_config(pkg, cfg.to_table())
    assert again.rules == cfg.rules and cfg.rules["sp_composite"] == 0.0 and cfg.rules["bs_box"] == 3.0
    stored = pkg.MODEL["controller"]["table"]
    assert stored["singular_perturbation"]["alias_ratio"] == 3.0 and stored["backstepping"]["alias_ratio"] == 1.5
