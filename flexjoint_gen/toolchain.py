"""Leaf module: the machine's tools that generator and runtime share.

* the C build policy, one for every C flexjoint_gen compiles or writes a recipe for (the runtime's
  chunks, a package's c/Makefile, a package's `compiled()`): the compiler `c_compiler()` (`$CC`, split
  like a shell, else `cc`) and the flags `c_flags()` (OPTIMISATION, or `$FLEXJOINT_GEN_CFLAGS`
  instead, and -fPIC); `run_compiler`, `build_shared_library`.  A generated package cannot import
  flexjoint_gen: its compiled.py gets these functions' source rendered in (`PACKAGE_TOOLCHAIN`);
* `write_atomically`, the one way any output is written: built under a
  temporary name beside its target, then renamed into place, so a reader
  never sees half a file or half a directory;
* `cache_dir`, where compiled simulation chunks and cached packages live
  (`$FLEXJOINT_GEN_CACHE`, else `$XDG_CACHE_HOME/flexjoint_gen`);
* `mujoco_module`, the optional MuJoCo bindings (the MJCF reader, the MuJoCo engine);
* `stage_timer`, the stage clock of a multi-stage run (`generate`, `identify`): each stage's seconds
  kept and handed to the caller's `Report` as it ends (the CLI's stage lines).
"""

from __future__ import annotations

import inspect
import os
import shlex
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

from .errors import ConfigError, OutputError

LIBS = ("-lm",)
Report = Callable[[str, float], None]  # report(stage, seconds) after each stage of a run
# CasADi's C is long straight-line code: at -Og its calls are as fast as at -O1 and it compiles 3-4 times
# quicker (bench/bench_c_export.py measures both levels, docs/benchmarks of the README)
OPTIMISATION = "-Og"
CFLAGS_ENV = "FLEXJOINT_GEN_CFLAGS"  # replaces OPTIMISATION, e.g. "-O3 -march=native" (for this machine only)


class CCompilerNotFound(RuntimeError):
    """No C compiler on this machine (`cc`, or `$CC`)."""


class CCompileError(RuntimeError):
    """The C compiler rejected generated sources."""


# ------------------------------------------------------------- C compiler


def c_compiler(needed_by: str = "flexjoint_gen") -> list[str]:
    """The C compiler command: `$CC` split like a shell (it may carry flags), else `cc`, found on PATH."""
    command = shlex.split(os.environ.get("CC") or "cc")
    found = shutil.which(command[0]) if command else None
    if found is None:
        raise CCompilerNotFound(f"no C compiler: {needed_by} needs a C compiler, and CC="
                                f"{os.environ.get('CC') or 'cc'!r} is not on PATH (install gcc or clang, or set CC)")
    return [found, *command[1:]]


def c_flags() -> tuple[str, ...]:
    """The compile flags of every C build: `$FLEXJOINT_GEN_CFLAGS` (default OPTIMISATION) and -fPIC."""
    return (*shlex.split(os.environ.get(CFLAGS_ENV) or OPTIMISATION), "-fPIC")



def run_compiler(command: list[str], cwd: Path) -> None:
    """Run one compiler command in `cwd`; a failure is a CCompileError with the compiler's stderr."""
    result = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        raise CCompileError(f"{' '.join(command)} failed in {cwd} (exit {result.returncode}):\n"
                            + result.stderr[-4000:])


def build_shared_library(sources: list[Path], target: Path) -> Path:
    """Compile `sources` (one object each, in parallel) and link them into the shared library `target`."""
    compiler, flags = c_compiler(), c_flags()

    def compile_one(source: Path) -> str:
        obj = source.with_suffix(".o")
        run_compiler([*compiler, *flags, "-c", source.name, "-o", obj.name], source.parent)
        return str(obj.resolve())

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        objects = list(pool.map(compile_one, sources))
    return write_atomically(target, lambda tmp: run_compiler(
        [*compiler, "-shared", *objects, "-o", str(tmp.resolve()), *LIBS], target.parent))


# ------------------------------------------------------------- atomic writes


def write_atomically(target: Path, build: Callable[[Path], None], *, directory: bool = False,
                     keep_existing: bool = False) -> Path:
    """Have `build(staging)` make `target` under a temporary name beside it, then rename it into place.

    With `directory`, `staging` is a fresh empty directory (ordinary permissions, not mkdtemp's
    0700) and a previous `target` directory is replaced whole; otherwise `build` writes the file
    `staging`.  If `build` fails or is interrupted, nothing of it is left and `target` is as before.
    With `keep_existing` (a cache entry, the same whoever writes it), a `target` that another process
    put there meanwhile wins: `staging` is dropped, and that `target` is never moved under its readers.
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
        if keep_existing and target.exists():
            _remove(staging)
            return target
        if directory and target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
            os.replace(target, old / target.name)
        os.replace(staging, target)
    except BaseException as exc:
        if keep_existing and isinstance(exc, OSError) and target.exists():  # the other rename came first
            _remove(staging)
            return target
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
    """Compiled chunks and cached packages: `$FLEXJOINT_GEN_CACHE`, else `$XDG_CACHE_HOME/flexjoint_gen`
    (an empty XDG_CACHE_HOME counts as unset), ~/.cache/flexjoint_gen by default."""
    base = os.environ.get("FLEXJOINT_GEN_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "flexjoint_gen")
    return Path(base)


def mujoco_module(feature: str):
    """The `mujoco` package, or a ConfigError saying how to install it (`feature` names what needs it)."""
    try:
        import mujoco
    except ImportError:
        raise ConfigError([f"{feature} needs MuJoCo: pip install 'flexjoint_gen[mujoco]'"]) from None
    return mujoco


# what a generated package shares with flexjoint_gen but cannot import (templates/compiled.py.j2 renders it)
PACKAGE_TOOLCHAIN = "\n".join([f"OPTIMISATION = {OPTIMISATION!r}", f"CFLAGS_ENV = {CFLAGS_ENV!r}", "", "",
                               *(inspect.getsource(item) + "\n" for item in (CCompilerNotFound, c_compiler, c_flags,
                                                                                cache_dir))]).rstrip("\n") + "\n"


def stage_timer(timings: dict[str, float], report: Report | None = None) -> Callable[[str], object]:
    """`with stage(name):` times one stage into `timings[name]`, then calls `report(name, seconds)`."""

    @contextmanager
    def stage(name: str) -> Iterator[None]:
        start = time.perf_counter()
        yield
        timings[name] = time.perf_counter() - start
        if report is not None:
            report(name, timings[name])

    return stage
