"""Stage 3 (laws): two switching-free adaptive controllers, one sample each as a step Function.

    <robot>_singular_perturbation_step, <robot>_backstepping_step (y, ref, z, theta) -> (tau, z_next, stage, qmd, s, sm)

Same signature as the two-stage steps (controller.py), with their own z and theta layouts (their
specs: controllers/singular_perturbation.py, controllers/backstepping.py).  Neither divides by a
signal or switches (stage is 0).
Laws, gain rules, Lyapunov function: docs/method.md, "Switching-free controllers".

* singular_perturbation: Spong's composite law (the slow rigid adaptive law on the reduced
  model q_m ~ q plus fast damping of the deflection rate) with the desired deflection of eq 34
  fed forward; gains scheduled on the estimate K^ through the spring mode w_f.
* backstepping: q_m* = q + Kinv^ o (Ybar P^ + k s) with Kinv^ estimating K^-1 (linear in the
  unknowns, Lozano and Brogliato 1992), the deflection passed through a second-order command
  filter (dynamic surface control, so no q'' or q''' is needed), the motor loop on z = q_m - q - d_c.

Both adapt P and K by their Lyapunov (tracking) terms plus prediction-error (composite) terms
from first-order filters of the sum of eqs 1 and 2 and of eq 2 alone, which hold exactly at any
stiffness and need no acceleration; every estimate moves through a smooth projection onto a box
around the initial estimates, then the forward-Euler update at Ts is clipped to the box.
"""

from __future__ import annotations

import casadi as ca

from ..controllers import ControllerSpec
from ..controllers.switching_free import FILTERS, filter_fields
from .context import REFERENCE_INPUTS, SX, LawContext, Terms, split_state
from .rigid import regressor, ybar_products
from .sample import Sample, saturate, split
from .two_stage import link_errors, motor_reference

__all__ = ["singular_perturbation_step", "backstepping_step"]


# ------------------------------------------------------------- projection


def smoothstep(x: SX) -> SX:
    """C1 ramp from 0 to 1 on [0, 1] (3x^2 - 2x^3), constant outside."""
    x = ca.fmin(ca.fmax(x, 0), 1)
    return x * x * (3 - 2 * x)


Box = tuple[SX, SX, SX, SX]  # lo, hi and the widths of the boundary layers inside lo and inside hi


def smooth_projection(estimate: SX, rate: SX, box: Box) -> SX:
    """The rate, faded out near a face of [lo, hi] when it points outwards (C1 in the estimate).

    rate_i (1 - c_i), c_i rising from 0 at hi - w_hi to 1 at hi when rate_i > 0 (likewise at lo).
    With the truth in the inner box, est~_i (proj_i - rate_i) >= 0: the term this adds to V' is <= 0.
    """
    lo, hi, w_lo, w_hi = box
    up = smoothstep((estimate - (hi - w_hi)) / w_hi)
    down = smoothstep(((lo + w_lo) - estimate) / w_lo)
    return rate * (1 - ca.if_else(rate > 0, up, down))


def boxes(th: dict[str, SX], box: SX) -> dict[str, Box]:
    """P^ within P^(0) +- box P_scale (layers 2 % of the width), K^ within K^(0) / (1 + box) .. K^(0) (1 + box)
    and Kinv^ = 1 / K^ within the inverse (layers 5 % of the face's value: the box is multiplicative)."""
    p_lo, p_hi = th["P_initial"] - box * th["P_scale"], th["P_initial"] + box * th["P_scale"]
    k_lo, k_hi = th["K_initial"] / (1 + box), th["K_initial"] * (1 + box)
    return {"P": (p_lo, p_hi, 0.02 * (p_hi - p_lo), 0.02 * (p_hi - p_lo)),
            "K": (k_lo, k_hi, 0.05 * k_lo, 0.05 * k_hi), "Kinv": (1 / k_hi, 1 / k_lo, 0.05 / k_hi, 0.05 / k_lo)}


def projected_euler(estimate: SX, rate: SX, box: Box, ts: SX) -> SX:
    """Forward Euler of the projected rate at Ts, clipped to the box (the sampled loop's safety net)."""
    return ca.fmin(ca.fmax(estimate + ts * smooth_projection(estimate, rate, box), box[0]), box[1])


# ------------------------------------------------------------- identification filters


def _split_regressor_terms(ctx: LawContext) -> Terms:
    """Ya P = D(q) q' and Yb P = C q' + G + F_l q' - D'(q, q') q', so eq 1's left side is d/dt(Ya P) + Yb P."""
    i = {"q": ctx.vec("q"), "dq": ctx.vec("dq")}
    q, dq, v, zero = i["q"], i["dq"], ctx.vec("v"), SX.zeros(ctx.n)
    y = regressor(ctx)
    ya_v = y(q, zero, zero, v) - y(q, zero, zero, zero)  # D(q) v over P (Y is linear in q''_ref)
    dya = ca.reshape(ca.substitute(ca.jtimes(ca.vec(ya_v), q, dq), v, dq), ctx.n, ctx.r)
    return i, {"Ya": ca.substitute(ya_v, v, dq), "Yb": y(q, dq, dq, zero) - dya}


def split_regressor(ctx: LawContext) -> ca.Function:
    return ctx.shared("split_regressor", _split_regressor_terms)


def _identification_terms(ctx: LawContext) -> Terms:
    """Exactly filtered equations, H = lam / (p + lam), zero initial state (rest):

        sum of eqs 1 and 2:  Yf P = y,   Yf = lam (Ya - H Ya) + H Yb = lam Ya - Yw_f,  Yw_f = H (lam Ya - Yb)
        eq 2:                K w_f = y,  y = tau_f - D_m lam (q_m' - q_m'_f) - B_m q_m'_f

    Out: the filters after one Euler step at Ts (tau: the applied torque), the normalised gradient
    P_rate = P_scale^2 Yf^T (y - Yf P^) / (|0.1 tau_ref|^2 + |Yf diag P_scale|^2) of the prediction error, y, w_f.
    """
    n, r, vec = ctx.n, ctx.r, ctx.matrix_vec  # MX in the C form: 12 n r products, as loops
    i = {"x": vec("x", 4 * n), "filters": vec("filters", n * r + 3 * n), "tau": vec("tau"),
         "P_hat": vec("P_hat", r), "Dm": vec("Dm"), "Bm": vec("Bm"), "lam": vec("lam", 1),
         "Ts": vec("Ts", 1), "P_scale": vec("P_scale", r), "tau_ref": vec("tau_ref")}
    f, lam = split(i["filters"], filter_fields(n, r)), i["lam"]
    q, dq, qm, dqm = split_state(i["x"], n)
    ya, yb = split_regressor(ctx)(q, dq)
    yf = lam * ya - ca.reshape(f["Yw_f"], n, r)  # one filtered matrix, not H Ya and H Yb apart
    y = f["tau_f"] - i["Dm"] * lam * (dqm - f["dqm_f"]) - i["Bm"] * f["dqm_f"]
    rates = {"Yw_f": lam * (ca.vec(lam * ya - yb) - f["Yw_f"]),
             "dqm_f": lam * (dqm - f["dqm_f"]), "tau_f": lam * (i["tau"] - f["tau_f"]),
             "w_f": lam * ((qm - q) - f["w_f"])}
    ps = i["P_scale"]
    m2 = 0.01 * ca.sumsqr(i["tau_ref"]) + ca.sumsqr(yf @ ca.diag(ps))
    return i, {"filters_next": ca.vertcat(*(f[k] + i["Ts"] * rates[k] for k in FILTERS)),
               "P_rate": ps ** 2 * (yf.T @ (y - yf @ i["P_hat"])) / m2, "y": y, "w": f["w_f"]}


def identification(ctx: LawContext, z: dict[str, SX], x: SX, tau: SX, th: dict[str, SX], lam: SX) -> dict[str, SX]:
    """The shared identification sub-Function (`_identification_terms`) on a step's z and theta, by name."""
    return identification_function(ctx)(
        x=x, filters=ca.vertcat(*(z[k] for k in FILTERS)), tau=tau, P_hat=z["P_hat"], Dm=th["Dm"], Bm=th["Bm"],
        lam=lam, Ts=th["Ts"], P_scale=th["P_scale"], tau_ref=th["tau_ref"])


def identification_function(ctx: LawContext) -> ca.Function:
    return ctx.shared("identification", _identification_terms)


# ------------------------------------------------------------- the two laws


def singular_perturbation_gains(k_hat: SX, th: dict[str, SX]) -> dict[str, SX]:
    """Gains scheduled on K^: w_f = sqrt(K^ (1/D0 + 1/D_m)), w_s = min(bandwidth_max, w_f / spring_ratio,
    bandwidth_Ts / Ts), k_v1 = w_s, k_D = (D0 + D_m) w_s, k_f = min(2 damping_ratio D_m w_f, damping_Ts D_m / Ts) a,
    a = 1 / (1 + (w_f Ts / alias_ratio)^4)."""
    dm, ts = th["Dm"], th["Ts"]
    w_f = ca.sqrt(k_hat * (1 / th["D0"] + 1 / dm))
    w_s = ca.fmin(ca.fmin(th["sp_bandwidth_max"], w_f / th["sp_spring_ratio"]), th["sp_bandwidth_Ts"] / ts)
    alias = 1 / (1 + (w_f * ts / th["sp_alias_ratio"]) ** 4)
    k_f = ca.fmin(2 * th["sp_damping_ratio"] * dm * w_f, th["sp_damping_Ts"] * dm / ts) * alias
    return {"kv1": w_s, "kD": (th["D0"] + dm) * w_s, "kf": k_f}


def singular_perturbation_torque(ctx: LawContext, x: SX, ref: dict[str, SX], p_hat: SX, k_hat: SX,
                                 th: dict[str, SX]) -> dict[str, SX]:
    """tau = Ybar P^ + D_m (eta' + delta'') + B_m (eta + delta') + k_D s + k_f (delta' - (q_m' - q')),
    delta = q_md^ - q_d of eq 34 (P^, K^ frozen in its derivatives)."""
    q, dq, _, dqm = split_state(x, ctx.n)
    g = singular_perturbation_gains(k_hat, th)
    qmd, dqmd, ddqmd = motor_reference(ctx)(*(ref[k] for k in REFERENCE_INPUTS), p_hat, k_hat)
    d1, d2 = dqmd - ref["dqd"], ddqmd - ref["ddqd"]
    err = link_errors(q, dq, ref, g["kv1"])
    ybar_p, ybar_s = ybar_products(ctx)(q, dq, err["eta"], err["deta"], p_hat, err["s"])
    tau = (ybar_p + th["Dm"] * (err["deta"] + d2)
           + th["Bm"] * (err["eta"] + d1) + g["kD"] * err["s"] + g["kf"] * (d1 - (dqm - dq)))
    return {"tau": tau, "s": err["s"], "ybar_s": ybar_s, "qmd": qmd,
            "dqmd": dqmd, "kv1": g["kv1"]}


def backstepping_gains(th: dict[str, SX]) -> dict[str, SX]:
    """w_1 = min(bandwidth_max, bandwidth_ratio sqrt(K^(0) / D0)): k_v1 = w_1, k = D0 w_1; k_v2 = motor_bandwidth,
    k_r = motor_damping_Ts D_m / Ts, w_c = filter_Ts / Ts, zeta_c = 1; Gamma_P = adaptation P_scale^2 / max tau_ref,
    Gamma_Kinv = adaptation / (K^(0)^2 tau_ref), Gamma_K = adaptation K^(0)^2 / tau_ref."""
    k0, ts, g, tau_ref = th["K_initial"], th["Ts"], th["bs_adaptation"], th["tau_ref"]
    w1 = ca.fmin(th["bs_bandwidth_max"], th["bs_bandwidth_ratio"] * ca.sqrt(k0 / th["D0"]))
    w_f = ca.sqrt(k0 * (1 / th["D0"] + 1 / th["Dm"]))  # the spring mode of the initial estimate
    alias = 1 / (1 + (w_f * ts / th["bs_alias_ratio"]) ** 4)
    ones = ca.DM.ones(k0.numel())
    return {"kv1": w1, "k": th["D0"] * w1, "kv2": th["bs_motor_bandwidth"] * ones,
            "kr": th["bs_motor_damping_Ts"] * th["Dm"] / ts * alias, "wc": th["bs_filter_Ts"] / ts * ones,
            "zeta": ones, "Gamma_P": g * th["P_scale"] ** 2 / ca.mmax(tau_ref),
            "Gamma_Kinv": g / (k0 ** 2 * tau_ref), "Gamma_K": g * k0 ** 2 / tau_ref}


def backstepping_virtual(ctx: LawContext, x: SX, ref: dict[str, SX], p_hat: SX, kinv_hat: SX,
                         g: dict[str, SX]) -> dict[str, SX]:
    """u = Ybar P^ + k s, the desired spring torque, and delta* = Kinv^ o u, the virtual deflection."""
    q, dq, _, _ = split_state(x, ctx.n)
    err = link_errors(q, dq, ref, g["kv1"])
    ybar_p, ybar_s = ybar_products(ctx)(q, dq, err["eta"], err["deta"], p_hat, err["s"])
    u = ybar_p + g["k"] * err["s"]
    return err | {"ybar_s": ybar_s, "u": u, "delta": kinv_hat * u}


def backstepping_terms(ctx: LawContext, x: SX, virtual: dict[str, SX], est: dict[str, SX], dm: SX, bm: SX,
                       g: dict[str, SX]) -> dict[str, SX]:
    """The backstepping law from the virtual control (backstepping_virtual), the estimates
    est = {Km_hat, d_c, v_c} and gains g:

        d_c' = v_c,  v_c' = w_c^2 (delta* - d_c) - 2 zeta w_c v_c
        z = q_m - q - d_c,  eta_m = eta + v_c - k_v2 z,  r = q_m' - eta_m
        tau = B_m q_m' + D_m eta_m' + K_m^ o d_c - k_r r,  eta_m' = eta' + v_c' - k_v2 (q_m' - q' - v_c)
    and the tracking adaptation rates P^' = Gamma_P Ybar^T s, Kinv^' = Gamma_Kinv u o s, K_m^' = -Gamma_K d_c o r.
    """
    q, dq, qm, dqm = split_state(x, ctx.n)
    s, u, delta, dc, vc = virtual["s"], virtual["u"], virtual["delta"], est["d_c"], est["v_c"]
    dvc = g["wc"] ** 2 * (delta - dc) - 2 * g["zeta"] * g["wc"] * vc
    zm = qm - q - dc
    eta_m = virtual["eta"] + vc - g["kv2"] * zm
    deta_m = virtual["deta"] + dvc - g["kv2"] * (dqm - dq - vc)
    r = dqm - eta_m
    tau = bm * dqm + dm * deta_m + est["Km_hat"] * dc - g["kr"] * r
    rates = {"P_hat": g["Gamma_P"] * virtual["ybar_s"], "Kinv_hat": g["Gamma_Kinv"] * u * s,
             "Km_hat": -g["Gamma_K"] * dc * r}
    return {"tau": tau, "dvc": dvc, "z": zm, "r": r, "rates": rates, "chi": dc - delta}


# ------------------------------------------------------------- the step Functions


def _sample(ctx: LawContext, controller: ControllerSpec) -> Sample:
    return Sample(ctx, controller.state_fields(ctx.n, ctx.r), controller.setting_fields(ctx.n, ctx.r), ctx.matrix_vec)


def _stiffness_composite(w: SX, y: SX, k_hat: SX, th: dict[str, SX]) -> SX:
    """Normalised gradient of |y - K^ o w_f|^2 (eq 2 filtered), tau_K = 0.01 tau_ref."""
    return w * (y - k_hat * w) / (w ** 2 + (0.01 * th["tau_ref"] / k_hat) ** 2)


def singular_perturbation_step(ctx: LawContext, controller: ControllerSpec) -> ca.Function:
    """One sample of the singular-perturbation composite controller (module docstring)."""
    n, r = ctx.n, ctx.r
    sample = _sample(ctx, controller)
    z, th, x = sample.z, sample.theta, sample.inputs["y"]
    _, _, qm, dqm = split_state(x, n)
    law = singular_perturbation_torque(ctx, x, sample.ref, z["P_hat"], z["K_hat"], th)
    tau = saturate(law["tau"], th["torque_limit"])
    ident = identification(ctx, z, x, tau, th, th["sp_filter_bandwidth"])
    mask = th["adapt_mask"]
    lam_p = th["sp_adaptation"] * th["P_scale"] ** 2 / ca.mmax(th["tau_ref"])
    rate_p = mask[:r] * (lam_p * law["ybar_s"] + th["sp_composite"] * ident["P_rate"])
    rate_k = mask[r:] * th["sp_stiffness_adaptation"] * _stiffness_composite(ident["w"], ident["y"], z["K_hat"], th)
    box = boxes(th, th["sp_box"])
    z_next = ca.vertcat(projected_euler(z["P_hat"], rate_p, box["P"], th["Ts"]),
                        projected_euler(z["K_hat"], rate_k, box["K"], th["Ts"]), ident["filters_next"])
    sm = (law["dqmd"] - dqm) + law["kv1"] * (law["qmd"] - qm)
    return ctx.fn(f"{controller.name}_step", sample.inputs,
                  {"tau": tau, "z_next": z_next, "stage": ca.DM(0), "qmd": law["qmd"], "s": law["s"], "sm": sm})


def backstepping_step(ctx: LawContext, controller: ControllerSpec) -> ca.Function:
    """One sample of the adaptive backstepping controller (module docstring); the command filter
    starts at its input (d_c = delta*, v_c = 0) in the first sample."""
    n, r = ctx.n, ctx.r
    sample = _sample(ctx, controller)
    z, th, x = sample.z, sample.theta, sample.inputs["y"]
    q, _, _, dqm = split_state(x, n)
    g = backstepping_gains(th)
    virtual = backstepping_virtual(ctx, x, sample.ref, z["P_hat"], z["Kinv_hat"], g)
    started = z["started"] > 0.5
    filt = {"d_c": ca.if_else(started, z["d_c"], virtual["delta"]), "v_c": ca.if_else(started, z["v_c"], 0)}
    law = backstepping_terms(ctx, x, virtual, {"Km_hat": z["Km_hat"]} | filt, th["Dm"], th["Bm"], g)
    tau = saturate(law["tau"], th["torque_limit"])
    gc = th["bs_composite"]
    ident = identification(ctx, z, x, tau, th, th["bs_filter_bandwidth"])
    y, w = ident["y"], ident["w"]
    tau_k = 0.01 * th["tau_ref"]
    mask_p, mask_k = th["adapt_mask"][:r], th["adapt_mask"][r:]
    rates = law["rates"]
    rate_p = mask_p * (rates["P_hat"] + gc * ident["P_rate"])
    rate_kinv = mask_k * (rates["Kinv_hat"] + gc * y * (w - z["Kinv_hat"] * y) / (y ** 2 + tau_k ** 2))
    rate_k = mask_k * (rates["Km_hat"] + gc * _stiffness_composite(w, y, z["Km_hat"], th))
    box = boxes(th, th["bs_box"])

    ts = th["Ts"]
    z_next = ca.vertcat(projected_euler(z["P_hat"], rate_p, box["P"], ts),
                        projected_euler(z["Kinv_hat"], rate_kinv, box["Kinv"], ts),
                        projected_euler(z["Km_hat"], rate_k, box["K"], ts),
                        filt["d_c"] + ts * filt["v_c"], filt["v_c"] + ts * law["dvc"], ca.DM(1), ident["filters_next"])
    return ctx.fn(f"{controller.name}_step", sample.inputs,
                  {"tau": tau, "z_next": z_next, "stage": ca.DM(0), "qmd": q + virtual["delta"], "s": virtual["s"],
                   "sm": law["r"]})
