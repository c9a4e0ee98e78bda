"""Identification stage 3: filtered signals -> the observation matrix W and the measured torques, tau = W beta.

The parameters beta are, in this order,

    the rigid-body base parameters  (the symbolic stage's base parameters whose names are not
                                     friction: Gautier's grouping of the 10 inertial parameters per body)
    F_v,j   viscous friction per joint      column  q'_j
    F_c,j   Coulomb friction per joint      column  tanh(q'_j / v_s)   (description/friction.py)
    o_j     torque offset per joint         column  1

so that, stacked over the samples, the link equation of the flexible-joint model ("Adaptive Control
of Flexible Joint Robot Manipulators", Chien & Huang, eq 1, its right side being the link-side
torque K (q_m - q)) reads  tau = Y(q, q', q', q'') P + F_v q' + F_c tanh(q'/v_s) + o.
Friction is built here from the one friction model, whether or not the regressor also carries
friction columns, so identification does not depend on them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description import Robot
from ..description.friction import COULOMB_PARAMETER, DEFAULT_VELOCITY_SCALE, coulomb_shape
from ..symbolic.kinematics import Intermediates, JointSymbols, motion_recursion
from ..symbolic.newton_euler import FRICTION_PARAMETER, INERTIAL_PARAMETERS, joint_torque_columns
from ..symbolic.regressor import RegressorModel, regressor_model

FRICTION_PREFIXES = (FRICTION_PARAMETER, COULOMB_PARAMETER)
OFFSET_PARAMETER = "OFF"


def derive_model(robot: Robot) -> RegressorModel:
    """The symbolic stage on one robot: its regressor over the raw and the base parameters."""
    symbols = JointSymbols.make(robot.n_joints)
    names = Intermediates()
    torques = joint_torque_columns(motion_recursion(robot, symbols, names), names)
    return regressor_model(robot, symbols, names, torques)


def is_friction(name: str) -> bool:
    """FV1, FC2, FV3R: a friction parameter of the regressor (no inertial name starts so)."""
    return name.startswith(FRICTION_PREFIXES)


@dataclass
class Observation:
    """The rigid base columns of a robot's regressor, its grouping, and the friction/offset columns.

    The Coulomb columns use each joint's velocity scale v_s (the description's, where it gives one).
    """

    model: RegressorModel

    def __post_init__(self):
        joints = self.model.robot.joints
        self.velocity_scale = np.array([getattr(j, "friction_velocity_scale", DEFAULT_VELOCITY_SCALE) for j in joints])
        base = self.model.base
        self.rigid_rows = [k for k, name in enumerate(base.names) if not is_friction(name)]
        self.rigid_names = tuple(base.names[k] for k in self.rigid_rows)
        self.raw_inertial = [c for c, name in enumerate(self.model.raw_names) if not is_friction(name)]
        # base rigid = grouping @ raw inertial (friction raw columns never group with inertial ones)
        self.grouping = base.grouping[np.ix_(self.rigid_rows, self.raw_inertial)]
        columns = [self.model.raw_columns[base.independent[k]] for k in self.rigid_rows]
        self._evaluate = self.model.numeric(columns)

    @property
    def n(self) -> int:
        return self.model.n_joints

    @property
    def names(self) -> tuple[str, ...]:
        n = self.n
        return self.rigid_names + tuple(f"{p}{j + 1}" for p in (FRICTION_PARAMETER, COULOMB_PARAMETER,
                                                                  OFFSET_PARAMETER) for j in range(n))

    @property
    def n_rigid(self) -> int:
        return len(self.rigid_names)

    def body_slots(self) -> list[list[int | None]]:
        """Per body, for each of the 10 INERTIAL_PARAMETERS, its index among the raw inertial columns (None: absent)."""
        raw = [self.model.raw_names[c] for c in self.raw_inertial]
        return [[raw.index(f"{p}{j + 1}") if f"{p}{j + 1}" in raw else None for p in INERTIAL_PARAMETERS]
                for j in range(self.n)]

    def description_values(self) -> np.ndarray:
        """beta of the description: base values, its viscous friction F_l and Coulomb F_c, no offset."""
        rigid = self.grouping @ self.model.raw_values[self.raw_inertial]
        coulomb = [getattr(j, "coulomb_friction", None) or 0.0 for j in self.model.robot.joints]
        return np.concatenate([rigid, self.model.robot.flexibility("link_damping"), coulomb, np.zeros(self.n)])

    def matrix(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """W of shape (N, n, len(names)): rigid base columns Y(q, q', q', q''), then F_v, F_c, offset columns."""
        count, n = q.shape
        eye = np.eye(n)
        rigid = self._evaluate(q, dq, dq, ddq)
        viscous = dq[:, :, None] * eye
        coulomb = coulomb_shape(dq, self.velocity_scale, np.tanh)[:, :, None] * eye
        offset = np.broadcast_to(eye, (count, n, n))
        return np.concatenate([rigid, viscous, coulomb, offset], axis=2)
