"""PUMA 560 reference numbers from roboticstoolbox-python (rtb.models.DH.Puma560), offline.

Prints (12 significant digits):
  * the toolbox's DH + dynamics table as it is (a, d, alpha, offset, m, r, I, Jm, G, B, Tc, qlim), gravity
  * at qz and qn, with qd = [0.1..0.6], qdd = [0.5..1.0]:
      A  toolbox as shipped, defaults: rne (includes Jm G^2 qdd and viscous + Coulomb friction),
         inertia (includes Jm G^2 on the diagonal), gravload, coriolis @ qd
      B  rigid body only (nofriction(True, True) and Jm = 0): rne, inertia
      C  B with link 3 Iyy 0.086 -> 0.078, i.e. the rigid part of flexjoint_gen's robots/puma560.toml
         (its m1 = 34.4 / I1 = diag(0.18, 0.35, 0.18) and d1 = 0 do not change joint torques)
  * cross-checks: B against a Pinocchio model built from the same table; C against flexjoint_gen's
    regressor for robots/puma560.toml (Y P - F_l qd, F_l = 0 there).

usage: PYTHONPATH=<site_rtb>:<flexjoint clone> python puma_oracle.py [--json out.json]

NOTE: this script needs roboticstoolbox-python (1.5.0 was used; `pip install
roboticstoolbox-python==1.5.0`, about 190 MB, not a dependency of flexjoint_gen) and is not
run by the tests: tests/test_puma_textbook.py embeds the numbers it printed (variant B).
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import numpy as np
import roboticstoolbox as rtb

np.set_printoptions(precision=12, linewidth=160)
QD = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
QDD = np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.0])


def fmt(x):
    x = np.asarray(x, dtype=float)
    if x.ndim == 0:
        return f"{float(x):.12g}"
    if x.ndim == 1:
        return "[" + ", ".join(f"{v:.12g}" for v in x) + "]"
    return "[" + ",\n ".join(fmt(r) for r in x) + "]"


def table(robot) -> list[dict]:
    out = []
    for L in robot.links:
        out.append(dict(a=L.a, d=L.d, alpha=L.alpha, offset=L.offset, sigma=L.sigma, m=L.m,
                        r=np.asarray(L.r).ravel().tolist(), I=np.asarray(L.I).tolist(), Jm=L.Jm, G=L.G, B=L.B,
                        Tc=np.asarray(L.Tc).ravel().tolist(), qlim=np.asarray(L.qlim).ravel().tolist(),
                        JmG2=L.Jm * L.G ** 2, BG2=L.B * L.G ** 2))
    return out


def rigid(robot, iyy3=None):
    r = robot.nofriction(coulomb=True, viscous=True)
    r = copy.deepcopy(r)
    for L in r.links:
        L.Jm = 0.0
    if iyy3 is not None:
        inertia = np.array(r.links[2].I, dtype=float)
        inertia[1, 1] = iyy3
        r.links[2].I = inertia
    r._frne_stale = True  # noqa: SLF001 - make sure the C rne sees the new numbers
    return r


def numbers(robot, q):
    return dict(tau=robot.rne(q, QD, QDD), M=robot.inertia(q), g=robot.gravload(q),
                Cqd=robot.coriolis(q, QD) @ QD)


def pinocchio_from_dh(robot):
    """Standard DH -> Pinocchio: joint i rotates about z_{i-1}; body i's data are in frame i."""
    import pinocchio as pin

    model = pin.Model()
    parent, prev_post = 0, pin.SE3.Identity()
    for i, L in enumerate(robot.links):
        rz_off = pin.SE3(pin.utils.rotate("z", L.offset), np.zeros(3))
        jid = model.addJoint(parent, pin.JointModelRZ(), prev_post * rz_off, f"j{i + 1}")
        post = pin.SE3(np.eye(3), np.array([0, 0, L.d])) * pin.SE3(np.eye(3), np.array([L.a, 0, 0])) \
            * pin.SE3(pin.utils.rotate("x", L.alpha), np.zeros(3))
        inertia = pin.Inertia(L.m, np.asarray(L.r, float).ravel(), np.asarray(L.I, float))
        model.appendBodyToJoint(jid, post.act(inertia), pin.SE3.Identity())
        parent, prev_post = jid, post
    model.gravity.linear = np.asarray(robot.gravity, float)
    return model


def main():
    p560 = rtb.models.DH.Puma560()
    out = {"rtb_version": rtb.__version__, "gravity": np.asarray(p560.gravity).tolist(),
           "table": table(p560), "qz": p560.qz.tolist(), "qn": p560.qn.tolist(), "qd": QD.tolist(),
           "qdd": QDD.tolist(), "states": {}}
    print(f"roboticstoolbox-python {rtb.__version__}; gravity {fmt(p560.gravity)} (the vector g, "
          "as pinocchio's model.gravity; not the base acceleration)")
    print("DH (standard) + dynamics, as the toolbox has it:")
    for i, row in enumerate(out["table"]):
        print(f" L{i + 1}: " + ", ".join(f"{k}={fmt(v) if not isinstance(v, list) else fmt(np.array(v))}"
                                         for k, v in row.items()))
    variants = {"A_default": p560, "B_rigid": rigid(p560), "C_rigid_iyy3_0.078": rigid(p560, 0.078)}
    for qname in ("qz", "qn"):
        q = getattr(p560, qname)
        for vname, rob in variants.items():
            res = numbers(rob, q)
            out["states"][f"{qname}/{vname}"] = {k: np.asarray(v).tolist() for k, v in res.items()}
            print(f"\n== {qname} = {fmt(q)}  [{vname}]")
            for k, v in res.items():
                print(f"{k} =\n{fmt(v)}")
    # --- cross-check B against Pinocchio built from the same table
    import pinocchio as pin

    model = pinocchio_from_dh(p560)
    data = model.createData()
    worst = 0.0
    for qname in ("qz", "qn"):
        q = getattr(p560, qname)
        b = out["states"][f"{qname}/B_rigid"]
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        for a, c in ((b["tau"], pin.rnea(model, data, q, QD, QDD)), (b["M"], m_pin),
                     (b["g"], pin.computeGeneralizedGravity(model, data, q))):
            worst = max(worst, float(np.max(np.abs(np.asarray(a) - c)) / max(1.0, np.max(np.abs(c)))))
    print(f"\nB (toolbox rigid) vs Pinocchio from the same DH table: worst rel err {worst:.3g}")
    out["B_vs_pinocchio_rel"] = worst
    # --- cross-check C against flexjoint_gen's robots/puma560.toml
    try:
        import flexjoint_gen
        from flexjoint_gen.description import load_robot
        from support.symbolic import derive_regressor
        toml = Path(flexjoint_gen.__file__).resolve().parent.parent / "robots" / "puma560.toml"
        robot = load_robot(toml)
        m = derive_regressor(robot)
        y = m.numeric(m.base_columns())
        worst = 0.0
        for qname in ("qz", "qn"):
            q = getattr(p560, qname)
            c = out["states"][f"{qname}/C_rigid_iyy3_0.078"]
            tau = y(q[None], QD[None], QD[None], QDD[None])[0] @ m.base.values - robot.flexibility("link_damping") * QD
            g = y(q[None], 0 * QD[None], 0 * QD[None], 0 * QD[None])[0] @ m.base.values
            for a, ref in ((tau, c["tau"]), (g, c["g"])):
                worst = max(worst, float(np.max(np.abs(a - ref)) / max(1.0, np.max(np.abs(ref)))))
        jmg2 = [r["JmG2"] for r in out["table"]]
        print(f"C (toolbox rigid, I3yy=0.078) vs flexjoint_gen robots/puma560.toml: worst rel err {worst:.3g}")
        print(f"toolbox Jm G^2 = {fmt(jmg2)}; puma560.toml motor_inertia = {fmt(robot.flexibility('motor_inertia'))}")
        out["C_vs_flexjoint_rel"] = worst
    except Exception as exc:  # noqa: BLE001
        print("flexjoint cross-check skipped:", exc)
    if "--json" in sys.argv:
        Path(sys.argv[sys.argv.index("--json") + 1]).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
