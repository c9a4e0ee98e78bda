"""Stage 4 (codegen): the files of a generated package -> a directory, atomically.

The previous package stays untouched until the new one is complete
(`toolchain.write_atomically`), and a package is never overwritten from
another description of the same name.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import OutputError
from ..toolchain import write_atomically

SOURCE_FILE = ".source"  # written beside the generated files: which description a package came from


def write_package(files: dict[str, str], target: Path, description: str, force: bool = False,
                  source: Path | None = None, keep_existing: bool = False) -> Path:
    """Write atomically: the previous package stays untouched until the new one is complete.

    With `source` (the description file), `SOURCE_FILE` records its path relative to the output
    directory, so that a package is never overwritten from another description of the same name.
    `keep_existing`: a package already at `target` when this one is complete is kept (the package cache).
    """
    target = Path(target)
    parent = target.parent
    if parent.exists() and not parent.is_dir():
        raise OutputError([f"output: {parent} is a file, not a directory"])
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError([f"output: cannot create {parent} ({exc.strerror})"]) from None
    origin = Path(os.path.relpath(Path(source).resolve(), parent.resolve())).as_posix() if source else None
    _refuse_foreign_package(target, description, force, origin)
    write_atomically(target, lambda staging: _fill(staging, files, origin), directory=True,
                     keep_existing=keep_existing)
    return target


def _fill(staging: Path, files: dict[str, str], origin: str | None) -> None:
    for rel, text in files.items():
        path = staging / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8", newline="\n")
    if origin is not None:
        (staging / SOURCE_FILE).write_text(origin + "\n", encoding="utf-8")


def _refuse_foreign_package(target: Path, description: str, force: bool, origin: str | None) -> None:
    manifest_path = target / "MANIFEST.json"
    if force or not target.exists():
        return
    if not manifest_path.exists():
        raise OutputError([f"output: {target} exists and is not a generated package "
                                     "(no MANIFEST.json); choose another -o or remove it"])
    recorded = target / SOURCE_FILE
    if origin is not None and recorded.exists():
        previous = recorded.read_text(encoding="utf-8").strip()
        if previous != origin:
            raise OutputError([f"output: {target} was generated from {previous}, not {origin}; "
                                         "rename the robot or pass --force to overwrite"])
        return
    try:
        previous = json.loads(manifest_path.read_text()).get("description")
    except (ValueError, AttributeError):
        raise OutputError([f"output: {manifest_path} is not a valid manifest; "
                                     "remove the directory or pass --force"]) from None
    if previous != description:
        raise OutputError([f"output: {target} was generated from {previous}, not {description}; "
                                     "rename the robot or pass --force to overwrite"])
