"""Identification stage 1: a measurement log (CSV) -> validated per-joint signal arrays.

The format (docs/identify.md): a header row, a column `t` (seconds) and per joint
`<signal>_<joint>`, where `<joint>` is the joint's name in the description or its
1-based index and `<signal>` is one of

    q, dq, ddq   link position, velocity, acceleration (rad or m)
    qm, dqm      motor position and velocity, already divided by the gear ratio
    tau          link-side joint torque (a joint torque sensor)
    u            motor torque, reflected to the link side

`q` is required for every joint; the other signals are all-or-nothing per signal
(present for every joint or for none).  Every problem is reported, one line
each, as `file: column: rule`; nothing is read from a refused file.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FlexjointError

SIGNALS = ("q", "dq", "ddq", "qm", "dqm", "tau", "u")
REQUIRED = ("q",)


class LogError(FlexjointError):
    """A measurement log that breaks the CSV convention (module docstring)."""


@dataclass(frozen=True)
class Log:
    """Raw samples of a log: `t` (N,) and each present signal as an (N, n) array, joint order of the robot."""

    source: str
    t: np.ndarray
    signals: dict[str, np.ndarray]

    @property
    def n_samples(self) -> int:
        return len(self.t)

    def has(self, signal: str) -> bool:
        return signal in self.signals


def column_name(signal: str, joint: str) -> str:
    return f"{signal}_{joint}"


def read_log(path: str | Path, joint_names: tuple[str, ...], need: tuple[str, ...] = ()) -> Log:
    """Read and validate a log for a robot with these joints; `need`: signals that must be present."""
    path = Path(path)
    label = path.name
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except OSError as exc:
        raise LogError(f"{label}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise LogError(f"{label}: not a UTF-8 text CSV file") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise LogError(f"{label}: needs a header row and at least one data row")
    header = [h.strip() for h in rows[0]]
    problems = _header_problems(label, header)
    index = {name: k for k, name in enumerate(header)}
    columns = _joint_columns(label, index, joint_names, need, problems)
    data = _numbers(label, header, rows[1:], problems)
    if problems:
        raise LogError(problems)
    t = data[:, index["t"]]
    _time_problems(label, t, problems)
    if problems:
        raise LogError(problems)
    signals = {s: data[:, [index[c] for c in cols]] for s, cols in columns.items()}
    return Log(label, t, signals)


def _header_problems(label: str, header: list[str]) -> list[str]:
    problems = []
    seen = set()
    for name in header:
        if name in seen:
            problems.append(f"{label}: {name}: column appears twice")
        seen.add(name)
    if "t" not in header:
        problems.append(f"{label}: t: missing (the time column, seconds)")
    for name in header:
        signal, _, joint = name.partition("_")
        if name != "t" and (signal not in SIGNALS or not joint):
            problems.append(f"{label}: {name}: not a known column (t, or <signal>_<joint> with signal in "
                            f"{', '.join(SIGNALS)})")
    return problems


def _joint_columns(label, index, joint_names, need, problems) -> dict[str, list[str]]:
    """signal -> its column per joint (by name or 1-based index); problems for missing or mixed ones."""
    out = {}
    for signal in SIGNALS:
        cols, missing = [], []
        for k, name in enumerate(joint_names):
            by_name, by_index = column_name(signal, name), column_name(signal, str(k + 1))
            if by_name in index and by_index in index and by_name != by_index:
                problems.append(f"{label}: {by_name}: joint {k + 1} given twice (also as {by_index})")
            cols.append(by_name if by_name in index else by_index if by_index in index else None)
            if cols[-1] is None:
                missing.append(name)
        if not missing:
            out[signal] = cols
        elif signal in REQUIRED or signal in need or len(missing) < len(joint_names):
            problems += [f"{label}: {column_name(signal, j)}: missing (joint {joint_names.index(j) + 1}, "
                         f"'{j}'; columns use the joint's name or its 1-based index)" for j in missing]
    valid = set(joint_names) | {str(k + 1) for k in range(len(joint_names))}
    for name in index:
        signal, _, joint = name.partition("_")
        if signal in SIGNALS and joint and joint not in valid:
            problems.append(f"{label}: {name}: no joint '{joint}' in the robot (joints: {', '.join(joint_names)} "
                            f"or 1..{len(joint_names)})")
    return out


def _numbers(label, header, rows, problems) -> np.ndarray:
    data = np.full((len(rows), len(header)), np.nan)
    bad: dict[str, int] = {}
    read = np.ones(len(rows), dtype=bool)  # a row with the wrong field count is its own line, not a NaN per column
    for r, row in enumerate(rows, start=2):
        if len(row) != len(header):
            read[r - 2] = False
            problems.append(f"{label}: line {r}: {len(row)} fields, the header has {len(header)}")
            if len(problems) > 20:
                read[r - 2:] = False  # not read either
                break
            continue
        for c, cell in enumerate(row):
            try:
                data[r - 2, c] = float(cell)
            except ValueError:
                bad.setdefault(header[c], r)
    for c, name in enumerate(header):
        finite = np.isfinite(data[:, c]) | ~read
        if name in bad:
            problems.append(f"{label}: {name}: line {bad[name]}: not a number")
        elif not finite.all():
            problems.append(f"{label}: {name}: line {int(np.argmin(finite)) + 2}: not finite (NaN or inf)")
    return data


def _time_problems(label, t, problems) -> None:
    steps = np.diff(t)
    back = np.flatnonzero(steps < 0)
    if back.size:
        problems.append(f"{label}: t: line {back[0] + 3}: time goes backwards ({t[back[0]]:g} -> "
                        f"{t[back[0] + 1]:g} s); the log must be in time order")
    if len(t) - np.count_nonzero(steps == 0) < 10:
        problems.append(f"{label}: t: fewer than 10 distinct time stamps")
