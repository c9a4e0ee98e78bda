"""Study: a sweep spec (TOML, docs/sweep.md) -> a validated `SweepSpec`.

The axes: stiffness scale (true K = scale * K of the description), relative
error of the initial estimates, gains, reference, switching rule, safeguards of the
two-stage law (the description's, the paper's law without any, or the schema's defaults),
controller ("default": the description's `[controller] default`), run conditions (a profile
name of the description: ideal, realistic, ...), an unknown payload (kg at the tip), a
scale on the true Coulomb friction and where the initial estimates start ("description", or an
identified.json of `flexjoint-gen identify`), each a grid or a seeded random draw; and the run settings.
Every problem is one `file: field: rule` line of a `SpecError`.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..controllers import GAIN_DEFAULTS, SAFEGUARD_SETS, SWITCHING_RULES, names
from ..errors import ConfigError, SpecError
from ..estimates import read_estimates
from ..runtime.cases import CASES
from ..runtime.config import controller_config

SETTINGS = {"samples": None, "seed": 0, "t_end": 20.0, "Ts": None, "batch": 25, "converged_below": 1e-2,
            "max_substeps": 320}
CHOICE_AXES = ("controller", "switching", "safeguards", "reference", "conditions", "estimates")
DESCRIPTION_START = "description"  # the estimates axis' value for the description's initial estimates
NUMBER_AXES = ("stiffness_scale", "estimate_error", "payload", "friction_scale")
NUMBER_RULES = {"stiffness_scale": (lambda v: v > 0, "> 0"), "estimate_error": (lambda v: v > -1, "> -1"),
                "payload": (lambda v: v >= 0, ">= 0"), "friction_scale": (lambda v: v >= 0, ">= 0")}
INTEGER_SETTINGS = {"samples": 1, "seed": 0, "batch": 1, "max_substeps": 1}  # key: minimum
NONNEGATIVE_GAINS = ("gamma", "lambda")  # adaptation gains may be 0 (frozen); every other gain must be > 0


def choices(axis: str) -> tuple[str, ...]:
    """The values a choice axis may take (the controllers: every registered one at the time of the spec, and
    "default": the description's `[controller] default`; None: any name)."""
    return {"controller": (*names(), "default"), "switching": SWITCHING_RULES, "safeguards": SAFEGUARD_SETS,
            "reference": CASES, "conditions": None,  # conditions: any name, checked against the description
            "estimates": None}[axis]  # "description" or an identified.json's path (checked by parse_spec)


@dataclass(frozen=True)
class Axis:
    """One swept input: a grid of `values` (a constant is a grid of one) or a seeded random draw."""

    name: str
    values: tuple = ()
    distribution: str = ""  # "uniform", "log_uniform" or "choice" when random
    bounds: tuple = ()  # (low, high), or the choices

    @property
    def is_random(self) -> bool:
        return bool(self.distribution)

    def draw(self, rng: np.random.Generator, size: int | None = None):
        if self.distribution == "choice":
            return self.bounds[int(rng.integers(len(self.bounds)))]
        low, high = self.bounds
        if self.distribution == "log_uniform":
            return np.exp(rng.uniform(math.log(low), math.log(high), size))
        return rng.uniform(low, high, size)

    def to_dict(self) -> dict:
        return {self.distribution: list(self.bounds)} if self.is_random else {"grid": list(self.values)}


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: axes in canonical order (controller, switching, reference, stiffness_scale,
    estimate_error, gains.<name> sorted) and the run settings (`SETTINGS`)."""

    axes: tuple[Axis, ...]
    samples: int
    seed: int = 0
    t_end: float = 20.0
    Ts: float | None = None  # None: the robot's controller.Ts (or its robot-scaled default)
    batch: int = 25
    converged_below: float = 1e-2
    max_substeps: int = 320
    estimates_files: tuple[tuple[str, str], ...] = ()  # the estimates axis' files: (value, resolved path)

    def for_robot(self, pkg) -> "SweepSpec":
        """The spec with Ts resolved: the spec's, else the robot's controller.Ts."""
        return self if self.Ts is not None else replace(self, Ts=controller_config(pkg).Ts)

    def axis(self, name: str) -> Axis | None:
        return next((a for a in self.axes if a.name == name), None)

    @property
    def gain_names(self) -> tuple[str, ...]:
        return tuple(a.name.split(".", 1)[1] for a in self.axes if a.name.startswith("gains."))

    def to_dict(self) -> dict:
        """What determines the table (so not `batch`)."""
        settings = {k: getattr(self, k) for k in SETTINGS if k != "batch"}
        files = {"estimates_files": {value: _digest(path) for value, path in self.estimates_files}} \
            if self.estimates_files else {}  # a new identification is another sweep
        return settings | {"axes": {a.name: a.to_dict() for a in self.axes}} | files


def grid_size(axes: tuple[Axis, ...]) -> int:
    return math.prod(len(a.values) for a in axes if not a.is_random)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec TOML; every problem is one `file: field: rule` line of a SpecError."""
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError([f"{path}: cannot read the sweep spec ({exc.strerror})"]) from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SpecError([f"{path}: not valid TOML ({exc})"]) from exc
    return parse_spec(table, str(path), path.parent)


def parse_spec(table: dict, source: str = "spec", folder: str | Path = ".") -> SweepSpec:
    """Validate a spec given as a dict (the TOML's content); the estimates axis' files are relative to `folder`
    (the spec file's)."""
    problems: list[str] = []
    for key in table:
        if key not in SETTINGS and key != "axes":
            problems.append(f"{source}: {key}: unknown field (allowed: axes, {', '.join(SETTINGS)})")
    axes = _parse_axes(table.get("axes", {}), source, problems)
    settings = _parse_settings(table, source, problems)
    files = _estimates_files(next((a for a in axes if a.name == "estimates"), None), Path(folder), source, problems)
    if problems:
        raise SpecError(problems)
    settings["samples"] = settings["samples"] or grid_size(axes)
    return SweepSpec(axes, **settings, estimates_files=files)


def _estimates_files(axis: Axis | None, folder: Path, source: str, problems: list[str]) -> tuple:
    """(value, path) of each identified.json the estimates axis names, each file's shape checked."""
    out = []
    for value in () if axis is None else (axis.bounds if axis.is_random else axis.values):
        if value == DESCRIPTION_START:
            continue
        path = folder / value
        try:
            read_estimates(path)
        except ConfigError as exc:
            problems.extend(f"{source}: axes.estimates: {line}" for line in exc.problems)
            continue
        out.append((value, str(path.resolve())))
    return tuple(out)


def _digest(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _parse_settings(table: dict, source: str, problems: list[str]) -> dict:
    out = {}
    for key, default in SETTINGS.items():
        value = table.get(key, default)
        if key in INTEGER_SETTINGS:
            minimum = INTEGER_SETTINGS[key]
            ok = (value is None and key == "samples") or (_integer(value) and value >= minimum)
            rule = f"an integer >= {minimum}"
        else:
            ok = (value is None and key == "Ts") or (_numbers([value]) and value > 0)
            rule = "a finite number > 0"
        if not ok:
            problems.append(f"{source}: {key}: must be {rule}, got {value!r}")
        out[key] = value
    if not problems and out["Ts"] is not None and out["Ts"] > out["t_end"]:
        problems.append(f"{source}: Ts: must be <= t_end ({out['Ts']} > {out['t_end']})")
    return out


def _parse_axes(table, source: str, problems: list[str]) -> tuple[Axis, ...]:
    if not isinstance(table, dict):
        problems.append(f"{source}: axes: must be a table")
        return ()
    axes = []
    for name, value in table.items():
        if name == "gains":
            continue
        if name in CHOICE_AXES:
            axes.append(_choice_axis(name, value, choices(name), f"{source}: axes.{name}", problems))
        elif name in NUMBER_AXES:
            axes.append(_number_axis(name, value, NUMBER_RULES[name], f"{source}: axes.{name}", problems))
        else:
            problems.append(f"{source}: axes.{name}: unknown axis (allowed: {', '.join([*CHOICE_AXES, *NUMBER_AXES])},"
                            " gains)")
    gains = table.get("gains", {})
    if not isinstance(gains, dict):
        problems.append(f"{source}: axes.gains: must be a table of gain = values")
        gains = {}
    for name in sorted(gains):
        where = f"{source}: axes.gains.{name}"
        if name not in GAIN_DEFAULTS:
            problems.append(f"{where}: unknown gain (allowed: {', '.join(GAIN_DEFAULTS)})")
            continue
        check = (lambda v: v >= 0, ">= 0") if name in NONNEGATIVE_GAINS else (lambda v: v > 0, "> 0")
        axes.append(_number_axis(f"gains.{name}", gains[name], check, where, problems))
    order = [*CHOICE_AXES, *NUMBER_AXES]
    return tuple(sorted((a for a in axes if a is not None),
                        key=lambda a: (order.index(a.name) if a.name in order else len(order), a.name)))


def _choice_axis(name: str, value, allowed: tuple, where: str, problems: list[str]) -> Axis | None:
    random = isinstance(value, dict)
    if random and set(value) != {"choice"}:
        problems.append(f"{where}: a random axis is {{ choice = [...] }}, got keys {sorted(value)}")
        return None
    items = value["choice"] if random else value
    items = [items] if isinstance(items, str) else items
    if allowed is None:
        if not isinstance(items, list) or not items or not all(isinstance(v, str) and v for v in items):
            problems.append(f"{where}: must be a name or a list of names, got {value!r}")
            return None
    elif not isinstance(items, list) or not items or any(v not in allowed for v in items):
        problems.append(f"{where}: must be one of {', '.join(allowed)} or a list of them, got {value!r}")
        return None
    return Axis(name, bounds=tuple(items), distribution="choice") if random else Axis(name, tuple(items))


def _number_axis(name: str, value, check: tuple[Callable, str], where: str, problems: list[str]) -> Axis | None:
    """A number, a list (grid), {range|log_range = [a, b], count = N} (grid) or {uniform|log_uniform = [a, b]}."""
    ok, rule = check
    forms = "a number, a list, { range = [a, b], count = N }, { log_range = ... }, { uniform = [a, b] } or " \
            "{ log_uniform = [a, b] }"
    if isinstance(value, dict):
        kinds = [k for k in ("range", "log_range", "uniform", "log_uniform") if k in value]
        extra = set(value) - {*kinds, "count"}
        if len(kinds) != 1 or extra or ("count" in value) != (kinds[0] in ("range", "log_range")):
            problems.append(f"{where}: must be {forms}, got {value!r}")
            return None
        kind = kinds[0]
        bounds = value[kind]
        if not (_numbers(bounds) and len(bounds) == 2 and bounds[0] <= bounds[1]):
            problems.append(f"{where}.{kind}: must be [low, high] with low <= high, got {bounds!r}")
            return None
        if "log" in kind and bounds[0] <= 0:
            problems.append(f"{where}.{kind}: bounds must be > 0 for a log scale, got {bounds!r}")
            return None
        if not all(ok(b) for b in bounds):
            problems.append(f"{where}.{kind}: every value must be {rule}, got {bounds!r}")
            return None
        if kind in ("uniform", "log_uniform"):
            return Axis(name, distribution=kind, bounds=(float(bounds[0]), float(bounds[1])))
        count = value["count"]
        if not (_integer(count) and count >= 1):
            problems.append(f"{where}.count: must be an integer >= 1, got {count!r}")
            return None
        grid = np.geomspace(*bounds, count) if kind == "log_range" else np.linspace(*bounds, count)
        return Axis(name, tuple(float(v) for v in grid))
    values = value if isinstance(value, list) else [value]
    if not (values and _numbers(values)):
        problems.append(f"{where}: must be {forms}, got {value!r}")
        return None
    if not all(ok(v) for v in values):
        problems.append(f"{where}: every value must be {rule}, got {value!r}")
        return None
    return Axis(name, tuple(float(v) for v in values))


def _integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _numbers(values) -> bool:
    return isinstance(values, list) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)
