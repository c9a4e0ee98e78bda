"""Real vendor URDFs (tests/data/urdf/, origins and licences in its README.md) against Pinocchio.

Each chain is loaded as `generate` loads it (any joint names, fixed-joint axes ignored, bodies
above or merged into the base ignored, warnings instead of errors for what real data breaks
without harm) and its derived regressor is compared with Pinocchio's model of the same URDF
(joints off the path locked at 0): D vs crba, C q' vs nle - G, G, Y P vs rnea + F_l q', and the
skew property of D' - 2C, at 20 seeded states each.  Chains of up to 5 joints run in the fast
tier; the 6- to 8-joint ones (1-4 s of SymPy each) are marked slow.
"""

from __future__ import annotations

import pytest
from conftest import ROOT
from support.corpus import CHAINS, REFUSED, write_toml
from support.corpus import compare_chain as compare

from flexjoint_gen.cli import main
from flexjoint_gen.description import load_robot

RTOL = 1e-9
SEED = 20240601
FAST = {"pyb_cartpole", "pyb_pendulum5", "pyb_a1_leg", "pyb_mini_cheetah_leg", "pyb_laikago_leg", "erd_go2_leg",
        "erd_solo12_leg", "erd_double_pendulum", "erd_allegro_finger"}
PARAMS = [pytest.param(c, id=c.id, marks=() if c.id in FAST else pytest.mark.slow) for c in CHAINS]


def test_corpus_is_large_enough():
    files = {c.urdf for c in CHAINS}
    assert len(files) >= 15 and len(CHAINS) >= 18
    assert any("P" in c.why or "prismatic" in c.why for c in CHAINS)
    readme = (ROOT / "tests" / "data" / "urdf" / "README.md").read_text(encoding="utf-8")
    for f in files:
        if "tests/data/urdf" in f.as_posix():
            assert f.relative_to(ROOT / "tests" / "data" / "urdf").as_posix() in readme, f


def test_every_corpus_chain_loads(tmp_path):
    """All of them, also the slow ones: loading is cheap (no SymPy)."""
    for chain in CHAINS:
        robot = load_robot(write_toml(chain, tmp_path))
        assert robot.n_joints >= 2, chain.id
    allegro = load_robot(write_toml(next(c for c in CHAINS if c.id == "erd_allegro_finger"), tmp_path))
    assert [j.name for j in allegro.joints] == ["joint_0.0", "joint_1.0", "joint_2.0", "joint_3.0"]
    assert [j.identifier for j in allegro.joints] == ["joint_0_0", "joint_1_0", "joint_2_0", "joint_3_0"]


@pytest.mark.parametrize("chain", PARAMS)
def test_corpus_chain_matches_pinocchio(chain, tmp_path):
    worst = compare(chain, tmp_path, SEED)
    bad = {k: v for k, v in worst.items() if k in ("D", "Cv", "G", "YP", "skew") and v > RTOL}
    assert not bad, (f"{chain.id}: {bad} > {RTOL} (seed={SEED}; replay with numpy.random.default_rng({SEED}))")


@pytest.mark.parametrize("chain, words", REFUSED, ids=[c.id for c, _ in REFUSED])
def test_corpus_chains_the_math_refuses(chain, words, tmp_path, capsys):
    path = write_toml(chain, tmp_path)
    out = tmp_path / "out"
    assert main(["generate", str(path), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in err, err
    assert not out.exists()
