"""The chunk engine: samples of the sampled loop (step.py) advanced CHUNK at a time, for one run or a batch.

`chunk_function` puts CHUNK samples into one `mapaccum` Function, code-generated
to C and compiled once per package, controller, integrator and substeps (cached in
`toolchain.cache_dir()`), or left on CasADi's virtual machine.  `run_chunks`
advances B runs at once through `fn.map(B)`; `simulate` is the case B = 1 and
a sweep's batch the general one, so the step count (`sample_count`) and the
divergence rule (`leaves_bounds`) exist once.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from ..toolchain import CCompilerNotFound, c_compiler, c_flags, cache_dir, flags_key, run_compiler, write_atomically
from . import sensors as sensors_module
from . import step as step_module
from .sensors import SensorModel
from .step import DEFAULT_INTEGRATOR, sample_step

CHUNK = 100  # samples per call (1 s at Ts = 0.01): divergence check and progress granularity
BOUNDS = {"angle": 1e3, "velocity": 1e5, "torque": 1e7}

Progress = Callable[[int, int], None]  # (chunks done, chunks in all)


def sample_count(t_end: float, Ts: float) -> int:
    """Samples t_k = k Ts in [0, t_end): the one rule for simulate, sweeps and replays."""
    return max(1, math.ceil(t_end / Ts - 1e-9))


def leaves_bounds(x: np.ndarray, axis=None) -> np.ndarray:
    """A state that is non-finite or beyond the velocity bound: the run stops being integrated."""
    return ~(np.max(np.abs(x), axis=axis) < BOUNDS["velocity"])  # NaN compares False: bad


# ------------------------------------------------------------- the chunk Function


_CHUNKS: dict[tuple, ca.Function] = {}


def package_identity(pkg) -> tuple:
    """A package's identity for the in-memory caches: its path and the state of its functions.py."""
    stat = os.stat(os.path.join(os.path.dirname(pkg.__file__), "functions.py"))  # (os.path: per run, cheap)
    return pkg.__file__, stat.st_mtime_ns, stat.st_size


def chunk_function(pkg, controller: str, substeps: int, compiled: bool,
                   sensors: SensorModel | None = None, integrator: str = DEFAULT_INTEGRATOR) -> ca.Function:
    """CHUNK samples in one Function (x0, c0, refs, par) -> (X, C, L); built once per process.

    The switching rule is a setting (theta), so one Function serves every rule and tuning; a
    non-ideal sensor model (sensors.py) is part of the loop's structure, so of the key.
    """
    sensors = None if sensors is None or sensors.ideal else sensors
    key = (package_identity(pkg), controller, substeps, compiled, sensors, integrator)
    if key not in _CHUNKS:
        _CHUNKS[key] = _build_chunk_function(pkg, controller, substeps, compiled, sensors, integrator)
    return _CHUNKS[key]


def _build_chunk_function(pkg, controller: str, substeps: int, compiled: bool,
                          sensors: SensorModel | None, integrator: str) -> ca.Function:
    key = _cache_key(pkg, controller, substeps, sensors, integrator) if compiled else ""
    if compiled:  # a library compiled before (this process or another) needs no Function built
        name = f"{pkg.NAME}_{controller}_sample_{substeps}_chunk"  # the name the Function below gets
        so = _library(name, key)
        if so.exists():
            return ca.external(name, str(so))
    step = sample_step(pkg, controller, substeps, sensors=sensors, integrator=integrator)
    x0, c0 = ca.MX.sym("x0", step.size1_in("x")), ca.MX.sym("c0", step.size1_in("c"))
    refs = ca.MX.sym("refs", step.size1_in("ref"), CHUNK)
    par = ca.MX.sym("par", step.size1_in("par"))
    # CHUNK calls in a row, not mapaccum: par reaches every call as it is (mapaccum maps it, so it would
    # be repeated CHUNK times and copied per sample: 4 % of the Panda's PD loop)
    x, c, columns = x0, c0, []
    for k in range(CHUNK):
        out = step(x=x, c=c, ref=refs[:, k], par=par)
        x, c = out["x_next"], out["c_next"]
        columns.append((x, c, out["log"]))
    outs = [ca.horzcat(*column) for column in zip(*columns)]
    name = f"{step.name()}_{substeps}_chunk"
    fn = ca.Function(name, [x0, c0, refs, par], outs, ["x0", "c0", "refs", "par"], ["X", "C", "L"])
    if not compiled:
        return fn
    try:
        c_compiler()
    except CCompilerNotFound:
        print("note: no C compiler found, simulating on CasADi's virtual machine", file=sys.stderr)
        return fn
    return _compiled(fn, key)


def _cache_key(pkg, controller: str, substeps: int, sensors: SensorModel | None, integrator: str) -> str:
    h = hashlib.sha256()
    h.update((Path(pkg.__file__).parent / "functions.py").read_bytes())
    h.update(inspect.getsource(step_module).encode())
    h.update(f"{controller}|{integrator}|{substeps}|{CHUNK}|{ca.__version__}|{flags_key()}".encode())
    if sensors is not None:
        h.update(inspect.getsource(sensors_module).encode() + repr(sensors).encode())
    return h.hexdigest()[:20]


def _library(name: str, key: str) -> Path:
    return cache_dir() / f"{name}_{key}.so"


def _compiled(fn: ca.Function, key: str) -> ca.Function:
    so = _library(fn.name(), key)
    if not so.exists():
        write_atomically(so, lambda target: _compile(fn, target))  # concurrent runs never load half a library
    return ca.external(fn.name(), str(so))


def _compile(fn: ca.Function, target: Path) -> None:
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        run_compiler([*c_compiler(), *c_flags(), "-shared", f"{fn.name()}.c", "-o", str(target.resolve()), "-lm"],
                     Path(tmp))


# ------------------------------------------------------------- running


_MAPPED: dict[tuple[int, int, int], tuple] = {}


def _mapped(fn: ca.Function, batch: int) -> tuple:
    """`fn.map(batch)` with a zero-copy buffer evaluator and the slots of its inputs (x0, c0, refs, par) and
    outputs (X, C, L), built once per thread, Function and batch size (a buffer holds one run's pointers:
    runs in two threads, e.g. a dask worker's, each need their own).

    Keyed by the Function object (chunk_function keeps one per controller, rule and substeps);
    the entry holds `fn`, so its id is not reused.
    """
    key = (id(fn), batch, threading.get_ident())
    if key not in _MAPPED:
        slots = ([fn.index_in(k) for k in ("x0", "c0", "refs", "par")], [fn.index_out(k) for k in ("X", "C", "L")])
        _MAPPED[key] = (fn, *fn.map(batch).buffer(), *slots)
    return _MAPPED[key][1:]


def run_chunks(fn: ca.Function, x0: np.ndarray, c0: np.ndarray, refs: np.ndarray, par: np.ndarray, steps: int,
               progress: Progress | None = None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """B runs through `fn.map(B)`, CHUNK samples per call; per run (xs, cs, logs), one row per sample.

    x0 (B, 4n), c0 (B, nc), refs (B, steps, 5n) (q_d and its 4 derivatives per sample), par (B, npar).
    CasADi matrices are column-major, so a C-ordered (B, CHUNK, rows) array is the mapped
    Function's (rows, B * CHUNK) argument as is.  One run (B = 1, `simulate`): the chunk writes its
    samples straight into the run's own arrays and reads its block of refs where it lies, so nothing is
    copied per chunk.  A run stops being recorded after the chunk that ends with a state that `leaves_bounds`;
    `simulate.result_from_logs` finds the first bad sample.
    """
    batch = x0.shape[0]
    if refs.shape[1] < steps:
        raise ValueError(f"run_chunks: refs has {refs.shape[1]} samples, {steps} steps need as many")
    buffer, evaluate, arg_slots, res_slots = _mapped(fn, batch)
    n_chunks = -(-steps // CHUNK)
    refs, par = np.ascontiguousarray(refs, dtype=float), np.ascontiguousarray(par, dtype=float)
    sizes = (x0.shape[1], c0.shape[1], fn.size1_out("L"))
    # xs, cs: row i the state at the start of sample i (row 0 the initial one); logs: row i sample i's log
    xs, cs, logs = (np.empty((batch, n_chunks * CHUNK + shift, size)) for size, shift in zip(sizes, (1, 1, 0)))
    xs[:, 0], cs[:, 0] = x0, c0
    scratch = None if batch == 1 else [np.empty((batch, CHUNK, size)) for size in sizes]
    buffer.set_arg(arg_slots[3], memoryview(par))
    recorded, alive = np.full(batch, n_chunks), np.ones(batch, dtype=bool)
    for k in range(n_chunks):
        first = k * CHUNK
        block = refs[:, first:first + CHUNK]
        if block.shape[1] < CHUNK:  # the last chunk: its missing samples repeat the last reference row
            block = np.concatenate([block, np.repeat(refs[:, -1:], CHUNK - block.shape[1], axis=1)], axis=1)
        # (named: each must live until evaluate() has run; for one run none of them is a copy)
        x, c, block = (np.ascontiguousarray(a) for a in (xs[:, first], cs[:, first], block))
        for slot, arg in zip(arg_slots[:3], (x, c, block)):
            buffer.set_arg(slot, memoryview(arg))
        windows = (xs[:, first + 1:first + 1 + CHUNK], cs[:, first + 1:first + 1 + CHUNK], logs[:, first:first + CHUNK])
        outs = windows if scratch is None else scratch
        for slot, res in zip(res_slots, outs):
            buffer.set_res(slot, memoryview(res))
        evaluate()
        if scratch is not None:
            for window, out in zip(windows, scratch):
                window[...] = out
        # the chunk's last state: a state that left the bounds within the chunk is non-finite or beyond them by
        # then (result_from_logs finds the first bad sample of what is recorded either way)
        bad = leaves_bounds(xs[:, first + CHUNK], axis=1)
        stopped = bad.any()  # (the bookkeeping only then: most chunks of most runs stay within the bounds)
        if stopped:
            recorded[alive & bad] = k + 1
            alive &= ~bad
        if progress is not None:
            progress(k + 1, n_chunks)
        if stopped and not alive.any():
            break
    keep = np.minimum(recorded * CHUNK, steps)
    return [(xs[b, :keep[b]], cs[b, :keep[b]], logs[b, :keep[b]]) for b in range(batch)]
