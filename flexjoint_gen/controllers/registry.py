"""The controller registry: one `ControllerSpec` per controller, registered under its name.

Every user of a controller iterates this table instead of naming controllers: the CLI's
choices, the laws built into a package (laws/: `build_functions`), model.json's step
layouts, `Controller`, the C struct, the runtime's layouts and sweeps' `controller` axis.
A spec holds what both sides of the package contract need (the generator and the runtime),
and nothing symbolic: its law builder is named by a "module:function" string that only
laws/ imports, so the runtime never imports a generator stage.

A new controller is one module that calls `register(ControllerSpec(...))` (the five shipped
ones: adaptive.py, known.py, pd_gravity.py, singular_perturbation.py, backstepping.py);
importing that module before `generate` (or naming it in FLEXJOINT_GEN_CONTROLLERS) is all it
takes (tests/test_registry.py).
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import ConfigError

Fields = tuple[tuple[str, int], ...]  # (name, size) of each field of a packed vector, in order
Layout = Callable[[int, int], Fields]  # (n joints, r base parameters) -> fields
Rule = tuple[float, bool, str]  # (default, may be zero, meaning) of one dimensionless rule
REQUIRED_SETTINGS = ("Dm", "Bm", "Ts", "torque_limit")
DEFAULT = "adaptive"  # the paper's two-stage law: the default wherever a description names none
PAPER = (DEFAULT, "known", "pd_gravity")  # the paper's comparison (section 5): adaptive vs known P, K vs PD
PLUGINS = "FLEXJOINT_GEN_CONTROLLERS"  # environment: modules registering more controllers, comma-separated
CALIBRATION_CONTROLLER = "pd_gravity"  # what the runtime's substep calibration runs: smooth, no adaptation


@dataclass(frozen=True, kw_only=True)
class ControllerSpec:
    """One controller: its name, law, z and theta layouts, rules and how its runs read.

    `law`: "module:function" (or the function) building the step Function
    `<robot>_<name>_step(y, ref, z, theta) -> (tau, z_next, stage, qmd, s, sm)`, called as
    `law(ctx, spec)` with a LawContext and this spec (its name and layouts).
    `state_fields`, `setting_fields`: z's and theta's layout for n joints and r base parameters;
    their names come from the shared vocabulary of config.py (`ControllerConfig.settings`,
    `initial_state`) and from `rules` (prefixed `<prefix>_`).  theta holds at least REQUIRED_SETTINGS
    (the runtime's plant reads D_m, B_m and Ts from it) and z the estimates P_hat and K_hat (or Kl_hat
    and Km_hat, or Kinv_hat and Km_hat) that results log (`check_layouts`).
    `adapts`: z starts from the initial estimates P^(0), K^(0) (else from the true P and K, never adapted).
    `stages`: the step's `stage` output is the two-stage law's 1 or 2 (else 0).
    `switching`: "table" (the `[controller] switching` rule applies), "literal" (always eq 33) or "none".
    `rules`: the `[controller.<name>]` subtable: key -> (default, may be zero, meaning).
    `panels`: the extra figure kinds of its replays (e.g. "estimates").
    `hint`: what to try first when one of its runs diverges.
    """

    name: str
    law: str | Callable
    state_fields: Layout
    setting_fields: Layout
    adapts: bool
    summary: str
    stages: bool = False
    switching: str = "none"
    rules: dict[str, Rule] = field(default_factory=dict)
    prefix: str = ""
    panels: tuple[str, ...] = ()
    hint: str = ""

    def __post_init__(self):
        if not self.name.isidentifier():
            raise ValueError(f"controller name {self.name!r}: must be an identifier (it names a C symbol)")
        if self.switching not in ("table", "literal", "none"):
            raise ValueError(f"controller {self.name}: switching must be table, literal or none")
        if self.rules and not self.prefix:
            raise ValueError(f"controller {self.name}: rules need a theta prefix")

    def law_builder(self) -> Callable:
        """The law builder (imported on first use: only laws/ calls this)."""
        if callable(self.law):
            return self.law
        module, _, attr = self.law.partition(":")
        return getattr(importlib.import_module(module), attr)

    def check_layouts(self, n: int, r: int) -> None:
        """The fields every user of a step relies on are there (ValueError naming the missing ones)."""
        theta = {name for name, _ in self.setting_fields(n, r)}
        z = {name for name, _ in self.state_fields(n, r)}
        missing = [f"theta.{k}" for k in REQUIRED_SETTINGS if k not in theta] + [f"theta.{k}" for k in
                                                                                 self.rule_names() if k not in theta]
        if "P_hat" not in z or not ({"K_hat"} <= z or {"Kl_hat", "Km_hat"} <= z or {"Kinv_hat", "Km_hat"} <= z):
            missing.append("z.P_hat and z.K_hat (or Kl_hat and Km_hat, or Kinv_hat and Km_hat)")
        if missing:
            raise ValueError(f"controller {self.name}: its layouts lack {', '.join(missing)}")

    def rule_names(self) -> tuple[str, ...]:
        """theta's field names of the rules, in table order."""
        return tuple(f"{self.prefix}_{key}" for key in self.rules)


_REGISTRY: dict[str, ControllerSpec] = {}


def register(spec: ControllerSpec) -> ControllerSpec:
    """Add a controller (again under the same name: replaced, so a re-imported module is harmless)."""
    taken = {s.prefix: s.name for s in _REGISTRY.values() if s.prefix and s.name != spec.name}
    if spec.prefix and spec.prefix in taken:
        raise ValueError(f"controller {spec.name}: prefix {spec.prefix!r} is {taken[spec.prefix]}'s")
    _REGISTRY[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove a registered controller (a test's temporary one)."""
    if name == DEFAULT:
        raise ValueError(f"{DEFAULT} is the default controller: it cannot be removed")
    _REGISTRY.pop(name, None)


def names() -> tuple[str, ...]:
    """Every registered controller, in registration order (the shipped ones first)."""
    return tuple(_REGISTRY)


def specs() -> tuple[ControllerSpec, ...]:
    return tuple(_REGISTRY.values())


def spec(name: str, source: str = "controller") -> ControllerSpec:
    """The spec of `name`; an unknown name is one ConfigError line listing the registered ones."""
    if name not in _REGISTRY:
        raise ConfigError([f"{source}: must be one of {', '.join(_REGISTRY)}, got {name!r}"])
    return _REGISTRY[name]


def default_controller(table: dict | None) -> str:
    """The controller a description runs by default: its `[controller] default`, else the paper's law."""
    name = (table or {}).get("default", DEFAULT)
    return spec(name, "controller.default").name


def markdown_table() -> str:
    """The registered controllers as a Markdown table (`flexjoint-gen list --controllers`; the docs' table)."""
    switching = {"table": "`[controller] switching`", "literal": "eq 33 as written", "none": "none"}
    rows = ["| controller | adapts P, K | stages | switching | own table | what it is |", "|---|---|---|---|---|---|"]
    for s in _REGISTRY.values():
        own = f"`[controller.{s.name}]`" if s.rules else ""
        name = f"`{s.name}`" + (" (default)" if s.name == DEFAULT else "")
        rows.append(f"| {name} | {'yes' if s.adapts else 'no: true values'} | {'1, 2' if s.stages else 'none'} | "
                    f"{switching[s.switching]} | {own} | {s.summary} |")
    return "\n".join(rows)


def registry_digest() -> str:
    """The registered controllers and their modules' sources (keys the package cache: a controller added
    or changed outside flexjoint_gen regenerates the packages)."""
    h = hashlib.sha256()
    for s in _REGISTRY.values():
        module = s.law.partition(":")[0] if isinstance(s.law, str) else s.law.__module__
        h.update(s.name.encode())
        try:
            h.update(inspect.getsource(importlib.import_module(module)).encode())
            h.update(inspect.getsource(inspect.getmodule(s.state_fields)).encode())
        except (OSError, TypeError):
            h.update(repr(s).encode())
    return h.hexdigest()
