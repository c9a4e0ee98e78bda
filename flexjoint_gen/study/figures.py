"""Study: a sweep's figures, drawn on the sweep's forked processes (local.py) after the simulations.

`summary.png` (plotting/sweep_figures.py) and the WORST_CASES worst samples replayed by
`simulate` as paper-style figures (positions, errors and the controller's own panels).
matplotlib draws one figure at a time in a process (a tenth of a second of CPU each, the summary
three to five times that; 16 per sweep: most of a small sweep's wall time), so the figures are drawn on the
`LocalPool` the sweep forked at its start: each of its processes imports matplotlib as it starts
(`import_plotting`, before its first batch), then, after the batches, draws one figure at a time,
each sample replayed once per process.  Without fork (or next to a dask Client's threads) they are drawn here, one
after the other: the same files either way.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from ..controllers import spec as controller_spec  # (study.spec is the sweep-spec module)
from ..runtime.cases import case_reference
from ..runtime.package import load_package
from ..runtime.simulate import SimulationDiverged, simulate
from .batches import sample_noise_seed
from .local import LocalPool
from .samples import SampleInputs, sample_config, sample_profile
from .spec import SweepSpec

WORST_CASES = 5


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


def import_plotting() -> None:
    """A sweep process's start when the sweep draws figures (local.py): matplotlib and the plotting modules,
    imported once per process, before its first batch (about half a second of CPU)."""
    from ..plotting import figures, sweep_figures  # noqa: F401


def write_figures(pool: LocalPool, folder: Path, table: pa.Table, package: str, spec: SweepSpec,
                  samples: list[SampleInputs], worst_cases: int = WORST_CASES) -> tuple[Path, ...]:
    """summary.png (sweep_plots) and the `worst_cases` worst samples replayed as paper-style figures; the paths
    written."""
    folder.mkdir(parents=True, exist_ok=True)
    _REPLAYS.clear()  # (drawn here without a pool: another sweep's replays)
    pkg = load_package(package)
    futures = [pool.run(_summary_figure, table, folder / "summary.png", spec.converged_below, pkg.NAME)]
    for rank, index in enumerate(worst_samples(table, worst_cases), start=1):
        sample = samples[index]
        for kind in replay_figures(sample):
            path = folder / f"worst{rank}-sample{index:07d}-{kind}.png"
            futures.append(pool.run(_replay_figure, package, spec, sample, rank, kind, path))
    paths = tuple(path for path in (pool.wait(future) for future in futures) if path is not None)
    _REPLAYS.clear()
    return paths


def _summary_figure(table: pa.Table, path: Path, converged_below: float, robot: str) -> Path:
    from ..plotting.sweep_figures import summary_figure  # matplotlib: in the figure processes only

    return summary_figure(table, path, converged_below, robot)


_REPLAYS: dict[int, object] = {}  # per process and sweep: a worst sample's replay serves each of its figures


def _replay_figure(package: str, spec: SweepSpec, sample: SampleInputs, rank: int, kind: str, path: Path):
    """One paper-style figure of a worst sample (None when its run stopped before a second sample), drawn into
    the process's kept figure of its structure (plotting/figures.py `plot(..., reuse=True)`: the same pixels)."""
    from ..plotting.figures import caption, plot

    if sample.index not in _REPLAYS:
        _REPLAYS[sample.index] = replay(load_package(package), spec, sample)
    res = _REPLAYS[sample.index]
    if res.nsamples < 2:
        return None
    status = (f"diverged at t = {res.t[-1] + spec.Ts:.2f} s" if res.diverged
              else f"final error {res.metrics['final_error']:.2e} rad")
    title = (f"worst {rank}: sample {sample.index} ({sample.controller}, {sample.switching}, "
             f"K x {sample.stiffness_scale:.3g}): {status}")
    plot(res, kind, path, title=f"{caption(kind, sample.reference)}\n{title}", reuse=True)
    return path
