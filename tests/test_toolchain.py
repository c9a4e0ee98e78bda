"""toolchain.forked and map_halves: a stage's work on two processes, its errors and its interruptions."""

from __future__ import annotations

import os
import time

import pytest

from flexjoint_gen.errors import ConfigError
from flexjoint_gen.toolchain import can_fork, forked, map_halves

needs_fork = pytest.mark.skipif(not can_fork(), reason="no fork here, or one core: the work runs in-process")


def test_map_halves_returns_the_items_in_order():
    items = list(range(11))
    assert map_halves(lambda k: k * k, items, weight=lambda k: k % 4 + 1, what="squares") == [k * k for k in items]


@needs_fork
def test_map_halves_runs_one_half_in_another_process():
    pids = map_halves(lambda _: os.getpid(), [1.0, 1.0, 1.0, 1.0], weight=float, what="pids")
    assert os.getpid() in pids and len(set(pids)) == 2
    assert pids.count(os.getpid()) == 2  # the halves weigh the same


@needs_fork
def test_an_error_in_the_child_is_raised_here_with_its_traceback():
    def work():
        raise ConfigError(["model: bad field"])

    with pytest.raises(ConfigError, match="model: bad field") as info:
        with forked(work, "the work") as result:
            result()
    assert any("in the forked process" in note and "raise ConfigError" in note for note in info.value.__notes__)


@needs_fork
def test_a_child_that_dies_is_an_error_naming_the_work():
    with pytest.raises(RuntimeError, match="the C export: its forked process stopped abruptly"):
        with forked(lambda: os._exit(3), "the C export") as result:
            result()


@needs_fork
def test_a_failing_block_ends_the_child_at_once(tmp_path):
    marker = tmp_path / "pid"

    def work():
        marker.write_text(str(os.getpid()))
        time.sleep(60)

    start = time.perf_counter()
    with pytest.raises(KeyError):
        with forked(work, "the work"):
            while not marker.exists():
                time.sleep(0.01)
            raise KeyError("the block's own error")
    assert time.perf_counter() - start < 30  # it did not wait for the sleeping child
    with pytest.raises(ProcessLookupError):
        os.kill(int(marker.read_text()), 0)  # killed and reaped


@needs_fork
def test_generate_writes_the_same_files_on_one_process(monkeypatch):
    """The codegen stage on two processes (Python source and C export side by side) changes no byte."""
    from flexjoint_gen import toolchain
    from flexjoint_gen.pipeline import generate
    from flexjoint_gen.resources import robots_dir

    path = robots_dir() / "planar_2r.toml"
    two = {c_export: generate(path, c_export=c_export).files for c_export in (False, True)}
    monkeypatch.setattr(toolchain, "can_fork", lambda: False)
    one = {c_export: generate(path, c_export=c_export).files for c_export in (False, True)}
    assert two == one
