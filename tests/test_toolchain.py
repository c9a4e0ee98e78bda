"""toolchain.forked and map_halves: a stage's work on two processes, its errors and its interruptions.

The fork paths are exercised in a fresh interpreter: a pytest worker may run other threads by the time
these tests run, and then `can_fork()` is rightly false (the work runs in-process).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from flexjoint_gen.toolchain import map_halves

FRESH_CHECKS = textwrap.dedent("""
    import os, time
    from flexjoint_gen.errors import ConfigError
    from flexjoint_gen.toolchain import can_fork, forked, map_halves

    if not can_fork():
        print("no fork")
        raise SystemExit(0)
    pids = map_halves(lambda _: os.getpid(), [1.0, 1.0, 1.0, 1.0], weight=float, what="pids")
    assert os.getpid() in pids and len(set(pids)) == 2 and pids.count(os.getpid()) == 2, pids
    print("halves on two processes")

    def bad():
        raise ConfigError(["model: bad field"])
    try:
        with forked(bad, "the work") as result:
            result()
    except ConfigError as exc:
        assert "model: bad field" in str(exc)
        assert any("in the forked process" in n and "in bad" in n for n in exc.__notes__)
        print("child error raised here")

    try:
        with forked(lambda: os._exit(3), "the C export") as result:
            result()
    except RuntimeError as exc:
        assert "the C export: its forked process stopped abruptly" in str(exc), exc
        print("dead child reported")

    read, write = os.pipe()
    def sleeper():
        os.write(write, str(os.getpid()).encode())
        time.sleep(60)
    start = time.perf_counter()
    try:
        with forked(sleeper, "the work"):
            pid = int(os.read(read, 32))
            raise KeyError("the block's own error")
    except KeyError:
        assert time.perf_counter() - start < 30
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            print("child ended with the block")

    import signal
    def interrupt(*_):
        raise KeyboardInterrupt
    signal.signal(signal.SIGALRM, interrupt)
    try:
        with forked(sleeper, "the work") as result:
            pid = int(os.read(read, 32))
            signal.setitimer(signal.ITIMER_REAL, 0.2)  # Ctrl-C while result() waits
            result()
    except KeyboardInterrupt:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            print("Ctrl-C while waiting ends the child")

    with forked(lambda: [1, 2], "the work") as result:
        assert result() == result() == [1, 2]
        print("result twice")
""")


def test_map_halves_returns_the_items_in_order():
    items = list(range(11))
    assert map_halves(lambda k: k * k, items, weight=lambda k: k % 4 + 1, what="squares") == [k * k for k in items]


def test_the_fork_paths_in_a_fresh_process():
    out = subprocess.run([sys.executable, "-c", FRESH_CHECKS], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    if out.stdout.strip() == "no fork":
        pytest.skip("no fork on this machine, or one core: the work runs in-process")
    expected = ["halves on two processes", "child error raised here", "dead child reported",
                "child ended with the block", "Ctrl-C while waiting ends the child", "result twice"]
    assert out.stdout.split("\n")[:6] == expected, out.stdout + out.stderr


SAME_FILES = textwrap.dedent("""
    from flexjoint_gen import toolchain
    from flexjoint_gen.pipeline import generate
    from flexjoint_gen.resources import robots_dir

    assert toolchain.can_fork()
    path = robots_dir() / "planar_2r.toml"
    two = {c: generate(path, c_export=c).files for c in (False, True)}
    toolchain.can_fork = lambda: False
    one = {c: generate(path, c_export=c).files for c in (False, True)}
    print("same" if two == one else "differ: " + str(sorted(k for k in two[True] if two[True][k] != one[True].get(k))))
""")


def test_generate_writes_the_same_files_on_one_process():
    """The codegen stage on two processes (Python source and C export side by side) changes no byte."""
    probe = subprocess.run([sys.executable, "-c", "from flexjoint_gen.toolchain import can_fork; "
                            "print(can_fork())"], capture_output=True, text=True, check=True)
    if probe.stdout.strip() != "True":
        pytest.skip("no fork on this machine, or one core: generate runs on one process anyway")
    out = subprocess.run([sys.executable, "-c", SAME_FILES], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "same", out.stdout + out.stderr


def test_a_native_flag_puts_the_processor_in_the_cache_key(monkeypatch):
    from flexjoint_gen.toolchain import CFLAGS_ENV, flags_key

    monkeypatch.setenv(CFLAGS_ENV, "-O1")
    assert flags_key() == "-O1 -fPIC"  # portable code: the flags alone
    monkeypatch.setenv(CFLAGS_ENV, "-O1 -march=native -ffp-contract=off")
    key = flags_key()
    assert key.startswith("-O1 -march=native -ffp-contract=off -fPIC|") and len(key.split("|")[-1]) == 16
