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
through the runtime's chunk engine (batches.py); dask runs the tasks (cluster.py; a
sweep too small to pay for starting a LocalCluster runs in this process) and the table
is stored part by part (store.py).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..controllers import spec as controller_spec  # (study.spec is the sweep-spec module)
from ..errors import OutputError, SpecError
from ..runtime.cases import case_reference
from ..runtime.package import load_package
from ..runtime.simulate import SimulationDiverged, simulate
from .batches import batch_jobs, run_batch, sample_noise_seed, table_schema
from .cluster import Progress, connect, run_here, run_jobs
from .samples import SampleInputs, sample_config, sample_inputs, sample_profile, substeps_for
from .spec import SweepSpec, load_spec, parse_spec
from .store import claim_output, combine_parts, finished_samples

WORST_CASES = 5
__all__ = ["sweep", "SweepResult", "SweepSpec", "load_spec", "parse_spec", "sample_inputs", "substeps_for",
           "batch_jobs", "run_batch", "table_schema", "replay", "worst_samples"]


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
          on_part: Callable[[int, int], None] | None = None) -> SweepResult:
    """Run (or resume) a sweep of a robot description; see the module docstring.

    `scheduler`: None for a LocalCluster of `workers` processes, a scheduler address
    ("tcp://host:port"), or a connected `distributed.Client`.  `on_part(done, total)` is
    called after each part file is written (done/total samples).
    """
    if not isinstance(workers, int) or workers < 1:
        raise SpecError([f"workers: must be an integer >= 1, got {workers!r}"])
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
    jobs = batch_jobs(spec, str(Path(pkg.__file__).parent), todo)
    seconds = 0.0
    if jobs:
        progress = Progress(len(samples), len(samples) - len(todo), enabled=not quiet and sys.stderr.isatty())
        if scheduler is None:  # a LocalCluster only when the work outweighs its start (cluster.py)
            jobs, seconds = run_here(jobs, out, schema, progress, workers, on_part)
        if jobs:
            with connect(scheduler, workers) as client:
                seconds += run_jobs(client, jobs, out, schema, progress, on_part)
        else:
            progress.close()
    table = combine_parts(out, schema)
    paths = write_figures(out / "figures", table, pkg, spec, samples) if figures else ()
    return SweepResult(table, out, len(todo), len(samples) - len(todo), seconds, paths)


def worst_samples(table: pa.Table, count: int = WORST_CASES) -> list[int]:
    """Sample indices of the worst rows: diverged first (earliest first), then the largest final error."""
    diverged = np.array(table.column("diverged").to_pylist(), dtype=bool)
    at = np.nan_to_num(np.array(table.column("diverged_at").to_pylist(), dtype=float), nan=np.inf)
    final = np.nan_to_num(np.array(table.column("final_error").to_pylist(), dtype=float), nan=-np.inf)
    order = np.lexsort((-final, at, ~diverged))
    return [int(i) for i in table.column("sample").to_numpy()[order[:count]]]


def replay(pkg, spec: SweepSpec, sample: SampleInputs):
    """The sample's full SimulationResult (the partial one if it diverged), from `simulate`."""
    ref = case_reference(pkg, sample.reference, spec.t_end)
    plant = {"K": sample.stiffness_scale * np.asarray(pkg.STIFFNESS, dtype=float)}
    try:
        return simulate(pkg, ref, sample.controller, t_end=spec.t_end, Ts=spec.Ts, substeps=sample.substeps,
                        plant=plant, config=sample_config(pkg, sample), progress=False,
                        conditions=sample_profile(pkg, sample), payload=sample.payload or None,
                        seed=sample_noise_seed(spec.seed, sample))
    except SimulationDiverged as exc:
        return exc.result


def replay_figures(sample: SampleInputs) -> tuple[str, ...]:
    """Paper-style kinds for a replay: positions, errors (Figures 1.1-1.2 or 2.1, 2.3), then the controller's
    own panels (its spec's: the estimates of an adaptive one)."""
    kinds = ("fig1_1", "fig1_2") if sample.reference == "regulation" else ("fig2_1", "fig2_3")
    return kinds + controller_spec(sample.controller).panels


def write_figures(folder: Path, table: pa.Table, pkg, spec: SweepSpec, samples: list[SampleInputs]) -> tuple[Path, ...]:
    """summary.png (sweep_plots) and the worst cases replayed as paper-style figures."""
    from ..plotting.figures import caption
    from ..plotting.sweep_figures import summary_figure

    folder.mkdir(parents=True, exist_ok=True)
    paths = [summary_figure(table, folder / "summary.png", spec.converged_below, pkg.NAME)]
    for rank, index in enumerate(worst_samples(table), start=1):
        sample = samples[index]
        res = replay(pkg, spec, sample)
        if res.nsamples < 2:
            continue
        status = (f"diverged at t = {res.t[-1] + spec.Ts:.2f} s" if res.diverged
                  else f"final error {res.metrics['final_error']:.2e} rad")
        title = (f"worst {rank}: sample {index} ({sample.controller}, {sample.switching}, "
                 f"K x {sample.stiffness_scale:.3g}): {status}")
        for kind in replay_figures(sample):
            paths.append(folder / f"worst{rank}-sample{index:07d}-{kind}.png")
            res.plot(kind, paths[-1], title=f"{caption(kind, sample.reference)}\n{title}")
    return tuple(paths)
