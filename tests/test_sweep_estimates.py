"""A sweep's `estimates` axis: the initial estimates from the description or from an identified.json.

The single link over 3 simulated seconds; the identified file is written here in identify's format.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from conftest import ROBOTS
from support.symbolic import cached_package

from flexjoint_gen import study as sw
from flexjoint_gen.errors import SpecError
from flexjoint_gen.estimates import load_estimates

IDENTIFIED = {"P_names": ["FV1", "MX1", "ZZ1"], "P": [0.45, 0.7, 0.22], "K": [14.0]}  # the file's order: by name


def identified(folder, estimates=IDENTIFIED, name="identified.json"):
    path = folder / name
    path.write_text(json.dumps({"format": "flexjoint_gen identified 1", "estimates": estimates}), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "single_link.toml"
    shutil.copy(ROBOTS / "single_link.toml", path)
    return path


def spec_file(folder, axes: str, t_end: float = 3.0):
    path = folder / "spec.toml"
    path.write_text(f"seed = 3\nt_end = {t_end}\nbatch = 2\n[axes]\ncontroller = \"adaptive\"\n"
                    f"reference = \"tracking\"\n{axes}\n")
    return path


def test_estimates_axis_starts_from_the_file(tmp_path, robot):
    """Each sample's P^(0), K^(0): the file's (mapped by name, as simulate --estimates) or the description's."""
    identified(tmp_path)
    spec = sw.load_spec(spec_file(tmp_path, 'estimates = ["description", "identified.json"]'))  # relative: the spec's
    pkg = cached_package(robot)
    spec = spec.for_robot(pkg)
    samples = sw.sample_inputs(spec, pkg)
    assert [s.estimates for s in samples] == ["description", "identified.json"]
    file_start = load_estimates(tmp_path / "identified.json", pkg.BASE_PARAMETER_NAMES, pkg.N_JOINTS)
    configs = [sw.sample_config(pkg, s) for s in samples]
    description = pkg.MODEL["controller"]["table"]["initial_estimates"]
    np.testing.assert_allclose(configs[0].P_hat0, description["P"], rtol=1e-12)
    np.testing.assert_allclose(configs[0].K_hat0, description["K"], rtol=1e-12)
    np.testing.assert_allclose(configs[1].P_hat0, file_start["P"], rtol=1e-12)  # [0.22, 0.7, 0.45]
    np.testing.assert_allclose(configs[1].K_hat0, [14.0], rtol=1e-12)

    result = sw.sweep(robot, spec, tmp_path / "out", quiet=True, figures=False, workers=1)
    rows = result.table.to_pylist()
    assert [r["estimates"] for r in rows] == ["description", "identified.json"]
    assert rows[0]["itae"] != rows[1]["itae"]  # the batch ran each sample from its own start

    errors = sw.sample_inputs(sw.parse_spec({"axes": {"estimates": str(tmp_path / "identified.json"),
                                                      "estimate_error": 0.1}}).for_robot(pkg), pkg)
    np.testing.assert_allclose(sw.sample_config(pkg, errors[0]).P_hat0, 1.1 * np.array(file_start["P"]),
                               rtol=1e-12)  # estimate_error: relative to the start


def test_a_new_identification_is_another_sweep(tmp_path):
    identified(tmp_path)
    before = sw.load_spec(spec_file(tmp_path, 'estimates = "identified.json"')).to_dict()
    identified(tmp_path, IDENTIFIED | {"K": [13.0]})
    assert sw.load_spec(tmp_path / "spec.toml").to_dict() != before


@pytest.mark.parametrize("content, message", [
    (None, "axes.estimates: identified.json: cannot read"),
    ({"P": [1.0]}, "axes.estimates: identified.json: estimates: missing or malformed"),
])
def test_bad_estimates_file_is_a_spec_error(tmp_path, content, message):
    if content is not None:
        identified(tmp_path, content)
    with pytest.raises(SpecError, match=message):
        sw.load_spec(spec_file(tmp_path, 'estimates = "identified.json"'))


def test_file_of_another_robot_is_refused(tmp_path, robot):
    identified(tmp_path, {"P_names": ["ZZ1R", "MX1R"], "P": [1.0, 2.0]})
    pkg = cached_package(robot)
    spec = sw.load_spec(spec_file(tmp_path, 'estimates = "identified.json"')).for_robot(pkg)
    with pytest.raises(SpecError, match="axes.estimates: identified.json: estimates.P_names: no ZZ1"):
        sw.sample_inputs(spec, pkg)
