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
from .errors import InputError, real_scalar, reals
from .linear import GAIN_WARN_DB, peak_gain
from .units import HZ, RAD_S

#: Greenwood's map constants (A in Hz, a per unit relative length, k) by species: human, cat (after Liberman
#: 1982), guinea pig and chinchilla (after Eldredge, Miller & Bohne 1981) from Greenwood (1990), J. Acoust. Soc.
#: Am. 87, 2592; the Mongolian gerbil from Mueller (1996), Hear. Res. 94, 148. Other species: pass ``constants``
#: from the source you cite.
GREENWOOD = {"human": (165.4, 2.1, 0.88), "cat": (456.0, 2.1, 0.8), "guinea_pig": (350.0, 2.1, 0.85),
             "chinchilla": (163.5, 2.1, 0.85), "gerbil": (398.0, 2.2, 0.631)}


def interleaved(n: int, chains: int) -> np.ndarray:
    """``feeds`` of ``chains`` interleaved chains of the paper's kind: oscillator j driven by j - chains."""
    return np.maximum(np.arange(n) - chains, -1)


def downstream(feeds: np.ndarray, q: int) -> np.ndarray:
    """0-based indices of the oscillators that oscillator ``q`` (0-based) drives, directly or through others,
    ``q`` first (``feeds[j] < j``: one pass in order)."""
    mask = np.zeros(len(feeds), bool)
    mask[q] = True
    for j in range(q + 1, len(feeds)):
        mask[j] = feeds[j] >= 0 and mask[feeds[j]]
    return np.flatnonzero(mask)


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
    coupling : feed-forward gain ``kappa`` in ``F_j = kappa z_{feeds[j]}`` (paper: 1).
    feeds : 0-based index of the oscillator that drives each one, -1 for the external input; each must drive from
        the base side (``feeds[j] < j``). Default: the paper's chain, ``feeds[j] = j - 1``. ``chains=k`` in
        :meth:`greenwood` interleaves k such chains (``feeds[j] = j - k``).

    A chain whose small-signal gain exceeds 100 dB anywhere (dense chains with unit coupling: every basal section
    amplifies a tone below its CF) warns once, saying where: such a chain sits at |z| ~ 1 for any audible input.
    """

    cf_rad_s: np.ndarray
    mu: np.ndarray = field(default=-0.05)  # type: ignore[assignment]
    coupling: float = 1.0
    feeds: np.ndarray | None = None

    def __post_init__(self) -> None:
        cf = np.atleast_1d(reals("cf_rad_s", self.cf_rad_s))
        if cf.ndim != 1 or cf.size < 1:
            raise InputError("cf_rad_s: need a 1-D array of at least one CF (N >= 1)")
        if not np.all(np.isfinite(cf)) or np.any(cf <= 0):
            raise InputError("cf_rad_s: every CF must be finite and positive")
        mu = reals("mu", self.mu)
        if mu.ndim == 0:
            mu = np.full(cf.size, float(mu))
        if mu.shape != cf.shape:
            raise InputError(f"mu: need a scalar or {cf.size} values, got shape {mu.shape}")
        if not np.all(np.isfinite(mu)):
            raise InputError("mu: every value must be finite")
        kappa = real_scalar("coupling", self.coupling)  # the feed-forward gain kappa
        if not np.isfinite(kappa):
            raise InputError("coupling: must be finite")
        if cf.size > 1 and np.all(np.diff(cf) > 0):
            warnings.warn(
                "Cochlea: the CFs rise along the chain, but oscillator 1 is the base (it receives the sound) and "
                "the signal travels toward the apex, where CFs are lower; pass them high to low "
                "(e.g. cf[::-1]) unless an apex-first chain is intended", UserWarning, stacklevel=3)
        feeds = np.arange(-1, cf.size - 1) if self.feeds is None else np.asarray(self.feeds)
        if feeds.shape != cf.shape or not np.issubdtype(feeds.dtype, np.integer):
            raise InputError(f"feeds: need {cf.size} integer indices (-1 = the external input)")
        if np.any(feeds < -1) or np.any(feeds >= np.arange(cf.size)):
            raise InputError("feeds: oscillator j must be driven by the input (-1) or by an oscillator before it "
                             "(0 <= feeds[j] < j): the coupling is feed-forward")
        object.__setattr__(self, "cf_rad_s", _readonly(cf))
        object.__setattr__(self, "mu", _readonly(mu))
        object.__setattr__(self, "coupling", kappa)
        fe = feeds.astype(np.int64)
        fe.setflags(write=False)
        object.__setattr__(self, "feeds", fe)
        if kappa == 0.0 and np.any(fe >= 0):
            warnings.warn("Cochlea: coupling 0: only the oscillators driven by the input itself respond; the others "
                          "receive nothing", UserWarning, stacklevel=3)
        if np.any(mu == 0) and np.all(mu <= 0):
            at = ", ".join(str(k + 1) for k in np.flatnonzero(mu == 0)[:8]) + (", ..." if np.sum(mu == 0) > 8 else "")
            warnings.warn(
                f"Cochlea: mu = 0 at oscillator(s) {at}: the small-signal gain at their CF is infinite (at the "
                "bifurcation a weak tone at CF gives |u| = |F|^(1/3)), so the chain saturates for any audible input "
                "there", UserWarning, stacklevel=3)
        elif np.all(mu < 0):  # the linear gain is finite only below the bifurcation
            gain, j, w = peak_gain(self.cf_rad_s, self.mu, kappa, fe)
            if gain > GAIN_WARN_DB:
                warnings.warn(
                    f"Cochlea: small-signal gain {gain:.0f} dB at oscillator {j} ({w / (2 * np.pi):.4g} Hz): above "
                    f"{GAIN_WARN_DB:g} dB the chain sits at |z| ~ 1 for any audible input (no compression range); "
                    "use fewer sections per chain (interleaved chains, Cochlea.greenwood(chains=k)), a coupling "
                    "below 1, or a more negative mu", UserWarning, stacklevel=3)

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
    def greenwood(cls, n: int, low_hz: float = 20.0, high_hz: float = 20000.0, species: str = "human",
                  mu: ArrayLike = -0.05, coupling: float = 1.0, chains: int = 1,
                  constants: tuple[float, float, float] | None = None) -> Cochlea:
        """CFs on Greenwood's frequency-position map ``f = A (10^(a x) - k)`` (x the relative distance from the
        apex), ``n`` places equally spaced in x from ``high_hz`` (base, oscillator 1) to ``low_hz``.

        ``species``: ``"human"`` (A = 165.4 Hz, a = 2.1, k = 0.88), ``"cat"`` (456 Hz, 2.1, 0.8),
        ``"guinea_pig"`` (350 Hz, 2.1, 0.85) and ``"chinchilla"`` (163.5 Hz, 2.1, 0.85), from Greenwood (1990),
        J. Acoust. Soc. Am. 87, 2592; ``"gerbil"`` (398 Hz, 2.2, 0.631), from Mueller (1996), Hear. Res. 94, 148.
        Other species: pass ``constants=(A, a, k)`` from the source you cite. ``chains=k`` interleaves k chains of
        the paper's kind (oscillator j driven by j - k), which keeps each chain's small-signal gain near the
        paper's instead of letting it grow with the density of the map.
        """
        if int(n) != n or n < 1:
            raise InputError(f"n: need an integer >= 1, got {n!r}")
        if int(chains) != chains or not 1 <= chains <= n:
            raise InputError(f"chains: need an integer in 1..n ({n}), got {chains!r}")
        if not (np.isfinite(low_hz) and np.isfinite(high_hz) and 0 < low_hz < high_hz):
            raise InputError(f"low_hz, high_hz: need 0 < low_hz < high_hz, got {low_hz!r}, {high_hz!r}")
        if constants is None:
            if species not in GREENWOOD:
                raise InputError(f"species: constants are included for {', '.join(GREENWOOD)} only; pass "
                                 "constants=(A, a, k) for another species")
            constants = GREENWOOD[species]
        A, a, k = (float(v) for v in constants)
        if not (A > 0 and a > 0 and low_hz / A + k > 0):
            raise InputError("constants: need A > 0, a > 0 and low_hz / A + k > 0")
        x = np.linspace(np.log10(high_hz / A + k) / a, np.log10(low_hz / A + k) / a, int(n))
        cf_hz = A * (10.0 ** (a * x) - k)
        return cls(cf_rad_s=2.0 * np.pi * cf_hz, mu=mu, coupling=coupling, feeds=interleaved(int(n), int(chains)))

    @classmethod
    def from_hz(cls, cf_hz: ArrayLike, mu: ArrayLike = -0.05, coupling: float = 1.0) -> Cochlea:
        """Chain from CFs given in Hz (stored in rad/s), base (highest CF) first."""
        return cls(cf_rad_s=2.0 * np.pi * reals("cf_hz", cf_hz), mu=mu, coupling=coupling)

    @classmethod
    def paper(cls) -> Cochlea:
        """The paper's chain: N = 10, mu = -0.05, w_1 = 1e5 rad/s, gamma = 2, kappa = 1."""
        return cls.geometric(10, 1e5, 2.0, -0.05, 1.0)

    def small_signal_gain(self, freq_hz: ArrayLike):
        """See :func:`hopfcochlea.linear.small_signal_gain`."""
        from .linear import small_signal_gain

        return small_signal_gain(self, freq_hz)

    def path(self, oscillator: int) -> np.ndarray:
        """0-based indices of the oscillators from the input to ``oscillator`` (1-based), in order: in a
        feed-forward graph nothing else reaches it."""
        keep = []
        j = int(oscillator) - 1
        while j >= 0:
            keep.append(j)
            j = int(self.feeds[j])
        return np.array(keep[::-1], dtype=np.int64)

    def ancestors(self, oscillator: int) -> tuple[Cochlea, int]:
        """The sub-cochlea of ``oscillator`` (1-based) and the oscillators feeding it (one chain, in order) and its
        index there. Solvers use it; results describe ``self``, never the sub-cochlea."""
        keep = self.path(oscillator)
        with warnings.catch_warnings():  # what it would warn of, the user's cochlea has warned of already
            warnings.simplefilter("ignore", UserWarning)
            sub = Cochlea(cf_rad_s=self.cf_rad_s[keep], mu=self.mu[keep], coupling=self.coupling,
                          feeds=np.arange(-1, keep.size - 1))
        return sub, int(keep.size)

    def require_input(self, oscillator: int, name: str = "oscillator") -> None:
        """Raise :class:`InputError` if no input reaches ``oscillator`` (coupling 0 and a feeding oscillator)."""
        if self.coupling == 0.0 and self.feeds[int(oscillator) - 1] >= 0:
            raise InputError(f"{name}: oscillator {int(oscillator)} receives no input (coupling 0: only the "
                             "oscillators driven by the input itself respond)")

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
            and np.array_equal(self.feeds, other.feeds)
        )

    def __hash__(self) -> int:
        return hash((self.cf_rad_s.tobytes(), self.mu.tobytes(), self.coupling, self.feeds.tobytes()))

    def attrs(self, coords: bool = True) -> dict:
        """Model parameters as netCDF-safe attributes. Per-oscillator values are in :meth:`coords`; a result
        without them (``coords=False``: a summary of one place) carries ``mu`` (where it varies),
        ``oscillator_cf_hz`` (every CF) and ``feeds`` (1-based, 0 = the input) as attribute arrays instead."""
        uniform = np.ptp(self.mu) == 0
        chain = np.array_equal(self.feeds, np.arange(-1, self.n - 1))
        out = {
            "model": "feed-forward Stuart-Landau chain, Ouchi & Nakao Eq. 1",
            "hopfcochlea_version": __version__,
            "n_oscillators": self.n,
            "mu": float(self.mu[0]) if uniform else ("varies along the chain (see the mu coordinate)" if coords
                                                     else self.mu.copy()),
            "coupling": self.coupling,
            "topology": "one chain (feeds[j] = j - 1)" if chain else (
                "feed-forward graph (see the feeds coordinate)" if coords else "feed-forward graph (see feeds)"),
        }
        if not coords:
            out["oscillator_cf_hz"] = self.cf_hz.copy()
            out["feeds"] = (self.feeds + 1).astype(np.int64)
            out["feeds_meaning"] = "the oscillator driving each one, 1-based; 0: the external input"
        return out

    def coords(self) -> dict:
        """The per-oscillator coordinates of every result: ``oscillator``, ``cf_rad_s``, ``cf_hz``, ``mu``,
        ``feeds``."""
        return {
            "oscillator": ("oscillator", self.oscillator, {"long_name": "oscillator j (1 = base)", "units": "1"}),
            "cf_rad_s": ("oscillator", self.cf_rad_s, {"long_name": "characteristic frequency w_j", "units": RAD_S}),
            "cf_hz": ("oscillator", self.cf_hz, {"long_name": "characteristic frequency w_j / 2 pi", "units": HZ}),
            "mu": ("oscillator", self.mu, {"long_name": "bifurcation parameter mu_j (Eq. 1)", "units": "1"}),
            "feeds": ("oscillator", self.feeds + 1, {"long_name": "oscillator driving j (1-based; 0 = the input)",
                                                      "units": "1"}),
        }
