"""Run a test as on a machine without an optional library."""

from __future__ import annotations

import builtins


def without_module(monkeypatch, missing: str) -> None:
    """Make `import missing` (and its submodules) raise ImportError for the rest of the test, as where it is
    not installed."""
    real_import = builtins.__import__

    def refuse(name, *args, **kwargs):
        if name == missing or name.startswith(f"{missing}."):
            raise ImportError(f"No module named {missing!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", refuse)
