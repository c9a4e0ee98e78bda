"""Stage 3 (laws): the flexible-joint plant (eqs 1-2) and D, C, G of eq 1, read off the linear map Y P.

The plant's link side is the symbolic stage's forward dynamics (the Articulated-Body Algorithm,
symbolic/articulated.py: O(n), no D(q) formed or solved), under the spring torque -K (q - q_m).

D = d(YP)/dq''_ref, C = d(YP)/dq'_ref - F_l, G = YP at zero velocities and
accelerations; exact, since YP is linear in q''_ref and q'_ref
(symbolic/newton_euler.py); F_l = d(YP)/dq'_ref at q' = 0, since C is linear in
q'.  Every one takes the base parameters P as an input (the description's
values are the package's BASE_PARAMETER_VALUES), so perturbed arms need no new
package.  x = [q, q', q_m, q_m'].

The regressor and the torque Y P are the shared sub-Functions of every law (context.py).
"""

from __future__ import annotations

import casadi as ca

from .context import SX, LawContext, Terms, split_state

REGRESSOR_INPUTS = ("q", "dq", "dq_ref", "ddq_ref")


def _regressor_terms(ctx: LawContext) -> Terms:
    i = {k: ctx.vec(k) for k in REGRESSOR_INPUTS}
    return i, {"Y": ctx.regressor(*i.values())}


def _torque_terms(ctx: LawContext) -> Terms:
    i = {k: ctx.vec(k) for k in REGRESSOR_INPUTS} | {"P": ctx.vec("P", ctx.r)}
    y = regressor(ctx)(*(i[k] for k in REGRESSOR_INPUTS))
    return i, {"tau": y @ i["P"]}


def regressor(ctx: LawContext) -> ca.Function:
    """Y(q, q', q'_ref, q''_ref) over the base parameters (shared: every other law calls it)."""
    return ctx.shared("regressor", _regressor_terms)


def torque(ctx: LawContext) -> ca.Function:
    """Y(q, q', q'_ref, q''_ref) P = D q''_ref + C q'_ref + G + F_l q'_ref (shared, not in the package contract)."""
    return ctx.shared("torque", _torque_terms)


def linear_part(ctx: LawContext, q: SX, dq: SX, p: SX, wrt: str) -> SX:
    """d(Y P)/d`wrt` (n x n) for `wrt` = dq_ref or ddq_ref, at q'_ref = q''_ref = 0.

    Exact for any q'_ref, q''_ref since Y P is linear in both.  One call of the n-direction forward
    derivative (identity seeds), not n one-direction calls.
    """
    f = torque(ctx)
    zero = SX.zeros(ctx.n)
    seeds = [SX.zeros(f.size1_in(k), ctx.n) for k in range(f.n_in())]
    seeds[f.index_in(wrt)] = SX.eye(ctx.n)
    # forward mode does not read the nominal output: zeros of its shape
    return f.forward(ctx.n)(q, dq, zero, zero, p, zero, *seeds)


def rigid_terms(ctx: LawContext, q: SX, dq: SX, p: SX) -> tuple[SX, SX]:
    """D(q) and h = C(q,q')q' + G(q) + F_l q' of eq 1, from Y P (linear in q''_ref)."""
    zero = SX.zeros(ctx.n)
    d = linear_part(ctx, q, zero, p, "ddq_ref")
    h = torque(ctx)(q, dq, dq, zero, p)
    return d, h


def plant(ctx: LawContext) -> ca.Function:
    """Eqs 1-2: x' for x = [q, q', q_m, q_m'], true base parameters P and K, D_m, B_m."""
    i = {"x": ctx.vec("x", 4 * ctx.n), "tau": ctx.vec("tau"), "P": ctx.vec("P", ctx.r),
         "K": ctx.vec("K"), "Dm": ctx.vec("Dm"), "Bm": ctx.vec("Bm")}
    q, dq, qm, dqm = split_state(i["x"], ctx.n)
    spring = i["K"] * (q - qm)
    ddq = ctx.forward_dynamics(q, dq, -spring, i["P"])
    ddqm = (i["tau"] - i["Bm"] * dqm + spring) / i["Dm"]
    return ctx.fn("plant", i, {"dx": ca.vertcat(dq, ddq, dqm, ddqm)})


def inertia(ctx: LawContext) -> ca.Function:
    """D(q) for base parameters P."""
    i = {"q": ctx.vec("q"), "P": ctx.vec("P", ctx.r)}
    d, _ = rigid_terms(ctx, i["q"], SX.zeros(ctx.n), i["P"])
    return ctx.fn("inertia", i, {"D": d})


def coriolis(ctx: LawContext) -> ca.Function:
    """C(q, q') with property P2 (D' - 2C skew-symmetric): d(Y P)/dq'_ref - F_l; G and D q''_ref do not depend
    on q'_ref."""
    i = {"q": ctx.vec("q"), "dq": ctx.vec("dq"), "P": ctx.vec("P", ctx.r)}
    c = linear_part(ctx, i["q"], i["dq"], i["P"], "dq_ref")
    friction = linear_part(ctx, i["q"], SX.zeros(ctx.n), i["P"], "dq_ref")  # F_l: C(q, 0) = 0
    return ctx.fn("coriolis", i, {"C": c - friction})


def gravity_terms(ctx: LawContext, q: SX, p: SX) -> SX:
    """G(q) of eq 1 for base parameters p: Y P at zero velocities and accelerations."""
    zero = SX.zeros(ctx.n)
    return torque(ctx)(q, zero, zero, zero, p)


def gravity(ctx: LawContext) -> ca.Function:
    """G(q) for base parameters P."""
    i = {"q": ctx.vec("q"), "P": ctx.vec("P", ctx.r)}
    return ctx.fn("gravity", i, {"G": gravity_terms(ctx, i["q"], i["P"])})
