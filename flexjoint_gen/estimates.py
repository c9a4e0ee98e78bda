"""Leaf module: identified parameters (identify's identified.json) as a controller's initial estimates.

`flexjoint-gen identify` writes, under `estimates`, the base parameter vector P by name (`P_names`,
the generated package's order) and, when the log had motor positions, the stiffness K.
`load_estimates(source, base_names, n)` maps them onto a package's base parameters and returns the
`initial_estimates` table every controller entry point takes ({"P": [...], "K": [...]}); a name the
package has and the file lacks, or a wrong count, is one `file: field: rule` line each.

The generated package's `Controller(estimates=...)` runs this module's functions, rendered into its
controller.py (codegen/package_files.py): one mapping rule for `simulate --estimates`, a description's
`initial_estimates = "identified.json"`, a sweep's `estimates` axis and the package.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .errors import ConfigError


def load_estimates(source: str | Path | dict, base_names, n: int) -> dict:
    """{"P": P^(0) in `base_names` order, "K": K^(0) if identified} from an identified.json: its path, or
    its parsed content (a dict; its lines then name "identified.json")."""
    if isinstance(source, dict):  # estimates_for checks the table's shape
        return estimates_for(source.get("estimates"), base_names, n, "identified.json")
    return estimates_for(read_estimates(source), base_names, n, Path(source).name)


def read_estimates(path: str | Path) -> dict:
    """The `estimates` table of an identified.json file ({"P_names", "P"[, "K"]}), its shape checked."""
    path = Path(path)
    label = path.name
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{label}: cannot read ({exc.strerror})") from None
    except (ValueError, UnicodeDecodeError):
        raise ConfigError(f"{label}: not a JSON file (expected identified.json from flexjoint-gen identify)") from None
    return estimates_table(data, label)


def estimates_table(data, label: str) -> dict:
    """The `estimates` table of an identified.json's content, its shape checked (`label` names the file)."""
    table = data.get("estimates") if isinstance(data, dict) else None
    if not isinstance(table, dict) or not isinstance(table.get("P_names"), list) or \
            not isinstance(table.get("P"), list) or len(table["P_names"]) != len(table["P"]):
        raise ConfigError(f"{label}: estimates: missing or malformed (needs P_names and P of equal length; "
                          f"write it with flexjoint-gen identify)")
    names = table["P_names"]
    if not all(isinstance(name, str) for name in names) or len(set(names)) != len(names):
        raise ConfigError(f"{label}: estimates.P_names: must be distinct names (strings), got {names!r}")
    return {key: table[key] for key in ("P_names", "P", "K") if key in table}


def estimates_for(table: dict, base_names, n: int, label: str) -> dict:
    """A read_estimates table (or a description's inline one) mapped by name onto these base parameters (module
    docstring)."""
    table = estimates_table({"estimates": table}, label)  # its shape checked again: an inline table was not
    by_name = dict(zip(table["P_names"], table["P"]))
    problems = [f"{label}: estimates.P_names: no {name} (the package's base parameters: {', '.join(base_names)})"
                for name in base_names if name not in by_name]
    problems += [f"{label}: estimates.P: {name} = {by_name[name]!r} is not a finite number"
                 for name in base_names if name in by_name and not finite_number(by_name[name])]
    out = {"P": [float(by_name[name]) for name in base_names]} if not problems else {}
    if "K" in table:
        k = table["K"]
        if not isinstance(k, list) or len(k) != n or not all(finite_number(v) and v > 0 for v in k):
            problems.append(f"{label}: estimates.K: must be {n} positive numbers")
        else:
            out["K"] = [float(v) for v in k]
    if problems:
        raise ConfigError(problems)
    return out


def finite_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
