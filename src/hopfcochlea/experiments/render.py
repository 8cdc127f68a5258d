"""Rendering figures to PNG: each file is written to a temporary name and renamed into place, so an
interrupted run never leaves a half-written figure."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

DPI = 110


def render_png(plot: Callable, args: tuple, path: Path) -> Path:
    """``plot(*args)`` -> Figure, saved atomically to ``path``."""
    fig = plot(*args)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        fig.savefig(tmp, dpi=DPI, format="png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
