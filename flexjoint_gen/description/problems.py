"""Stage 1 (description): the problem report and the checks of single values.

`Problems` collects every problem of a description so that the user sees all
of them at once, each as `file: field: rule`; `raise_if_any` turns them into
one `DescriptionError` (exit 2 from the CLI).  Warnings (physics.py's policy)
are collected the same way and become errors when the description is strict.
"""

from __future__ import annotations

import keyword
import math

import numpy as np

from ..errors import DescriptionError
from .model import FLEX_FIELDS, FRICTION_FIELDS

TOP_DH_FIELDS = ("name", "convention", "gravity", "links", "controller", "zero_parameters", "description",
                 "strict", "conditions", "home")
TOP_URDF_FIELDS = ("name", "urdf", "mjcf", "base_link", "tip_link", "gravity", "flexibility", "joints",
                   "controller", "zero_parameters", "description", "strict", "conditions", "home")


class Problems:
    """Collects validation problems (and warnings) so that the user sees all of them at once."""

    def __init__(self, label: str, strict: bool = False):
        self.label = label
        self.strict = strict
        self.items: list[str] = []
        self.warnings: list[str] = []

    def add(self, where: str, rule: str) -> None:
        self.items.append(f"{self.label}: {where}: {rule}")

    def warn(self, where: str, rule: str) -> None:
        """A problem real data has without harm: a warning, an error when strict."""
        line = f"{self.label}: {where}: {rule}"
        if self.strict:
            self.items.append(f"{line} (an error under --strict / strict = true)")
        else:
            self.warnings.append(line)

    def raise_if_any(self) -> None:
        if self.items:
            raise DescriptionError(self.items)

    def number(self, table: dict, key: str, where: str, *, positive=False, nonneg=False,
               default: float | None = None) -> float:
        if key not in table:
            if default is not None:
                return default
            self.add(f"{where}.{key}", "missing")
            return math.nan
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.add(f"{where}.{key}", f"must be a number, got {value!r}")
            return math.nan
        value = float(value)
        if not math.isfinite(value):
            self.add(f"{where}.{key}", "must be finite")
        elif positive and value <= 0:
            self.add(f"{where}.{key}", f"must be > 0, got {value:g}")
        elif nonneg and value < 0:
            self.add(f"{where}.{key}", f"must be >= 0, got {value:g}")
        return value

    def vector(self, table: dict, key: str, where: str, length: int,
               default: tuple[float, ...] | None = None) -> np.ndarray:
        if key not in table:
            if default is not None:
                return np.array(default, dtype=float)
            self.add(f"{where}.{key}", "missing")
            return np.full(length, math.nan)
        value = table[key]
        ok = isinstance(value, list) and len(value) == length and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok:
            self.add(f"{where}.{key}", f"must be a list of {length} numbers, got {value!r}")
            return np.full(length, math.nan)
        arr = np.array(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            self.add(f"{where}.{key}", "must be finite")
        return arr

    def unknown(self, table: dict, allowed: tuple[str, ...], where: str) -> None:
        for key in table:
            if key not in allowed:
                self.add(f"{where}.{key}" if where else key,
                         f"unknown field (allowed: {', '.join(allowed)})")

    def identifier(self, value, where: str) -> str:
        if not isinstance(value, str) or not value.isidentifier() or keyword.iskeyword(value):
            self.add(where, f"must be a Python identifier, got {value!r}")
            return "invalid"
        return value


def inertia_matrix(ixx, iyy, izz, ixy, ixz, iyz) -> np.ndarray:
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)



def check_plain_values(problems: Problems, value, where: str) -> None:
    """Controller settings go to model.json as they are: finite numbers, strings, booleans, arrays, tables."""
    if isinstance(value, dict):
        for key, item in value.items():
            check_plain_values(problems, item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            check_plain_values(problems, item, f"{where}[{i}]")
    elif isinstance(value, float) and not math.isfinite(value):
        problems.add(where, "must be finite")
    elif not isinstance(value, (str, int, float)):
        problems.add(where, f"must be a number, string, boolean, array or table, got a {type(value).__name__}")



def flex_values(problems: Problems, table: dict, where: str, defaults: dict) -> dict:
    """The four FLEX_FIELDS, the optional torque_limit (> 0), Coulomb friction (>= 0, velocity scale
    > 0: friction.py) and position range (`range` = [lower, upper], lower < upper) of one joint."""
    values = {}
    for key in FLEX_FIELDS:
        positive = key in ("stiffness", "motor_inertia")
        values[key] = problems.number(table, key, where, positive=positive, nonneg=not positive,
                                      default=defaults.get(key))
    values["torque_limit"] = None
    if "torque_limit" in table or defaults.get("torque_limit") is not None:
        values["torque_limit"] = problems.number(table, "torque_limit", where, positive=True,
                                                 default=defaults.get("torque_limit"))
    for key in FRICTION_FIELDS:
        if key in table:
            scale = key == "friction_velocity_scale"
            values[key] = problems.number(table, key, where, positive=scale, nonneg=not scale)
    if "range" in table:
        lower, upper = problems.vector(table, "range", where, 2)
        if lower >= upper:
            problems.add(f"{where}.range", f"must be [lower, upper] with lower < upper, got {table['range']!r}")
        values["limits"] = (float(lower), float(upper))
    return values


def check_unique_names(problems: Problems, names: list[str]) -> None:
    seen = set()
    for n in names:
        if n in seen:
            problems.add("joints", f"joint name {n!r} is used twice")
        seen.add(n)


def strict_flag(problems: Problems, data: dict, strict: bool) -> bool:
    """`--strict` or the description's `strict = true` (a boolean)."""
    value = data.get("strict", False)
    if not isinstance(value, bool):
        problems.add("strict", f"must be true or false, got {value!r}")
        value = False
    return strict or value


def common_top(problems: Problems, data: dict,
               default_gravity=None) -> tuple[str, np.ndarray, tuple[str, ...], dict]:
    name = problems.identifier(data.get("name"), "name")
    gravity = problems.vector(data, "gravity", "", 3, default_gravity)
    zero = data.get("zero_parameters", [])
    if not isinstance(zero, list) or not all(isinstance(z, str) for z in zero):
        problems.add("zero_parameters", "must be a list of raw parameter names such as \"MY1\"")
        zero = []
    controller = data.get("controller", {})
    if not isinstance(controller, dict):
        problems.add("controller", "must be a table")
        controller = {}
    check_plain_values(problems, controller, "controller")
    return name, gravity, tuple(zero), controller



def home_pose(problems: Problems, data: dict, joints) -> np.ndarray:
    """`home = [..]` (one position per joint, inside its range): the pose the built-in cases move about.

    Default: 0 for a joint without a range or whose range holds 0 at least a quarter of its width from
    either end, else the middle of its range.
    """
    def default_home(limits) -> float:
        if limits is None:
            return 0.0
        lower, upper = limits
        margin = 0.25 * (upper - lower)
        return 0.0 if lower + margin <= 0.0 <= upper - margin else 0.5 * (lower + upper)

    default = [default_home(j.limits) for j in joints]
    home = problems.vector(data, "home", "", len(joints), tuple(default))
    for j, value in zip(joints, home):
        if j.limits is not None and np.isfinite(value) and not j.limits[0] <= value <= j.limits[1]:
            problems.add("home", f"{value:g} is outside joint {j.name!r}'s range [{j.limits[0]:g}, {j.limits[1]:g}]")
    return home
