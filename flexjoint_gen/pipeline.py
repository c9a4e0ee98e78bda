"""The whole generator, stage by stage: description file -> files of the generated package.

    description/  load_robot             -> Robot
    symbolic/     kinematics, Newton-Euler, regressor, base parameters, SymPy -> SX
    laws/         build_functions        -> every CasADi Function of the package
    codegen/      render_package         -> {relative path: text}

`generate(path)` runs them in that order and reports each stage's wall time to
an optional callback (the CLI prints them).  `cached_package_dir(path)` keeps a
description's package in the user cache, generated once per content.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from . import __version__
from .codegen.writer import write_package
from .controllers import ArmData, ControllerConfig, controller_config, gravity_scale, registry_digest
from .description import Robot, description_digest, load_robot
from .laws import LawContext, build_functions
from .resources import templates_dir
from .toolchain import Report, cache_dir, forked, stage_timer

if TYPE_CHECKING:
    from .laws import LawContext
    from .symbolic.regressor import RegressorModel

GENERATOR_FOLDERS = ("controllers", "description", "symbolic", "laws", "codegen")  # their sources key the cache


@dataclass
class GeneratedPackage:
    """What `generate` returns: the robot, its regressor model, the files and the stage timings."""

    robot: Robot
    model: RegressorModel
    files: dict[str, str]
    controller: ControllerConfig  # the description's [controller] table, resolved (robot-scaled defaults)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.robot.name


def generate(path: str | Path, report: Report | None = None, c_export: bool = False,
             strict: bool = False) -> GeneratedPackage:
    """Run every stage on one description; `report(stage, seconds)` after each.

    `c_export` adds the package's `c/` directory (CasADi C of every Function and a build recipe);
    `strict` makes the description's warnings (`Robot.warnings`) errors.
    """
    # the stages (SymPy, the laws, the templates) load here, not at import: a cached package
    # (`cached_package_dir`, what simulate and sweep use) needs none of them
    from .codegen.c_export import c_export_files, c_functions
    from .codegen.package_files import controller_description, render_package
    from .symbolic.kinematics import Intermediates, JointSymbols, motion_recursion
    from .symbolic.newton_euler import joint_torque_columns
    from .symbolic.regressor import regressor_model

    timings: dict[str, float] = {}
    stage = stage_timer(timings, report)

    with stage("description"):
        robot = load_robot(path, strict)
    with stage("kinematics"):
        symbols = JointSymbols.make(robot.n_joints)
        names = Intermediates()
        motions = motion_recursion(robot, symbols, names)
    with stage("newton_euler"):
        torques = joint_torque_columns(motions, names)
    with stage("regressor"):
        model = regressor_model(robot, symbols, names, torques)
    with stage("laws"):
        context = law_context(model)
        functions = build_functions(context)
        controller = resolve_controller_table(robot, model, functions)
    with stage("codegen"):
        # C: the sub-Functions that are differentiated expanded (faster), the others called (compiled once);
        # exported in a forked process while this one prints the Python package (toolchain.forked)
        truth = {"P": model.base.values, "K": robot.flexibility("stiffness")}
        if c_export:
            with forked(lambda: c_export_files(c_functions(context, functions), robot.name,
                                               controller_description(model, controller), truth),
                        "the C export") as c_files:
                files = render_package(model, functions, controller, c_files)
        else:
            files = render_package(model, functions, controller)
    return GeneratedPackage(robot, model, files, controller, timings)


def law_context(model: RegressorModel) -> LawContext:
    """What the laws need from the symbolic stage: the SX regressor, the forward dynamics, D, C, G and the bias,
    and the dimensions."""
    from .laws import LawContext
    from .symbolic.articulated import forward_dynamics_function
    from .symbolic.recursive import rigid_body_functions
    from .symbolic.to_casadi import regressor_function

    robot = model.robot
    forward_dynamics = forward_dynamics_function(robot, model.raw_names, model.base)
    rigid_body = rigid_body_functions(robot, model.raw_names, model.base)
    return LawContext(robot.name, regressor_function(model), forward_dynamics, rigid_body, robot.n_joints,
                      len(model.base.names))


def resolve_controller_table(robot: Robot, model: RegressorModel,
                             functions: dict[str, ca.Function]) -> ControllerConfig:
    """The description's [controller] table resolved against the derived arm (a bad table: exit 2 now)."""
    inertia = np.array(functions[f"{robot.name}_inertia"](q=np.zeros(robot.n_joints), P=model.base.values)["D"])
    gravity = gravity_scale(lambda q: functions[f"{robot.name}_gravity"](q=q, P=model.base.values)["G"], robot.n_joints)
    arm = ArmData(name=robot.name, n=robot.n_joints, base_names=model.base.names, base_values=model.base.values,
                  stiffness=robot.flexibility("stiffness"), motor_inertia=robot.flexibility("motor_inertia"),
                  inertia_at_zero=inertia, gravity_scale=gravity)
    return controller_config(arm, robot.controller, source=f"{robot.source}: controller")


def cached_package_dir(path: str | Path, report: Report | None = None) -> Path:
    """A description's package in the user cache, generated only when the description or the generator changed.

    Keyed by the description's content (its TOML and the URDF it names), the generator
    version, the generator's own sources and the registered controllers (one registered from outside
    flexjoint_gen included), so `simulate` of a description derives once per change.
    """
    key = f"{description_digest(path)}|{__version__}|{_generator_digest()}|{registry_digest()}"
    digest = hashlib.sha256(key.encode()).hexdigest()
    folder = cache_dir() / "packages" / digest[:16]
    # not a dot-named staging directory: another process's package, still being written
    found = [p.parent for p in folder.glob("*/MANIFEST.json") if not p.parent.name.startswith(".")]
    if found:
        return found[0]
    package = generate(path, report)
    # a process that derived the same package meanwhile (parallel runs on a fresh cache) wrote it first: keep that
    return write_package(package.files, folder / package.name, package.robot.source, force=True, keep_existing=True)


_GENERATOR_DIGEST: list[str] = []


def _generator_digest() -> str:
    if not _GENERATOR_DIGEST:
        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        files = [p for folder in GENERATOR_FOLDERS for p in sorted((root / folder).rglob("*.py"))]
        for p in [*files, *sorted(templates_dir().glob("*.j2"))]:
            h.update(p.read_bytes())
        _GENERATOR_DIGEST.append(h.hexdigest())
    return _GENERATOR_DIGEST[0]
