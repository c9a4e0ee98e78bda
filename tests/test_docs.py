"""Every code block of the docs runs, so the docs cannot rot.

Blocks tagged `python` are executed in order per file (one namespace per file), `bash` blocks
with `bash -e`, and `toml` blocks that describe a robot are loaded and generated.  They run in
a scratch directory laid out like a checkout (robots/, generated/, examples/ linked, docs/
empty), with the venv's bin/ first on PATH.  Blocks tagged `text` are output, not run.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

pytestmark = pytest.mark.slow  # make test-fast skips this module (docs/architecture.md)

DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
BLOCK = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```", re.S | re.M)


def blocks(path: Path) -> list[tuple[str, str]]:
    return [(lang, body) for lang, body in BLOCK.findall(path.read_text()) if lang in ("python", "bash", "toml")]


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
    for k, (lang, body) in enumerate(blocks(doc)):
        where = f"{doc.name} block {k + 1} ({lang})"
        if lang == "python":
            exec(compile(body, where, "exec"), namespace)  # noqa: S102 - the docs' own examples
        elif lang == "bash":
            proc = subprocess.run(["bash", "-e", "-c", body], capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{where} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        elif re.search(r"^name\s*=", body, re.M):
            path = scratch / "docs" / f"block{k + 1}.toml"
            path.write_text(body)
            package = generate(path)
            assert package.files["MANIFEST.json"], where
