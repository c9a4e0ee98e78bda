"""Identification stage 5: the physically consistent fit, per body a mass, centre of mass and inertia.

A body's 10 inertial parameters (about its joint frame's origin: inertia I_o, first moment h = m c,
mass m) are physically realisable exactly when its pseudo-inertia

    J = [[Sigma, h], [h^T, m]],   Sigma = 1/2 tr(I_o) 1 - I_o   (the second moments of the mass)

is positive semidefinite (Wensing, Kim, Slotine, "Linear matrix inequalities for physically
consistent inertial parameter identification", 2017): m >= 0, and the inertia about the centre of
mass meets the triangle inequalities.  The log-Cholesky parametrisation (Rucker, Wensing,
"Smooth parameterization of rigid-body inertia", 2022) writes J = U U^T with

    U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3], [0, 0, 0, 1]],

10 unconstrained numbers per body, every value a consistent body.  The fit minimises the weighted
least-squares cost of least_squares.py (its normal equations) over these, the viscous and Coulomb
coefficients (bounded >= 0) and the offsets, with CasADi's ipopt, plus a prior PRIOR_WEIGHT times
the squared distance to the description's bodies (each parameter in units of its body's mass and
size): weak beside the data on every excited direction, it decides the directions the data leave
free (the raw parameters that never reach the base ones among them).  Started from the description
and from the raw parameters nearest to it that reproduce the least-squares base values (each made
consistent by clipping J's eigenvalues); the better end wins.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description import Body
from ..symbolic.newton_euler import inertial_parameter_values
from .least_squares import Fit
from .observation import Observation

PRIOR_WEIGHT = 1.0  # in samples' worth of weighted squared residual per unit parameter change
MIN_EIGENVALUE = 1e-9  # clip of a start's pseudo-inertia eigenvalues (relative to its largest)
SIZE_FLOOR = 0.05  # m: smallest body size used to scale the prior
MAX_ITERATIONS = 300
BOUNDARY_WEIGHT = 1e-6  # on the log coordinates: a body at the PSD boundary (a thin rod) no longer drifts to -inf


@dataclass(frozen=True)
class ConsistentFit:
    """Per-body raw inertial parameters (n, 10), friction and offsets, and the base values they give."""

    bodies: np.ndarray  # (n, 10) in INERTIAL_PARAMETERS order
    viscous: np.ndarray
    coulomb: np.ndarray
    offsets: np.ndarray
    beta: np.ndarray  # the same parameters as the least-squares fit (rigid base, F_v, F_c, offsets)
    cost: float  # weighted cost per row (1 = residuals at the noise level)
    least_squares_cost: float
    solver_status: str


def pseudo_inertia(p: np.ndarray) -> np.ndarray:
    """J (4x4) of one body's 10 inertial parameters [XX XY XZ YY YZ ZZ MX MY MZ M] about the frame origin."""
    xx, xy, xz, yy, yz, zz, mx, my, mz, m = p
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    return np.block([[sigma, np.array([[mx], [my], [mz]])], [np.array([[mx, my, mz]]), np.array([[m]])]])


def body_of(p: np.ndarray) -> Body:
    """A body (mass, centre of mass, inertia about it) from its 10 parameters about the frame origin."""
    m = float(p[9])
    com = np.asarray(p[6:9], dtype=float) / m if m > 0 else np.zeros(3)
    xx, xy, xz, yy, yz, zz = p[:6]
    origin = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)
    return Body(m, com, origin - m * (float(com @ com) * np.eye(3) - np.outer(com, com)))


def parameters_of(j) -> list:
    """Inverse of pseudo_inertia, for numpy or CasADi entries: I_o = tr(Sigma) 1 - Sigma."""
    trace = j[0, 0] + j[1, 1] + j[2, 2]
    return [trace - j[0, 0], -j[0, 1], -j[0, 2], trace - j[1, 1], -j[1, 2], trace - j[2, 2],
            j[0, 3], j[1, 3], j[2, 3], j[3, 3]]


def log_cholesky(theta):
    """U of the module docstring from theta = [alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3] (CasADi)."""
    alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3 = (theta[k] for k in range(10))
    zero = ca.SX(0)
    u = ca.vertcat(ca.horzcat(ca.exp(d1), s12, s13, t1), ca.horzcat(zero, ca.exp(d2), s23, t2),
                   ca.horzcat(zero, zero, ca.exp(d3), t3), ca.horzcat(zero, zero, zero, ca.SX(1)))
    return ca.exp(alpha) * u


def theta_of(p: np.ndarray) -> np.ndarray:
    """log-Cholesky coordinates of one body's parameters, its pseudo-inertia first clipped to positive definite."""
    j = pseudo_inertia(p)
    values, vectors = np.linalg.eigh(j)
    floor = MIN_EIGENVALUE * max(values.max(), 1e-12)
    j = (vectors * np.maximum(values, floor)) @ vectors.T
    # J = U U^T with U upper triangular: flip, Cholesky, flip back
    flip = np.eye(4)[::-1]
    u = flip @ np.linalg.cholesky(flip @ j @ flip) @ flip
    alpha = np.log(u[3, 3])
    u = u / u[3, 3]
    return np.array([alpha, np.log(u[0, 0]), np.log(u[1, 1]), np.log(u[2, 2]), u[0, 1], u[1, 2], u[0, 2],
                     u[0, 3], u[1, 3], u[2, 3]])


def prior_scales(bodies: np.ndarray) -> np.ndarray:
    """Per body and parameter, the unit of the prior: inertia m L^2, first moment m L, mass m."""
    out = []
    for p in bodies:
        m = max(abs(p[9]), 1e-3)
        size = max(float(np.linalg.norm(p[6:9])) / m, SIZE_FLOOR)
        out.append([m * size**2] * 6 + [m * size] * 3 + [m])
    return np.array(out)


def consistent_fit(observation: Observation, ls: Fit, prior_weight: float = PRIOR_WEIGHT) -> ConsistentFit:
    """The physically consistent fit of the module docstring, on the least-squares fit's weighted cost."""
    n, r = observation.n, observation.n_rigid
    slots = observation.body_slots()
    description = np.array([[observation.model.raw_values[observation.raw_inertial[s]] if s is not None else 0.0
                             for s in body] for body in slots])
    _fill_absent(description, observation)
    scales = prior_scales(description)
    theta = ca.SX.sym("theta", 10 * n)
    friction = ca.SX.sym("friction", 2 * n)
    offsets = ca.SX.sym("offsets", n)
    bodies = []
    for j in range(n):
        u = log_cholesky(theta[10 * j:10 * (j + 1)])
        bodies.append(ca.vertcat(*parameters_of(u @ u.T)))
    raw = ca.vertcat(*[bodies[j][k] for j in range(n) for k, s in enumerate(slots[j]) if s is not None])
    order = [s for body in slots for s in body if s is not None]
    grouping = observation.grouping[:, order]
    beta = ca.vertcat(ca.mtimes(ca.DM(grouping), raw), friction, offsets)
    rows = ls.samples * n
    data = (ca.bilin(ca.DM(ls.normal_matrix), beta, beta) - 2 * ca.dot(ca.DM(ls.normal_rhs), beta)
            + ls.weighted_tau_square) / rows
    deviation = (ca.vertcat(*bodies) - description.ravel()) / scales.ravel()
    logs = ca.vertcat(*[theta[10 * j + k] for j in range(n) for k in range(4)])  # alpha, d1..d3 per body
    objective = data + prior_weight / rows * ca.sumsqr(deviation) + BOUNDARY_WEIGHT / rows * ca.sumsqr(logs)
    x = ca.vertcat(theta, friction, offsets)
    solver = ca.nlpsol("consistent", "ipopt", {"x": x, "f": objective},
                       {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                        "ipopt.max_iter": MAX_ITERATIONS,
                        "ipopt.tol": 1e-9, "ipopt.acceptable_tol": 1e-3, "ipopt.acceptable_iter": 10,
                        "ipopt.acceptable_obj_change_tol": 1e-10})
    lower = np.concatenate([-np.inf * np.ones(10 * n), np.zeros(2 * n), -np.inf * np.ones(n)])
    best = None
    for start in _starts(observation, ls, description, grouping, order):
        x0 = np.concatenate([np.concatenate([theta_of(b) for b in start]),
                             np.maximum(ls.values[r:r + 2 * n], 0.0), ls.values[r + 2 * n:]])
        solution = solver(x0=x0, lbx=lower)
        if best is None or float(solution["f"]) < float(best[0]["f"]):
            best = (solution, solver.stats()["return_status"])
    solution, status = best
    evaluate = ca.Function("evaluate", [x], [ca.vertcat(*bodies), beta])
    x_value = np.array(solution["x"]).ravel()
    x_value[10 * n:12 * n] = np.maximum(x_value[10 * n:12 * n], 0.0)  # ipopt may end 1e-9 outside a bound
    values, beta_value = (np.array(v).ravel() for v in evaluate(x_value))
    beta_value = np.asarray(beta_value)
    return ConsistentFit(values.reshape(n, 10), beta_value[r:r + n], beta_value[r + n:r + 2 * n],
                         beta_value[r + 2 * n:], beta_value, ls.weighted_cost(beta_value) / rows,
                         ls.weighted_cost(ls.values) / rows, status)


def _fill_absent(description: np.ndarray, observation: Observation) -> None:
    """Parameters the regressor dropped (no column, or zero by symmetry) keep the description's body value."""
    for j, joint in enumerate(observation.model.robot.joints):
        full = inertial_parameter_values(joint.body)
        for k, slot in enumerate(observation.body_slots()[j]):
            if slot is None:
                description[j, k] = full[k]


def _starts(observation, ls, description, grouping, order) -> list[np.ndarray]:
    """The description, and the raw set nearest to it whose base values are the least-squares ones."""
    flat = description.ravel().copy()
    index = [j * 10 + k for j, body in enumerate(observation.body_slots()) for k, s in enumerate(body)
             if s is not None]
    raw = flat[index]
    target = ls.values[:observation.n_rigid]
    nearest = raw + np.linalg.pinv(grouping) @ (target - grouping @ raw)
    moved = flat.copy()
    moved[index] = nearest
    return [description, moved.reshape(description.shape)]
