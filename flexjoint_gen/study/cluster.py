"""Study: running batch jobs on dask.distributed (a LocalCluster or a scheduler) with a progress bar.

On dask each batch is retried if it fails or its worker dies (on the sweep's own processes a failure
stops the sweep); each finished batch is written as a part file at once, so an interrupted sweep
resumes where it stopped.

Without a scheduler, `run_here` first runs batches on the sweep's own forked processes (local.py:
`workers` of them, or this process alone where there is no fork) and starts the LocalCluster only once the
batches left would take longer there than the cluster's fixed cost (`CLUSTER_START_S`: starting the
workers, their imports, closing them) plus their share on the cluster's workers: a sweep of a few seconds'
work pays no cluster at all, and with `workers` forked processes a LocalCluster of as many workers would be
no faster, so only a sweep without fork moves to one.
"""

from __future__ import annotations

import logging
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pyarrow as pa

from ..errors import SpecError
from .batches import BatchJob, run_batch
from .local import LocalPool
from .store import write_part


@contextmanager
def connect(scheduler, workers: int) -> Iterator:
    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler:
        try:
            client = Client(scheduler, timeout=20)
        except (OSError, ValueError) as exc:
            raise SpecError([f"--scheduler {scheduler}: cannot connect ({exc})"]) from exc
        with client:
            yield client
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


CLUSTER_START_S = 3.0  # LocalCluster start + workers' first imports + close, 2 workers on 2 cores (bench_sweep.py)


def run_here(jobs: list[BatchJob], out: Path, schema: pa.Schema, progress: Progress, workers: int,
             on_part: Callable[[int, int], None] | None, pool: LocalPool) -> tuple[list[BatchJob], float]:
    """Run batches on `pool`, `pool.size` at a time, each part written in the batches' order, while the rest
    would take less than `CLUSTER_START_S` plus its time on `workers` cluster workers (at the rate measured
    so far); (the batches left for a cluster, seconds spent)."""
    start, done = time.perf_counter(), 0
    running: deque = deque()
    submitted = 0
    while submitted < len(jobs) or running:
        while submitted < len(jobs) and len(running) < pool.size:
            running.append(pool.run(run_batch, jobs[submitted]))
            submitted += 1
        rows = pool.wait(running.popleft())
        write_part(out, rows, schema)
        progress.advance(len(rows))
        if on_part is not None:
            on_part(progress.done, progress.total)
        done += len(rows)
        left = sum(len(j.samples) for j in jobs[submitted:]) * (time.perf_counter() - start) / done
        if not running and left * (1 - pool.size / workers) > CLUSTER_START_S:
            return jobs[submitted:], time.perf_counter() - start
    return [], time.perf_counter() - start


def run_jobs(client, jobs: list[BatchJob], out: Path, schema: pa.Schema, progress: Progress,
              on_part: Callable[[int, int], None] | None) -> float:
    """Submit every batch (retried if it fails or its worker dies), write each part as it finishes; seconds."""
    from distributed import as_completed

    start = time.perf_counter()
    futures = [client.submit(run_batch, job, retries=2, pure=False) for job in jobs]
    try:
        for future, rows in as_completed(futures, with_results=True):
            write_part(out, rows, schema)
            future.release()
            progress.advance(len(rows))
            if on_part is not None:
                on_part(progress.done, progress.total)
    except BaseException:
        client.cancel(futures)  # a shared cluster must not go on computing an interrupted sweep
        raise
    finally:
        progress.close()
    return time.perf_counter() - start


class Progress:
    """A one-line progress bar on stderr (only on a terminal)."""

    def __init__(self, total: int, done: int, enabled: bool):
        self.total, self.done, self.enabled = total, done, enabled
        self.start, self.first = time.perf_counter(), done
        self.advance(0)

    def advance(self, count: int) -> None:
        self.done += count
        if self.enabled:
            rate = (self.done - self.first) / max(time.perf_counter() - self.start, 1e-9)
            eta = f"{(self.total - self.done) / rate:5.0f} s" if rate > 0 else "    ?"
            filled = 30 * self.done // max(self.total, 1)
            print(f"\r  sweep [{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} samples "
                  f"{rate:6.1f}/s  eta {eta}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)
