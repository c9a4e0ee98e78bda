"""The layout rule of docs/architecture.md, read off the sources: which folder may import which.

Every import is read, function-level ones included (ast, not a regex), resolved to
the module it names, and mapped to its stage; a stage may import only the stages
below it.  Also: no module over 450 lines, and one atomic writer (toolchain.py).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "flexjoint_gen"
GENERATOR = {"description", "symbolic", "laws", "codegen", "pipeline"}
# "flexjoint_gen": the package's __version__
LEAVES = {"flexjoint_gen", "errors", "resources", "toolchain", "estimates"}
# stage -> the stages it may import (besides itself, its own folder)
ALLOWED = {
    "errors": set(),
    "estimates": {"errors"},
    "resources": set(),
    "toolchain": {"errors"},
    "description": {"errors", "toolchain", "estimates"},
    "symbolic": {"description", "errors"},
    "laws": {"errors", "description.controller_table"},
    "codegen": {"laws", "symbolic", "description", "errors", "resources", "toolchain", "flexjoint_gen"},
    "pipeline": GENERATOR | LEAVES,
    "identification": {"description", "symbolic", "errors", "toolchain", "plotting"},
    "plotting": {"errors"},
    "runtime": {"errors", "toolchain", "plotting", "description.controller_table", "description.conditions",
                "description.friction"},
    "study": {"pipeline", "runtime", "plotting", "description.controller_table", "description.conditions", "errors",
              "toolchain"},
    "cli": GENERATOR | LEAVES | {"runtime", "plotting", "study", "identification"},
    "flexjoint_gen": set(),  # the package __init__: lazy entry points only (importlib strings)
}
MAX_LINES = 450


def modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def stage(module: str) -> str:
    """flexjoint_gen.symbolic.regressor -> symbolic; flexjoint_gen.errors -> errors; flexjoint_gen -> flexjoint_gen."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in the file, at any depth."""
    own = module_name(path)
    package = own if path.name == "__init__.py" else own.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.append((node.lineno, target))
            # `from . import inspect` names a submodule: check it too
            found += [(node.lineno, f"{target}.{alias.name}") for alias in node.names
                      if (PACKAGE.parent / f"{target}.{alias.name}".replace(".", "/")).with_suffix(".py").exists()
                      or (PACKAGE.parent / f"{target}.{alias.name}".replace(".", "/")).is_dir()]
    return [(line, m) for line, m in found if m == "flexjoint_gen" or m.startswith("flexjoint_gen.")]


def allowed(importer: str, imported: str) -> bool:
    own, other = stage(importer), stage(imported)
    if own == other:
        return True
    rules = ALLOWED[own]
    return other in rules or any(imported == f"flexjoint_gen.{r}" or imported.startswith(f"flexjoint_gen.{r}.")
                                 for r in rules if "." in r)


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_only_downward(path):
    importer = module_name(path)
    bad = [f"line {line}: {importer} imports {imported} ({stage(importer)} may import: "
           f"{', '.join(sorted(ALLOWED[stage(importer)])) or 'nothing of flexjoint_gen'})"
           for line, imported in imported_modules(path) if not allowed(importer, imported)]
    assert not bad, "\n".join(bad)


def test_every_module_has_a_stage():
    assert {stage(module_name(p)) for p in modules()} <= set(ALLOWED)


def test_the_rule_catches_a_back_edge():
    """The checker itself: back-edges are refused, and function-level imports are read."""
    assert not allowed("flexjoint_gen.runtime.simulate", "flexjoint_gen.pipeline")
    assert not allowed("flexjoint_gen.runtime.config", "flexjoint_gen.description.chain")
    assert not allowed("flexjoint_gen.symbolic.regressor", "flexjoint_gen.laws.context")
    assert not allowed("flexjoint_gen.codegen.writer", "flexjoint_gen.runtime.package")
    assert allowed("flexjoint_gen.runtime.config", "flexjoint_gen.description.controller_table")
    inner = [m for _, m in imported_modules(PACKAGE / "runtime" / "result.py")]
    assert "flexjoint_gen.plotting" in inner  # imported inside SimulationResult.plot


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_over_450_lines(path):
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{path.relative_to(PACKAGE)} has {lines} lines (> {MAX_LINES}): split it by concern"


def test_one_atomic_writer():
    """Only toolchain.write_atomically renames outputs into place or makes staging directories."""
    offenders = [f"{p.relative_to(PACKAGE)}:{k}" for p in modules() if p.name != "toolchain.py"
                 for k, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
                 if any(word in line for word in ("os.replace(", "os.rename(", "mkdtemp(", "mkstemp("))]
    assert not offenders, f"write through toolchain.write_atomically instead: {', '.join(offenders)}"
