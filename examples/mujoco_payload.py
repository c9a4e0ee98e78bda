"""The generated controller driving MuJoCo with a payload it does not know about.

Loads a package's own MJCF model (`<package>/<robot>.xml`), adds a payload body to the last
link with MuJoCo's model editing (MjSpec), and runs the package's `Controller` against it at Ts
with zero-order hold: q, q', q_m, q_m' read from MuJoCo each sample, tau written to the motor
actuators `<joint>_motor`, MuJoCo's RK4 in between.  Prints the final tracking error with and
without the payload.  Needs `pip install 'flexjoint_gen[mujoco]'`.

    python examples/mujoco_payload.py [generated/planar_2r] [--mass 0.5] [--t-end 5] [--controller pd_gravity]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mujoco
import numpy as np


def run(package: Path, payload: float, t_end: float, controller: str, substeps: int = 10) -> float:
    sys.path.insert(0, str(package.parent))
    pkg = __import__(package.name)
    names = list(pkg.JOINT_NAMES)
    spec = mujoco.MjSpec.from_file(str(package / f"{package.name}.xml"))
    if payload > 0:
        tip = spec.body(f"{names[-1]}_link")
        body = tip.add_body(name="payload", pos=[0.1, 0.0, 0.0])
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.04, 0, 0], contype=0, conaffinity=0)
        body.mass, body.inertia, body.explicitinertial = payload, [1e-4] * 3, True
    model = spec.compile()
    ctl = pkg.Controller(controller)
    model.opt.timestep = ctl.Ts / substeps
    data = mujoco.MjData(model)
    link = [model.joint(n) for n in names]
    rotor = [model.joint(f"{n}_motor") for n in names]
    actuators = [model.actuator(f"{n}_motor").id for n in names]
    target = np.full(len(names), 0.5)
    ref = np.vstack([target, np.zeros((4, len(names)))])  # regulation: q_d = 0.5 rad, derivatives 0
    for _ in range(int(round(t_end / ctl.Ts))):
        q = np.array([data.qpos[j.qposadr[0]] for j in link])
        dq = np.array([data.qvel[j.dofadr[0]] for j in link])
        qm = np.array([data.qpos[j.qposadr[0]] for j in rotor])
        dqm = np.array([data.qvel[j.dofadr[0]] for j in rotor])
        data.ctrl[actuators] = ctl.step(q, dq, qm, dqm, ref)
        for _ in range(substeps):
            mujoco.mj_step(model, data)
    q = np.array([data.qpos[j.qposadr[0]] for j in link])
    return float(np.max(np.abs(q - target)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("package", nargs="?", default="generated/planar_2r")
    parser.add_argument("--mass", type=float, default=0.5, help="payload mass in kg")
    parser.add_argument("--t-end", type=float, default=5.0)
    parser.add_argument("--controller", default="pd_gravity")
    args = parser.parse_args()
    package = Path(args.package).resolve()
    for mass in (0.0, args.mass):
        error = run(package, mass, args.t_end, args.controller)
        print(f"payload {mass:g} kg: final max |q - q_d| = {error:.3g} rad after {args.t_end:g} s ({args.controller})")


if __name__ == "__main__":
    main()
