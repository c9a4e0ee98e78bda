"""Stage 1 (description): the inertia policy, what the math needs and what is only warned about.

Errors (exit 2): a clearly negative principal moment (`negative_moment_problem`)
and an arm whose D(q) is singular at sampled states (`check_mass_matrix`, which
names the joint that moves nothing).  Warnings, errors only under `strict`
(`check_body`): a massless body with rotational inertia (a rotor), a zero
principal moment (a point mass, a thin rod) and a triangle-inequality miss:
real data has them and the dynamics stay well defined.  Non-finite values and
negative masses are caught where the numbers are read.
"""

from __future__ import annotations

import math

import numpy as np

from .model import Body, Joint

NEGATIVE_TOLERANCE = 1e-6  # a principal moment below -this * the largest is "clearly negative"
ZERO_TOLERANCE = 1e-9  # below +this * the largest (or a triangle miss by more) counts
SINGULAR_TOLERANCE = 1e-10  # smallest / largest eigenvalue of D(q) below this: singular
MASS_MATRIX_SAMPLES = 8
MASS_MATRIX_SEED = 20240601


def _moments(inertia: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(0.5 * (inertia + inertia.T))


def _show(moments: np.ndarray) -> str:
    return ", ".join(f"{m:.6g}" for m in moments)


def negative_moment_problem(inertia: np.ndarray) -> str | None:
    """The rule a rotational inertia breaks if it has a clearly negative principal moment, else None."""
    if not np.all(np.isfinite(inertia)):
        return None
    moments = _moments(inertia)
    scale = float(np.max(np.abs(moments)))
    if moments[0] < -NEGATIVE_TOLERANCE * scale - 1e-15:
        return f"inertia has a negative principal moment (principal moments {_show(moments)}): not physical"
    return None


def body_warning(body: Body) -> str | None:
    """What a physically odd but usable body would be warned about (one rule, or None)."""
    if not (math.isfinite(body.mass) and np.all(np.isfinite(body.inertia))):
        return None
    moments = _moments(body.inertia)
    scale = float(np.max(np.abs(moments)))
    if body.mass == 0:
        return (f"massless body with rotational inertia (principal moments {_show(moments)}): kept as it is"
                if scale > 0 else None)
    if moments[0] <= ZERO_TOLERANCE * scale:
        return f"inertia has a zero principal moment (principal moments {_show(moments)})"
    if moments[0] + moments[1] < moments[2] - ZERO_TOLERANCE * scale:
        return ("inertia misses the triangle inequality of principal moments "
                f"({moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g})")
    return None


def _joint_motion(joint: Joint, q: float) -> np.ndarray:
    t = np.eye(4)
    if joint.kind == "prismatic":
        t[:3, 3] = joint.axis * q
    else:
        u = joint.axis
        k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        t[:3, :3] = np.eye(3) + math.sin(q) * k + (1 - math.cos(q)) * k @ k
    return t


def mass_matrix(joints: tuple[Joint, ...] | list[Joint], q: np.ndarray) -> np.ndarray:
    """D(q) = sum over bodies of m Jv^T Jv + Jw^T I Jw, numerically (the check below needs no SymPy)."""
    n = len(joints)
    pose = np.eye(4)
    axes, origins, kinds = [], [], []
    d = np.zeros((n, n))
    for k, joint in enumerate(joints):
        origin = np.eye(4)
        origin[:3, :3], origin[:3, 3] = joint.rotation, joint.translation
        pose = pose @ origin @ _joint_motion(joint, float(q[k]))
        axes.append(pose[:3, :3] @ joint.axis)
        origins.append(pose[:3, 3].copy())
        kinds.append(joint.kind)
        body = joint.body
        com = pose[:3, :3] @ body.com + pose[:3, 3]
        inertia = pose[:3, :3] @ body.inertia @ pose[:3, :3].T
        jv, jw = np.zeros((3, n)), np.zeros((3, n))
        for i in range(k + 1):
            if kinds[i] == "prismatic":
                jv[:, i] = axes[i]
            else:
                jw[:, i] = axes[i]
                jv[:, i] = np.cross(axes[i], com - origins[i])
        d += body.mass * jv.T @ jv + jw.T @ inertia @ jw
    return d


def check_mass_matrix(joints: tuple[Joint, ...] | list[Joint]) -> tuple[str, str] | None:
    """(where, rule) if D(q) is singular at any of a few seeded states, else None."""
    rng = np.random.default_rng(MASS_MATRIX_SEED)
    for _ in range(MASS_MATRIX_SAMPLES):
        q = rng.uniform(-math.pi, math.pi, len(joints))
        d = mass_matrix(joints, q)
        values, vectors = np.linalg.eigh(d)
        if values[0] > SINGULAR_TOLERANCE * max(float(values[-1]), 1e-300):
            continue
        if not np.any(np.diag(d) > 0):
            return "joints", "D(q) is zero: every body of the chain is massless (give the links mass and inertia)"
        k = int(np.argmax(np.abs(vectors[:, 0])))
        name = joints[k].name
        return f"joint {name!r}", (f"D(q) is singular (smallest eigenvalue {values[0]:.3g}, largest "
                f"{values[-1]:.3g}, at q = [{', '.join(f'{x:.3g}' for x in q)}]): accelerating {name} "
                "moves no mass or inertia (massless bodies or point masses on its axis); add the link "
                "or rotor inertia")
    return None


def check_chain(problems, joints: list[Joint], body_labels: list[str]) -> None:
    """The policy on a whole chain: a warning per odd body, then (if all else is fine) the D(q) check."""
    for joint, label in zip(joints, body_labels):
        rule = body_warning(joint.body)
        if rule:
            problems.warn(label, rule)
    if not problems.items:
        found = check_mass_matrix(joints)
        if found:
            problems.add(*found)
