"""Every code block of the docs runs, so the docs cannot rot.

Blocks tagged `python` are executed in order per file (one namespace per file), `bash` blocks
with `bash -e`, and `toml` blocks that describe a robot are loaded and generated.  They run in
a scratch directory laid out like a checkout (robots/, generated/, examples/ linked, docs/
empty), with the venv's bin/ first on PATH.  Blocks tagged `text` are output, not run; a
```` ```text output ```` block right after a `python` block is what that block prints, deterministic:
compared token by token, numbers to 1e-6 relative (1e-12 absolute), everything else exactly.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

pytestmark = pytest.mark.slow  # make test-fast skips this module (docs/architecture.md)

DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
BLOCK = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```", re.S | re.M)
TOKEN = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[^\s\d]+")
OUTPUT_RTOL, OUTPUT_ATOL = 1e-6, 1e-12


def blocks(path: Path) -> list[tuple[str, str, str | None]]:
    """(language, body, the printed output it promises: a `text output` block right after it, or None)."""
    found = BLOCK.findall(path.read_text())
    out = []
    for k, (lang, _, body) in enumerate(found):
        if lang in ("python", "bash", "toml"):
            after = found[k + 1] if k + 1 < len(found) else None
            promised = after[2] if after and after[0] == "text" and "output" in after[1].split() else None
            out.append((lang, body, promised))
    return out


def same_output(printed: str, promised: str) -> bool:
    """Token by token: numbers within OUTPUT_RTOL (relative) or OUTPUT_ATOL, everything else equal."""
    a, b = TOKEN.findall(printed), TOKEN.findall(promised)
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        try:
            fx, fy = float(x), float(y)
        except ValueError:
            if x != y:
                return False
            continue
        if abs(fx - fy) > max(OUTPUT_ATOL, OUTPUT_RTOL * abs(fy)):
            return False
    return True


def test_same_output_rule():
    assert not same_output("[[0.2, 4.6985, 0.1]]\n", "[[0.2, 4.69837, 0.1]]")
    assert same_output("[[0.2, 4.698371, 0.1]]\n", "[[0.2, 4.69837, 0.1]]")
    assert same_output("tracked 0.0097 1030", "tracked 0.009700000001 1030")
    assert not same_output("tracked 0.0097 1030", "did not track 0.0097 1030")


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    for name in ("robots", "generated", "examples", "bench"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "docs").mkdir()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    return tmp_path


@pytest.mark.parametrize("doc", [d for d in DOCS if blocks(d)], ids=lambda d: d.name)
def test_doc_code_blocks_run(doc, scratch):
    from flexjoint_gen.pipeline import generate

    namespace: dict = {"__name__": f"doc_{doc.stem}"}
    for k, (lang, body, promised) in enumerate(blocks(doc)):
        where = f"{doc.name} block {k + 1} ({lang})"
        if lang == "python":
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                exec(compile(body, where, "exec"), namespace)  # noqa: S102 - the docs' own examples
            if promised is not None:
                assert same_output(printed.getvalue(), promised), \
                    f"{where} printed:\n{printed.getvalue()}\nthe doc says:\n{promised}"
        elif lang == "bash":
            proc = subprocess.run(["bash", "-e", "-c", body], capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{where} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        elif re.search(r"^name\s*=", body, re.M):
            path = scratch / "docs" / f"block{k + 1}.toml"
            path.write_text(body)
            package = generate(path)
            assert package.files["MANIFEST.json"], where
