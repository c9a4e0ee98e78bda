"""Study (parameter sweeps): one robot, many closed-loop simulations on dask.distributed -> a Parquet table + figures.

Takes a robot description and a sweep spec (spec.py, docs/sweep.md) naming
the axes, each a grid or a seeded random draw (samples.py).  Gives one row per simulation (inputs, seed,
metrics, converged / diverged at t) in `<out>/parts/part-*.parquet`, written
atomically one file per finished task, `<out>/results.parquet` sorted by
sample index at the end, and summary figures in `<out>/figures/`.

Sample i takes grid point i mod (grid size) and draws its random inputs from
`numpy.random.default_rng([seed, i])`, so the table does not depend on the
number of workers or on how a resumed run regroups the samples.  Rerunning
with the same spec and output skips the samples already on disk.

Each task advances a batch of samples that share controller and substeps
through the runtime's chunk engine (batches.py); the sweep's own forked processes run them (local.py),
or dask where that pays (cluster.py: a scheduler given, or no fork and enough work for a LocalCluster),
and the table is stored part by part (store.py); the figures are drawn on the same forked processes
(figures.py).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..errors import OutputError, SpecError
from ..runtime.package import load_package
from .batches import batch_jobs, run_batch, table_schema
from .cluster import Progress, connect, run_here, run_jobs
from .figures import WORST_CASES, import_plotting, replay, replay_figures, worst_samples, write_figures
from .local import LocalPool, PoolProcessDied
from .samples import SampleInputs, sample_config, sample_inputs, sample_profile, substeps_for
from .spec import SweepSpec, load_spec, parse_spec
from .store import claim_output, combine_parts, finished_samples

__all__ = ["sweep", "SweepResult", "SweepSpec", "load_spec", "parse_spec", "sample_inputs", "substeps_for",
           "batch_jobs", "run_batch", "table_schema", "replay", "replay_figures", "worst_samples", "WORST_CASES",
           "SampleInputs", "sample_config", "sample_profile", "PoolProcessDied"]


@dataclass
class SweepResult:
    """What `sweep` returns: the table and where it is; `computed` of its rows were simulated by this run."""

    table: pa.Table
    output: Path
    computed: int
    skipped: int
    seconds: float  # wall time of the simulation phase (submit -> last part written)
    figures: tuple[Path, ...] = field(default_factory=tuple)

    def convergence(self) -> dict[str, tuple[int, int, int]]:
        """Per controller: (converged, diverged, total) rows."""
        controller = np.array(self.table.column("controller").to_pylist())
        converged = np.array(self.table.column("converged").to_pylist(), dtype=bool)
        diverged = np.array(self.table.column("diverged").to_pylist(), dtype=bool)
        return {c: (int(converged[controller == c].sum()), int(diverged[controller == c].sum()),
                    int((controller == c).sum())) for c in dict.fromkeys(controller.tolist())}


def sweep(robot: str | Path, spec: str | Path | SweepSpec | dict, output: str | Path = "out/sweep", *,
          scheduler=None, workers: int = 2, quiet: bool = False, figures: bool = True,
          worst_cases: int | None = None, on_part: Callable[[int, int], None] | None = None) -> SweepResult:
    """Run (or resume) a sweep of a robot description; see the module docstring.

    `scheduler`: None for `workers` processes of the sweep's own (forked, local.py; a LocalCluster where
    there is no fork: cluster.py), a scheduler address ("tcp://host:port"), or a connected
    `distributed.Client`.  With `figures`, the summary and the `worst_cases` worst samples replayed as
    paper-style figures (None: WORST_CASES; 0: the summary alone).  `on_part(done, total)` is called after
    each part file is written (done/total samples).  A process of its own that dies raises
    `PoolProcessDied` (the parts so far are kept).
    """
    if not isinstance(workers, int) or workers < 1:
        raise SpecError([f"workers: must be an integer >= 1, got {workers!r}"])
    worst_cases = WORST_CASES if worst_cases is None else worst_cases
    if isinstance(worst_cases, bool) or not isinstance(worst_cases, int) or worst_cases < 0:
        raise SpecError([f"worst_cases: must be an integer >= 0, got {worst_cases!r}"])
    # the generator (sympy) and matplotlib are imported here, not at module level: the workers import this
    # package to run batches (batches.py) and need neither
    from ..pipeline import cached_package_dir

    spec = spec if isinstance(spec, SweepSpec) else parse_spec(spec) if isinstance(spec, dict) else load_spec(spec)
    pkg = load_package(cached_package_dir(robot))
    spec = spec.for_robot(pkg)
    samples = sample_inputs(spec, pkg)
    out = Path(output)
    if out.exists() and not out.is_dir():
        raise OutputError(f"output: {out} is a file, not a directory; give the sweep a folder")
    claim_output(out, spec, pkg)
    done = finished_samples(out)
    todo = [s for s in samples if s.index not in done]
    schema = table_schema(spec)
    package = str(Path(pkg.__file__).parent)
    # forked now, before any thread: it runs the batches (none on a scheduler: then only figures, on no more
    # processes than cores); with figures, each process imports matplotlib as it starts
    size = workers if scheduler is None else min(workers, os.cpu_count() or 1)
    with LocalPool(size, import_plotting if figures else None, fork=scheduler is None or figures) as pool:
        seconds = _simulate(batch_jobs(spec, package, todo, pool.size if scheduler is None else 1), out, schema,
                            scheduler, workers,
                            (len(samples), len(samples) - len(todo), not quiet and sys.stderr.isatty()), on_part, pool)
        table = combine_parts(out, schema)
        paths = write_figures(pool, out / "figures", table, package, spec, samples, worst_cases) if figures else ()
    return SweepResult(table, out, len(todo), len(samples) - len(todo), seconds, paths)


def _simulate(jobs, out: Path, schema, scheduler, workers: int, bar: tuple[int, int, bool], on_part,
              pool: LocalPool) -> float:
    """Run the batches (on `pool` while that is quicker than starting a LocalCluster: cluster.py) with a
    progress `bar` (total, done, shown); seconds."""
    if not jobs:
        return 0.0
    progress, seconds = Progress(*bar), 0.0
    if scheduler is None:
        jobs, seconds = run_here(jobs, out, schema, progress, workers, on_part, pool)
    if jobs:
        with connect(scheduler, workers) as client:
            seconds += run_jobs(client, jobs, out, schema, progress, on_part)
    else:
        progress.close()
    return seconds
