"""A user's trajectory from a CSV file -> a reference with the four derivatives the controllers need.

The file (one CSV convention for every time series of the tool, docs/real-arm.md): a header row,
a column `t` (s) and per joint a column `q_<joint>` (or the bare `<joint>`), where `<joint>` is the
joint's name or its 1-based index; rad for a revolute joint, m for a prismatic one.  Other columns
of the convention (`dq_*`, `ddq_*`, `tau_*`, ...) are ignored: the derivatives come from the
interpolant, so they agree with q_d exactly.

q_d(t) is the quintic interpolating spline through the samples (SciPy's `make_interp_spline`, k = 5,
not-a-knot ends): C^4, so q_d' .. q_d'''' exist everywhere and eq 34's motor reference is
continuous; it passes through every sample exactly.  Before the first sample and after the last one
q_d holds the end value with zero derivatives.  Exact duplicate rows (a logger writing a row twice)
are dropped; anything else that breaks the math is refused with one line per problem.
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .references import Reference

SPLINE_DEGREE = 5
SIGNALS = ("q", "dq", "ddq", "qm", "dqm", "tau", "u")


@dataclass(frozen=True)
class SampledReference(Reference):
    """q_d from samples (module docstring): callable t -> (5, len(t), n)."""

    t: np.ndarray
    q: np.ndarray  # (N, n)
    source: str = ""

    def __call__(self, t: np.ndarray) -> np.ndarray:
        from scipy.interpolate import make_interp_spline

        t = np.asarray(t, dtype=float)
        spline = make_interp_spline(self.t, self.q, k=SPLINE_DEGREE)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        clamped = np.clip(t, self.t[0], self.t[-1])
        out = np.empty((5, t.shape[0], self.q.shape[1]))
        for k in range(5):
            values = spline(clamped, nu=k)
            out[k] = values if k == 0 else np.where(inside[:, None], values, 0.0)
        return out


def read_reference(path: str | Path, joint_names, joint_types=None) -> tuple[SampledReference, list[str]]:
    """(reference, warnings) from a CSV file; ConfigError with every problem, `file: field: rule`."""
    path = Path(path)
    label = path.name
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([f"{label}: cannot read the reference file ({exc})"]) from None
    if not rows or not rows[0]:
        raise ConfigError([f"{label}: empty file (needs a header row: t, q_<joint> ...)"])
    header = [h.strip() for h in rows[0]]
    problems, warnings = [], []
    columns = _joint_columns(header, list(joint_names), label, problems, warnings)
    if "t" not in header:
        problems.append(f"{label}: column t: missing (time in s)")
    if problems:
        raise ConfigError(problems)
    wanted = [header.index("t")] + columns
    data = np.empty((len(rows) - 1, len(wanted)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            problems.append(f"{label}: row {i + 2}: has {len(row)} fields, the header {len(header)}")
            continue
        for c, col in enumerate(wanted):
            value = _number(row[col])
            if value is None:
                problems.append(f"{label}: row {i + 2}, column {header[col]}: not a finite number ({row[col]!r})")
            data[i, c] = math.nan if value is None else value
        if len(problems) > 20:
            break
    if problems:
        raise ConfigError(problems[:20] + ([f"{label}: ... and more"] if len(problems) > 20 else []))
    data = _drop_duplicates(data, label, warnings)
    t, q = data[:, 0], data[:, 1:]
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise ConfigError([f"{label}: column t: must increase (t = {t[k + 1]:g} s follows {t[k]:g} s)"])
    if t.shape[0] < SPLINE_DEGREE + 1:
        raise ConfigError([f"{label}: needs at least {SPLINE_DEGREE + 1} samples for the quintic spline, "
                           f"got {t.shape[0]}"])
    return SampledReference(t, q, label), warnings


def reference_from_file(path: str | Path, pkg) -> SampledReference:
    """`read_reference` for a generated package, its warnings printed (one `warning:` line each)."""
    ref, warnings = read_reference(path, pkg.JOINT_NAMES, pkg.JOINT_TYPES)
    for line in warnings:
        print(f"warning: {line}", file=sys.stderr)
    return ref


def _joint_columns(header, joint_names, label, problems, warnings) -> list[int]:
    """The column of each joint's q: `q_<name>`, `q_<index>` or the bare name, exactly one of them."""
    used, columns = set(), []
    for j, name in enumerate(joint_names):
        candidates = [c for c, h in enumerate(header) if h in (f"q_{name}", f"q_{j + 1}", name)]
        if not candidates:
            problems.append(f"{label}: joint {name}: no column q_{name} (or q_{j + 1}, or {name})")
        elif len(candidates) > 1:
            problems.append(f"{label}: joint {name}: several columns ({', '.join(header[c] for c in candidates)})")
        else:
            columns.append(candidates[0])
            used.add(candidates[0])
    known = {f"{s}_{k}" for s in SIGNALS for k in [*joint_names, *map(str, range(1, len(joint_names) + 1))]}
    for c, h in enumerate(header):
        if c not in used and h != "t" and h not in known:
            warnings.append(f"{label}: column {h}: not a column of the convention, ignored")
    return columns


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _drop_duplicates(data: np.ndarray, label: str, warnings: list[str]) -> np.ndarray:
    """Exact repeats of the previous row go (a logger writing a row twice); a repeated t with other values stays
    (and is refused as a non-increasing t)."""
    if data.shape[0] < 2:
        return data
    repeat = np.concatenate([[False], np.all(data[1:] == data[:-1], axis=1)])
    if repeat.any():
        warnings.append(f"{label}: {int(repeat.sum())} exact duplicate rows dropped")
    return data[~repeat]
