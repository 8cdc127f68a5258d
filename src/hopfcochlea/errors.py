"""Exceptions raised by hopfcochlea. Each carries a one-line, user-facing message."""

from __future__ import annotations

from typing import Any


class HopfCochleaError(Exception):
    """Base class of every error the package raises on purpose."""


class SelfOscillationError(HopfCochleaError, ValueError):
    """mu > 0: the oscillators oscillate spontaneously, so no periodic steady state exists."""


class NotConvergedError(HopfCochleaError, RuntimeError):
    """A solver did not reach the requested tolerance.

    ``dataset`` holds everything that was computed (flags included), so nothing is lost.
    """

    def __init__(self, message: str, dataset: Any = None) -> None:
        super().__init__(message)
        self.dataset = dataset
