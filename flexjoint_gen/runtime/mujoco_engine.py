"""Runtime: the package's sampled controller driving MuJoCo's model of the arm (`engine="mujoco"`).

The plant is the package's own MJCF model, `<package>/<robot>.xml` (written by `generate`:
link joints named as JOINT_NAMES, rotor hinges `<joint>_motor`, springs as fixed tendons
`<joint>_spring`, motor actuators `<joint>_motor`; codegen/mjcf_model.py), so this module
needs nothing of the generator.  Each sample calls the package's step Function
`<robot>_<controller>_step` by input name (what `Controller.step` calls), holds its torque on
the motor actuators (zero-order hold) and lets MuJoCo's RK4 take `substeps` steps of
Ts / substeps: the same loop as the Python reference engine (simulate.py), MuJoCo in place of
the package's plant Function.  A different true stiffness (`plant={"K": ...}`) is set on the
tendons; a different true P cannot be set on MuJoCo's bodies and is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..toolchain import mujoco_module
from .engine import CHUNK, leaves_bounds
from .package import coulomb_entries
from .references import sample_rows
from .step import LOG_FIELDS, Layout


def package_mjcf(pkg) -> Path:
    """The package's MJCF model of its flexible-joint arm."""
    path = Path(pkg.__file__).parent / f"{pkg.NAME}.xml"
    if not path.is_file():
        raise ConfigError([f"engine mujoco: {path} is missing: regenerate the package (flexjoint-gen generate)"])
    return path


class MujocoArm:
    """MuJoCo's model of the package's arm, read and written as the runtime's x = [q, q', q_m, q_m']."""

    def __init__(self, pkg, h: float, stiffness=None):
        self.mujoco = mujoco_module("engine mujoco")
        self.model = self.mujoco.MjModel.from_xml_path(str(package_mjcf(pkg)))
        self.model.opt.timestep = h
        self.model.opt.integrator = int(self.mujoco.mjtIntegrator.mjINT_RK4)
        self.data = self.mujoco.MjData(self.model)
        names = list(pkg.JOINT_NAMES)
        joint = self.mujoco.mjtObj.mjOBJ_JOINT
        link = [self.mujoco.mj_name2id(self.model, joint, name) for name in names]
        rotor = [self.mujoco.mj_name2id(self.model, joint, f"{name}_motor") for name in names]
        self.qpos = np.array([self.model.jnt_qposadr[j] for j in link + rotor])
        self.qvel = np.array([self.model.jnt_dofadr[j] for j in link + rotor])
        self.actuators = [self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_motor")
                          for name in names]
        if stiffness is not None:
            springs = [self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_TENDON, f"{name}_spring")
                       for name in names]
            self.model.tendon_stiffness[springs] = np.asarray(stiffness, dtype=float)
        self.n = len(names)

    def set_state(self, x: np.ndarray) -> None:
        n = self.n
        self.data.qpos[self.qpos] = np.concatenate([x[:n], x[2 * n:3 * n]])
        self.data.qvel[self.qvel] = np.concatenate([x[n:2 * n], x[3 * n:]])

    def state(self) -> np.ndarray:
        n = self.n
        q, v = self.data.qpos[self.qpos], self.data.qvel[self.qvel]
        return np.concatenate([q[:n], v[:n], q[n:], v[n:]])

    def advance(self, tau: np.ndarray, steps: int) -> np.ndarray:
        """Hold `tau` on the motors for `steps` RK4 steps; the new x."""
        self.data.ctrl[self.actuators] = tau
        self.mujoco.mj_step(self.model, self.data, nstep=steps)
        return self.state()


def exported_parameters(pkg) -> np.ndarray:
    """The base parameters of the package's MJCF: the description's, without Coulomb friction (not exported)."""
    p = np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float).copy()
    p[coulomb_entries(pkg)] = 0.0
    return p


def run_mujoco(pkg, controller, substeps, x, c, refs, par, layout: Layout, plant: dict | None, progress=None):
    """(xs, cs, logs) of the sampled loop with MuJoCo as the plant (module docstring)."""
    if plant and "P" in plant and not np.array_equal(np.asarray(plant["P"], dtype=float), exported_parameters(pkg)):
        raise ConfigError(["plant: engine mujoco cannot change the true P (it is MuJoCo's bodies); "
                           "use another engine, or edit the package's MJCF"])
    truth = Layout.split(par, layout.parameter_fields)
    theta = par[layout.r + layout.n:]
    arm = MujocoArm(pkg, truth["Ts"][0] / substeps, (plant or {}).get("K"))
    arm.set_state(x)
    step = pkg.functions()[f"{pkg.NAME}_{controller}_step"]
    xs, cs, logs = [], [], []
    rows = sample_rows(refs)
    steps = rows.shape[0]
    for k in range(steps):
        xs.append(x.copy())
        cs.append(c.copy())
        out = {key: np.array(v).ravel() for key, v in step(y=x, ref=rows[k], z=c, theta=theta).items()}
        logs.append(np.concatenate([out[key] for key in LOG_FIELDS]))
        x = arm.advance(out["tau"], substeps)
        c = out["z_next"]
        if progress and (k + 1) % CHUNK == 0:
            progress((k + 1) // CHUNK, -(-steps // CHUNK))
        if leaves_bounds(x):
            break
    return np.array(xs), np.array(cs), np.array(logs)
