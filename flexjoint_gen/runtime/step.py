"""One control sample as one CasADi Function: stage choice, tau (held), adaptation step, plant over Ts.

    (x_k, c_k, ref_k, par) -> (x_{k+1}, c_{k+1}, log_k)

x = [q, q', q_m, q_m'] is the plant state; c = [xi, P^, K_l^, K_m^, stage] the
controller state; ref_k the five derivatives of q_d at t_k; par the packed
numeric settings (true plant parameters, gains, eps, mu, Ts, K^ floor), so
that one compiled Function serves every tuning.  The controller is evaluated
once per sample and held (zero-order hold) while the plant eqs 1-2 are
integrated with `substeps` classical RK4 steps.  xi and the estimates are
integrated by forward Euler at the sample rate, as a digital controller does:
xi_{k+1} = xi_k + Ts (s_k - s_m,k),  P_E^_{k+1} = P_E^_k + Ts P_E^'_k,
then K^ is projected onto K^ >= floor (ERRATA 3).

In the adaptive controller the two stages are a short-circuit
`Function.if_else`: stage 1's 1/||s_m||^2 is only evaluated when
||s_m||^2 > eps (ERRATA 6).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description.controller_table import K_FLOOR_FRACTION, ControllerConfig

MX = ca.MX


@dataclass(frozen=True)
class Layout:
    """Sizes and the order of the packed vectors c, par and log."""

    n: int
    r: int

    @property
    def controller_fields(self) -> tuple[tuple[str, int], ...]:
        n, r = self.n, self.r
        return (("xi", n), ("P_hat", r), ("Kl_hat", n), ("Km_hat", n), ("stage", 1))

    @property
    def parameter_fields(self) -> tuple[tuple[str, int], ...]:
        n, r = self.n, self.r
        return (("P", r), ("K", n), ("Dm", n), ("Bm", n), ("kv1", n), ("kv2", n), ("kd1", n), ("kd2", n),
                ("kD", n), ("Gamma", r + 2 * n), ("Lambda", r), ("mu_min", n), ("mu_max", n), ("pd_kp", n),
                ("pd_kd", n), ("eps", 1), ("eps_hi", 1), ("Ts", 1), ("K_floor", n))

    @property
    def log_fields(self) -> tuple[tuple[str, int], ...]:
        n = self.n
        return (("tau", n), ("stage", 1), ("qmd_hat", n), ("s", n), ("sm", n))

    @staticmethod
    def size(fields) -> int:
        return sum(size for _, size in fields)

    @staticmethod
    def split(vector, fields) -> dict:
        out, k = {}, 0
        for name, size in fields:
            out[name] = vector[k:k + size]
            k += size
        return out


def pack_parameters(layout: Layout, pkg, cfg: ControllerConfig, Ts: float, plant: dict | None = None) -> np.ndarray:
    """The `par` vector: true plant values (description, or `plant` overrides) and the settings."""
    plant = plant or {}
    g = cfg.gains
    values = {"P": plant.get("P", pkg.BASE_PARAMETER_VALUES), "K": plant.get("K", pkg.STIFFNESS),
              "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING, "kv1": g.kv1, "kv2": g.kv2, "kd1": g.kd1,
              "kd2": g.kd2, "kD": g.kD, "Gamma": g.Gamma, "Lambda": g.Lambda, "mu_min": cfg.mu_min,
              "mu_max": cfg.mu_max, "pd_kp": g.pd_kp, "pd_kd": g.pd_kd, "eps": cfg.eps, "eps_hi": cfg.eps_hi,
              "Ts": Ts, "K_floor": K_FLOOR_FRACTION * cfg.K_hat0}
    return np.concatenate([np.broadcast_to(np.asarray(values[name], dtype=float), (size,))
                           for name, size in layout.parameter_fields])


def initial_controller_state(layout: Layout, cfg: ControllerConfig) -> np.ndarray:
    return np.concatenate([np.zeros(layout.n), cfg.P_hat0, cfg.K_hat0, cfg.K_hat0, [1.0]])


def rk4(plant: ca.Function, x, tau, par: dict, h, substeps: int):
    """Classical RK4 with tau held over the whole sample."""
    def f(z):
        return plant(z, tau, par["P"], par["K"], par["Dm"], par["Bm"])

    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def _adaptive_branches(fns: dict, name: str, layout: Layout, blend: bool = False) -> ca.Function:
    """if_else(stage1, branch1, branch2) over (x, xi, ref..., P^, Kl^, Km^, par) -> (tau, s, sm, dPE).

    With `blend` the first branch (only ever taken above eps) is sigma * stage 1 + (1 - sigma) * stage 2,
    sigma rising from 0 at ||s_m||^2 = eps to 1 at eps_hi: the two laws merged into one continuous
    law, the open problem of the paper's conclusion.  Not covered by the paper's proof.
    """
    n, r = layout.n, layout.r
    x, xi, p_hat, kl, km = MX.sym("x", 4 * n), MX.sym("xi", n), MX.sym("P_hat", r), MX.sym("Kl", n), MX.sym("Km", n)
    ref = [MX.sym(k, n) for k in ("qd", "dqd", "ddqd", "d3qd", "d4qd")]
    par_vec = MX.sym("par", Layout.size(layout.parameter_fields))
    par = Layout.split(par_vec, layout.parameter_fields)
    args = [x, xi, *ref, p_hat, kl, km, par_vec]
    s1 = [x, xi, *ref, p_hat, kl, km, par["Dm"], par["Bm"], par["kv1"], par["kv2"], par["kd1"], par["kd2"]]
    tau1, s_1, sm_1 = fns[f"{name}_stage1_control"](*s1)
    dpe1 = fns[f"{name}_stage1_adaptation"](*s1, par["Gamma"])
    s2 = [x, *ref, p_hat, kl, par["Dm"], par["Bm"], par["kv1"], par["kv2"], par["kD"], par["mu_min"],
          par["mu_max"]]
    tau2, s_2, sm_2 = fns[f"{name}_stage2_control"](*s2)
    dp2 = fns[f"{name}_stage2_adaptation"](*s2, par["Lambda"])
    out2 = [tau2, s_2, sm_2, ca.vertcat(dp2, MX.zeros(2 * n))]
    branch1 = ca.Function("stage1", args, [tau1, s_1, sm_1, dpe1])
    branch2 = ca.Function("stage2", args, out2)
    if blend:
        sigma = blend_weight(ca.dot(sm_1, sm_1), par["eps"], par["eps_hi"])
        branch1 = ca.Function("blend", args, [sigma * a + (1 - sigma) * b
                                              for a, b in zip([tau1, s_1, sm_1, dpe1], out2)])
    return ca.Function.if_else("two_stage", branch1, branch2)


def blend_weight(norm2, eps, eps_hi):
    """Weight of stage 1 in the blend rule: 0 at ||s_m||^2 = eps, 1 at eps_hi, linear between."""
    return ca.fmin(ca.fmax((norm2 - eps) / (eps_hi - eps), 0), 1)


def expanded_functions(pkg) -> dict[str, ca.Function]:
    """The package's Functions with every sub-Function call expanded: slower to build than the default,
    faster on CasADi's virtual machine and in compiled C.  Packages generated before sub-Functions
    existed have only this form (`functions()` without `inline`)."""
    if "inline" in inspect.signature(pkg.functions).parameters:
        return pkg.functions(inline=True)
    return pkg.functions()


def sample_step(pkg, controller: str, switching: str, substeps: int) -> ca.Function:
    """The whole sample (module docstring) for one controller and switching rule."""
    fns = expanded_functions(pkg)
    name, layout = pkg.NAME, Layout(pkg.N_JOINTS, len(pkg.BASE_PARAMETER_NAMES))
    n = layout.n
    x = MX.sym("x", 4 * n)
    c_vec = MX.sym("c", Layout.size(layout.controller_fields))
    ref_vec = MX.sym("ref", 5 * n)
    par_vec = MX.sym("par", Layout.size(layout.parameter_fields))
    c = Layout.split(c_vec, layout.controller_fields)
    par = Layout.split(par_vec, layout.parameter_fields)
    ref = [ref_vec[k * n:(k + 1) * n] for k in range(5)]
    q, dq, qm, dqm = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
    if controller == "adaptive":
        qmd, dqmd, _ = fns[f"{name}_motor_reference"](*ref, c["P_hat"], c["Kl_hat"])
        sm_pre = (dqmd - dqm) + par["kv2"] * (qmd - qm)
        norm2 = ca.dot(sm_pre, sm_pre)
        if switching == "hysteresis":
            first = ca.if_else(c["stage"] < 1.5, norm2 > par["eps"], norm2 > par["eps_hi"])
        else:
            first = norm2 > par["eps"]
        two_stage = _adaptive_branches(fns, name, layout, blend=(switching == "blend"))
        tau, s, sm, dpe = two_stage(first, x, c["xi"], *ref, c["P_hat"], c["Kl_hat"], c["Km_hat"], par_vec)
        pe = ca.vertcat(c["P_hat"], c["Kl_hat"], c["Km_hat"]) + par["Ts"] * dpe
        r = layout.r
        estimates = [pe[:r], ca.fmax(pe[r:r + n], par["K_floor"]), ca.fmax(pe[r + n:], par["K_floor"])]
        if switching == "blend":  # logged as 2 - sigma: 1 is pure stage 1, 2 pure stage 2
            stage = ca.if_else(first, 2 - blend_weight(norm2, par["eps"], par["eps_hi"]), 2)
        else:
            stage = ca.if_else(first, 1, 2)
    elif controller == "known":
        qmd, _, _ = fns[f"{name}_motor_reference"](*ref, par["P"], par["K"])
        tau, s, sm = fns[f"{name}_known_control"](x, c["xi"], *ref, par["P"], par["K"], par["Dm"], par["Bm"],
                                                   par["kv1"], par["kv2"], par["kd1"], par["kd2"], par["kD"],
                                                   par["mu_min"], par["mu_max"], par["eps"])
        estimates = [c["P_hat"], c["Kl_hat"], c["Km_hat"]]
        stage = ca.if_else(ca.dot(sm, sm) > par["eps"], 1, 2)
    elif controller == "pd_gravity":
        gd = fns[f"{name}_gravity"](ref[0])
        qmd = ref[0] + gd / par["K"]  # motor position that holds q_d against gravity
        tau = gd + par["pd_kp"] * (qmd - qm) + par["pd_kd"] * (ref[1] - dqm)
        s = (ref[1] - dq) + par["kv1"] * (ref[0] - q)
        sm = (ref[1] - dqm) + par["kv2"] * (qmd - qm)
        estimates = [c["P_hat"], c["Kl_hat"], c["Km_hat"]]
        stage = MX(0)
    else:
        raise ValueError(f"unknown controller {controller!r}")
    x_next = rk4(fns[f"{name}_plant"], x, tau, par, par["Ts"] / substeps, substeps)
    c_next = ca.vertcat(c["xi"] + par["Ts"] * (s - sm), *estimates, stage)
    log = ca.vertcat(tau, stage, qmd, s, sm)
    return ca.Function(f"{name}_{controller}_{switching}_step", [x, c_vec, ref_vec, par_vec], [x_next, c_next, log],
                       ["x", "c", "ref", "par"], ["x_next", "c_next", "log"])
