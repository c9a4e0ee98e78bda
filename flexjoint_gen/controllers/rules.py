"""The controllers' own subtables `[controller.<name>]`: a few dimensionless rules each.

A controller's spec may carry rules (registry.py: `rules`, `prefix`) instead of per-joint gains:
its step Function derives the gains from them and from the arm's D(0), D_m, torque scale and
Ts (the switching-free controllers: docs/method.md, "Switching-free controllers").  In theta
each key is prefixed (`sp_bandwidth_max`, ...).  Every key is optional; every value is a
finite number > 0 (>= 0 where the rule may be zero: an adaptation gain of 0 switches it off).
"""

from __future__ import annotations

import math

from ..errors import ConfigError
from .registry import specs


def with_rules() -> dict:
    """The registered controllers that have rules, by name."""
    return {s.name: s for s in specs() if s.rules}


def zero_allowed() -> tuple[str, ...]:
    """theta's rule fields that may be 0 (adaptation gains: 0 switches that adaptation off)."""
    return tuple(f"{s.prefix}_{key}" for s in with_rules().values() for key, (_, zero_ok, _) in s.rules.items()
                 if zero_ok)


def resolve_rules(table: dict, source: str) -> dict[str, float]:
    """theta's rule fields (prefixed) of every controller from the `[controller]` table's subtables."""
    out = {}
    for name, s in with_rules().items():
        sub = table.get(name, {})
        if not isinstance(sub, dict):
            raise ConfigError([f"{source}.{name}: must be a table ([{source}.{name}])"])
        for key in sub:
            if key not in s.rules:
                raise ConfigError([f"{source}.{name}.{key}: unknown field (allowed: {', '.join(s.rules)})"])
        for key, (default, zero_ok, _) in s.rules.items():
            out[f"{s.prefix}_{key}"] = _rule(sub.get(key, default), zero_ok, f"{source}.{name}.{key}")
    return out


def rules_table(rules: dict[str, float]) -> dict[str, dict[str, float]]:
    """The resolved rules as the `[controller.<name>]` subtables (resolving them again gives the same)."""
    return {name: {key: float(rules[f"{s.prefix}_{key}"]) for key in s.rules} for name, s in with_rules().items()
            if all(f"{s.prefix}_{key}" in rules for key in s.rules)}


def _rule(value, zero_ok: bool, where: str) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(float(value))
    if not ok or float(value) < 0 or (float(value) == 0 and not zero_ok):
        bound = ">= 0" if zero_ok else "> 0"
        raise ConfigError([f"{where}: must be a finite number {bound}, got {value!r}"])
    return float(value)
