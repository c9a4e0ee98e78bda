"""Study: the sweep's own processes, forked at its start, for its batches and then its figures.

A sweep that is too small to pay for a LocalCluster (cluster.py) still has `workers` cores: `LocalPool`
forks `workers` processes when the sweep starts, before any thread exists (a fork copies the package and
its Functions already loaded, so a process is ready in milliseconds where a dask worker needs seconds of
imports), and the batches, then the figures (figures.py), run on them side by side.  Where there is no
fork, or the caller already runs threads (e.g. a dask Client), or there is one worker, everything runs in
the calling process, one task after the other: the same results either way.  (With one worker the
process is still forked: it imports matplotlib while this one samples the sweep's inputs.)
"""

from __future__ import annotations

import multiprocessing
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor


class LocalPool:
    """`workers` forked processes, each started by `initializer` (or none: tasks run in this process)."""

    def __init__(self, workers: int, initializer: Callable[[], None] | None = None):
        self.executor = None
        if threading.active_count() == 1 and "fork" in multiprocessing.get_all_start_methods():
            self.executor = ProcessPoolExecutor(workers, multiprocessing.get_context("fork"), initializer=initializer)
            self.executor.submit(int)  # forks every process now, before the sweep starts any thread
        self.size = workers if self.executor is not None else 1  # tasks that run at once

    def run(self, fn, *args) -> Future:
        """`fn(*args)` on a pool process, or here (done when this returns)."""
        if self.executor is not None:
            return self.executor.submit(fn, *args)
        done = Future()
        done.set_result(fn(*args))
        return done

    def close(self) -> None:
        if self.executor is not None:
            self.executor.shutdown(cancel_futures=True)

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
