"""Leaf module: the one error family of flexjoint_gen.

Every error a user can fix is a `FlexjointError` holding one `file: field: rule`
line per problem; the CLI prints the lines and exits 2, never a traceback.  The
subclasses say which input was wrong, so a caller can tell them apart.
"""

from __future__ import annotations


class FlexjointError(ValueError):
    """A problem the user can fix; `problems` holds one `file: field: rule` line each."""

    def __init__(self, problems: list[str] | str):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


class DescriptionError(FlexjointError):
    """A robot description (TOML, DH table, URDF) that breaks a rule."""


class ConfigError(FlexjointError):
    """A controller setting or a simulation argument (gains, eps, Ts, x0, ...)."""


class SpecError(FlexjointError):
    """A sweep spec (axes and settings)."""


class OutputError(FlexjointError):
    """An output path that cannot or may not be written (a file, a foreign directory, no permission)."""
