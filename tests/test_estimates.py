"""Identified parameters as initial estimates: load_estimates, `initial_estimates = "file"`, simulate --estimates."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import ROBOTS
from conftest import generated as generated_package

from flexjoint_gen.cli import main
from flexjoint_gen.description import description_digest, load_robot
from flexjoint_gen.errors import ConfigError, DescriptionError
from flexjoint_gen.estimates import load_estimates
from flexjoint_gen.pipeline import generate
from flexjoint_gen.runtime.package import load_package
from flexjoint_gen.runtime.simulate import _config as simulate_config
from flexjoint_gen.runtime.step import Layout, for_controller, initial_controller_state, pack_parameters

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


@pytest.mark.parametrize("names", [[["ZZ1R"]] + NAMES[1:], NAMES[:-1] + ["ZZ1R"], NAMES[:-1] + [7]])
def test_names_that_are_not_distinct_strings_are_one_line(tmp_path, names):
    """A list, a repeated or a numeric name in P_names: one line, not a TypeError (nor a silent last-wins)."""
    path = identified(tmp_path, names, P)
    for source in (path, json.loads(path.read_text())):
        with pytest.raises(ConfigError, match="identified.json: estimates.P_names: must be distinct names"):
            load_estimates(source, NAMES, 2)


@pytest.mark.parametrize("inline, message", [
    ('P_names = [["ZZ1R"]]\nP = [1.0]', "estimates.P_names: must be distinct names"),
    ('P_names = ["ZZ1R", "MX1R"]\nP = [1.0]', "estimates: missing or malformed"),
    ('P_names = ["ZZ1R"]\nP = "x"', "estimates: missing or malformed"),
])
def test_inline_estimates_by_name_are_checked_like_a_file(tmp_path, capfd, inline, message):
    """[controller.initial_estimates] with P_names and P written in the description: the file's shape rules."""
    text = (ROBOTS / "planar_2r.toml").read_text()
    old = "[controller.initial_estimates]\nP_scale = 0.5\nK_scale = 1.5\n"
    assert old in text
    path = tmp_path / "planar_2r.toml"
    path.write_text(text.replace(old, f"[controller.initial_estimates]\n{inline}\n"), encoding="utf-8")
    assert main(["generate", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capfd.readouterr().err
    assert f"planar_2r.toml: controller.initial_estimates: {message}" in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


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


def runtime_start(pkg, controller, estimates):
    """z and theta at t = 0 as `simulate --estimates` builds them (flexjoint_gen.estimates, simulate's config)."""
    start = load_estimates(estimates, pkg.BASE_PARAMETER_NAMES, pkg.N_JOINTS)
    cfg = for_controller(simulate_config(pkg, None, start, None, None), controller, pkg)
    layout = Layout.of(pkg, controller)
    theta = pack_parameters(layout, pkg, cfg, cfg.Ts)[layout.r + layout.n:]
    return initial_controller_state(layout, cfg), theta


def knowing_more(folder):
    """planar_2r with one base parameter and the stiffness known: their starts are the description's."""
    text = (ROBOTS / "planar_2r.toml").read_text()
    old = 'known = ["motor_inertia", "motor_damping"]'
    assert old in text
    path = folder / "planar_2r.toml"
    path.write_text(text.replace(old, 'known = ["motor_inertia", "motor_damping", "stiffness", "MX1R"]'))
    assert main(["generate", str(path), "-o", str(folder / "generated"), "--quiet"]) == 0
    return load_package(folder / "generated" / "planar_2r")


@pytest.mark.parametrize("controller", ["adaptive", "backstepping", "singular_perturbation"])
def test_package_controller_starts_from_identified_json(tmp_path, controller):
    """Controller(estimates=identified.json) starts where simulate --estimates does: z and theta equal, from the
    path or the parsed dict; known entries stay the description's in both."""
    path = identified(tmp_path, list(reversed(NAMES)), list(reversed(P)), k=(101.0, 79.0))
    for pkg in (generated_package("planar_2r"), knowing_more(tmp_path)):
        z, theta = runtime_start(pkg, controller, path)
        for source in (path, json.loads(path.read_text())):
            ctl = pkg.Controller(controller, estimates=source)
            np.testing.assert_array_equal(ctl.z, z, err_msg=f"{controller}: z from {type(source).__name__}")
            np.testing.assert_array_equal(ctl.theta, theta, err_msg=f"{controller}: theta")
    known = knowing_more(tmp_path).Controller(controller, estimates=path)
    assert known.P_hat[NAMES.index("MX1R")] == pytest.approx(known_value(tmp_path, "MX1R"))
    assert np.allclose(known.Km_hat, generated_package("planar_2r").STIFFNESS)


def known_value(folder, name):
    pkg = load_package(folder / "generated" / "planar_2r")
    return pkg.BASE_PARAMETER_VALUES[pkg.BASE_PARAMETER_NAMES.index(name)]


@pytest.mark.parametrize("names, p, k, message", [
    (NAMES[:-1], P[:-1], (1.0, 1.0), "identified.json: estimates.P_names: no FV2"),
    (NAMES, P[:-1] + [float("nan")], (1.0, 1.0), "identified.json: estimates.P: FV2 = nan is not a finite number"),
    (NAMES, P, (1.0, 2.0, 3.0), "identified.json: estimates.K: must be 2 positive numbers"),
])
def test_package_controller_refuses_a_bad_identified_json(tmp_path, names, p, k, message):
    pkg = generated_package("planar_2r")
    path = identified(tmp_path, names, p, k)
    for source in (path, json.loads(path.read_text())):
        with pytest.raises(ValueError) as info:
            pkg.Controller(estimates=source)
        assert message in str(info.value), str(info.value)


def test_package_controller_refuses_an_unreadable_file(tmp_path):
    pkg = generated_package("planar_2r")
    with pytest.raises(ValueError, match="nowhere.json: cannot read"):
        pkg.Controller(estimates=tmp_path / "nowhere.json")
    (tmp_path / "log.csv").write_text("t,q_1\n0,0\n")
    with pytest.raises(ValueError, match="log.csv: not a JSON file"):
        pkg.Controller(estimates=tmp_path / "log.csv")
    with pytest.raises(ValueError, match="identified.json: estimates: missing or malformed"):
        pkg.Controller(estimates={"format": "something else"})
    with pytest.raises(ValueError, match="either estimates"):
        pkg.Controller(estimates=identified(tmp_path), initial_estimates={"K": [1.0, 1.0]})


@pytest.mark.parametrize("controller", ["adaptive", "backstepping"])
def test_a_file_without_k_keeps_the_description_k_everywhere(tmp_path, controller):
    """Identified P only (no motor positions in the log): K^(0) stays the description's (K_scale = 2 here, not the
    schema's default 1.5) in simulate --estimates, Controller(estimates=...) and a sweep's estimates axis alike.
    Before the fix simulate dropped the description's K_scale and the sweep started K^(0) at the true K."""
    from flexjoint_gen import study as sw

    text = (ROBOTS / "planar_2r.toml").read_text()
    assert "K_scale = 1.5" in text
    (tmp_path / "planar_2r.toml").write_text(text.replace("K_scale = 1.5", "K_scale = 2.0"))
    assert main(["generate", str(tmp_path / "planar_2r.toml"), "-o", str(tmp_path / "g"), "--quiet"]) == 0
    pkg = load_package(tmp_path / "g" / "planar_2r")
    path = identified(tmp_path, k=None)
    z, theta = runtime_start(pkg, controller, path)
    ctl = pkg.Controller(controller, estimates=path)
    np.testing.assert_array_equal(ctl.z, z)
    np.testing.assert_array_equal(ctl.theta, theta)
    if controller == "adaptive":
        np.testing.assert_allclose(ctl.Km_hat, 2.0 * np.asarray(pkg.STIFFNESS), rtol=1e-12)
    spec = sw.parse_spec({"axes": {"estimates": "identified.json", "stiffness_scale": 3.0}}, folder=tmp_path)
    sample = sw.sample_inputs(spec.for_robot(pkg), pkg)[0]
    config = sw.sample_config(pkg, sample)
    np.testing.assert_allclose(config.P_hat0, P, rtol=1e-12)
    np.testing.assert_allclose(config.K_hat0, 2.0 * 3.0 * np.asarray(pkg.STIFFNESS), rtol=1e-12)
