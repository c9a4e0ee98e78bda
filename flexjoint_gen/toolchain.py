"""Leaf module: the machine's tools that generator and runtime share.

* the C compiler (`c_compiler`, `run_compiler`, `build_shared_library`);
* `write_atomically`, the one way any output is written: built under a
  temporary name beside its target, then renamed into place, so a reader
  never sees half a file or half a directory;
* `cache_dir`, where compiled simulation chunks and cached packages live
  (`$FLEXJOINT_GEN_CACHE`, else `$XDG_CACHE_HOME/flexjoint_gen`);
* `mujoco_module`, the optional MuJoCo bindings (the MJCF reader, the MuJoCo engine).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .errors import ConfigError, OutputError

LIBS = ("-lm",)


class CCompilerNotFound(RuntimeError):
    """No C compiler on this machine (`cc`, or `$CC`)."""


class CCompileError(RuntimeError):
    """The C compiler rejected generated sources."""


# ------------------------------------------------------------- C compiler


def c_compiler() -> str:
    """The system C compiler: `$CC` if set, else `cc` on PATH."""
    name = os.environ.get("CC") or "cc"
    found = shutil.which(name)
    if found is None:
        raise CCompilerNotFound(f"no C compiler: {name!r} is not on PATH (install gcc or clang, or set CC)")
    return found


def run_compiler(command: list[str], cwd: Path) -> None:
    """Run one compiler command in `cwd`; a failure is a CCompileError with the compiler's stderr."""
    result = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        raise CCompileError(f"{' '.join(command)} failed in {cwd} (exit {result.returncode}):\n"
                            + result.stderr[-4000:])


def build_shared_library(sources: list[Path], target: Path, opt: str = "-O1") -> Path:
    """Compile `sources` (one object each, in parallel) and link them into the shared library `target`."""
    compiler = c_compiler()

    def compile_one(source: Path) -> str:
        obj = source.with_suffix(".o")
        run_compiler([compiler, opt, "-fPIC", "-c", source.name, "-o", obj.name], source.parent)
        return str(obj.resolve())

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        objects = list(pool.map(compile_one, sources))
    return write_atomically(target, lambda tmp: run_compiler(
        [compiler, "-shared", *objects, "-o", str(tmp.resolve()), *LIBS], target.parent))


# ------------------------------------------------------------- atomic writes


def write_atomically(target: Path, build: Callable[[Path], None], *, directory: bool = False) -> Path:
    """Have `build(staging)` make `target` under a temporary name beside it, then rename it into place.

    With `directory`, `staging` is a fresh empty directory (ordinary permissions, not mkdtemp's
    0700) and a previous `target` directory is replaced whole; otherwise `build` writes the file
    `staging`.  If `build` fails or is interrupted, nothing of it is left and `target` is as before.
    """
    target = Path(target)
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-", dir=parent)) if directory else \
            parent / f".{target.name}.{os.getpid()}.tmp"
    except OSError as exc:
        raise OutputError(f"output: cannot write in {parent} ({exc.strerror})") from None
    if directory:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(staging, 0o777 & ~umask)
    old = None
    try:
        build(staging)
        if directory and target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
            os.replace(target, old / target.name)
        os.replace(staging, target)
    except BaseException:
        if old is not None and not target.exists():
            os.replace(old / target.name, target)  # put the previous directory back
        _remove(staging)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old)
    return target


def write_text_atomically(target: Path, text: str) -> Path:
    """`write_atomically` for one text file (UTF-8, Unix newlines)."""
    return write_atomically(target, lambda tmp: tmp.write_text(text, encoding="utf-8", newline="\n"))


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


# ------------------------------------------------------------- cache


def cache_dir() -> Path:
    """Compiled chunks and cached packages: `$FLEXJOINT_GEN_CACHE`, else the user's cache directory."""
    base = os.environ.get("FLEXJOINT_GEN_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "flexjoint_gen")
    return Path(base)


def mujoco_module(feature: str):
    """The `mujoco` package, or a ConfigError saying how to install it (`feature` names what needs it)."""
    try:
        import mujoco
    except ImportError:
        raise ConfigError([f"{feature} needs MuJoCo: pip install 'flexjoint_gen[mujoco]'"]) from None
    return mujoco
