"""Test-only shortcuts through the generator's stages."""

from __future__ import annotations

from pathlib import Path

from flexjoint_gen.description import Robot
from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.runtime.package import load_package
from flexjoint_gen.symbolic.kinematics import Intermediates, JointSymbols, motion_recursion
from flexjoint_gen.symbolic.newton_euler import joint_torque_columns
from flexjoint_gen.symbolic.regressor import RegressorModel, regressor_model

_DERIVED: dict[tuple[str, str, str], RegressorModel] = {}


def derive_regressor(robot: Robot) -> RegressorModel:
    """Symbolic Y for the robot, its raw parameter values and its base parameters (the symbolic stage).

    Derived once per description in a session: the seeded tests of one robot share it.
    """
    key = (robot.name, robot.source, robot.source_sha256)
    if key not in _DERIVED:
        _DERIVED[key] = _derive(robot)
    return _DERIVED[key]


def _derive(robot: Robot) -> RegressorModel:
    symbols = JointSymbols.make(robot.n_joints)
    names = Intermediates()
    torques = joint_torque_columns(motion_recursion(robot, symbols, names), names)
    return regressor_model(robot, symbols, names, torques)


def cached_package(path: str | Path):
    """A description's package from the (session-wide, temporary) package cache, imported."""
    return load_package(cached_package_dir(path))
