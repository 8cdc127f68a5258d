"""The feed-forward Hopf cochlea (paper, Eq. 1).

    dz_j/dt = w_j [ (mu_j + i) z_j - |z_j|^2 z_j + F_j ],   F_1 = F_ext(t),  F_j = kappa z_{j-1}

``w_j`` is the characteristic frequency (CF) of oscillator j in rad/s, ``mu_j`` its bifurcation
parameter (``mu < 0``: quiescent, below the Hopf bifurcation) and ``kappa`` the feed-forward gain
(1 in the paper: the signal is relayed without loss).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._version import __version__
from .errors import InputError
from .units import HZ, RAD_S


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Cochlea:
    """A chain of N Stuart-Landau oscillators with feed-forward coupling (paper, Eq. 1, Fig. 1A).

    Parameters
    ----------
    cf_rad_s : CF ``w_j`` of each oscillator, rad/s, base (j = 1) first. Any positive array. The chain runs
        from base to apex, so CFs normally fall along it; rising CFs (an apex-first array) are accepted with a
        warning, since every section then filters the tone above its CF and the response stays linear and weak.
    mu : bifurcation parameter, scalar or one value per oscillator.
    coupling : feed-forward gain ``kappa`` in ``F_j = kappa z_{j-1}`` (paper: 1).
    """

    cf_rad_s: np.ndarray
    mu: np.ndarray = field(default=-0.05)  # type: ignore[assignment]
    coupling: float = 1.0

    def __post_init__(self) -> None:
        cf = np.atleast_1d(np.asarray(self.cf_rad_s, dtype=float))
        if cf.ndim != 1 or cf.size < 1:
            raise InputError("cf_rad_s: need a 1-D array of at least one CF (N >= 1)")
        if not np.all(np.isfinite(cf)) or np.any(cf <= 0):
            raise InputError("cf_rad_s: every CF must be finite and positive")
        mu = np.asarray(self.mu, dtype=float)
        if mu.ndim == 0:
            mu = np.full(cf.size, float(mu))
        if mu.shape != cf.shape:
            raise InputError(f"mu: need a scalar or {cf.size} values, got shape {mu.shape}")
        if not np.all(np.isfinite(mu)):
            raise InputError("mu: every value must be finite")
        kappa = float(self.coupling)
        if not np.isfinite(kappa):
            raise InputError("coupling: must be finite")
        if cf.size > 1 and np.all(np.diff(cf) > 0):
            warnings.warn(
                "Cochlea: the CFs rise along the chain, but oscillator 1 is the base (it receives the sound) and "
                "the signal travels toward the apex, where CFs are lower; pass them high to low "
                "(e.g. cf[::-1]) unless an apex-first chain is intended", UserWarning, stacklevel=3)
        object.__setattr__(self, "cf_rad_s", _readonly(cf))
        object.__setattr__(self, "mu", _readonly(mu))
        object.__setattr__(self, "coupling", kappa)

    @classmethod
    def geometric(
        cls, n: int, cf1_rad_s: float, gamma: float, mu: ArrayLike = -0.05, coupling: float = 1.0
    ) -> Cochlea:
        """Exponential CF map ``w_j = w_1 gamma^-(j-1)`` (paper, Sec. II)."""
        if int(n) != n or n < 1:
            raise InputError(f"n: need an integer >= 1, got {n!r}")
        if not np.isfinite(gamma) or gamma <= 0:
            raise InputError(f"gamma: need a finite positive ratio, got {gamma!r}")
        if not np.isfinite(cf1_rad_s) or cf1_rad_s <= 0:
            raise InputError(f"cf1_rad_s: need a finite positive CF, got {cf1_rad_s!r}")
        cf = float(cf1_rad_s) * float(gamma) ** -np.arange(int(n), dtype=float)
        return cls(cf_rad_s=cf, mu=mu, coupling=coupling)

    @classmethod
    def from_hz(cls, cf_hz: ArrayLike, mu: ArrayLike = -0.05, coupling: float = 1.0) -> Cochlea:
        """Chain from CFs given in Hz (stored in rad/s), base (highest CF) first."""
        return cls(cf_rad_s=2.0 * np.pi * np.asarray(cf_hz, dtype=float), mu=mu, coupling=coupling)

    @classmethod
    def paper(cls) -> Cochlea:
        """The paper's chain: N = 10, mu = -0.05, w_1 = 1e5 rad/s, gamma = 2, kappa = 1."""
        return cls.geometric(10, 1e5, 2.0, -0.05, 1.0)

    @property
    def n(self) -> int:
        """Number of oscillators N."""
        return int(self.cf_rad_s.size)

    @property
    def cf_hz(self) -> np.ndarray:
        """CFs in Hz, ``w_j / (2 pi)``."""
        return self.cf_rad_s / (2.0 * np.pi)

    @property
    def oscillator(self) -> np.ndarray:
        """1-based oscillator numbers 1..N (the paper's j)."""
        return np.arange(1, self.n + 1)

    @property
    def self_oscillating(self) -> bool:
        """True if any mu_j > 0 (spontaneous oscillation, no two-tone steady state)."""
        return bool(np.any(self.mu > 0))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Cochlea):
            return NotImplemented
        return (
            np.array_equal(self.cf_rad_s, other.cf_rad_s)
            and np.array_equal(self.mu, other.mu)
            and self.coupling == other.coupling
        )

    def __hash__(self) -> int:
        return hash((self.cf_rad_s.tobytes(), self.mu.tobytes(), self.coupling))

    def attrs(self) -> dict:
        """Model parameters as netCDF-safe attributes (per-oscillator values are in :meth:`coords`)."""
        return {
            "model": "feed-forward Stuart-Landau chain, Ouchi & Nakao Eq. 1",
            "hopfcochlea_version": __version__,
            "n_oscillators": self.n,
            "mu": float(self.mu[0]) if np.ptp(self.mu) == 0 else "varies along the chain (see the mu coordinate)",
            "coupling": self.coupling,
        }

    def coords(self) -> dict:
        """The per-oscillator coordinates of every result: ``oscillator``, ``cf_rad_s``, ``cf_hz``, ``mu``."""
        return {
            "oscillator": ("oscillator", self.oscillator, {"long_name": "oscillator j (1 = base)", "units": "1"}),
            "cf_rad_s": ("oscillator", self.cf_rad_s, {"long_name": "characteristic frequency w_j", "units": RAD_S}),
            "cf_hz": ("oscillator", self.cf_hz, {"long_name": "characteristic frequency w_j / 2 pi", "units": HZ}),
            "mu": ("oscillator", self.mu, {"long_name": "bifurcation parameter mu_j (Eq. 1)", "units": "1"}),
        }
