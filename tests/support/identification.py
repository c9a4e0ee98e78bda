"""Synthetic identification logs for tests: an exciting trajectory, the generated plant along it, a messy logger."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import ROBOTS, generated

from flexjoint_gen.description import load_robot
from flexjoint_gen.identification import excite, synthetic
from flexjoint_gen.identification.observation import Observation, derive_model

_CACHE: dict = {}


def observation_of(name: str) -> Observation:
    if name not in _CACHE:
        _CACHE[name] = Observation(derive_model(load_robot(ROBOTS / f"{name}.toml")))
    return _CACHE[name]


def plant_motion(name: str, settings: excite.Excitation) -> synthetic.Motion:
    """The generated package's plant driven along an optimised exciting trajectory (1 kHz)."""
    key = (name, settings)
    if key not in _CACHE:
        obs = observation_of(name)
        coefficients, _ = excite.optimise(obs, settings)
        middle, _ = excite.joint_ranges(obs)
        t, q, dq, ddq = excite.trajectory_rows(coefficients, settings, middle, 1e-3)
        pkg = generated(name)
        plant = pkg.functions()[f"{name}_plant"]
        flex = {"K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
        _CACHE[key] = synthetic.simulate_plant(plant, obs, pkg.BASE_PARAMETER_VALUES, flex, t, q, dq, ddq)
    return _CACHE[key]


def write_messy_log(path: Path, name: str, settings: excite.Excitation, seed: int,
                    mess: synthetic.Mess = synthetic.Mess(), offsets: np.ndarray | None = None) -> np.ndarray:
    """A messy CSV log of the plant motion at `path`; returns the torque offsets the logger added."""
    motion = plant_motion(name, settings)
    rng = np.random.default_rng(seed)
    header, rows, offsets = synthetic.messy_log(motion, tuple(generated(name).JOINT_NAMES), rng, mess, offsets)
    synthetic.write_csv(path, header, rows)
    return offsets
