"""The layout rule of docs/architecture.md, read off the sources: which folder may import which.

Every import is read, function-level ones included (ast, not a regex), resolved to
the module it names, and mapped to its stage; a stage may import only the stages
below it.  Also: no module over 450 lines, and one atomic writer (toolchain.py).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "flexjoint_gen"
GENERATOR = {"description", "symbolic", "laws", "codegen", "pipeline"}
# "flexjoint_gen": the package's __version__; "controllers": the registry and the [controller] schema;
# "estimates": reading identify's identified.json
LEAVES = {"flexjoint_gen", "errors", "resources", "toolchain", "controllers", "estimates"}
# stage -> the stages it may import (besides itself, its own folder)
ALLOWED = {
    "errors": set(),
    "estimates": {"errors"},
    "resources": set(),
    "toolchain": {"errors"},
    "controllers": {"errors", "estimates"},  # the registry and the [controller] schema: a leaf, no law
    "description": {"errors", "toolchain", "estimates"},
    "symbolic": {"description", "errors"},
    "laws": {"errors", "controllers"},
    "codegen": {"laws", "symbolic", "description", "controllers", "errors", "resources", "toolchain",
                "flexjoint_gen", "estimates"},  # estimates: rendered into the package's controller.py
    "pipeline": GENERATOR | LEAVES,
    "identification": {"description", "symbolic", "errors", "toolchain", "plotting"},
    "plotting": {"errors", "controllers"},
    "runtime": {"errors", "toolchain", "plotting", "controllers", "description.conditions", "description.friction"},
    "study": {"pipeline", "runtime", "plotting", "controllers", "description.conditions", "errors", "toolchain",
              "estimates"},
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
    assert allowed("flexjoint_gen.runtime.config", "flexjoint_gen.controllers.schema")
    assert not allowed("flexjoint_gen.controllers.registry", "flexjoint_gen.laws.controller")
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


ROOT = PACKAGE.parent
SHIPPED_CONTROLLERS = ("adaptive", "pd_gravity", "singular_perturbation", "backstepping")  # "known" is a table key too


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the string constants that are docstrings (module, class, function)."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
    return ids


@pytest.mark.parametrize("path", [p for p in modules() if "controllers" not in p.parts],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_controllers_are_named_only_in_their_modules(path):
    """No code outside controllers/ names a controller: it iterates the registry (docstrings may name them)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = _docstrings(tree)
    found = [f"line {node.lineno}: {node.value!r}" for node in ast.walk(tree)
             if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
             and node.value in SHIPPED_CONTROLLERS]
    assert not found, f"use the registry (flexjoint_gen.controllers) instead: {', '.join(found)}"


def test_templates_name_no_controller():
    found = [f"{p.name}: {name}" for p in sorted((ROOT / "templates").glob("*.j2"))
             for name in SHIPPED_CONTROLLERS if f'"{name}"' in p.read_text(encoding="utf-8")]
    assert not found, f"render the names from the registry: {', '.join(found)}"


# files the repository does not have, cited by earlier drafts
MISSING_SOURCES = re.compile(r"\bERRATA\b|\bpaper\.md\b|\bDESIGN(\.md)?\b")
# a repository path in prose: folder/name.ext under one of the repository's folders (a path inside
# flexjoint_gen/ may omit "flexjoint_gen/"); other trees (pybullet/, a generated package's c/) are not ours
OUTPUTS = {"out", "build", "dist"}  # what `make demo`, benches and builds write (git-ignored): cited, not shipped
FOLDERS = ({p.name for p in ROOT.iterdir() if p.is_dir() and not p.name.startswith(".")} - OUTPUTS) | \
    {p.name for p in PACKAGE.iterdir() if p.is_dir() and not p.name.startswith("_")}
CITED_PATH = re.compile(r"(?<![\w./<{-])((?:[\w-]+/)+[\w.-]+\.(?:md|py|toml|j2|c|h|urdf|csv))(?![\w-]|\.\w)")


def _prose_files() -> list[Path]:
    """Where docstrings, comments and docs live: sources, templates, benchmarks, descriptions, docs."""
    files = [*modules(), *sorted((ROOT / "templates").glob("*.j2")), *sorted((ROOT / "bench").glob("*.py")),
             *sorted((ROOT / "robots").glob("*.toml")), *sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md",
             *sorted((ROOT / "examples").glob("*.*"))]
    return [p for p in files if p.is_file()]


def _exists(cited: str) -> bool:
    """True for a file the repository has, or a path that is not the repository's (or a user's own, my_*)."""
    if cited.split("/")[0] not in FOLDERS or "my_" in cited:
        return True
    return any((base / cited).exists() for base in (ROOT, PACKAGE, ROOT / "docs"))


@pytest.mark.parametrize("path", _prose_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_reference_to_a_missing_file(path):
    """Docs, docstrings and comments cite only files the repository has (the paper by title and equation)."""
    bad = []
    for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        bad += [f"line {k}: {m.group(0)!r}" for m in MISSING_SOURCES.finditer(line)]
        bad += [f"line {k}: {m.group(1)} (no such file)" for m in CITED_PATH.finditer(line)
                if not _exists(m.group(1))]
    assert not bad, f"{path.relative_to(ROOT)}: " + "; ".join(bad)


def test_the_missing_file_check_catches_one():
    assert MISSING_SOURCES.search("the corrected spec (ERRATA 3)")
    assert [m.group(1) for m in CITED_PATH.finditer("see docs/nowhere.md and laws/controller.py")] == \
        ["docs/nowhere.md", "laws/controller.py"]
    assert not _exists("docs/nowhere.md") and _exists("laws/controller.py") and _exists("pybullet/a1/a1.urdf")
