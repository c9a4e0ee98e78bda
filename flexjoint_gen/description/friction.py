"""Stage 1 (description): the joint friction model, one definition for the plant, the regressor and identification.

Per joint, link side and motor side alike:

    tau_f(v) = F_v v + F_c tanh(v / v_s)

F_v is the viscous coefficient (link_damping F_l, motor_damping B_m), F_c >= 0 the Coulomb level
(coulomb_friction on the link side, in the plant and the regressor; identification also estimates
the motor side's, which the plant does not model yet) and v_s > 0 the velocity scale of the smooth sign
(friction_velocity_scale, rad/s or m/s).  tanh(v / v_s) reaches 0.76 F_c at v = v_s and 0.995 F_c at
3 v_s; it is smooth, so the Runge-Kutta integrators keep their order, and its slope F_c / v_s at rest
behaves as a viscous damping that the substep choice sees like any other.  The default v_s = 0.05 rad/s follows the
sigmoid friction models identified on real arms (Gaz et al., "Dynamic identification of the Franka
Emika Panda robot with retrieval of feasible parameters using penalty-based optimization",
IEEE RA-L 4(4), 2019: transition velocities of a few hundredths of a rad/s).

The Coulomb term enters the regressor with the *measured* velocity q' (column FC_j = tanh(q'_j / v_s)),
never the reference velocity: Y(q, q', q'_ref, q''_ref) P then equals eq 1's left side for the real
friction, as the linear-in-parameters property of eq 3 asks, and D, C, G read off Y P stay exact
(G is Y P at zero velocity, where tanh vanishes; C differentiates in q'_ref only).
"""

from __future__ import annotations

DEFAULT_VELOCITY_SCALE = 0.05  # rad/s (m/s for a prismatic joint)
COULOMB_PARAMETER = "FC"  # base/raw parameter names FC1..FCn, beside the viscous FV1..FVn


def coulomb_shape(velocity, scale, tanh):
    """tanh(v / v_s): the smooth sign of the Coulomb term, for any backend's tanh (numpy, SymPy, CasADi)."""
    return tanh(velocity / scale)


def friction_torque(velocity, viscous, coulomb, scale, tanh):
    """F_v v + F_c tanh(v / v_s), elementwise (module docstring)."""
    return viscous * velocity + coulomb * coulomb_shape(velocity, scale, tanh)
