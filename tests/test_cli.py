"""`flexjoint-gen generate|check|list|--version` and its exit statuses."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from conftest import ROOT

from flexjoint_gen import __version__
from flexjoint_gen.cli import main

STAGES = ("description", "kinematics", "newton_euler", "regressor", "laws", "codegen")
PLANAR = "robots/planar_2r.toml"


@pytest.fixture(autouse=True)
def in_checkout(monkeypatch):
    monkeypatch.chdir(ROOT)


@pytest.fixture
def planar(tmp_path, capsys):
    """planar_2r generated quietly into tmp_path; returns the package directory."""
    assert main(["generate", PLANAR, "-o", str(tmp_path), "--quiet"]) == 0
    capsys.readouterr()
    return tmp_path / "planar_2r"


def test_generate_prints_stage_timings(tmp_path, capsys):
    assert main(["generate", PLANAR, "-o", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert out == ""
    for stage in STAGES:
        assert re.search(rf"^\s+{stage}\s+\d+\.\d+ s$", err, re.MULTILINE), f"no timing line for {stage}:\n{err}"
    assert "wrote" in err and "2 joints" in err and "8 base parameters" in err
    assert (tmp_path / "planar_2r" / "MANIFEST.json").is_file()


def test_generate_quiet_prints_nothing(tmp_path, capfd):
    assert main(["generate", PLANAR, "-o", str(tmp_path), "--quiet"]) == 0
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")
    assert (tmp_path / "planar_2r" / "functions.py").is_file()


def test_check_fresh_package(planar, capsys):
    assert main(["check", PLANAR, "-o", str(planar.parent)]) == 0
    out, err = capsys.readouterr()
    assert out == ""
    assert "ok" in err and "planar_2r" in err


def test_check_edited_file(planar, capsys):
    with open(planar / "model.json", "a", encoding="utf-8") as fh:
        fh.write("edited by hand\n")
    assert main(["check", PLANAR, "-o", str(planar.parent)]) == 1
    out, err = capsys.readouterr()
    assert "--- a/planar_2r/model.json" in out and "+++ b/planar_2r/model.json" in out
    assert "-edited by hand" in out
    assert "@@" in out
    assert "STALE planar_2r" in err


def test_check_deleted_file(planar, capsys):
    (planar / "README.md").unlink()
    assert main(["check", PLANAR, "-o", str(planar.parent)]) == 1
    out, _ = capsys.readouterr()
    assert "+++ b/planar_2r/README.md" in out


def test_check_extra_file(planar, capsys):
    (planar / "notes.txt").write_text("not generated\n")
    assert main(["check", PLANAR, "-o", str(planar.parent)]) == 1
    out, _ = capsys.readouterr()
    assert "planar_2r/notes.txt" in out


def test_check_extra_empty_file(planar, capsys):
    (planar / "empty.txt").write_text("")
    assert main(["check", PLANAR, "-o", str(planar.parent)]) == 1


def test_check_missing_package(tmp_path, capsys):
    assert main(["check", PLANAR, "-o", str(tmp_path)]) == 1
    out, _ = capsys.readouterr()
    assert "+++ b/planar_2r/functions.py" in out


def test_list(capsys):
    assert main(["list"]) == 0
    out, _ = capsys.readouterr()
    rows = {}
    for line in out.splitlines()[1:]:
        fields = line.split()
        rows[fields[0]] = (int(fields[1]), int(fields[2]))
    assert rows == {"single_link": (1, 3), "planar_2r": (2, 8), "puma560": (6, 42), "panda": (7, 57),
                    "puma560_textbook": (6, 42), "scara_rrpr": (4, 12), "gantry_pppr": (4, 10)}


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out, _ = capsys.readouterr()
    assert out.strip() == f"flexjoint-gen {__version__}"


def test_missing_description_exits_2_without_traceback(tmp_path):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-m", "flexjoint_gen.cli", "generate", "robots/does_not_exist.toml",
                           "-o", str(tmp_path)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, proc.stderr
    assert "does_not_exist.toml" in errors[0]
    assert proc.stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [["list"], ["list", "--controllers"]], ids=["robots", "controllers"])
def test_a_reader_that_stops_early_gets_no_traceback(argv):
    """`flexjoint-gen list | head -1`: the pipe closes before the output is written."""
    proc = subprocess.Popen([sys.executable, "-m", "flexjoint_gen.cli", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    stderr = proc.stderr.read()
    assert proc.wait(timeout=120) == 1, stderr
    assert stderr == "", stderr


def test_check_extra_binary_file(planar, capsys):
    (planar / "blob.bin").write_bytes(b"\xff\xfe\x00")
    assert main(["check", PLANAR, "-o", str(planar.parent)]) == 1
    out, _ = capsys.readouterr()
    assert "planar_2r/blob.bin" in out


def test_stale_message_names_the_real_command_and_no_double_slash(planar, capsys):
    (planar / "README.md").write_text("edited\n")
    assert main(["check", PLANAR, "-o", str(planar.parent) + "/"]) == 1
    err = capsys.readouterr().err
    assert f"flexjoint-gen generate {PLANAR} -o {planar.parent}" in err and "make generate" not in err
    assert "//" not in err


def test_generate_says_how_ts_was_chosen(tmp_path, capsys):
    assert main(["generate", PLANAR, "-o", str(tmp_path)]) == 0
    assert "controller: Ts = 0.01 s (from the description)" in capsys.readouterr().err


def test_simulate_says_when_ts_was_chosen_automatically(tmp_path, capsys):
    """A description without [controller] Ts: generate and simulate both say it was chosen."""
    text = (ROOT / PLANAR).read_text()
    bare = tmp_path / "bare_2r.toml"
    bare.write_text(text.split("[controller]")[0].replace('name = "planar_2r"', 'name = "bare_2r"'))
    # 0.05 s cannot track: exit 4 (finished, did not track); the run itself is what is checked here
    assert main(["simulate", str(bare), "--t-end", "0.05", "-o", str(tmp_path / "sim")]) == 4
    err = capsys.readouterr().err
    assert re.search(r"simulating bare_2r regulation adaptive \(ideal conditions\): "
                     r"Ts = [0-9.e-]+ s \(chosen automatically", err), err


def test_sweep_into_a_file_is_a_clear_error(tmp_path, capsys):
    target = tmp_path / "a_file"
    target.write_text("x")
    code = main(["sweep", PLANAR, "--spec", "sweeps/small.toml", "-o", str(target), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "is a file, not a directory" in err and "Traceback" not in err
    assert target.read_text() == "x"


def test_log_every_decimates_log_csv(tmp_path, capsys):
    args = ["simulate", "robots/single_link.toml", "--t-end", "1", "--quiet", "--tolerance", "2", "--log-every", "10"]
    assert main([*args, "-o", str(tmp_path / "sim")]) == 0
    assert len((tmp_path / "sim" / "log.csv").read_text().splitlines()) == 1 + 10  # header + 100 samples / 10
    assert main([*args[:-1], "0", "-o", str(tmp_path / "bad")]) == 2
    assert "--log-every" in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_the_cli_starts_without_sympy_or_matplotlib():
    """Every command pays the CLI's imports (a sweep of 300 single-link runs takes about a second): the symbolic
    stages' sympy and the figures' matplotlib are imported by the commands that use them, not at start."""
    code = ("import sys, flexjoint_gen.cli; "
            "print(sorted(m for m in ('sympy', 'matplotlib', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", f"imported at the CLI's start: {out.stdout.strip()}"
