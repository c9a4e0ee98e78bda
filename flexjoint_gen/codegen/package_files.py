"""Stage 4 (codegen): Functions and the regressor model -> the files of `generated/<robot>/`.

`render_package` renders the Jinja2 templates (`__init__.py`, `functions.py`,
`compiled.py`, `README.md`) and writes `model.json`, the MJCF model `<robot>.xml` (mjcf_model.py)
and `MANIFEST.json`, all as a
`dict[relative path, text]`: nothing is written here (writer.py does that).
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
from collections.abc import Callable

import casadi as ca
import jinja2
import numpy as np

from .. import __version__, estimates
from ..controllers import SWITCHING_RULES, ControllerConfig, specs, zero_allowed
from ..controllers import config as settings_rules
from ..controllers.config import K_FLOOR_FRACTION, k_estimate_fields, known_exact, p_estimate_fields
from ..controllers.schema import freeze_known
from ..description import FLEX_FIELDS, Robot
from ..errors import FlexjointError
from ..resources import templates_dir
from ..symbolic.regressor import RegressorModel
from ..toolchain import OPTIMISATION, PACKAGE_TOOLCHAIN
from .mjcf_model import mjcf_text
from .python_source import OPERATIONS, DerivedSource, FunctionSource, SxSourcePrinter


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    """One environment per process: it compiles each template once (and again only when its file changes)."""
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(templates_dir())),
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                              trim_blocks=True, lstrip_blocks=True)


def render(template: str, context: dict) -> str:
    """One template of templates/ filled with `context` (the C export's too: c_controller.py)."""
    return _environment().get_template(template).render(template=template, **context)


def _array(values: np.ndarray) -> str:
    return "np.array([" + ", ".join(repr(float(v)) for v in values) + "])"


def _tuple(values: list) -> str:
    """A Python tuple literal (repr of str, float or None: any joint name is safe in it)."""
    return "(" + "".join(f"{v!r}, " for v in values).rstrip() + ")"


def _json_float(value) -> float | None:
    """JSON has no inf: an absent limit (+inf in theta) is stored as null."""
    return float(value) if np.isfinite(value) else None


def controller_description(model: RegressorModel, controller: ControllerConfig) -> dict:
    """model.json's resolved controller settings: the explicit table, theta's fields by name (every
    controller's), each controller's initial z, and the layout of each controller's step Function (the
    order of its theta's and z's fields), so every user packs them alike.
    theta's torque_limit is null where the joint has no limit (+inf wherever it is packed)."""
    robot, n, r = model.robot, model.robot.n_joints, len(model.base.names)
    layouts = {s.name: (s.state_fields(n, r), s.setting_fields(n, r)) for s in specs()}
    settings = controller.settings(robot.flexibility("motor_inertia"), robot.flexibility("motor_damping"),
                                   torque_limit=[j.torque_limit for j in robot.joints])
    return {"table": controller.to_table(), "automatic": list(controller.automatic),
            "settings": {k: [_json_float(x) for x in v] for k, v in settings.items()},
            "initial_state": {name: {k: [float(x) for x in state.initial_state()[k]] for k, _ in layouts[name][0]}
                              for name, state in _per_controller(controller, model).items()},
            "step": {"controllers": list(layouts), "default": controller.default,
                     "staged": [s.name for s in specs() if s.stages], "switching_rules": list(SWITCHING_RULES),
                     "prefixes": {s.name: s.prefix for s in specs() if s.prefix},
                     "state": {c: [[name, size] for name, size in state] for c, (state, _) in layouts.items()},
                     "settings": {c: [[name, size] for name, size in theta] for c, (_, theta) in layouts.items()}}}


def _per_controller(controller: ControllerConfig, model: RegressorModel) -> dict[str, ControllerConfig]:
    """Each controller's settings with the description's values as the true plant."""
    p, k = model.base.values, model.robot.flexibility("stiffness")
    return {s.name: controller.for_controller(s.name, p, k) for s in specs()}


def model_description(model: RegressorModel, sources: list[FunctionSource], controller: ControllerConfig) -> dict:
    """Content of model.json: dimensions, parameters, grouping, controller settings, every Function's signature."""
    robot = model.robot
    return {
        "name": robot.name,
        "n_joints": robot.n_joints,
        "joint_names": [j.name for j in robot.joints],
        "joint_identifiers": [j.identifier for j in robot.joints],
        "joint_types": [j.kind for j in robot.joints],
        "state": "x = [q, dq, qm, dqm] (4 n)",
        "gravity": [float(g) for g in robot.gravity],
        "base_parameters": [
            {"name": name, "value": float(value),
             "grouping": [{"raw": raw, "coefficient": coef} for raw, coef in terms]}
            for name, value, terms in zip(model.base.names, model.base.values, model.base.terms(model.raw_names))],
        "raw_parameters": [{"name": n, "value": float(v)} for n, v in zip(model.raw_names, model.raw_values)],
        "flexibility": {key: [float(v) for v in robot.flexibility(key)] for key in FLEX_FIELDS},
        "torque_limit": [j.torque_limit for j in robot.joints],
        "position_limits": [list(j.limits) if j.limits is not None else None for j in robot.joints],
        "home": [float(v) for v in robot.home],
        "coulomb_friction": [j.coulomb_friction for j in robot.joints] if robot.has_coulomb else None,
        "friction_velocity_scale": [j.friction_velocity_scale for j in robot.joints],
        "tip_pose": [[float(v) for v in row] for row in robot.tip_pose],
        "conditions": robot.conditions,
        "controller": controller_description(model, controller),
        "notes": list(robot.notes) + [f"warning: {w}" for w in robot.warnings],
        "functions": {
            s.name: {"inputs": [{"name": n, "shape": [size, 1]} for n, size in zip(s.input_names, s.input_sizes)],
                     "outputs": [{"name": n, "shape": list(shape)}
                                 for n, shape in zip(s.output_names, s.output_shapes)],
                     "n_instructions": s.n_instructions}
            for s in sources},
    }


def render_package(model: RegressorModel, functions: dict[str, ca.Function], controller: ControllerConfig,
                   extra: Callable[[], dict[str, str]] | None = None) -> dict[str, str]:
    """All files of generated/<name>/ as {relative path: text}, with the files `extra()` returns (the C
    export, which `pipeline.generate` runs in a forked process meanwhile: it is asked for last).  Without
    `extra` the Python sources are printed on two processes instead (`SxSourcePrinter.package`)."""
    robot = model.robot
    package = SxSourcePrinter().package(functions, two_processes=extra is None)
    sources = package.functions
    env = _environment()
    context = {
        "robot": robot, "version": __version__, "sources": sources,
        "built": [s for s in package.steps if isinstance(s, FunctionSource)],
        "derived": [s for s in package.steps if isinstance(s, DerivedSource)],
        "public": package.public, "operations": OPERATIONS,
        "base_names": model.base.names, "base_values": _array(model.base.values),
        "flex": {key: _array(robot.flexibility(key)) for key in FLEX_FIELDS},
        "n_base": len(model.base.names),
        "joint_names": _tuple([j.name for j in robot.joints]),
        "joint_identifiers": _tuple([j.identifier for j in robot.joints]),
        "joint_types": _tuple([j.kind for j in robot.joints]),
        "torque_limit": _tuple([j.torque_limit for j in robot.joints]),
        "position_limits": _tuple([tuple(j.limits) if j.limits is not None else None for j in robot.joints]),
        "home": _array(robot.home),
        "setting_rules": {"fixed": _tuple(list(settings_rules.FIXED_SETTINGS)),
                          "table_names": repr(settings_rules.TABLE_NAMES),
                          "nonnegative": _tuple([*settings_rules.NONNEGATIVE_SETTINGS, *zero_allowed()]),
                          "any_sign": _tuple(list(settings_rules.ANY_SIGN_SETTINGS)),
                          "unbounded": _tuple(list(settings_rules.UNBOUNDED_SETTINGS))},
        "default_controller": controller.default,
        "package_toolchain": PACKAGE_TOOLCHAIN, "c_optimisation": OPTIMISATION,
        "k_floor_fraction": repr(K_FLOOR_FRACTION),
        "shared_rules": "\n\n".join(inspect.getsource(f) for f in (freeze_known, p_estimate_fields,
                                                                     k_estimate_fields, known_exact)),
        "estimates_rules": "\n\n".join(inspect.getsource(f) for f in (
            FlexjointError, estimates.load_estimates, estimates.read_estimates, estimates.estimates_table,
            estimates.estimates_for, estimates.finite_number)),
        "other_controllers": [s.name for s in specs() if s.name != controller.default],
        "ruled": [(s.name, next(iter(s.rules))) for s in specs() if s.rules],
    }
    files = {}
    for template in ("__init__.py", "functions.py", "controller.py", "compiled.py", "README.md"):
        files[template] = env.get_template(template + ".j2").render(template=template + ".j2", **context)
    files["model.json"] = json.dumps(model_description(model, sources, controller), indent=2) + "\n"
    files[f"{robot.name}.xml"] = mjcf_text(robot, controller.Ts)
    files.update(extra() if extra is not None else {})
    files["MANIFEST.json"] = manifest(robot, files)
    return files


def manifest(robot: Robot, files: dict[str, str]) -> str:
    data = {"generator": "flexjoint_gen", "generator_version": __version__,
            "description": robot.source, "description_sha256": robot.source_sha256,
            "files": {path: hashlib.sha256(text.encode()).hexdigest() for path, text in sorted(files.items())}}
    return json.dumps(data, indent=2) + "\n"
