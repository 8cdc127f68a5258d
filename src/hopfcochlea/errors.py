"""Exceptions raised by hopfcochlea. Each carries a one-line, user-facing message.

``InputError`` (a ``ValueError``) is the package's own validation error: the command line maps it, and only
it, to exit code 2. Anything else that escapes is a bug (exit 1).
"""

from __future__ import annotations

from typing import Any


class HopfCochleaError(Exception):
    """Base class of every error the package raises on purpose."""


class InputError(HopfCochleaError, ValueError):
    """An argument, option or file the package cannot accept; the message names it."""


class SelfOscillationError(InputError):
    """mu > 0: the oscillators oscillate spontaneously, so no periodic steady state exists."""


class NotConvergedError(HopfCochleaError, RuntimeError):
    """A solver did not reach the requested tolerance.

    ``dataset`` holds everything that was computed (its ``status`` variable says why, point by point),
    so nothing is lost.
    """

    def __init__(self, message: str, dataset: Any = None) -> None:
        super().__init__(message)
        self.dataset = dataset


def reals(name: str, value: Any) -> Any:
    """``value`` as a float array (numpy); complex numbers, text or other objects are an :class:`InputError`
    naming ``name`` (``float()`` would raise a TypeError, or drop an imaginary part)."""
    import numpy as np

    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: need real numbers") from None
    if a.dtype.kind not in "biuf":
        raise InputError(f"{name}: need real numbers, got {a.dtype.name} values")
    return a.astype(float)


def real_scalar(name: str, value: Any) -> float:
    """``value`` as one real number (:func:`reals`, and an array is an :class:`InputError` naming ``name``)."""
    a = reals(name, value)
    if a.ndim != 0:
        raise InputError(f"{name}: need one number, got shape {a.shape}")
    return float(a)


def per_tone(name: str, value: Any, n: int) -> Any:
    """``value`` as ``n`` real numbers, one for all tones or one per tone (:func:`reals`); another count is an
    :class:`InputError` naming ``name``."""
    import numpy as np

    a = np.atleast_1d(reals(name, value))
    if a.ndim != 1 or a.size not in (1, n):
        raise InputError(f"{name}: need one value or one per tone ({n}), got shape {a.shape}")
    return np.broadcast_to(a, (n,)).copy()
