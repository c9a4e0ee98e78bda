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
  kept and handed to the caller's `Report` as it ends (the CLI's stage lines);
* `forked` and `map_halves`, a stage's work split over two processes (the generator's codegen: the
  Python source and the C export side by side).
"""

from __future__ import annotations

import hashlib
import inspect
import os
import pickle
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from .errors import ConfigError, OutputError

LIBS = ("-lm",)
Report = Callable[[str, float], None]  # report(stage, seconds) after each stage of a run
T = TypeVar("T")
R = TypeVar("R")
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


def flags_key() -> str:
    """What a cached library depends on beyond its C: the flags, and with a `native` one (`-march=native`: code
    for this processor only) the processor, so that a cache shared by several machines (a network home)
    never serves one machine's library to another that lacks its instructions."""
    flags = " ".join(c_flags())
    if "native" not in flags:
        return flags
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:  # (Linux) the model and its instruction sets
            cpu = "".join(sorted({line for line in fh if line.startswith(("model name", "flags", "Features"))}))
    except OSError:
        cpu = platform.processor()
    return f"{flags}|{platform.machine()}|{hashlib.sha256(cpu.encode()).hexdigest()[:16]}"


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
_RENDERED = (CCompilerNotFound, c_compiler, c_flags, flags_key, cache_dir)  # into every package's compiled.py
PACKAGE_TOOLCHAIN = "\n".join([f"OPTIMISATION = {OPTIMISATION!r}", f"CFLAGS_ENV = {CFLAGS_ENV!r}", "", "",
                               *(inspect.getsource(item) + "\n" for item in _RENDERED)]).rstrip("\n") + "\n"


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


# ------------------------------------------------------------- two processes for one stage


def fork_is_safe() -> bool:
    """A fork exists and this process runs no other thread (a fork copies only the calling thread: another's
    locks would stay held in the child).  `forked` here and the sweep's LocalPool (study/local.py) fork only
    then."""
    return hasattr(os, "fork") and threading.active_count() == 1


def can_fork() -> bool:
    """A second process for a stage's other half: `fork_is_safe()` and this process may use a second core (its
    CPU affinity, where the system has one)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return fork_is_safe() and cores > 1


@contextmanager
def forked(work: Callable[[], T], what: str) -> Iterator[Callable[[], T]]:
    """`with forked(work, what) as result:` runs `work()` in a forked child while the block runs here;
    `result()` waits for it and returns its value (pickled back through a pipe), or raises its exception.

    The child inherits this process's memory, so nothing is sent to it, and it ignores Ctrl-C: SIGINT
    is blocked from before the fork until the child ignores it and the parent is inside the `try` that
    ends the child, so neither process can be interrupted between the two; the block's KeyboardInterrupt
    (or any exception, also one raised while `result()` waits) leaves the `with`, which ends the child.
    Where `can_fork()` is false, `work()` runs here first.  `what` names the work in the error of a
    child that died.
    """
    if not can_fork():
        value = work()
        yield lambda: value
        return
    sys.stdout.flush()  # (what is buffered now would be printed by both processes)
    sys.stderr.flush()
    read, write = os.pipe()
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    pid = os.fork()
    if pid == 0:  # the child: work, its outcome into the pipe, then out without the parent's exit handlers
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            os.close(read)
            with os.fdopen(write, "wb") as out:
                out.write(_outcome(work))
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(0)
    child = {"pid": pid}
    pipe = None
    try:
        os.close(write)
        pipe = os.fdopen(read, "rb")
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)

        def result() -> T:
            if "status" not in child:
                child["data"] = pipe.read()
                _, child["status"] = os.waitpid(child.pop("pid"), 0)
            data, status = child["data"], child["status"]
            if not (os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0) or not data:
                raise RuntimeError(f"{what}: its forked process stopped abruptly (wait status {status})")
            ok, value = pickle.loads(data)
            if not ok:
                raise value
            return value

        yield result
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        if "pid" in child:  # the block failed before the result came: end the child
            os.kill(child["pid"], signal.SIGKILL)
            os.waitpid(child.pop("pid"), 0)
        if pipe is not None:
            pipe.close()
        else:
            os.close(read)


def _outcome(work: Callable[[], T]) -> bytes:
    """(True, work()) pickled, or (False, its exception), the child's traceback added as a note; an exception
    that does not come back whole from pickle comes back as a RuntimeError with its text."""
    try:
        return pickle.dumps((True, work()))
    except BaseException as exc:  # noqa: BLE001 (every outcome goes back to the parent)
        exc.add_note("(in the forked process)\n" + "".join(traceback.format_exception(exc)).rstrip())
        try:
            data = pickle.dumps((False, exc))
            pickle.loads(data)
            return data
        except Exception:  # noqa: BLE001 (an exception that does not pickle: its text does)
            return pickle.dumps((False, RuntimeError("".join(traceback.format_exception(exc)))))


def map_halves(fn: Callable[[T], R], items: Sequence[T], weight: Callable[[T], float], what: str) -> list[R]:
    """[fn(item) for item in items], the items dealt into two halves of about equal total `weight`
    (heaviest first), one half computed in a forked child (`forked`) while this process does the other."""
    weights = [weight(item) for item in items]
    halves, loads = ([], []), [0.0, 0.0]
    for k in sorted(range(len(items)), key=lambda k: -weights[k]):
        side = 0 if loads[0] <= loads[1] else 1
        halves[side].append(k)
        loads[side] += weights[k]
    if not halves[1]:
        return [fn(item) for item in items]
    out: list = [None] * len(items)
    with forked(lambda: [fn(items[k]) for k in halves[1]], what) as theirs:
        for k in halves[0]:
            out[k] = fn(items[k])
        for k, value in zip(halves[1], theirs()):
            out[k] = value
    return out
