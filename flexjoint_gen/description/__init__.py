"""Stage 1 (description): a robot description file -> a validated `Robot`.

    load_robot(path)   TOML with a DH/MDH `[[links]]` table (tables.py), or a TOML that
                       names a URDF or MJCF chain (urdf.py or mjcf.py reads the tree,
                       chain.py cuts the chain)

Nothing from a description is evaluated as code; every number is checked
(finite, physical) and every problem is reported as `file: field: rule`
(problems.py).  A Robot keeps its `[controller]` table as written: its schema is
controllers/'s (schema.py), which the generator and the runtime both read.
"""

from __future__ import annotations

import hashlib
import tomllib
from pathlib import Path

from ..errors import ConfigError, DescriptionError
from ..estimates import read_estimates
from .chain import load_urdf_description
from .model import FLEX_FIELDS, JOINT_FIELDS, LINK_FIELDS, Body, Joint, Robot
from .tables import load_table_description
from .urdf import read_urdf

__all__ = ["load_robot", "Robot", "Joint", "Body", "FLEX_FIELDS", "JOINT_FIELDS", "LINK_FIELDS",
           "description_digest"]


def load_robot(path: str | Path, strict: bool = False) -> Robot:
    """Read and validate a robot description (DH/MDH table or URDF reference).

    `strict` (or `strict = true` in the file) makes every warning of the inertia
    policy (physics.py) an error; otherwise they are in `Robot.warnings`.
    """
    path = Path(path)
    label = path.name
    data, raw_bytes = _read_toml(path, label)
    digest = hashlib.sha256(raw_bytes).hexdigest()
    data = _identified_estimates(data, path, label)
    if "urdf" in data or "mjcf" in data:
        return load_urdf_description(data, path, label, digest, strict)
    return load_table_description(data, label, digest, strict)


def description_digest(path: str | Path) -> str:
    """SHA-256 of everything a description is read from: its TOML and the URDF or MJCF file it names (if
    readable; an MJCF's <include>d files and meshes are not hashed)."""
    path = Path(path)
    h = hashlib.sha256()
    try:
        raw = path.read_bytes()
    except OSError:
        return ""
    h.update(raw)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
        robot_file = data.get("urdf", data.get("mjcf"))
        if isinstance(robot_file, str):
            h.update((path.parent / robot_file).read_bytes())
        estimates = _estimates_file(data)
        if estimates is not None:
            h.update((path.parent / estimates).read_bytes())
    except (OSError, ValueError):
        pass  # load_robot reports it
    return h.hexdigest()


def _urdf_hint(path: Path) -> str:
    """A command that writes a description of the URDF's chain to its first leaf (the others listed)."""
    try:
        tree = read_urdf(path)
    except DescriptionError:
        return f"run `flexjoint-gen inspect {path}` to see what is wrong with it"
    tips = [leaf for leaf in tree.leaves(tree.root_link) if leaf != tree.root_link]
    if not tips:
        return f"it has no link below its root {tree.root_link}: nothing moves"
    others = f" (other leaf links: {', '.join(tips[1:])})" if len(tips) > 1 else ""
    return f"run `flexjoint-gen inspect {path} --tip {tips[0]} --write {tree.name}.toml`{others}"


def _estimates_file(data: dict) -> str | None:
    """`[controller] initial_estimates = "identified.json"`: the file named, else None."""
    controller = data.get("controller")
    name = controller.get("initial_estimates") if isinstance(controller, dict) else None
    return name if isinstance(name, str) else None


def _identified_estimates(data: dict, path: Path, label: str) -> dict:
    """The named identified.json's estimates (P by name, K) in place of the file name; mapped onto the
    base parameters by controller_table once the symbolic stage has named them."""
    name = _estimates_file(data)
    if name is None:
        return data
    try:
        table = read_estimates(path.parent / name)
    except ConfigError as exc:
        raise DescriptionError([f"{label}: controller.initial_estimates: {p}" for p in exc.problems]) from None
    return {**data, "controller": {**data["controller"], "initial_estimates": table}}


def _read_toml(path: Path, label: str) -> tuple[dict, bytes]:
    if path.is_dir():  # often a generated package: the CLI takes its description, Python runs the package
        raise DescriptionError([f"{label}: is a directory, not a robot description TOML (a generated package is "
                                f"simulated from Python: flexjoint_gen.runtime.simulate(\"{path}\", ...))"])
    try:
        raw_bytes = path.read_bytes()
    except OSError as exc:
        raise DescriptionError([f"{label}: cannot read file ({exc.strerror})"]) from None
    try:
        return tomllib.loads(raw_bytes.decode("utf-8")), raw_bytes
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        if path.suffix.lower() in (".urdf", ".xml") or raw_bytes.lstrip()[:1] == b"<":
            raise DescriptionError([f"{label}: this looks like a URDF, not a robot description TOML: "
                                    f"{_urdf_hint(path)}"]) from None
        raise DescriptionError([f"{label}: not valid TOML ({exc})"]) from None
