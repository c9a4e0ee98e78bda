"""Study: samples -> batch jobs -> table rows, run through the runtime's own chunk engine.

Each job advances samples that share controller and substeps through
`runtime.engine.run_chunks` (one CasADi call per CHUNK samples of the whole batch),
so the step count and the divergence rule are
those of `simulate`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pyarrow as pa

from ..controllers import ControllerConfig
from ..runtime.cases import case_reference
from ..runtime.engine import chunk_function, run_chunks, sample_count
from ..runtime.package import load_package
from ..runtime.references import as_reference, sample_rows
from ..runtime.sensors import SensorModel, with_sensors
from ..runtime.simulate import SimulationDiverged, result_from_logs, true_plant
from ..runtime.step import Layout, for_controller, initial_controller_state, pack_parameters, rest_at_home
from ..runtime.verdict import verdict
from .samples import SampleInputs, sample_config, sample_profile
from .spec import SweepSpec


@dataclass(frozen=True)
class BatchJob:
    """One dask task: samples sharing the chunk Function (controller, substeps and run conditions; the rule
    is a setting)."""

    package: str  # the generated package's directory; each worker imports it by path
    seed: int
    controller: str
    substeps: int
    conditions: str
    t_end: float
    Ts: float
    converged_below: float
    samples: tuple[SampleInputs, ...]


def run_batch(job: BatchJob) -> list[dict]:
    """Simulate a batch on a worker; one table row (a dict, `table_schema` order) per sample."""
    pkg = load_package(job.package)
    layout = Layout.of(pkg, job.controller)
    n = layout.n
    steps = sample_count(job.t_end, job.Ts)
    t = np.arange(steps) * job.Ts
    refs = {case: as_reference(case_reference(pkg, case, job.t_end), n)(t)
            for case in {s.reference for s in job.samples}}
    plants = [true_plant(pkg, {"K": s.stiffness_scale * np.asarray(pkg.STIFFNESS, dtype=float)},
                         sample_profile(pkg, s), s.payload or None) for s in job.samples]
    configs = [for_controller(sample_config(pkg, s), job.controller, pkg, plant)
               for s, plant in zip(job.samples, plants, strict=True)]
    par = np.array([pack_parameters(layout, pkg, cfg, job.Ts, plant)
                    for cfg, plant in zip(configs, plants, strict=True)])
    sensors = SensorModel.of(sample_profile(pkg, job.samples[0]), pkg.JOINT_TYPES, job.Ts)
    x0 = rest_at_home(pkg)
    inputs = [with_sensors(sensors, initial_controller_state(layout, cfg), sample_rows(refs[s.reference]), x0, n,
                           sample_noise_seed(job.seed, s)) for s, cfg in zip(job.samples, configs, strict=True)]
    c0, rows = (np.array(part) for part in zip(*inputs))  # (B, nc), (B, steps, 5n [+ 2n noise])
    fn = chunk_function(pkg, job.controller, job.substeps, compiled=True, sensors=sensors)
    runs = run_chunks(fn, np.repeat(x0[None], len(job.samples), 0), c0, rows, par, steps)
    return [_row(pkg, layout, job, s, cfg, t, refs[s.reference], run)
            for s, cfg, run in zip(job.samples, configs, runs, strict=True)]


def _row(pkg, layout: Layout, job: BatchJob, sample: SampleInputs, cfg: ControllerConfig, t: np.ndarray,
         refs: np.ndarray, run: tuple) -> dict:
    """Inputs and metrics of one sample; null where a metric does not apply (final error of a diverged run).

    Converged: the run's verdict (runtime/verdict.py) is "tracked" with `converged_below` as the
    tolerance: final error below it, no joint at its torque limit in the final-error window (the last
    FINAL_WINDOW s; a loop that holds its error only by saturating does not count), no joint range left.
    """
    try:
        res = result_from_logs(pkg, layout, job.controller, cfg, t, refs, *run)
    except SimulationDiverged as exc:
        res = exc.result
    m = res.metrics
    stage_time = m.get("time_in_stage", {})
    final = None if res.diverged else m["final_error"]
    outcome = verdict(m, job.converged_below)
    inputs = asdict(sample)
    for key in ("gains", "P_start", "K_start"):  # the start is the estimates column's file
        inputs.pop(key)
    inputs["P_error"], inputs["K_error"] = list(sample.P_error), list(sample.K_error)
    return {"sample": inputs.pop("index"), "seed": job.seed, **inputs, "t_end": job.t_end, "Ts": job.Ts,
            **{f"gain_{g}": v for g, v in sample.gains},
            "final_error": final, **{k: m.get(k) for k in ("itae", "rms_error", "max_abs_torque", "max_deflection")},
            "time_saturated": m.get("time_saturated", 0.0), "time_saturated_final": m.get("time_saturated_final", 0.0),
            "stage_switches": m.get("stage_switches", 0), "time_in_stage1": stage_time.get("1", 0.0),
            "time_in_stage2": stage_time.get("2", 0.0), "diverged": res.diverged,
            "diverged_at": float(t[min(res.nsamples, t.shape[0] - 1)]) if res.diverged else None,
            "position_limit_violated": bool(m.get("position_limit_violated", False)), "verdict": outcome,
            "converged": outcome == "tracked"}


def table_schema(spec: SweepSpec) -> pa.Schema:
    """Column order and types of the results table (one row per simulation)."""
    f64, i64, text, flag = pa.float64(), pa.int64(), pa.string(), pa.bool_()
    columns = [("sample", i64), ("seed", i64), ("controller", text), ("switching", text), ("safeguards", text),
               ("reference", text), ("stiffness_scale", f64), ("conditions", text), ("payload", f64),
               ("friction_scale", f64), ("estimates", text), ("P_error", pa.list_(f64)), ("K_error", pa.list_(f64)),
               ("substeps", i64), ("under_resolved", flag), ("t_end", f64), ("Ts", f64),
               *((f"gain_{g}", f64) for g in spec.gain_names),
               ("final_error", f64), ("itae", f64), ("rms_error", f64), ("max_abs_torque", f64),
               ("max_deflection", f64), ("time_saturated", f64), ("time_saturated_final", f64),
               ("stage_switches", i64), ("time_in_stage1", f64), ("time_in_stage2", f64),
               ("diverged", flag), ("diverged_at", f64), ("position_limit_violated", flag), ("verdict", text),
               ("converged", flag)]
    return pa.schema(columns)


def batch_jobs(spec: SweepSpec, package: str, samples: list[SampleInputs], parallel: int = 1) -> list[BatchJob]:
    """Group samples by chunk Function, then cut each group in index order into batches of at most
    `spec.batch`, as many as a multiple of `parallel` (the processes that run them at once) and of equal
    size: 300 samples in batches of 100 on 2 processes are 4 of 75, in two rounds of 75, not 3 of 100 in
    rounds of 200 and 100."""
    groups: dict[tuple, list[SampleInputs]] = {}
    for s in samples:
        groups.setdefault((s.controller, s.substeps, s.conditions), []).append(s)
    jobs = []
    for (controller, substeps, conditions), group in groups.items():
        count = parallel * -(-len(group) // (spec.batch * parallel))  # batches, a multiple of `parallel`
        size = -(-len(group) // min(count, len(group)))
        jobs += [BatchJob(package, spec.seed, controller, substeps, conditions, spec.t_end, spec.Ts,
                          spec.converged_below, tuple(group[k:k + size]))
                 for k in range(0, len(group), size)]
    return jobs


def sample_noise_seed(seed: int, sample: SampleInputs) -> list[int]:
    """The seed of a sample's sensor noise: its own stream, whatever batch it runs in."""
    return [seed, sample.index, 1]
