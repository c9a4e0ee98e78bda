"""Sweeps on dask.distributed: spec validation, the batched runner, the table, determinism, resume, faults.

Every sweep here is the single link over 5 simulated seconds; the clusters are local
(LocalCluster processes, or `dask scheduler` / `dask worker` subprocesses on 127.0.0.1).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import ROBOTS
from support.symbolic import cached_package

from flexjoint_gen import study as sw
from flexjoint_gen.cli import main
from flexjoint_gen.errors import SpecError
from flexjoint_gen.runtime.verdict import verdict

SMALL = """\
samples = 40
seed = 11
t_end = 5.0
batch = 4
[axes]
stiffness_scale = { log_range = [0.3, 3.0], count = 2 }
estimate_error = { uniform = [-0.4, 0.4] }
controller = ["adaptive", "pd_gravity"]
reference = ["regulation", "tracking"]
conditions = { choice = ["ideal", "realistic"] }
payload = { uniform = [0.0, 0.5] }
[axes.gains]
kd1 = { log_uniform = [2.0, 6.0] }
"""
BIN = Path(sys.executable).parent


class Interrupted(Exception):
    """Raised from on_part to stop a sweep mid-run."""


@pytest.fixture(scope="module")
def robot(tmp_path_factory) -> Path:
    """A private copy of the paper's robot, so tuning robots/single_link.toml meanwhile cannot change a run."""
    path = tmp_path_factory.mktemp("robot") / "single_link.toml"
    shutil.copy(ROBOTS / "single_link.toml", path)
    return path


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=40) as cluster, Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def reference_run(robot, spec_path, tmp_path_factory):
    """The small sweep through the command line (2 workers, figures on; forked processes where this process has
    no thread, else here: study/local.py)."""
    out = tmp_path_factory.mktemp("cli") / "sweep"
    code = main(["sweep", str(robot), "--spec", str(spec_path), "-o", str(out), "--workers", "2", "--quiet"])
    assert code == 0
    return out, pq.read_table(out / "results.parquet")


def _spec(text: str) -> sw.SweepSpec:
    return sw.parse_spec(tomllib.loads(text))


def _samples(table) -> list[int]:
    return table.column("sample").to_pylist()


# ------------------------------------------------------------- spec validation (no cluster)


@pytest.mark.parametrize("body, message", [
    ("[axes.gains]\nkd1 = [2.0, -1.0]\n", "axes.gains.kd1: every value must be > 0"),
    ("[axes.gains]\nkv2 = { uniform = [-1.0, 3.0] }\n", "axes.gains.kv2.uniform: every value must be > 0"),
    ("[axes.gains]\nk_v9 = 1.0\n", "axes.gains.k_v9: unknown gain"),
    ("[axes]\nstiffness_scale = { log_range = [0.0, 10.0], count = 3 }\n", "bounds must be > 0 for a log scale"),
    ("[axes]\nestimate_error = -1.5\n", "axes.estimate_error: every value must be > -1"),
    ("[axes]\ncontroller = [\"adaptive\", \"lqr\"]\n", "axes.controller: must be one of adaptive, known, pd_gravity"),
    ("[axes]\nwind = 3\n", "axes.wind: unknown axis"),
    ("samples = 0\n", "samples: must be an integer >= 1"),
    ("t_end = 1.0\nTs = 2.0\n", "Ts: must be <= t_end"),
], ids=["negative-gain", "negative-range", "unknown-gain", "log-zero", "error-below-minus-one", "controller",
        "unknown-axis", "samples", "Ts"])
def test_invalid_spec_is_rejected(tmp_path, robot, capsys, body, message):
    spec = tmp_path / "bad.toml"
    spec.write_text(body)
    with pytest.raises(SpecError, match=message.replace("[", r"\[")):
        sw.load_spec(spec)
    assert main(["sweep", str(robot), "--spec", str(spec), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"error: {spec}: " in err and message in err, err
    assert not (tmp_path / "out").exists()


def test_spec_counts_and_defaults():
    spec = sw.parse_spec({"axes": {"stiffness_scale": {"log_range": [0.1, 100.0], "count": 25},
                                   "controller": ["adaptive", "known", "pd_gravity"]}})
    assert spec.samples == 75 and spec.seed == 0 and spec.t_end == 20.0
    assert [a.name for a in spec.axes] == ["controller", "stiffness_scale"]
    assert spec.axis("stiffness_scale").values[0] == pytest.approx(0.1)
    assert spec.axis("stiffness_scale").values[-1] == pytest.approx(100.0)


def test_sample_draws_depend_on_seed_and_index_only(robot, seed):
    """Sample i is the same whatever the sample count: its draws come from default_rng([seed, i])."""
    pkg = cached_package(robot)
    table = {"seed": seed, "axes": {"estimate_error": {"uniform": [-0.5, 0.5]}, "gains": {"kd1": {"log_uniform":
                                                                                                   [1.0, 9.0]}}}}
    few = sw.sample_inputs(sw.parse_spec(table | {"samples": 7}).for_robot(pkg), pkg)
    many = sw.sample_inputs(sw.parse_spec(table | {"samples": 30}).for_robot(pkg), pkg)
    pick = np.random.default_rng(seed).integers(0, 7, 3)
    for i in pick:
        assert few[i] == many[i], f"sample {i} differs (seed={seed}; replay with numpy.random.default_rng({seed}))"
    assert len({s.P_error for s in many}) == 30, f"draws repeat (seed={seed})"
    known = [k for k, name in enumerate(pkg.BASE_PARAMETER_NAMES) if name in pkg.MODEL["controller"]["table"]["known"]]
    assert all(s.P_error[k] == 0.0 for s in many for k in known)


def test_substeps_grow_with_stiffness():
    """The nominal count keeps its h omega: 100 x K needs 10 x the substeps (doubled from 2: 32)."""
    assert sw.substeps_for(1.0, 19.36, 0.01, 2, 320) == (2, False)
    assert sw.substeps_for(0.1, 19.36, 0.01, 2, 320) == (2, False)
    assert sw.substeps_for(100.0, 19.36, 0.01, 2, 320) == (32, False)
    assert sw.substeps_for(1e6, 19.36, 0.01, 2, 320) == (320, True)
    assert sw.substeps_for(1.0, 19.36, 1.0, 2, 320) == (16, False)  # ld7's stability: h omega <= 1.7 (12)


def test_sample_config_equals_its_whole_table_resolved(robot):
    """sample_config resolves the table without the initial estimates once per sweep point and then sets
    the sample's: the same settings as resolving each sample's whole table (the schema's validation)."""
    from dataclasses import asdict

    from flexjoint_gen.controllers import safeguard_set
    from flexjoint_gen.runtime.config import controller_config

    pkg = cached_package(robot)
    spec = sw.parse_spec({"samples": 12, "seed": 3, "axes": {
        "safeguards": ["paper", "default", "description"], "stiffness_scale": [0.5, 2.0],
        "estimate_error": {"uniform": [-0.5, 0.5]}, "gains": {"kd1": [1.0, 3.0], "gamma": {"uniform": [0.05, 0.2]}}},
    }).for_robot(pkg)
    for sample in sw.sample_inputs(spec, pkg):
        table = dict(pkg.MODEL["controller"]["table"])
        if sample.safeguards != "description":
            table["safeguards"] = safeguard_set(sample.safeguards)
        table["gains"] = dict(table.get("gains", {})) | dict(sample.gains)
        table["switching"] = sample.switching
        k_true = sample.stiffness_scale * np.asarray(pkg.STIFFNESS, dtype=float)
        table["initial_estimates"] = {"P": ((1 + np.asarray(sample.P_error)) * pkg.BASE_PARAMETER_VALUES).tolist(),
                                      "K": ((1 + np.asarray(sample.K_error)) * k_true).tolist()}
        whole = controller_config(pkg, table)
        np.testing.assert_equal(asdict(sw.sample_config(pkg, sample)), asdict(whole), err_msg=str(sample))


def test_batched_runner_matches_simulate(robot):
    """One mapped call per chunk for the whole batch gives simulate()'s metrics exactly, diverged ones included."""
    pkg = cached_package(robot)
    spec = sw.parse_spec({"t_end": 3.0, "max_substeps": 16, "axes": {
        "stiffness_scale": [0.5, 1.0, 100.0, 1e6], "estimate_error": {"uniform": [-0.3, 0.3]}}}).for_robot(pkg)
    samples = sw.sample_inputs(spec, pkg)
    jobs = sw.batch_jobs(spec, str(Path(pkg.__file__).parent), samples)
    # 100 x K needs 10 substeps (10 x the nominal 1), doubled to 16: another Function, mapped with the same batch size
    assert [(job.substeps, len(job.samples)) for job in jobs] == [(1, 2), (16, 2)]
    rows = sorted((row for job in jobs for row in sw.run_batch(job)), key=lambda row: row["sample"])
    assert [row["substeps"] for row in rows] == [1, 1, 16, 16]
    _assert_rows_match_simulate(pkg, spec, samples, rows)
    assert rows[3]["diverged"] and rows[3]["under_resolved"] and not rows[3]["converged"]
    assert not rows[2]["under_resolved"]


def test_batched_runner_matches_simulate_two_joints():
    """Two joints: the packed reference rows (derivative-major, then joint) reach the right inputs."""
    pkg = cached_package(ROBOTS / "planar_2r.toml")
    spec = sw.parse_spec({"samples": 3, "t_end": 1.0, "axes": {
        "controller": "pd_gravity", "reference": ["tracking", "sines", "point_to_point"],
        "estimate_error": {"uniform": [-0.3, 0.3]}}}).for_robot(pkg)
    samples = sw.sample_inputs(spec, pkg)
    (job,) = sw.batch_jobs(spec, str(Path(pkg.__file__).parent), samples)
    _assert_rows_match_simulate(pkg, spec, samples, sw.run_batch(job))


def test_conditions_payload_and_friction_axes_match_simulate(tmp_path):
    """The real-arm axes reach the batches: sensor noise (each sample its own seeded stream), delay,
    payload and the Coulomb scale give simulate()'s rows exactly; the verdict is simulate()'s."""
    text = (ROBOTS / "planar_2r.toml").read_text().replace("stiffness = 80.0",
                                                           "stiffness = 80.0\ncoulomb_friction = 0.5")
    # FC1, FC2 join the base parameters: the tuned gamma and lambda lists no longer have r (+ 2n) entries
    text = "\n".join(line for line in text.splitlines() if not line.startswith(("gamma =", "lambda =")))
    path = tmp_path / "planar_2r.toml"
    path.write_text(text)
    pkg = cached_package(path)
    spec = sw.parse_spec({"samples": 4, "t_end": 1.0, "axes": {
        "controller": "default", "reference": "point_to_point",
        "conditions": ["ideal", "fast"], "payload": {"uniform": [0.0, 1.0]},
        "friction_scale": [0.0, 2.0]}}).for_robot(pkg)
    with pytest.raises(SpecError, match="axes.conditions: fast: not a profile of planar_2r"):
        sw.sample_inputs(spec, pkg)
    path.write_text(text + "\n[conditions.fast]\nposition_noise = 1e-4\nvelocity_cutoff = 30.0\ndelay = 1\n")
    pkg = cached_package(path)
    samples = sw.sample_inputs(spec, pkg)
    assert {s.conditions for s in samples} == {"ideal", "fast"} and all(s.controller == "singular_perturbation"
                                                                         for s in samples)
    rows = sorted((row for job in sw.batch_jobs(spec, str(Path(pkg.__file__).parent), samples)
                   for row in sw.run_batch(job)), key=lambda row: row["sample"])
    _assert_rows_match_simulate(pkg, spec, samples, rows)
    assert [row["payload"] for row in rows] == [s.payload for s in samples]


@pytest.mark.slow
def test_every_controller_and_safeguard_set_in_a_batch(robot):
    """The switching-free controllers' own z/theta layouts and the safeguards axis reach the batches:
    rows equal simulate() of the same sample, and each set's table is the one its name says."""
    pkg = cached_package(robot)
    controllers = ["adaptive", "known", "pd_gravity", "singular_perturbation", "backstepping"]
    spec = sw.parse_spec({"t_end": 2.0, "axes": {"controller": controllers, "safeguards": ["paper", "default"],
                                                 "estimate_error": {"uniform": [-0.3, 0.3]}}}).for_robot(pkg)
    samples = sw.sample_inputs(spec, pkg)
    assert len(samples) == 10 and {s.safeguards for s in samples} == {"paper", "default"}
    rows = sorted((row for job in sw.batch_jobs(spec, str(Path(pkg.__file__).parent), samples)
                   for row in sw.run_batch(job)), key=lambda row: row["sample"])
    assert [row["safeguards"] for row in rows] == [s.safeguards for s in samples]
    _assert_rows_match_simulate(pkg, spec, samples, rows)
    paper, default = (sw.sample_config(pkg, next(s for s in samples if s.safeguards == name))
                      for name in ("paper", "default"))
    assert (paper.estimate_box, paper.gain_cap) == (0.0, 0.0) and (default.estimate_box, default.gain_cap) == (1.0, 2.0)


def _assert_rows_match_simulate(pkg, spec, samples, rows) -> None:
    for sample, row in zip(samples, rows, strict=True):
        res = sw.replay(pkg, spec, sample)
        assert row["diverged"] == res.diverged, sample
        assert row["max_abs_torque"] == res.metrics["max_abs_torque"], sample
        assert row["verdict"] == verdict(res.metrics, spec.converged_below), sample
        if not res.diverged:
            assert row["final_error"] == res.metrics["final_error"] and row["itae"] == res.metrics["itae"], sample


# ------------------------------------------------------------- sweeps on a cluster


@pytest.mark.slow
def test_small_sweep_table_and_figures(reference_run, spec_path):
    out, table = reference_run
    spec = sw.load_spec(spec_path)
    assert table.num_rows == 40
    assert table.schema == sw.table_schema(spec)
    assert _samples(table) == list(range(40))
    assert set(table.column("controller").to_pylist()) == {"adaptive", "pd_gravity"}
    assert table.column("seed").to_pylist() == [11] * 40
    assert all(len(e) == 3 for e in table.column("P_error").to_pylist())
    final = np.array(table.column("final_error").to_pylist(), dtype=float)
    converged = np.array(table.column("converged").to_pylist())
    saturated = np.array(table.column("time_saturated_final").to_pylist()) > 0
    assert np.array_equal(converged, (final < spec.converged_below) & ~saturated)
    parts = sorted((out / "parts").glob("part-*.parquet"))
    assert sum(pq.read_metadata(p).num_rows for p in parts) == 40
    assert not list((out / "parts").glob(".*")), "a temp file was left behind"
    figures = {p.name for p in (out / "figures").iterdir()}
    assert "summary.png" in figures and sum(name.startswith("worst") for name in figures) >= 5, figures


@pytest.mark.slow
def test_worst_cases_sets_how_many_samples_are_replayed(robot, tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(SMALL.replace("samples = 40", "samples = 6").replace("t_end = 5.0", "t_end = 2.0"))
    out = tmp_path / "sweep"
    assert main(["sweep", str(robot), "--spec", str(spec), "-o", str(out), "--worst-cases", "1", "--quiet"]) == 0
    names = sorted(p.name for p in (out / "figures").iterdir())
    assert names[0] == "summary.png" and len(names) > 1, names
    assert all(name.startswith("worst1-") for name in names[1:]), names


def test_negative_worst_cases_is_refused(robot, spec_path, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", str(robot), "--spec", str(spec_path), "-o", str(out), "--worst-cases", "-1",
                 "--quiet"]) == 2
    assert "worst_cases: must be an integer >= 0, got -1" in capsys.readouterr().err
    assert not out.exists()


FORKED_FIGURES = """
import sys
from pathlib import Path
import pyarrow.parquet as pq
from flexjoint_gen import study as sw
from flexjoint_gen.runtime.package import load_package
from flexjoint_gen.study import figures
from flexjoint_gen.study.local import LocalPool
out, package, spec_path, folder = sys.argv[1:]
pkg = load_package(package)
spec = sw.load_spec(spec_path).for_robot(pkg)
with LocalPool(2, figures.import_plotting) as pool:
    assert pool.executor is not None, "no fork in a fresh process"
    paths = figures.write_figures(pool, Path(folder), pq.read_table(Path(out) / "results.parquet"), package, spec,
                                  sw.sample_inputs(spec, pkg))
print("\\n".join(p.name for p in paths))
"""


@pytest.mark.slow
def test_figures_drawn_on_forked_processes_equal_those_drawn_here(reference_run, robot, spec_path, tmp_path,
                                                                    monkeypatch):
    """The sweep's figures from its forked figure processes (a fresh process, no thread: it forks) are byte
    for byte those drawn in this process (threads, e.g. a dask Client's, or none: drawn here)."""
    from flexjoint_gen.study import figures as study_figures
    from flexjoint_gen.study import local

    out, table = reference_run
    pkg = cached_package(robot)
    spec = sw.load_spec(spec_path).for_robot(pkg)
    package = str(Path(pkg.__file__).parent)
    run = subprocess.run([sys.executable, "-c", FORKED_FIGURES, str(out), package, str(spec_path),
                          str(tmp_path / "forked")], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    monkeypatch.setattr(threading, "active_count", lambda: 2)  # as if a Client ran: no fork
    with local.LocalPool(2) as pool:
        assert pool.executor is None
        here = study_figures.write_figures(pool, tmp_path / "here", table, package, spec, sw.sample_inputs(spec, pkg))
    assert run.stdout.split() == [p.name for p in here] and len(here) >= 6, (run.stdout, here)
    for path in here:
        assert (tmp_path / "forked" / path.name).read_bytes() == path.read_bytes(), path.name


FORKED_BATCHES = """
import sys
from flexjoint_gen import study as sw
from flexjoint_gen.study import local
robot, spec_path, out = sys.argv[1:]
forks = []
fork = local.LocalPool.__init__
def counted(self, *args, **kwargs):
    fork(self, *args, **kwargs)
    forks.append(self.size)
local.LocalPool.__init__ = counted
sw.sweep(robot, spec_path, out, workers=2, quiet=True, figures=False)
assert forks == [2], f"not run on 2 forked processes: {forks}"
"""


@pytest.mark.slow
def test_batches_on_forked_processes_give_the_table_of_one_process(reference_run, robot, spec_path, tmp_path,
                                                                    monkeypatch):
    """The sweep's batches on its 2 forked processes (a fresh process, no thread: it forks) give the table of
    the batches run one after the other in this process (threads, e.g. a dask Client's: no fork)."""

    run = subprocess.run([sys.executable, "-c", FORKED_BATCHES, str(robot), str(spec_path), str(tmp_path / "forked")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    here = sw.sweep(robot, spec_path, tmp_path / "here", workers=2, quiet=True, figures=False)
    assert pq.read_table(tmp_path / "forked" / "results.parquet").equals(here.table)


@pytest.mark.slow
def test_same_table_with_one_worker_and_other_batches(reference_run, robot, tmp_path):
    _, expected = reference_run
    one = sw.sweep(robot, _spec(SMALL), tmp_path / "one", workers=1, quiet=True, figures=False)
    assert one.table.equals(expected)
    rebatched = _spec(SMALL.replace("batch = 4", "batch = 13"))
    again = sw.sweep(robot, rebatched, tmp_path / "rebatched", workers=2, quiet=True, figures=False)
    assert again.table.equals(expected)


@pytest.mark.slow
def test_resume_skips_finished_samples(reference_run, robot, client, tmp_path, seed):
    _, expected = reference_run
    out = tmp_path / "resume"

    def stop_after_three_parts(done: int, total: int) -> None:
        if len(list((out / "parts").glob("part-*.parquet"))) == 3:
            raise Interrupted

    with pytest.raises(Interrupted):
        sw.sweep(robot, _spec(SMALL), out, scheduler=client, quiet=True, figures=False,
                 on_part=stop_after_three_parts)
    first = {p: p.stat().st_mtime_ns for p in (out / "parts").glob("part-*.parquet")}
    assert len(first) == 3 and not (out / "results.parquet").exists()
    finished = sum(pq.read_metadata(p).num_rows for p in first)  # batches differ in size (their groups do)
    (out / "parts" / ".part-0000099.parquet.1.tmp").write_bytes(b"half a file")  # a writer killed mid-write
    resumed = sw.sweep(robot, _spec(SMALL), out, scheduler=client, quiet=True, figures=False)
    assert (resumed.skipped, resumed.computed) == (finished, 40 - finished), (resumed.skipped, resumed.computed)
    assert resumed.table.equals(expected)
    assert all(p.stat().st_mtime_ns == t for p, t in first.items()), "a finished part was rewritten"
    # lose some parts at random: exactly their samples are simulated again
    parts = sorted((out / "parts").glob("part-*.parquet"))
    lost = np.random.default_rng(seed).choice(len(parts), 3, replace=False)
    lost_rows = sum(pq.read_metadata(parts[k]).num_rows for k in lost)
    for k in lost:
        parts[k].unlink()
    again = sw.sweep(robot, _spec(SMALL), out, scheduler=client, quiet=True, figures=False)
    assert again.computed == lost_rows, f"seed={seed}: lost parts {lost.tolist()}"
    assert again.table.equals(expected), f"seed={seed}"
    done = sw.sweep(robot, _spec(SMALL), out, scheduler=client, quiet=True, figures=False)
    assert done.computed == 0 and done.table.equals(expected)


@pytest.mark.slow
def test_other_spec_in_same_folder_is_rejected(reference_run, robot, tmp_path, capsys):
    out, _ = reference_run
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace("seed = 11", "seed = 12"))
    assert main(["sweep", str(robot), "--spec", str(other), "-o", str(out), "--quiet"]) == 2
    assert "holds the results of another sweep" in capsys.readouterr().err


@pytest.mark.slow
def test_absurd_stiffness_is_flagged_diverged(robot, client, tmp_path):
    spec = sw.parse_spec({"samples": 4, "t_end": 2.0, "max_substeps": 20, "batch": 2,
                          "axes": {"stiffness_scale": [1.0, 1e6]}})
    table = sw.sweep(robot, spec, tmp_path / "absurd", scheduler=client, quiet=True).table
    rows = table.to_pylist()
    assert [r["diverged"] for r in rows] == [False, True, False, True]
    for r in rows[1::2]:
        assert r["under_resolved"] and not r["converged"] and 0 <= r["diverged_at"] < 2.0
        assert r["final_error"] is None


@pytest.mark.slow
def test_killed_worker_loses_no_sample(reference_run, robot, tmp_path):
    """SIGKILL one of two worker processes after the first part: every sample still lands exactly once."""
    from distributed import Client, LocalCluster

    _, expected = reference_run
    spec = _spec(SMALL.replace("batch = 4", "batch = 1"))
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=50) as cluster, Client(cluster) as c:
        pids = c.run(os.getpid)
        victim = sorted(pids.values())[0]

        def kill_one(done: int, total: int) -> None:
            if not killed:
                os.kill(victim, signal.SIGKILL)
                killed.append(done)

        result = sw.sweep(robot, spec, tmp_path / "fault", scheduler=c, quiet=True, figures=False, on_part=kill_one)
    assert killed and killed[0] < 40, killed
    assert _samples(result.table) == list(range(40))
    assert result.table.equals(expected)
    rows = sum(pq.read_metadata(p).num_rows for p in (tmp_path / "fault" / "parts").glob("part-*.parquet"))
    assert rows == 40


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_existing_scheduler_address(reference_run, robot, spec_path, tmp_path):
    _, expected = reference_run
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = (tmp_path / "scheduler.log").open("w"), (tmp_path / "worker.log").open("w")
    procs = []
    try:
        procs.append(subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], stdout=logs[0], stderr=subprocess.STDOUT))
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-dashboard",
                                       "--host", "127.0.0.1"], stdout=logs[1], stderr=subprocess.STDOUT))
        _wait_for_port(port)
        code = main(["sweep", str(robot), "--spec", str(spec_path), "-o", str(tmp_path / "remote"),
                        "--scheduler", address, "--no-figures", "--quiet"])
        assert code == 0
        assert pq.read_table(tmp_path / "remote" / "results.parquet").equals(expected)
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in reversed(procs):
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        for log in logs:
            log.close()


def _wait_for_port(port: int, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise TimeoutError(f"dask scheduler did not listen on 127.0.0.1:{port} within {timeout} s")


def test_a_part_without_a_newer_column_gets_it_as_nulls(tmp_path):
    """A sweep resumed by a version whose table gained a column: the old parts' rows get nulls there, not an
    error (and results.parquet has every column)."""
    import pyarrow as pa

    from flexjoint_gen.study import store

    schema = pa.schema([("sample", pa.int64()), ("final_error", pa.float64()), ("verdict", pa.string())])
    (tmp_path / "parts").mkdir()
    old = pa.table({"sample": [3, 1], "final_error": [0.5, 0.25]})  # no verdict column
    pq.write_table(old, tmp_path / "parts" / "part-0000001.parquet")
    store.write_part(tmp_path, [{"sample": 2, "final_error": 0.125, "verdict": "tracked"}], schema)
    table = store.combine_parts(tmp_path, schema)
    assert table.schema == schema
    assert table.to_pydict() == {"sample": [1, 2, 3], "final_error": [0.25, 0.125, 0.5],
                                 "verdict": [None, "tracked", None]}


DYING_PROCESS = """
import os, signal
from flexjoint_gen.study.local import LocalPool, PoolProcessDied
def die(_):
    os.kill(os.getpid(), signal.SIGKILL)
with LocalPool(2) as pool:
    assert pool.executor is not None, "no fork in a fresh process"
    try:
        pool.wait(pool.run(die, 0))
    except PoolProcessDied as exc:
        print(exc)
"""


def test_a_process_of_the_sweep_that_dies_is_a_clear_error():
    """A pool process killed (e.g. out of memory) surfaces as PoolProcessDied with what to do, which the CLI
    prints as one `error:` line (exit 1), not as concurrent.futures' BrokenProcessPool traceback."""
    run = subprocess.run([sys.executable, "-c", DYING_PROCESS], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "stopped abruptly" in run.stdout and "run the same command again to resume" in run.stdout, run.stdout


@pytest.mark.parametrize("count, batch, parallel, sizes", [
    (300, 100, 2, [75] * 4),  # not 100, 100, 100: a second round of one batch while the other process idles
    (300, 100, 1, [100] * 3), (10, 100, 2, [5, 5]), (1, 100, 2, [1]), (250, 100, 1, [84, 84, 82]),
    (2000, 100, 2, [100] * 20)])
def test_batches_are_as_many_as_a_multiple_of_the_processes_and_equal(count, batch, parallel, sizes):
    from types import SimpleNamespace

    spec = sw.parse_spec({"samples": count, "batch": batch, "axes": {"controller": "adaptive"}})
    samples = [SimpleNamespace(index=k, controller="adaptive", substeps=1, conditions="ideal") for k in range(count)]
    jobs = sw.batch_jobs(spec, "pkg", samples, parallel)
    assert [len(job.samples) for job in jobs] == sizes
    assert [s.index for job in jobs for s in job.samples] == list(range(count))  # in index order, each once
