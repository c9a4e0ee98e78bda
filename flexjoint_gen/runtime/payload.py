"""An unknown payload: a point mass at the tip, added to the true plant and not to the controller's model.

A mass m at the point p of the last joint's frame (the tip frame's origin moved by `offset`, given in
the tip frame) adds to that body's raw inertial parameters (about the joint-frame origin, as the
regressor orders them: XX, XY, XZ, YY, YZ, ZZ, MX, MY, MZ, M)

    Ibar += m (|p|^2 1 - p p^T),   m c += m p,   m += m,

and so to each base parameter its grouping's combination of them (model.json: P_base = grouping P_raw).
Y P is linear in the raw parameters, so the true plant with the payload is the package's plant at
P + dP: exact, no new package.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError

RAW_ORDER = ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M")


def payload_raw(mass: float, point: np.ndarray) -> dict[str, float]:
    """The raw inertial parameters of a point mass at `point` (module docstring), by RAW_ORDER name."""
    p = np.asarray(point, dtype=float)
    inertia = mass * (float(p @ p) * np.eye(3) - np.outer(p, p))
    first = mass * p
    values = (inertia[0, 0], inertia[0, 1], inertia[0, 2], inertia[1, 1], inertia[1, 2], inertia[2, 2], *first, mass)
    return dict(zip(RAW_ORDER, (float(v) for v in values)))


def payload_parameters(pkg, mass: float, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """dP, the change of the base parameters by a point mass `mass` (kg) at the tip (+ `offset`, m)."""
    offset = np.asarray(offset, dtype=float).ravel()
    if not (np.isfinite(mass) and mass >= 0) or offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ConfigError([f"payload: needs a mass >= 0 kg and a finite 3-vector offset, got {mass!r}, "
                           f"{offset.tolist()}"])
    tip = np.asarray(pkg.MODEL["tip_pose"], dtype=float)
    raw = payload_raw(float(mass), tip[:3, :3] @ offset + tip[:3, 3])
    last = pkg.N_JOINTS
    by_name = {f"{k}{last}": v for k, v in raw.items()}
    return np.array([sum(term["coefficient"] * by_name.get(term["raw"], 0.0) for term in entry["grouping"])
                     for entry in pkg.MODEL["base_parameters"]])
