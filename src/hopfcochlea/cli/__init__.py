"""The command line, ``hopfcochlea``: one module per command family on one typer app (``app``), the options the
commands share (``options``). ``main`` is the entry point (``pyproject.toml``)."""

from __future__ import annotations

from .main import main

__all__ = ["main"]
