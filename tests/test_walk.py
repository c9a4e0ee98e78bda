"""The walk of a description through `generate` and of a package through `simulate`.

docs/architecture.md: a description enters each generator stage once, in pipeline order
(description -> symbolic -> laws -> codegen), and a package goes through the runtime's stages
once each (load, settings, the sample Function, substeps, the chunk engine, the result) without
entering any generator stage.  Checked by tracing every Python call (`sys.setprofile`).
"""
from __future__ import annotations

import sys
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

import flexjoint_gen
import flexjoint_gen.pipeline as pipeline
from flexjoint_gen.runtime import cosine, simulate

ROOT = Path(flexjoint_gen.__file__).parent
REPO = ROOT.parent
LEAVES = {"controllers", "errors", "toolchain", "resources", "estimates"}
GENERATOR = ("description", "symbolic", "laws", "codegen", "pipeline")


def _where(code) -> tuple[str, ...] | None:
    return _parts(code.co_filename)


@lru_cache(maxsize=None)
def _parts(filename: str) -> tuple[str, ...] | None:
    """A file's path inside flexjoint_gen as parts, or None (once per file: the hook sees millions of calls)."""
    path = Path(filename)
    return path.relative_to(ROOT).parts if path.is_relative_to(ROOT) else None


@contextmanager
def _calls(keep):
    """Every call `keep(callee, caller)` accepts, in order, as (module path, qualified name)."""
    seen: list[tuple[str, str]] = []

    def profile(frame, event, arg):
        if event != "call" or frame.f_code.co_name == "<module>":
            return
        callee, caller = _where(frame.f_code), frame.f_back and _where(frame.f_back.f_code)
        if callee and keep(callee, caller):
            seen.append(("/".join(callee), frame.f_code.co_qualname))

    sys.setprofile(profile)
    try:
        yield seen
    finally:
        sys.setprofile(None)


def _runs(items):
    out = []
    for item in items:
        if not out or out[-1] != item:
            out.append(item)
    return out


def test_generate_enters_each_stage_once_in_order():
    # what the pipeline calls: stage functions (a method of a stage's data, `robot.flexibility()`,
    # reads what that stage produced and does not enter it again); the leaves are everyone's
    def keep(callee, caller):
        return caller == ("pipeline.py",) and callee[0].removesuffix(".py") not in LEAVES | {"pipeline"}

    with _calls(keep) as seen:
        # a report asks for the stages to run (tests/conftest.py memoises generate without one)
        pipeline.generate(REPO / "robots" / "planar_2r.toml", report=lambda stage, seconds: None)
    stages = _runs(module.split("/")[0] for module, qualname in seen if "." not in qualname)
    assert stages == ["description", "symbolic", "laws", "codegen"], seen


def test_simulate_walks_the_runtime_once_and_no_generator_stage(tmp_path):
    package = REPO / "generated" / "planar_2r"
    simulate(package, cosine(2), t_end=0.05)  # the substep choice and the chunk library cached
    with _calls(lambda callee, caller: True) as seen:
        simulate(package, cosine(2), t_end=0.05)
    generator = sorted({m for m, _ in seen if m.split("/")[0].removesuffix(".py") in GENERATOR
                        and m not in ("description/conditions.py", "description/friction.py")})
    assert not generator, f"simulate entered generator stages: {generator}"
    once = {"runtime/package.py": "load_package", "runtime/config.py": "controller_config",
            "runtime/step.py": "for_controller", "runtime/substeps.py": "default_substeps",
            "runtime/engine.py": "run_chunks", "runtime/simulate.py": "result_from_logs"}
    first = []
    for module, name in once.items():
        calls = [i for i, call in enumerate(seen) if call == (module, name)]
        assert len(calls) == 1, f"{module}:{name} called {len(calls)} times"
        first.append(calls[0])
    assert first == sorted(first), dict(zip(once, first))
