"""Run a generated controller in your own real-time loop: only casadi and numpy, no flexjoint_gen.

Every `ctl.Ts` seconds: read q, q', q_m, q_m', call `ctl.step` (one sample of the
whole two-stage controller: stage choice, torque, estimate update) and send tau.
Here the package's own plant Function, integrated with RK4, stands in for the robot.

    python examples/embed_controller.py generated/single_link --t-end 10
"""

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np


def import_generated(path: str):
    """Import generated/<name> as a module (or `import <name>` with generated/ on sys.path)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(path.name, path / "__init__.py",
                                                  submodule_search_locations=[str(path)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.name] = module
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("package", help="directory of a generated package, e.g. generated/single_link")
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--target", type=float, default=0.5, help="regulation target of every joint [rad]")
    args = parser.parse_args(argv)

    robot = import_generated(args.package)
    ctl = robot.Controller()  # the description's settings; e.g. Controller(switching="hysteresis", kv1=2.0)
    plant = robot.functions()[f"{robot.NAME}_plant"]
    n, h = robot.N_JOINTS, ctl.Ts / 10
    ref = np.zeros((5, n))
    ref[0] = args.target  # q_d; its derivatives are zero for a constant target
    x = np.zeros(4 * n)  # the "robot": [q, q', q_m, q_m'] at rest
    truth = {"P": robot.BASE_PARAMETER_VALUES, "K": robot.STIFFNESS, "Dm": robot.MOTOR_INERTIA,
             "Bm": robot.MOTOR_DAMPING}
    for _ in range(round(args.t_end / ctl.Ts)):
        q, dq, qm, dqm = np.split(x, 4)
        tau = ctl.step(q, dq, qm, dqm, ref)  # the controller: one call per sample
        for _ in range(10):  # the robot: tau held for Ts (zero-order hold)
            def f(z):
                return np.array(plant(x=z, tau=tau, **truth)["dx"]).ravel()
            k1 = f(x)
            k2 = f(x + h / 2 * k1)
            k3 = f(x + h / 2 * k2)
            k4 = f(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    error = np.abs(args.target - x[:n]).max()
    print(f"{robot.NAME}: final link error {error:.2e} rad after {args.t_end:g} s at Ts = {ctl.Ts:g} s; "
          f"stage {ctl.stage:g}; K_l^ = {np.round(ctl.Kl_hat, 4).tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
