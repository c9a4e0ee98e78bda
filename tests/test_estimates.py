"""Identified parameters as initial estimates: load_estimates, `initial_estimates = "file"`, simulate --estimates."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import ROBOTS

from flexjoint_gen.cli import main
from flexjoint_gen.description import description_digest, load_robot
from flexjoint_gen.errors import ConfigError, DescriptionError
from flexjoint_gen.estimates import load_estimates
from flexjoint_gen.pipeline import generate

NAMES = ["ZZ1R", "MX1R", "MY1", "FV1", "ZZ2", "MX2", "MY2", "FV2"]
P = [0.53, 1.26, 0.001, 0.11, 0.081, 0.302, 0.0, 0.095]


def identified(folder, names=NAMES, p=P, k=(101.0, 79.0)):
    path = folder / "identified.json"
    estimates = {"P_names": list(names), "P": list(p)} | ({"K": list(k)} if k is not None else {})
    path.write_text(json.dumps({"format": "flexjoint_gen identified 1", "estimates": estimates}), encoding="utf-8")
    return path


def test_load_estimates_maps_by_name(tmp_path):
    order = list(reversed(NAMES))  # the file's order does not matter, the names do
    path = identified(tmp_path, order, list(reversed(P)))
    assert load_estimates(path, NAMES, 2) == {"P": P, "K": [101.0, 79.0]}
    assert load_estimates(identified(tmp_path, k=None), NAMES, 2) == {"P": P}


@pytest.mark.parametrize("names, p, k, message", [
    (NAMES[:-1], P[:-1], (1.0, 1.0), "estimates.P_names: no FV2"),
    (NAMES, P[:-1] + [float("nan")], (1.0, 1.0), "FV2 = nan is not a finite number"),
    (NAMES, P, (1.0, -1.0), "estimates.K: must be 2 positive numbers"),
])
def test_bad_estimates_one_line_each(tmp_path, names, p, k, message):
    with pytest.raises(ConfigError) as info:
        load_estimates(identified(tmp_path, names, p, k), NAMES, 2)
    assert any(line.startswith("identified.json: ") and message in line for line in info.value.problems), \
        info.value.problems


def description_with_estimates(folder, name="identified.json"):
    text = (ROBOTS / "planar_2r.toml").read_text()
    text = text.replace("[controller]\n", f'[controller]\ninitial_estimates = "{name}"\n')
    text = text.replace("[controller.initial_estimates]\nP_scale = 0.5\nK_scale = 1.5\n", "")
    path = folder / "planar_2r.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_description_starts_from_an_identified_file(tmp_path):
    identified(tmp_path)
    path = description_with_estimates(tmp_path)
    package = generate(path)  # planar_2r knows only its motor values: every P entry is the file's
    assert np.allclose(package.controller.P_hat0, P) and np.allclose(package.controller.K_hat0, [101.0, 79.0])
    before = description_digest(path)
    identified(tmp_path, k=(102.0, 79.0))
    assert description_digest(path) != before  # a new identification regenerates the cached package


def test_description_names_a_missing_file(tmp_path):
    path = description_with_estimates(tmp_path, "nowhere.json")
    with pytest.raises(DescriptionError, match=r"planar_2r.toml: controller.initial_estimates: nowhere.json: "
                                               r"cannot read"):
        load_robot(path)


def test_simulate_with_estimates(tmp_path, capfd):
    path = identified(tmp_path)
    out = tmp_path / "sim"
    code = main(["simulate", str(ROBOTS / "planar_2r.toml"), "--case", "regulation", "--t-end", "1",
                 "--controller", "adaptive", "--estimates", str(path), "-o", str(out), "--quiet"])
    assert code in (0, 4)  # 4: not settled within 1 s (the verdict), beside the point here
    capfd.readouterr()
    with (out / "log.csv").open() as handle:
        header = handle.readline().strip().split(",")
        first = np.array(handle.readline().strip().split(","), dtype=float)
    p_hat = first[[header.index(f"P_hat[{k}]") for k in range(len(NAMES))]]
    k_hat = first[[header.index(f"Kl_hat[{k}]") for k in range(2)]]
    # the first logged sample has adapted once (Ts = 0.01 s): within 1e-3 of the file's values
    assert np.allclose(p_hat, P, atol=1e-3) and np.allclose(k_hat, [101.0, 79.0], atol=1e-2), (p_hat, k_hat)
    bad = identified(tmp_path, NAMES[:-1], P[:-1])
    assert main(["simulate", str(ROBOTS / "planar_2r.toml"), "--t-end", "1", "--estimates", str(bad),
                 "-o", str(tmp_path / "sim2"), "--quiet"]) == 2
    assert "identified.json: estimates.P_names: no FV2" in capfd.readouterr().err
