"""Stage 2 (symbolic): joint-torque columns -> the regressor Y over the raw and the base parameters.

Y(q, q', q'_ref, q''_ref) P = D q''_ref + C(q, q') q'_ref + G + F_l q'_ref + F_c tanh(q' / v_s)   (P3, eq 3)

Its two uses in the paper are Y(q_d'', q_d', q_d) = Y(q_d, q_d', q_d', q_d'')
(eq 4, 34) and Ybar(q_d'', q_d', q_d, q', q) = Y(q, q', eta, eta') (eq 37).

The raw parameters are 10 inertial per body and one viscous friction per
joint, then, when the description gives Coulomb friction, one Coulomb level
FC per joint (the smooth model of description/friction.py, at the measured
velocity q': linear in F_c, zero at rest, independent of q'_ref, so D, C and G
read off Y P are unchanged); the base parameters over which Y is emitted come
from base_parameters.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..description import Robot
from ..description.friction import COULOMB_PARAMETER, coulomb_shape
from ..errors import DescriptionError
from .base_parameters import BaseParameters, Evaluate, find_base_parameters, numeric_regressor
from .kinematics import Intermediates, JointSymbols
from .newton_euler import FRICTION_PARAMETER, INERTIAL_PARAMETERS, inertial_parameter_values
from .to_casadi import SxColumns, sx_columns


@dataclass(frozen=True)
class RegressorModel:
    """Symbolic regressor over the raw and the base parameters (module docstring)."""

    robot: Robot
    symbols: JointSymbols
    definitions: list[tuple[sp.Symbol, sp.Expr]]
    raw_names: tuple[str, ...]
    raw_columns: list[list[sp.Expr]]  # raw_columns[c][k]: row k of raw column c
    raw_values: np.ndarray
    base: BaseParameters
    raw_sx: SxColumns | None = None  # the raw columns as SX (what the generator's Functions are built from)

    @property
    def n_joints(self) -> int:
        return self.robot.n_joints

    def base_columns(self) -> list[list[sp.Expr]]:
        return [self.raw_columns[c] for c in self.base.independent]

    def numeric(self, columns: list[list[sp.Expr]]) -> Evaluate:
        """These columns as a vectorised numpy function (q, dq, dq_ref, ddq_ref) -> (N, n, len(columns))."""
        return numeric_regressor(self.symbols, self.definitions, columns)


def regressor_model(robot: Robot, symbols: JointSymbols, names: Intermediates, torques) -> RegressorModel:
    """Raw columns (+ friction) from the joint-torque columns, reduced to the base parameters."""
    raw_names, raw_columns, raw_values = _raw_columns(robot, symbols, torques)
    kept = _drop_zero_parameters(robot, raw_names, raw_values, raw_columns)
    raw_names = tuple(raw_names[c] for c in kept)
    raw_columns = [raw_columns[c] for c in kept]
    raw_values = raw_values[kept]
    raw_sx = sx_columns(symbols, names.definitions, raw_columns)  # evaluated in CasADi: no SymPy printing
    base = find_base_parameters(raw_names, raw_values, robot.n_joints, raw_sx.evaluate)
    return RegressorModel(robot, symbols, names.definitions, raw_names, raw_columns, raw_values, base, raw_sx)


def _raw_columns(robot: Robot, symbols: JointSymbols, torques) -> tuple[list[str], list[list[sp.Expr]], np.ndarray]:
    n = robot.n_joints
    raw_names, columns, values = [], [], []
    for j, joint in enumerate(robot.joints):
        for name, column, value in zip(INERTIAL_PARAMETERS, torques[j], inertial_parameter_values(joint.body)):
            raw_names.append(f"{name}{j + 1}")
            columns.append(column)
            values.append(value)
        raw_names.append(f"{FRICTION_PARAMETER}{j + 1}")
        columns.append([symbols.dq_ref[j] if k == j else sp.Integer(0) for k in range(n)])
        values.append(joint.link_damping)
    if robot.has_coulomb:
        for j, joint in enumerate(robot.joints):
            raw_names.append(f"{COULOMB_PARAMETER}{j + 1}")
            shape = coulomb_shape(symbols.dq[j], sp.Float(joint.friction_velocity_scale), sp.tanh)
            columns.append([shape if k == j else sp.Integer(0) for k in range(n)])
            values.append(joint.coulomb_friction or 0.0)
    return raw_names, columns, np.array(values, dtype=float)


def _drop_zero_parameters(robot: Robot, raw_names, raw_values, raw_columns) -> list[int]:
    """Structurally absent columns, and the ones the description declares zero by symmetry."""
    problems = []
    for name in robot.zero_parameters:
        if name not in raw_names:
            problems.append(f"{robot.source}: zero_parameters: {name!r} is not a raw parameter "
                            f"(names look like {raw_names[0]}, MY1, FV2)")
            continue
        value = raw_values[raw_names.index(name)]
        if abs(value) > 1e-12:
            problems.append(f"{robot.source}: zero_parameters: {name} is {value:g} in the description, not 0")
    if problems:
        raise DescriptionError(problems)
    return [c for c, name in enumerate(raw_names)
            if name not in robot.zero_parameters and any(e != 0 for e in raw_columns[c])]
