"""Study: the sweep's own processes, forked at its start, for its batches and then its figures.

A sweep that is too small to pay for a LocalCluster (cluster.py) still has `workers` cores: `LocalPool`
forks `workers` processes when the sweep starts, before any thread exists (a fork copies the package and
its Functions already loaded, so a process is ready in milliseconds where a dask worker needs seconds of
imports), and the batches, then the figures (figures.py), run on them side by side.  Where there is no
fork, or the caller already runs threads (e.g. a dask Client), or the sweep has nothing for them (its
batches on a scheduler, no figures), tasks run in the calling process, one after the other: the same
results either way.  Ctrl-C reaches the sweep alone (the processes ignore it), which then ends them; a
process that dies stops the sweep with `PoolProcessDied`.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from ..toolchain import fork_is_safe


class PoolProcessDied(RuntimeError):
    """A process of the sweep's pool stopped abruptly (killed, out of memory, or failed to start)."""


class LocalPool:
    """`workers` forked processes, each started by `initializer` (or none, or `fork` false: tasks run in this
    process)."""

    def __init__(self, workers: int, initializer: Callable[[], None] | None = None, fork: bool = True):
        self.executor = None
        if fork and fork_is_safe():
            self.executor = ProcessPoolExecutor(workers, multiprocessing.get_context("fork"),
                                                initializer=_Start(initializer))
            self.executor.submit(int)  # forks every process now, before the sweep starts any thread
        self.size = workers if self.executor is not None else 1  # tasks that run at once

    def run(self, fn, *args) -> Future:
        """`fn(*args)` on a pool process, or here (done when this returns)."""
        if self.executor is not None:
            return self.executor.submit(fn, *args)
        done = Future()
        done.set_result(fn(*args))
        return done

    def wait(self, future: Future):
        """The task's result; its exception, or PoolProcessDied when its process stopped abruptly."""
        try:
            return future.result()
        except BrokenProcessPool as exc:
            raise PoolProcessDied("sweep: one of its processes stopped abruptly (killed, out of memory, or it "
                                  "failed to start); the parts written so far are kept: run the same command "
                                  "again to resume") from exc

    def close(self, stop: bool = False) -> None:
        """Wait for the processes to finish their tasks, or (`stop`) end them at once."""
        if self.executor is None:
            return
        if stop:  # (the executor has no public way to end running tasks)
            processes = getattr(self.executor, "_processes", None) or {}
            for process in list(processes.values()):
                process.terminate()
        self.executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, kind, *exc) -> None:
        self.close(stop=kind is not None)  # an error or Ctrl-C here: the tasks left are not wanted


class _Start:
    """A pool process's initializer (picklable, unlike a closure): SIGINT ignored (Ctrl-C is the sweep's to
    handle: it ends the processes), then `initializer`."""

    def __init__(self, initializer: Callable[[], None] | None):
        self.initializer = initializer

    def __call__(self) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if self.initializer is not None:
            self.initializer()
