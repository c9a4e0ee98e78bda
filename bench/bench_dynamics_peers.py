"""D(q), the bias h = C(q, q') q' + G(q), G(q) and the forward dynamics q'' here and in the CasADi peers, on the Panda
and a 15-joint chain.

Peers, each from the package index (`pip install -e '.[bench]'`; `make bench` makes the venv
.venv-bench for them, since their Pinocchio pin clashes with the test extra's):

* casadi_kin_dyn (Pinocchio templated on casadi::SX; `crba()`, `rnea()`, `aba()`);
* adam-robotics (`adam.casadi.KinDynComputations`: floating base, evaluated at the identity base
  pose and zero base velocity, joint block; no forward-dynamics row: its ABA is of the floating base);
* urdf2casadi (`URDFparser`: `get_inertia_matrix_crba`, `get_inverse_dynamics_rnea`,
  `get_gravity_rnea`, `get_forward_dynamics_aba`).

The forward dynamics q''(q, q', tau) is the plant's articulated-body algorithm (symbolic/articulated.py,
what the simulation evaluates seven times a sample), compared with the link friction of P set to zero
(the peers have none): in the "P fixed" row those terms fold away.

Every tool reads the same URDF: our description exported by `flexjoint_gen.description.export.to_urdf`
(the Panda's fingers merged into the hand, as robots/panda.toml does), with the description's
gravity.  Each Function is traced into one SX Function of (q) or (q, dq) with `casadi.cse`, the
same for everyone; ours keep their base-parameter input P (the peers bake their numbers in).
Columns: SX instructions (`n_instructions()`, the stable measure), one Python call with numpy
arguments (best of 10 x 300, us), `gcc -O1 -fPIC -shared` of CasADi's C of that Function (s), and
the largest difference to ours at 5 random states, relative to max(1, |ours|) (for our C, the
largest |C q' - (h(q, q') - h(q, 0))|).  The machine is
shared: times carry tens of percent of noise.

    python bench/bench_dynamics_peers.py [--joints 15] [--skip-gcc]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
QUANTITIES = ("inertia", "bias", "gravity", "forward")
SYMBOL = {"inertia": "M", "bias": "h = C q' + G", "gravity": "G", "coriolis": "C (n x n)",
          "forward": "q'' (ABA)"}
ORDER = (*QUANTITIES[:3], "coriolis", "forward")
ARGUMENTS = {"inertia": 1, "gravity": 1, "bias": 2, "forward": 3}  # (q), (q, dq) or (q, dq, tau)


def chain_toml(n: int) -> str:
    """A spatial DH chain of n revolute joints (twists pi/2, -pi/2, 0 in turn, offsets, full inertias)."""
    lines = [f'name = "chain{n}"', f'description = "{n}-joint spatial DH chain (bench)"', 'convention = "dh"',
             "gravity = [0.0, 0.0, -9.81]"]
    twists = (math.pi / 2, -math.pi / 2, 0.0)
    for i in range(n):
        lines += ["", "[[links]]", f'name = "joint{i + 1}"', 'type = "revolute"', f"a = {0.05 + 0.02 * (i % 3)}",
                  f"alpha = {twists[i % 3]!r}", f"d = {0.1 * ((i + 1) % 2)}", "theta_offset = 0.0",
                  f"mass = {1.0 + 0.05 * i}", "com = [0.01, -0.02, 0.05]",
                  "inertia = [0.01, 0.012, 0.008, 0.001, -0.0005, 0.0002]", "stiffness = 1000.0",
                  "motor_inertia = 0.05", "motor_damping = 0.05", "link_damping = 0.1"]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------- the tools, each as {quantity: SX Function}


def traced(n: int, m, h, g, a=None) -> dict[str, ca.Function]:
    """SX Functions of (q), (q, dq) and (q, dq, tau) from callables on SX: m(q), h(q, dq), g(q), a(q, dq, tau)."""
    q, dq, tau = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("tau", n)
    out = {"inertia": ca.Function("M", [q], [ca.cse(m(q))]),
           "bias": ca.Function("h", [q, dq], [ca.cse(h(q, dq))]),
           "gravity": ca.Function("G", [q], [ca.cse(g(q))])}
    if a is not None:
        out["forward"] = ca.Function("a", [q, dq, tau], [ca.cse(a(q, dq, tau))])
    return out


def ours(toml: Path) -> tuple[dict[str, ca.Function], np.ndarray, object]:
    from flexjoint_gen.description import load_robot
    from flexjoint_gen.description.friction import COULOMB_PARAMETER as COULOMB
    from flexjoint_gen.symbolic.articulated import forward_dynamics_function
    from flexjoint_gen.symbolic.kinematics import Intermediates, JointSymbols, motion_recursion
    from flexjoint_gen.symbolic.newton_euler import FRICTION_PARAMETER, joint_torque_columns
    from flexjoint_gen.symbolic.recursive import rigid_body_functions
    from flexjoint_gen.symbolic.regressor import regressor_model

    robot = load_robot(toml)
    symbols, names = JointSymbols.make(robot.n_joints), Intermediates()
    motions = motion_recursion(robot, symbols, names)
    model = regressor_model(robot, symbols, names, joint_torque_columns(motions, names))
    start = time.perf_counter()
    functions = rigid_body_functions(robot, model.raw_names, model.base)
    build = time.perf_counter() - start
    functions["forward"] = forward_dynamics_function(robot, model.raw_names, model.base)
    friction = [k for k, name in enumerate(model.base.names) if name.startswith((FRICTION_PARAMETER, COULOMB))]
    rigid = np.array(model.base.values, dtype=float)
    rigid[friction] = 0.0  # link friction off: the rigid chain the peers model
    return functions, rigid, (robot, build)


CKD_CHILD = """
import json, sys
import casadi_kin_dyn.casadi_kin_dyn as ckd
kd = ckd.CasadiKinDyn(sys.stdin.read())
print(json.dumps({"crba": kd.crba().serialize(), "rnea": kd.rnea().serialize(), "aba": kd.aba().serialize()}))
"""


def casadi_kin_dyn(urdf: str, n: int) -> dict[str, ca.Function]:
    """Pinocchio's CasADi build links the casadi of its own prefix (cmeel): run it in a child on that prefix and
    read its Functions back serialized."""
    import sysconfig

    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    site = next((prefix / "lib").glob("python3*/site-packages"))
    env = os.environ | {"PYTHONPATH": str(site), "LD_LIBRARY_PATH": str(prefix / "lib")}
    out = subprocess.run([sys.executable, "-c", CKD_CHILD], input=urdf, env=env, capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "no output")
    functions = {k: ca.Function.deserialize(v) for k, v in json.loads(out.stdout).items()}
    zero = ca.SX.zeros(n)
    return traced(n, lambda q: functions["crba"](q), lambda q, dq: functions["rnea"](q, dq, zero),
                  lambda q: functions["rnea"](q, zero, zero), lambda q, dq, tau: functions["aba"](q, dq, tau))


def adam(urdf: str, n: int, joints: list[str], gravity) -> dict[str, ca.Function]:
    from adam.casadi import KinDynComputations

    kd = KinDynComputations(urdf, joints, gravity=np.concatenate([gravity, np.zeros(3)]))
    mass, bias, grav = (_sx(f) for f in (kd.mass_matrix_fun(), kd.bias_force_fun(), kd.gravity_term_fun()))
    eye, zero6 = ca.SX.eye(4), ca.SX.zeros(6)
    return traced(n, lambda q: mass(eye, q)[6:, 6:], lambda q, dq: bias(eye, q, zero6, dq)[6:],
                  lambda q: grav(eye, q)[6:])


def urdf2casadi(urdf: str, n: int, root: str, tip: str, gravity) -> dict[str, ca.Function]:
    from urdf2casadi import urdfparser

    parser = urdfparser.URDFparser()
    parser.from_string(urdf)
    mass = _sx(parser.get_inertia_matrix_crba(root, tip))
    rnea = _sx(parser.get_inverse_dynamics_rnea(root, tip, list(gravity)))
    grav = _sx(parser.get_gravity_rnea(root, tip, list(gravity)))
    aba = _sx(parser.get_forward_dynamics_aba(root, tip, list(gravity)))
    zero = ca.SX.zeros(n)
    return traced(n, lambda q: mass(q), lambda q, dq: rnea(q, dq, zero), lambda q: grav(q),
                  lambda q, dq, tau: aba(q, dq, tau))


def _sx(f: ca.Function) -> ca.Function:
    return f.expand() if f.is_a("MXFunction") else f


# ------------------------------------------------------------- measures


def call_us(f: ca.Function, args: list) -> float:
    return min(timeit.repeat(lambda: f(*args), number=300, repeat=10)) / 300 * 1e6


def gcc_s(f: ca.Function, name: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / f"{name}.c"
        generator = ca.CodeGenerator(source.name)
        generator.add(ca.Function(name, f.sx_in(), f.call(f.sx_in())))
        generator.generate(f"{tmp}/")
        start = time.perf_counter()
        subprocess.run(["gcc", "-O1", "-fPIC", "-shared", str(source), "-o", str(Path(tmp) / f"{name}.so")],
                       check=True, capture_output=True)
        return time.perf_counter() - start


def measure(label: str, functions: dict[str, ca.Function], extra: list, reference: dict, states, gcc: bool) -> list:
    rows = []
    for quantity in (k for k in QUANTITIES if k in functions):
        f = functions[quantity]
        args = (lambda state: [*state[:ARGUMENTS[quantity]], *extra])
        values = [np.array(f(*args(state))).reshape(-1) for state in states]
        diff = max(np.abs(v - r).max() / max(1.0, np.abs(r).max()) for v, r in zip(values, reference[quantity]))
        rows.append((quantity, label, f.n_instructions(), call_us(f, args(states[0])),
                     gcc_s(f, f"{label.split()[0]}_{quantity}") if gcc else None, diff))
    return rows


def coriolis_row(bias: ca.Function, n: int, p: np.ndarray, states, gcc: bool) -> tuple:
    """Ours only (no peer has a C matrix Function): C = 1/2 dh/dq', flat, checked on C q' = h(q, q') - h(q, 0)."""
    q, dq, sym_p = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("P", len(p))
    c = ca.Function("C", [q, dq, sym_p], [ca.cse(0.5 * ca.jacobian(bias(q, dq, sym_p), dq))])
    diff = max(np.abs(np.array(c(x, v, p)) @ v - (np.array(bias(x, v, p)) - np.array(bias(x, 0 * v, p))).ravel()).max()
               for x, v, _ in states)
    return ("coriolis", "flexjoint_gen (P input)", c.n_instructions(), call_us(c, [states[0][0], states[0][1], p]),
            gcc_s(c, "ours_coriolis") if gcc else None, diff)


def robot_rows(toml: Path, gcc: bool) -> tuple[str, list, str]:
    from flexjoint_gen.description.export import to_urdf

    mine, p, (robot, build) = ours(toml)
    n, urdf = robot.n_joints, to_urdf(robot)
    rng = np.random.default_rng(3)
    states = [(rng.uniform(-2.5, 2.5, n), rng.normal(size=n), rng.normal(size=n)) for _ in range(5)]
    reference = {k: [np.array(mine[k](*state[:ARGUMENTS[k]], p)).reshape(-1) for state in states] for k in QUANTITIES}
    rows = measure("flexjoint_gen (P input)", mine, [p], reference, states, gcc)
    rows.append(coriolis_row(mine["bias"], n, p, states, gcc))
    fixed = traced(n, lambda q: mine["inertia"](q, p), lambda q, dq: mine["bias"](q, dq, p),
                   lambda q: mine["gravity"](q, p), lambda q, dq, tau: mine["forward"](q, dq, tau, p))
    rows += measure("flexjoint_gen (P fixed)", fixed, [], reference, states, gcc)
    joints = [j.name for j in robot.joints]
    root, tip = _root_tip(urdf)
    peers = {"casadi_kin_dyn": lambda: casadi_kin_dyn(urdf, n),
             "adam": lambda: adam(urdf, n, joints, np.asarray(robot.gravity)),
             "urdf2casadi": lambda: urdf2casadi(urdf, n, root, tip, robot.gravity)}
    for label, build_peer in peers.items():
        try:
            functions = build_peer()
        except Exception as error:  # a peer that fails to install or to read the URDF: a row that says so
            rows.append(("all", label, None, None, None, f"failed: {type(error).__name__}: {error}"[:90]))
            continue
        rows += measure(label, functions, [], reference, states, gcc)
    return robot.name, rows, f"{n} joints, ours built in {build:.2f} s"


def _root_tip(urdf: str) -> tuple[str, str]:
    import xml.etree.ElementTree as ET

    tree = ET.fromstring(urdf)
    parents = {j.find("parent").get("link") for j in tree.iter("joint")}
    children = {j.find("child").get("link") for j in tree.iter("joint")}
    return next(iter(parents - children)), next(iter(children - parents))


def _cell(x, fmt: str) -> str:
    return "-" if x is None else x if isinstance(x, str) else format(x, fmt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--joints", type=int, default=15, help="joints of the spatial chain (default 15)")
    parser.add_argument("--skip-gcc", action="store_true", help="no compile times")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        chain = Path(tmp) / f"chain{args.joints}.toml"
        chain.write_text(chain_toml(args.joints), encoding="utf-8")
        print("| robot | Function | tool | SX instructions | Python call (us) | gcc -O1 (s) | max rel. diff to ours |")
        print("|---|---|---|---:|---:|---:|---:|")
        notes = []
        for toml in (ROOT / "robots" / "panda.toml", chain):
            name, rows, note = robot_rows(toml, not args.skip_gcc)
            notes.append(f"{name}: {note}")
            for quantity, tool, instructions, us, gcc, diff in sorted(rows, key=lambda r: ORDER.index(r[0])
                                                                      if r[0] in ORDER else -1):
                print(f"| {name} | {SYMBOL.get(quantity, quantity)} | {tool} | {_cell(instructions, ',')} | "
                      f"{_cell(us, '.1f')} | {_cell(gcc, '.2f')} | {_cell(diff, '.1e')} |")
    versions = []
    for module in ("casadi", "casadi_kin_dyn", "adam", "urdf2casadi"):
        try:
            from importlib.metadata import version
            dist = {"casadi_kin_dyn": "cmeel-casadi-kin-dyn", "adam": "adam-robotics"}.get(module, module)
            versions.append(f"{module} {version(dist)}")
        except Exception:
            versions.append(f"{module} not installed")
    print(f"\n{'; '.join(notes)}.  {', '.join(versions)}; Python {platform.python_version()}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}.", file=sys.stdout)


if __name__ == "__main__":
    main()
