"""Stage 3 (laws): the flexible-joint plant (eqs 1-2) and D, C, G of eq 1, read off the linear map Y P.

D = d(YP)/dq''_ref, C = d(YP)/dq'_ref - F_l, G = YP at zero velocities and
accelerations; exact, since YP is linear in q''_ref and q'_ref
(symbolic/newton_euler.py).  x = [q, q', q_m, q_m'].
"""

from __future__ import annotations

import casadi as ca

from .context import SX, LawContext, split_state


def rigid_terms(ctx: LawContext, q: SX, dq: SX, p: SX) -> tuple[SX, SX]:
    """D(q) and h = C(q,q')q' + G(q) + F_l q' of eq 1, from Y P (linear in q''_ref)."""
    a = SX.sym("a", ctx.n)
    d = ca.jacobian(ctx.regressor(q, SX.zeros(ctx.n), SX.zeros(ctx.n), a) @ p, a)
    h = ctx.regressor(q, dq, dq, SX.zeros(ctx.n)) @ p
    return d, h


def plant(ctx: LawContext) -> ca.Function:
    """Eqs 1-2: x' for x = [q, q', q_m, q_m'], true base parameters P and K, D_m, B_m."""
    i = {"x": ctx.vec("x", 4 * ctx.n), "tau": ctx.vec("tau"), "P": ctx.vec("P", ctx.r),
         "K": ctx.vec("K"), "Dm": ctx.vec("Dm"), "Bm": ctx.vec("Bm")}
    q, dq, qm, dqm = split_state(i["x"], ctx.n)
    d, h = rigid_terms(ctx, q, dq, i["P"])
    spring = i["K"] * (q - qm)
    ddq = ca.solve(d, -h - spring)
    ddqm = (i["tau"] - i["Bm"] * dqm + spring) / i["Dm"]
    return ctx.fn("plant", i, {"dx": ca.vertcat(dq, ddq, dqm, ddqm)})


def inertia(ctx: LawContext) -> ca.Function:
    q = ctx.vec("q")
    d, _ = rigid_terms(ctx, q, SX.zeros(ctx.n), SX(ctx.base_values))
    return ctx.fn("inertia", {"q": q}, {"D": d})


def coriolis(ctx: LawContext) -> ca.Function:
    """C(q, q') with property P2 (ERRATA 1): d(Y P)/dq'_ref - F_l; G and D q''_ref do not depend on q'_ref."""
    q, dq, vr = ctx.vec("q"), ctx.vec("dq"), SX.sym("vr", ctx.n)
    c = ca.jacobian(ctx.regressor(q, dq, vr, SX.zeros(ctx.n)) @ SX(ctx.base_values), vr)
    return ctx.fn("coriolis", {"q": q, "dq": dq}, {"C": c - ca.diag(SX(ctx.link_damping))})


def gravity_terms(ctx: LawContext, q: SX, p: SX) -> SX:
    """G(q) of eq 1 for base parameters p: Y P at zero velocities and accelerations."""
    zero = SX.zeros(ctx.n)
    return ctx.regressor(q, zero, zero, zero) @ p


def gravity(ctx: LawContext) -> ca.Function:
    q = ctx.vec("q")
    return ctx.fn("gravity", {"q": q}, {"G": gravity_terms(ctx, q, SX(ctx.base_values))})


def regressor(ctx: LawContext) -> ca.Function:
    i = {k: ctx.vec(k) for k in ("q", "dq", "dq_ref", "ddq_ref")}
    return ctx.fn("regressor", i, {"Y": ctx.regressor(*i.values())})
