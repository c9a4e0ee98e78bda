"""Sweep throughput on a LocalCluster with 1 and 2 worker processes; prints a Markdown table.

For each robot the cluster is started, every worker is warmed up (the compiled chunk
Function loaded or compiled, via `client.run`), then `flexjoint_gen.study.sweep` runs a
fresh sweep on it `--repeats` times.  "sim phase" is SweepResult.seconds (first submit to
last part file written, the Parquet writes included); "end to end" is the whole `sweep()`
call (package generation, sample table, results.parquet; no figures, no cluster start);
"client CPU" is the CPU time of this process during it (the LocalCluster's scheduler runs here).
Diverged samples stop early and would flatter the rate, so the table counts them.
The machine's own ceiling is printed first: a pure-Python busy loop in 1 and in 2
processes at once (on a shared or throttled host two processes may not get two cores).
Last, what a user waits for: `flexjoint-gen sweep robots/single_link.toml` in a fresh process
(20 s runs, 2 workers, the package cached), 10 and 300 samples, with and without figures, each the
median of `--fresh-repeats` runs; without a scheduler the batches and then the figures run on
the sweep's two forked processes (study/local.py).  The CLI runs as an installed package does: with
its bytecode (an untimed first run writes it, whatever PYTHONDONTWRITEBYTECODE says here), else each
run would compile flexjoint_gen's sources again (about 0.1 s).

    python bench/bench_sweep.py [--samples 2000] [--panda-samples 8] [--panda-t-end 2] [--repeats 3] [--skip-panda]
                                [--fresh-repeats 3]
    python bench/bench_sweep.py --samples 200 --panda-samples 200 --panda-t-end 10 --panda-batch 25 --repeats 1
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from flexjoint_gen import study as sw
from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.runtime.package import load_package
from flexjoint_gen.study.batches import BatchJob

ROOT = Path(__file__).resolve().parent.parent


def specs(args) -> dict[str, tuple[Path, dict]]:
    single = {"samples": args.samples, "seed": 1, "t_end": 20.0, "batch": 100,
              "axes": {"controller": "adaptive", "reference": ["regulation", "tracking"],
                       "estimate_error": {"uniform": [-0.3, 0.3]}}}
    # the Panda's adaptive loop diverges within 0.5 s with the default gains; the PD baseline runs the full 2 s
    panda = {"samples": args.panda_samples, "seed": 1, "t_end": args.panda_t_end, "batch": args.panda_batch,
             "axes": {"controller": "adaptive", "reference": "point_to_point"}}  # Ts: the robot's 1 kHz
    out = {"single_link": (ROOT / "robots" / "single_link.toml", single)}
    if not args.skip_panda:
        out["panda"] = (ROOT / "robots" / "panda.toml", panda)
    return out


def warm(client: Client, robot: Path, spec: sw.SweepSpec) -> None:
    """Load (or compile) every chunk Function of the sweep on every worker, outside the timing."""
    pkg = load_package(cached_package_dir(robot))
    spec = spec.for_robot(pkg)
    samples = sw.sample_inputs(spec, pkg)
    for job in sw.batch_jobs(spec, str(Path(pkg.__file__).parent), samples):
        client.run(sw.run_batch, BatchJob(**{**job.__dict__, "samples": job.samples[:1]}))


def measure(robot: Path, table: dict, workers: int, repeats: int) -> dict:
    spec = sw.parse_spec(table)
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        warm(client, robot, spec)
        runs = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as tmp:
                start, cpu = time.perf_counter(), time.process_time()
                result = sw.sweep(robot, spec, Path(tmp) / "sweep", scheduler=client, quiet=True, figures=False)
                runs.append((result.seconds, time.perf_counter() - start, result, time.process_time() - cpu))
    phase = statistics.median(r[0] for r in runs)
    total = statistics.median(r[1] for r in runs)
    diverged = sum(runs[0][2].table.column("diverged").to_pylist())
    client_cpu = statistics.median(r[3] for r in runs)
    return {"workers": workers, "samples": spec.samples, "t_end": spec.t_end, "batch": spec.batch,
            "phase": phase, "total": total, "client_cpu": client_cpu, "rate": spec.samples / phase,
            "diverged": diverged,
            "substeps": sorted(set(runs[0][2].table.column("substeps").to_pylist()))}


FRESH_SPEC = """samples = {samples}
seed = 1
t_end = 20.0
batch = 100
[axes]
controller = "adaptive"
reference = ["regulation", "tracking"]
estimate_error = {{ uniform = [-0.3, 0.3] }}
"""


def fresh_sweeps(repeats: int) -> list[tuple[int, bool, float]]:
    """(samples, figures, median wall seconds of `repeats`) of `flexjoint-gen sweep` in a fresh process, end to
    end, with bytecode (module docstring)."""
    import subprocess

    cli = Path(sys.executable).parent / "flexjoint-gen"
    cached_package_dir(ROOT / "robots" / "single_link.toml")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}

    def wall(samples: int, figures: bool) -> float:
        with tempfile.TemporaryDirectory() as tmp:
            spec = Path(tmp) / "spec.toml"
            spec.write_text(FRESH_SPEC.format(samples=samples), encoding="utf-8")
            start = time.perf_counter()
            subprocess.run([str(cli), "sweep", str(ROOT / "robots" / "single_link.toml"), "--spec", str(spec),
                            "-o", str(Path(tmp) / "out"), "--quiet", *([] if figures else ["--no-figures"])],
                           check=True, env=env)
            return time.perf_counter() - start

    wall(10, True)  # writes the bytecode; loads or compiles the chunk library
    settings = [(samples, figures) for samples in (10, 300) for figures in (False, True)]
    walls = {setting: [] for setting in settings}
    for _ in range(repeats):  # interleaved: a slow spell of the host spreads over every setting
        for setting in settings:
            walls[setting].append(wall(*setting))
    return [(samples, figures, statistics.median(walls[samples, figures])) for samples, figures in settings]


def _busy(_: int) -> float:
    start = time.perf_counter()
    total = 0
    for i in range(20_000_000):
        total += i
    return time.perf_counter() - start


def cpu_ceiling() -> tuple[float, float]:
    """(seconds of one busy loop alone, 2 x that / wall time of two at once): the best 1 -> 2 scaling here."""
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_busy, range(2))  # start both processes before timing
        alone = pool.apply(_busy, (0,))
        start = time.perf_counter()
        pool.map(_busy, range(2), chunksize=1)
        return alone, 2 * alone / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="single-link samples (20 s each)")
    parser.add_argument("--panda-samples", type=int, default=8, help="Panda samples")
    parser.add_argument("--panda-t-end", type=float, default=2.0, help="simulated seconds per Panda sample")
    parser.add_argument("--panda-batch", type=int, default=2, help="Panda samples per dask task")
    parser.add_argument("--repeats", type=int, default=3, help="timed sweeps per setting (median reported)")
    parser.add_argument("--skip-panda", action="store_true")
    parser.add_argument("--fresh-repeats", type=int, default=3, help="fresh CLI sweeps per setting (median)")
    args = parser.parse_args(argv)
    print(f"command: {' '.join([Path(sys.executable).name, *sys.argv])}")
    alone, ceiling = cpu_ceiling()
    print(f"machine: {os.cpu_count()} CPUs, load average before {os.getloadavg()[0]:.2f}; busy loop {alone:.2f} s "
          f"alone, 1 -> 2 process ceiling {ceiling:.2f}x\n")
    print("| robot | controller | workers | samples x t_end | batch | substeps | diverged | sim phase [s] "
          "| sims/s | end to end [s] | client CPU [s] | scaling 1 -> 2 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, (robot, table) in specs(args).items():
        rows = [measure(robot, table, workers, args.repeats) for workers in (1, 2)]
        for row in rows:
            scaling = f"{rows[1]['rate'] / rows[0]['rate']:.2f}x" if row["workers"] == 2 else ""
            print(f"| {name} | {table['axes']['controller']} | {row['workers']} | {row['samples']} x "
                  f"{row['t_end']:g} s | {row['batch']} | {row['substeps']} | {row['diverged']} | {row['phase']:.2f} "
                  f"| {row['rate']:.1f} | {row['total']:.2f} | {row['client_cpu']:.2f} | {scaling} |", flush=True)
    print(f"\n| fresh `flexjoint-gen sweep` (single link, 20 s runs, with bytecode; median of {args.fresh_repeats}) "
          "| figures | wall [s] | sims/s end to end |")
    print("|---|---|---|---|")
    for samples, figures, wall in fresh_sweeps(args.fresh_repeats):
        print(f"| {samples} samples | {'yes' if figures else 'no'} | {wall:.2f} | {samples / wall:.0f} |", flush=True)
    print(f"\nload average after {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
