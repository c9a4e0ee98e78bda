"""Identification stage 7: an `Identification` -> identified.json, identified.toml, validation.json, torques.png.

identified.json holds every number (base values and standard deviations of both fits, the
consistent bodies, friction with its velocity scale, offsets, the motor side, the condition number,
what the signal processing did) and `estimates`: the base parameter vector P in the generated
package's order (`P_names`), rigid part and friction from the recommended fit, which the adaptive
controllers can start from.  identified.toml is the same as description tables; validation.json
the prediction errors; torques.png measured against predicted torques and the residuals.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..description.friction import COULOMB_PARAMETER
from ..symbolic.newton_euler import FRICTION_PARAMETER
from ..toolchain import write_atomically
from .consistent import body_of, pseudo_inertia
from .identify import Identification

FORMAT = "flexjoint_gen identified 1"


def _list(values) -> list:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def is_consistent(result: Identification) -> bool:
    """Every body's pseudo-inertia PSD (numpy's eigenvalues, -1e-9 relative) and friction >= 0."""
    fit = result.consistent
    if fit is None:
        return False
    for body in fit.bodies:
        eig = np.linalg.eigvalsh(pseudo_inertia(body))
        if eig.min() < -1e-9 * max(eig.max(), 1e-300):
            return False
    return bool(np.all(fit.viscous >= 0) and np.all(fit.coulomb >= 0))


def estimates(result: Identification) -> dict:
    """P in the package's base-parameter order: rigid base values, FV_j (and FC_j where the regressor has them)."""
    obs, beta = result.observation, result.chosen
    n, r = obs.n, obs.n_rigid
    by_name = dict(zip(obs.rigid_names, beta[:r]))
    for j in range(n):
        by_name[f"{FRICTION_PARAMETER}{j + 1}"] = beta[r + j]
        by_name[f"{COULOMB_PARAMETER}{j + 1}"] = beta[r + n + j]
    names = obs.model.base.names
    out = {"P_names": list(names), "P": [float(by_name[name]) for name in names]}
    if result.motor is not None:
        out["K"] = _list(result.motor.stiffness)
        if result.motor.motor_inertia is not None:
            out["motor_inertia"] = _list(result.motor.motor_inertia)
            out["motor_damping"] = _list(result.motor.motor_damping)
    return out


def identified(result: Identification, log_name: str) -> dict:
    obs, ls, fit = result.observation, result.least_squares, result.consistent
    n, r = obs.n, obs.n_rigid
    joints = [j.name for j in result.robot.joints]
    chosen = result.chosen
    out = {"format": FORMAT, "robot": result.robot.name, "log": log_name, "consistent": is_consistent(result),
           "fit": "consistent" if fit is not None else "least_squares",
           "condition_number": ls.condition_number, "poorly_excited": ls.poorly_excited(),
           "signals": result.signals.report, "velocity_scale": _list(obs.velocity_scale),
           "base_parameters": {"names": list(obs.rigid_names), "least_squares": _list(ls.values[:r]),
                               "std": _list(ls.std[:r]), "chosen": _list(chosen[:r])},
           "friction": [{"joint": joints[j], "viscous": float(chosen[r + j]), "coulomb": float(chosen[r + n + j]),
                         "viscous_least_squares": float(ls.values[r + j]), "viscous_std": float(ls.std[r + j]),
                         "coulomb_least_squares": float(ls.values[r + n + j]),
                         "coulomb_std": float(ls.std[r + n + j])} for j in range(n)],
           "offsets": _list(chosen[r + 2 * n:]), "offsets_std": _list(ls.std[r + 2 * n:]),
           "estimates": estimates(result)}
    if fit is not None:
        out["bodies"] = []
        for name, p in zip(joints, fit.bodies):
            body = body_of(p)
            i = body.inertia
            out["bodies"].append({"joint": name, "mass": body.mass, "com": _list(body.com),
                                  "inertia": [float(i[0, 0]), float(i[1, 1]), float(i[2, 2]), float(i[0, 1]),
                                              float(i[0, 2]), float(i[1, 2])],
                                  "pseudo_inertia_eigenvalues": _list(np.linalg.eigvalsh(pseudo_inertia(p)))})
        out["solver_status"] = fit.solver_status
    if result.motor is not None:
        m = result.motor
        out["motor"] = {key: _list(value) for key, value in vars(m).items() if value is not None}
    return out


def identified_toml(data: dict) -> str:
    """The identified values as description tables (bodies in each joint's frame, URDF convention)."""
    lines = [f"# Identified by flexjoint-gen identify from {data['log']} ({data['fit']} fit; "
             f"physically consistent: {str(data['consistent']).lower()}).",
             "# [joints.NAME] tables are description syntax (they set the per-joint values); mass, com and",
             "# inertia ([ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass) are in the joint's frame of the",
             "# URDF convention (description.export.to_urdf writes the chain so): copy them into that joint's body.",
             "# Coulomb friction uses the smooth sign tanh(v / v_s), v_s per joint: "
             f"{', '.join(f'{v:g}' for v in data['velocity_scale'])} (friction_velocity_scale).", ""]
    motor = data.get("motor", {})
    bodies = {b["joint"]: b for b in data.get("bodies", [])}
    for j, friction in enumerate(data["friction"]):
        name = friction["joint"]
        lines.append(f"[joints.{json.dumps(name)}]")
        lines.append(f"link_damping = {friction['viscous']:.6g}")
        lines.append(f"coulomb_friction = {friction['coulomb']:.6g}")
        for key, field in (("stiffness", "stiffness"), ("motor_inertia", "motor_inertia"),
                           ("motor_damping", "motor_damping")):
            if key in motor:
                lines.append(f"{field} = {motor[key][j]:.6g}  # std {motor[key + '_std'][j]:.2g}")
        if "motor_coulomb" in motor:  # identified, but not a description field: the plant has no motor-side Coulomb
            lines.append(f"# motor-side Coulomb friction = {motor['motor_coulomb'][j]:.6g} "
                         f"(std {motor['motor_coulomb_std'][j]:.2g}; not modelled by the plant)")
        if name in bodies:
            b = bodies[name]
            lines.append(f"# body: mass = {b['mass']:.6g}, com = [{', '.join(f'{c:.6g}' for c in b['com'])}], "
                         f"inertia = [{', '.join(f'{c:.6g}' for c in b['inertia'])}]")
        lines.append("")
    return "\n".join(lines)


def write_outputs(result: Identification, folder: str | Path, log_name: str) -> list[Path]:
    """Every output file into `folder` (each written atomically); returns their paths."""
    folder = Path(folder)
    data = identified(result, log_name)
    texts = {"identified.json": json.dumps(data, indent=2) + "\n", "identified.toml": identified_toml(data),
             "validation.json": json.dumps(result.errors, indent=2) + "\n"}
    paths = []
    for name, text in texts.items():
        paths.append(write_atomically(folder / name, lambda staging, text=text: staging.write_text(text,
                                                                                                  encoding="utf-8")))
    paths.append(write_atomically(folder / "torques.png", lambda staging: _figure(result, staging)))
    return paths


def _figure(result: Identification, path: Path) -> None:
    from ..plotting.torque_figures import torque_figure

    held_out = result.validation if result.validation is not None else result.signals
    obs = result.observation
    w = obs.matrix(held_out["q"], held_out["dq"], held_out["ddq"])
    torque_figure(held_out.t, held_out["tau"], w @ result.chosen, [j.name for j in result.robot.joints],
                  "validation log" if result.validation is not None else "fit log", path)
