"""Stage 3 (laws): the flexible-joint plant (eqs 1-2) and D, C, G and the bias h = C q' + G of eq 1.

The plant's link side is the symbolic stage's forward dynamics (the Articulated-Body Algorithm,
symbolic/articulated.py: O(n), no D(q) formed or solved), under the spring torque -K (q - q_m).

D, G and h are the symbolic stage's recursions on the same frames and raw parameters
(symbolic/recursive.py: composite-rigid-body D, Newton-Euler h, G from the composite first
moments) and C = 1/2 dh/dq', not derivatives of Y P: the same values as d(YP)/dq''_ref,
d(YP)/dq'_ref - F_l and YP at rest, with a fraction of the instructions.  Every one takes the
base parameters P as an input (the description's values are the package's BASE_PARAMETER_VALUES),
so perturbed arms need no new package.  x = [q, q', q_m, q_m'].

The regressor, Y P with Y^T s, the inverse dynamics, h and G are shared sub-Functions (context.py).
"""

from __future__ import annotations

import casadi as ca

from .context import SX, LawContext, Terms, split_state

REGRESSOR_INPUTS = ("q", "dq", "dq_ref", "ddq_ref")


def _regressor_terms(ctx: LawContext) -> Terms:
    i = {k: ctx.vec(k) for k in REGRESSOR_INPUTS}
    return i, {"Y": ctx.regressor(*i.values())}


def _ybar_products_terms(ctx: LawContext) -> Terms:
    i = {k: ctx.vec(k) for k in REGRESSOR_INPUTS} | {"P": ctx.vec("P", ctx.r), "s": ctx.vec("s")}
    y = regressor(ctx)(*(i[k] for k in REGRESSOR_INPUTS))
    return i, {"tau": y @ i["P"], "Yts": y.T @ i["s"]}


def ybar_products(ctx: LawContext) -> ca.Function:
    """Y(q, q', q'_ref, q''_ref) P = D q''_ref + C q'_ref + G + F_l q'_ref and Y^T s, what every law takes from
    the regressor, Ybar of eq 37 at q'_ref = eta (shared, not in the package contract: the n x r Y never
    reaches a law, and one Y serves both)."""
    return ctx.shared("ybar_products", _ybar_products_terms)


def regressor(ctx: LawContext) -> ca.Function:
    """Y(q, q', q'_ref, q''_ref) over the base parameters (shared: every other law calls it)."""
    return ctx.shared("regressor", _regressor_terms)


def _inverse_dynamics_terms(ctx: LawContext) -> Terms:
    i = {"q": ctx.vec("q"), "dq": ctx.vec("dq"), "ddq": ctx.vec("ddq"), "P": ctx.vec("P", ctx.r)}
    return i, {"tau": ctx.rigid_body["inverse_dynamics"](*i.values())}


def inverse_dynamics(ctx: LawContext) -> ca.Function:
    """D(q) q'' + C(q, q') q' + G(q) + F_l q' + F_c tanh(q' / v_s), eq 1's rigid part (recursive Newton-Euler:
    the value of Y(q, q', q', q'') P; shared: eq 34 and its time derivatives call it)."""
    return ctx.shared("inverse_dynamics", _inverse_dynamics_terms)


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
    """D(q) for base parameters P (composite-rigid-body algorithm)."""
    i = {"q": ctx.vec("q"), "P": ctx.vec("P", ctx.r)}
    return ctx.fn("inertia", i, {"D": ctx.rigid_body["inertia"](i["q"], i["P"])})


def _bias_terms(ctx: LawContext) -> Terms:
    i = {"q": ctx.vec("q"), "dq": ctx.vec("dq"), "P": ctx.vec("P", ctx.r)}
    return i, {"h": ctx.rigid_body["bias"](i["q"], i["dq"], i["P"])}


def bias(ctx: LawContext) -> ca.Function:
    """h = C(q, q') q' + G(q) of eq 1 for base parameters P (recursive Newton-Euler at q'' = 0), no friction
    (shared: C is its derivative)."""
    return ctx.shared("bias", _bias_terms)


def coriolis(ctx: LawContext) -> ca.Function:
    """C(q, q') = 1/2 dh/dq' (the Christoffel C, property P2; symbolic/recursive.py).

    One call of the n-direction forward derivative of h, seeded with 1/2 times the identity (the
    derivative is linear in its seeds), not n one-direction calls.
    """
    i = {"q": ctx.vec("q"), "dq": ctx.vec("dq"), "P": ctx.vec("P", ctx.r)}
    f = bias(ctx)
    seeds = [SX.zeros(f.size1_in(k), ctx.n) for k in range(f.n_in())]
    seeds[f.index_in("dq")] = 0.5 * SX.eye(ctx.n)
    # forward mode does not read the nominal output: zeros of its shape
    return ctx.fn("coriolis", i, {"C": f.forward(ctx.n)(i["q"], i["dq"], i["P"], SX.zeros(ctx.n), *seeds)})


def _gravity_terms(ctx: LawContext) -> Terms:
    i = {"q": ctx.vec("q"), "P": ctx.vec("P", ctx.r)}
    return i, {"G": ctx.rigid_body["gravity"](i["q"], i["P"])}


def gravity(ctx: LawContext) -> ca.Function:
    """G(q) for base parameters P, the subtrees' weights (shared: the gravity-compensating controller calls it)."""
    return ctx.shared("gravity", _gravity_terms)


def gravity_terms(ctx: LawContext, q: SX, p: SX) -> SX:
    """G(q) of eq 1 for base parameters p."""
    return gravity(ctx)(q, p)
