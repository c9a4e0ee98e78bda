"""Stage 3 (laws): the symbolic inputs of one controller step, split into named fields.

    <robot>_<controller>_step(y, ref, z, theta) -> (tau, z_next, stage, qmd, s, sm)

y = [q, q', q_m, q_m'] are the measurements at t_k, ref = [q_d, q_d', q_d'', q_d''', q_d''''] the
reference at t_k, z the controller's state and theta its settings, each laid out by the
controller's own fields (its spec in controllers/: `state_fields`, `setting_fields`).
"""

from __future__ import annotations

import casadi as ca

from .context import REFERENCE_INPUTS, SX, LawContext

Fields = tuple[tuple[str, int], ...]


def split(vector: SX, fields: Fields) -> dict[str, SX]:
    out, k = {}, 0
    for name, size in fields:
        out[name] = vector[k:k + size]
        k += size
    return out


class Sample:
    """y, ref, z and theta of one step as symbols, and their fields by name."""

    def __init__(self, ctx: LawContext, state: Fields, settings: Fields, vec=None):
        n, vec = ctx.n, vec or ctx.vec  # `vec`: ctx.matrix_vec for a step built as MX in the C form
        self.inputs = {"y": vec("y", 4 * n), "ref": vec("ref", 5 * n),
                       "z": vec("z", sum(s for _, s in state)),
                       "theta": vec("theta", sum(s for _, s in settings))}
        self.ref = {k: self.inputs["ref"][i * n:(i + 1) * n] for i, k in enumerate(REFERENCE_INPUTS)}
        self.z = split(self.inputs["z"], state)
        self.theta = split(self.inputs["theta"], settings)


def saturate(tau: SX, limit: SX) -> SX:
    """The actuator limit: each tau_i clipped to [-limit_i, limit_i] (limit_i = +inf: unchanged)."""
    return ca.fmin(ca.fmax(tau, -limit), limit)
