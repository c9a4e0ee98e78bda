"""Stage 3 (laws): one sample of the whole sampled controller as one CasADi Function per controller.

    <robot>_<controller>_step(y, ref, z, theta) -> (tau, z_next, stage, qmd, s, sm)

y = [q, q', q_m, q_m'] are the measurements at t_k, ref = [q_d, q_d', q_d'',
q_d''', q_d''''] the reference at t_k, z the controller state and theta the
settings (gains, eps, mu, Ts, K^ floor, the switching rule, torque limits), laid out
by the controller's spec (controllers/two_stage.py); tau is held over [t_k, t_k + Ts).  This is the digital
controller of the paper's section 4, once, for every user of the package
(the runtime, `Controller`, the C struct):

* stage choice: stage 1 when ||s_m||^2 > eps (eq 33); the hysteresis rule
  returns to stage 1 only above eps_hi; the blend rule (beyond the paper)
  weights stage 1 by w_1 rising from 0 at eps to 1 at eps_hi (`blend_weight`; not the
  sigma of the sigma-modification safeguard);
* tau from eq 36 (stage 1) or eq 40 (stage 2); the stage-1 division is only
  formed with a denominator > eps (the paper's eq 36 divides by ||s_m||^2 unguarded);
* forward-Euler update of the estimates at the sample rate, eqs 38 / 41:
  P_E^_{k+1} = P_E^_k + Ts P_E^'_k, then K^ >= K floor (beyond the paper: eq 34 divides by K_l^);
* xi_{k+1} = xi_k + Ts (s_k - s_m,k) (eq 16);
* actuator limits: the torque is clipped to |tau_i| <= theta["torque_limit"]_i
  (the description's `torque_limit`, +inf where none is given), for every
  controller, so every user of the step saturates alike.  The adaptation and xi
  use the signals, not tau, so they are unchanged by the clip.

`known` is the same loop with the true P and K (held in z, never adapted);
`pd_gravity` is the motor PD baseline with gravity compensation.  The switching-free
controllers are in switching_free.py.  Each spec of controllers/ names its step here
(`law = "flexjoint_gen.laws.controller:adaptive_step"`); `build_functions` builds every registered one.
"""

from __future__ import annotations

import casadi as ca

from ..controllers import ControllerSpec
from .context import SX, LawContext
from .rigid import gravity_terms
from .sample import Sample, saturate
from .two_stage import Signals, extended_regressor_term, signals, stage1_torque, stage2_torque


class _Sample(Sample):
    """The symbolic inputs of one two-stage step, split into named fields."""

    def __init__(self, ctx: LawContext, controller: ControllerSpec):
        super().__init__(ctx, controller.state_fields(ctx.n, ctx.r), controller.setting_fields(ctx.n, ctx.r))

    def signals(self, ctx: LawContext) -> Signals:
        z, th = self.z, self.theta
        return signals(ctx, self.inputs["y"], self.ref, z["P_hat"], z["Kl_hat"], th["kv1"], th["kv2"])

    def z_next(self, sig: Signals, estimates: list[SX], stage: SX) -> SX:
        """xi integrates s - s_m (eq 16), except in pure stage-2 samples with the xi_freeze safeguard
        (anti-windup: stage 2 never uses xi, eq 40)."""
        frozen = ca.logic_and(self.theta["xi_freeze"] > 0.5, stage > 1.999)
        xi = self.z["xi"] + ca.if_else(frozen, 0, self.theta["Ts"]) * (sig.s - sig.sm)
        return ca.vertcat(xi, *estimates, stage)

    def outputs(self, tau: SX, sig: Signals, estimates: list[SX], stage: SX, qmd: SX) -> dict:
        return {"tau": saturate(tau, self.theta["torque_limit"]), "z_next": self.z_next(sig, estimates, stage),
                "stage": stage, "qmd": qmd, "s": sig.s, "sm": sig.sm}


def _two_stage_torques(sample: _Sample, sig: Signals, first: SX, kl: SX, km: SX) -> tuple[SX, SX]:
    """Eqs 36 and 40; with the gain_cap safeguard (> 0) stage 1's s^T W / ||s_m||^2 is capped at
    g_max = gain_cap min(D_m) / Ts (the sampled loop's effective gain on s_m), without a division by a
    small number: s^T W / max(||s_m||^2, |s^T W| / g_max)."""
    z, th = sample.z, sample.theta
    norm2 = ca.dot(sig.sm, sig.sm)
    g_max = ca.if_else(th["gain_cap"] > 0, th["gain_cap"] * ca.mmin(th["Dm"]) / th["Ts"], ca.inf)
    tau1 = stage1_torque(sig, z["xi"], kl, km, th["Dm"], th["Bm"], th["kd1"], th["kd2"],
                         ca.if_else(first, norm2, 1.0), g_max)
    tau2 = stage2_torque(sig, th["Dm"], th["Bm"], th["kD"], th["mu_min"], th["mu_max"])
    return tau1, tau2


def blend_weight(norm2: SX, eps: SX, eps_hi: SX) -> SX:
    """Weight of stage 1 in the blend rule: 0 at ||s_m||^2 = eps, 1 at eps_hi, linear between."""
    return ca.fmin(ca.fmax((norm2 - eps) / ca.fmax(eps_hi - eps, 1e-300), 0), 1)


def project_estimates(th: dict[str, SX], p: SX, kl: SX, km: SX) -> list[SX]:
    """After the Euler step: K^ >= K floor (eq 34 divides by K_l^, so K^ stays > 0); with the estimate_box
    safeguard (box > 0) the projection onto the box P^(0) +- box P_scale, K^(0) / (1 + box) .. K^(0) (1 + box)
    around the initial estimates (theta's P_initial, K_initial: the description's values unless the user
    gives others).

    The projection of the Euler-updated estimate onto a convex set containing the truth never
    increases the distance to it, so the Lyapunov terms of the estimation errors keep their sign.
    """
    box = th["box"]
    on = box > 0
    p_box = ca.fmin(ca.fmax(p, th["P_initial"] - box * th["P_scale"]), th["P_initial"] + box * th["P_scale"])
    k_lo = ca.if_else(on, ca.fmax(th["K_floor"], th["K_initial"] / (1 + box)), th["K_floor"])

    def k_box(k: SX) -> SX:
        return ca.if_else(on, ca.fmin(ca.fmax(k, k_lo), th["K_initial"] * (1 + box)), ca.fmax(k, th["K_floor"]))

    return [ca.if_else(on, p_box, p), k_box(kl), k_box(km)]


def sigma_modification(th: dict[str, SX], pe: SX) -> SX:
    """sigma (P_E^ - P_E^(0)) on the adapted entries (Gamma > 0): pulls the estimates back to the initial ones
    (bounded estimates whatever the excitation; the price is a bias: errors converge to a set, not to 0)."""
    initial = ca.vertcat(th["P_initial"], th["K_initial"], th["K_initial"])
    return th["sigma"] * (th["Gamma"] > 0) * (pe - initial)


def adaptive_step(ctx: LawContext, controller: ControllerSpec) -> ca.Function:
    """The two-stage adaptive controller (eqs 33-41) with the switching rule theta["rule"]."""
    sample = _Sample(ctx, controller)
    z, th = sample.z, sample.theta
    sig = sample.signals(ctx)
    norm2 = ca.dot(sig.sm, sig.sm)
    hysteresis, blend = th["rule"] == 1, th["rule"] == 2
    threshold = ca.if_else(ca.logic_and(hysteresis, z["stage"] > 1.5), th["eps_hi"], th["eps"])
    first = norm2 > threshold
    w1 = ca.if_else(first, ca.if_else(blend, blend_weight(norm2, th["eps"], th["eps_hi"]), 1), 0)
    tau1, tau2 = _two_stage_torques(sample, sig, first, z["Kl_hat"], z["Km_hat"])
    rate1 = th["Gamma"] * extended_regressor_term(sig, z["xi"])
    rate2 = ca.vertcat(th["Lambda"] * sig.ybar_s, SX.zeros(2 * ctx.n))
    tau = ca.if_else(blend, w1 * tau1 + (1 - w1) * tau2, ca.if_else(first, tau1, tau2))
    rate = ca.if_else(blend, w1 * rate1 + (1 - w1) * rate2, ca.if_else(first, rate1, rate2))
    pe = ca.vertcat(z["P_hat"], z["Kl_hat"], z["Km_hat"])
    pe = pe + th["Ts"] * (rate - sigma_modification(th, pe))
    r, n = ctx.r, ctx.n
    estimates = project_estimates(th, pe[:r], pe[r:r + n], pe[r + n:])
    stage = ca.if_else(blend, 2 - w1, ca.if_else(first, 1, 2))  # the blend logs 2 - w_1
    return ctx.fn(f"{controller.name}_step", sample.inputs, sample.outputs(tau, sig, estimates, stage, sig.qmd))


def known_step(ctx: LawContext, controller: ControllerSpec) -> ca.Function:
    """Eqs 19/30 with the true P and K (z holds them, unchanged), switched on ||s_m||^2 > eps."""
    sample = _Sample(ctx, controller)  # SX in the C form too: small, and 1.4 times faster to call than as MX
    z, th = sample.z, sample.theta
    sig = sample.signals(ctx)
    first = ca.dot(sig.sm, sig.sm) > th["eps"]
    tau1, tau2 = _two_stage_torques(sample, sig, first, z["Kl_hat"], z["Kl_hat"])
    stage = ca.if_else(first, 1, 2)
    estimates = [z["P_hat"], z["Kl_hat"], z["Km_hat"]]
    return ctx.fn(f"{controller.name}_step", sample.inputs,
                  sample.outputs(ca.if_else(first, tau1, tau2), sig, estimates, stage, sig.qmd))


def pd_gravity_step(ctx: LawContext, controller: ControllerSpec) -> ca.Function:
    """Motor PD with gravity compensation: q_md = q_d + K^-1 G(q_d), tau = G(q_d) + k_p e_m + k_d e_m'."""
    sample = _Sample(ctx, controller)
    z, th = sample.z, sample.theta
    n = ctx.n
    y, qd, dqd = sample.inputs["y"], sample.ref["qd"], sample.ref["dqd"]
    q, dq, qm, dqm = y[:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:]
    gd = gravity_terms(ctx, qd, z["P_hat"])
    qmd = qd + gd / z["Kl_hat"]
    tau = gd + th["pd_kp"] * (qmd - qm) + th["pd_kd"] * (dqd - dqm)
    sig = Signals(q, dq, qm, dqm, (dqd - dq) + th["kv1"] * (qd - q), (dqd - dqm) + th["kv2"] * (qmd - qm),
                  SX.zeros(n), SX.zeros(n), SX.zeros(ctx.r), SX.zeros(n), qmd)
    estimates = [z["P_hat"], z["Kl_hat"], z["Km_hat"]]
    return ctx.fn(f"{controller.name}_step", sample.inputs, sample.outputs(tau, sig, estimates, SX(0), qmd))

