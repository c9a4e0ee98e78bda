"""Stage 3 (laws): eq 34 and the paper's two-stage adaptive controller (eqs 33-41) as CasADi Functions.

* eq 34 and its two time derivatives (P^, K^ held constant; exact forward AD of the inverse dynamics)
* stage 1: control eq 36, extended adaptation eqs 38-39
* stage 2: control eq 40 with lambda of eq 24, adaptation eq 41
* the known-parameter two-stage controller, eqs 19 and 30 with eqs 4-6
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .context import REFERENCE_INPUTS, SX, LawContext, Terms, split_state
from .rigid import inverse_dynamics, ybar_products

# ------------------------------------------------------------- eq 34


def _motor_reference_terms(ctx: LawContext) -> Terms:
    """Eq 34 (eq 4 with P^, K_l^) and its first two time derivatives along q_d(t), estimates frozen."""
    i = ctx.reference_symbols() | {"P_hat": ctx.vec("P_hat", ctx.r), "Kl_hat": ctx.vec("Kl_hat")}
    qd, dqd, ddqd, d3qd, d4qd = (i[k] for k in REFERENCE_INPUTS)
    qmd = inverse_dynamics(ctx)(qd, dqd, ddqd, i["P_hat"]) / i["Kl_hat"] + qd  # Y(q_d, q_d', q_d', q_d'') P^
    dqmd = ca.jtimes(qmd, ca.vertcat(qd, dqd, ddqd), ca.vertcat(dqd, ddqd, d3qd))
    ddqmd = ca.jtimes(dqmd, ca.vertcat(qd, dqd, ddqd, d3qd), ca.vertcat(dqd, ddqd, d3qd, d4qd))
    return i, {"qmd": qmd, "dqmd": dqmd, "ddqmd": ddqmd}


def motor_reference(ctx: LawContext) -> ca.Function:
    """Eq 34 and two time derivatives (shared: the control and adaptation laws call it)."""
    return ctx.shared("motor_reference", _motor_reference_terms)


# ------------------------------------------------------------- signals


@dataclass
class Signals:
    """The error signals of eqs 7-14 and the products of Ybar of eq 37 that the laws use."""

    q: SX
    dq: SX
    qm: SX
    dqm: SX
    s: SX
    sm: SX
    deta_m: SX  # eta_m' = q_md'' + k_v2 e_m'
    ddqmd: SX
    ybar_s: SX  # Ybar^T s and ...
    ybar_p: SX  # ... Ybar P^: one call of the shared regressor products (the n x r Ybar never reaches a law)
    qmd: SX  # q_md^ of eq 34 (q_md of eq 4 with the true values)


def link_errors(q: SX, dq: SX, ref: dict[str, SX], kv1: SX) -> dict[str, SX]:
    """e = q_d - q, s = e' + k_v1 e, eta = q_d' + k_v1 e, eta' = q_d'' + k_v1 e' (eqs 7-9)."""
    e, de = ref["qd"] - q, ref["dqd"] - dq
    return {"s": de + kv1 * e, "eta": ref["dqd"] + kv1 * e, "deta": ref["ddqd"] + kv1 * de}


def signals(ctx: LawContext, x: SX, ref: dict[str, SX], p: SX, k: SX, kv1: SX, kv2: SX) -> Signals:
    q, dq, qm, dqm = split_state(x, ctx.n)
    qmd, dqmd, ddqmd = motor_reference(ctx)(*(ref[k_] for k_ in REFERENCE_INPUTS), p, k)
    em, dem = qmd - qm, dqmd - dqm
    err = link_errors(q, dq, ref, kv1)
    eta, deta = err["eta"], err["deta"]
    ybar_p, ybar_s = ybar_products(ctx)(q, dq, eta, deta, p, err["s"])
    return Signals(q, dq, qm, dqm, err["s"], dem + kv2 * em, ddqmd + kv2 * dem, ddqmd, ybar_s, ybar_p, qmd)


def stage1_torque(sig: Signals, xi: SX, kl: SX, km: SX, dm: SX, bm: SX, kd1: SX, kd2: SX,
                  sm_norm2: SX, gain_max: SX | float = ca.inf) -> SX:
    """Eq 36 (eq 19 when the estimates are the true values); `sm_norm2` = ||s_m||^2 > eps.

    `gain_max` (inf: the paper) caps the factor s^T W / ||s_m||^2 in magnitude (a safeguard)."""
    link = sig.ybar_p + kl * ((sig.q - sig.qm) + xi) + kd1 * sig.s
    num = ca.dot(sig.s, link)
    return (dm * sig.deta_m + bm * sig.dqm + km * ((sig.qm - sig.q) - xi) + kd2 * sig.sm
            + sig.sm * num / ca.fmax(sm_norm2, ca.fabs(num) / gain_max))


def stage2_torque(sig: Signals, dm: SX, bm: SX, kd: SX, mu_min: SX, mu_max: SX) -> SX:
    """Eq 40 (eq 30) with lambda of eq 24; sgn(0) = 0."""
    lam = 0.5 * dm * (ca.sign(sig.s) * (mu_min - mu_max) + mu_min + mu_max)
    return sig.ybar_p + dm * sig.ddqmd + bm * sig.dqm + kd * sig.s - lam


def extended_regressor_term(sig: Signals, xi: SX) -> SX:
    """Y_E^T s_a of eqs 38-39: the stage-1 adaptation rate of [P^; K_l^; K_m^] before the gain Gamma."""
    spring = (sig.q - sig.qm) + xi
    return ca.vertcat(sig.ybar_s, spring * sig.s, -spring * sig.sm)


def _stage1_inputs(ctx: LawContext) -> dict[str, SX]:
    i = {"x": ctx.vec("x", 4 * ctx.n), "xi": ctx.vec("xi")} | ctx.reference_symbols()
    i |= {"P_hat": ctx.vec("P_hat", ctx.r), "Kl_hat": ctx.vec("Kl_hat"), "Km_hat": ctx.vec("Km_hat")}
    return i | {k: ctx.vec(k) for k in ("Dm", "Bm", "kv1", "kv2", "kd1", "kd2")}


def _estimated_signals(ctx: LawContext, i: dict[str, SX]) -> Signals:
    """Signals with q_md^ of eq 34 from the estimates P^, K_l^ (both stages)."""
    ref = {k: i[k] for k in REFERENCE_INPUTS}
    return signals(ctx, i["x"], ref, i["P_hat"], i["Kl_hat"], i["kv1"], i["kv2"])


def stage1_control(ctx: LawContext) -> ca.Function:
    i = _stage1_inputs(ctx)
    sig = _estimated_signals(ctx, i)
    tau = stage1_torque(sig, i["xi"], i["Kl_hat"], i["Km_hat"], i["Dm"], i["Bm"], i["kd1"],
                        i["kd2"], ca.dot(sig.sm, sig.sm))
    return ctx.fn("stage1_control", i, {"tau": tau, "s": sig.s, "sm": sig.sm})


def stage1_adaptation(ctx: LawContext) -> ca.Function:
    """Eq 38: P_E^' = Gamma Y_E^T s_a with Y_E of eq 39."""
    i = _stage1_inputs(ctx) | {"Gamma": ctx.vec("Gamma", ctx.r + 2 * ctx.n)}
    sig = _estimated_signals(ctx, i)
    return ctx.fn("stage1_adaptation", i, {"dPE_hat": i["Gamma"] * extended_regressor_term(sig, i["xi"])})


def _stage2_inputs(ctx: LawContext) -> dict[str, SX]:
    i = {"x": ctx.vec("x", 4 * ctx.n)} | ctx.reference_symbols()
    i |= {"P_hat": ctx.vec("P_hat", ctx.r), "Kl_hat": ctx.vec("Kl_hat")}
    return i | {k: ctx.vec(k) for k in ("Dm", "Bm", "kv1", "kv2", "kD", "mu_min", "mu_max")}


def stage2_control(ctx: LawContext) -> ca.Function:
    i = _stage2_inputs(ctx)
    sig = _estimated_signals(ctx, i)
    tau = stage2_torque(sig, i["Dm"], i["Bm"], i["kD"], i["mu_min"], i["mu_max"])
    return ctx.fn("stage2_control", i, {"tau": tau, "s": sig.s, "sm": sig.sm})


def stage2_adaptation(ctx: LawContext) -> ca.Function:
    """Eq 41: P^' = Lambda Ybar^T s (K_l^, K_m^ frozen in stage 2)."""
    i = _stage2_inputs(ctx) | {"Lambda": ctx.vec("Lambda", ctx.r)}
    sig = _estimated_signals(ctx, i)
    return ctx.fn("stage2_adaptation", i, {"dP_hat": i["Lambda"] * sig.ybar_s})


def known_control(ctx: LawContext) -> ca.Function:
    """Eqs 19/30 with the exact P and K (q_md from eq 4), switched on ||s_m||^2 > eps."""
    i = {"x": ctx.vec("x", 4 * ctx.n), "xi": ctx.vec("xi")} | ctx.reference_symbols()
    i |= {"P": ctx.vec("P", ctx.r), "K": ctx.vec("K")}
    i |= {k: ctx.vec(k) for k in ("Dm", "Bm", "kv1", "kv2", "kd1", "kd2", "kD", "mu_min", "mu_max")}
    i["eps"] = SX.sym("eps")
    ref = {k: i[k] for k in REFERENCE_INPUTS}
    sig = signals(ctx, i["x"], ref, i["P"], i["K"], i["kv1"], i["kv2"])
    norm2 = ca.dot(sig.sm, sig.sm)
    first = norm2 > i["eps"]
    # the stage-1 division is only formed with a denominator > eps (eq 36 itself has no guard)
    tau1 = stage1_torque(sig, i["xi"], i["K"], i["K"], i["Dm"], i["Bm"], i["kd1"], i["kd2"],
                         ca.if_else(first, norm2, 1.0))
    tau2 = stage2_torque(sig, i["Dm"], i["Bm"], i["kD"], i["mu_min"], i["mu_max"])
    return ctx.fn("known_control", i, {"tau": ca.if_else(first, tau1, tau2), "s": sig.s, "sm": sig.sm})
