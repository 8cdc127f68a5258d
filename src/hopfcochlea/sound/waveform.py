"""Sampled sounds: calibrated real waveforms, audio files and the stimuli physiologists use.

Calibration (the paper's convention, Sec. II, carried over to real sounds): a sine whose RMS level is L dB SPL is
the paper's tone of L dB SPL, whose forcing is ``1e-4 * 10**(L/20) * e^{i w t}``; its real samples therefore have
peak amplitude ``a = 1e-4 * 10**(L/20)`` and RMS ``a / sqrt(2)``. Uncalibrated samples are in the model's
amplitude units: a sine of peak amplitude ``a`` enters as the forcing ``a e^{i w t}`` (docs/numerics.md Sec. 1.2).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, per_tone, reals
from ..units import amplitude_to_db_spl, db_spl_to_amplitude

#: The level of a digital full-scale sine when a file is read without a calibration, dB SPL (everywhere: the
#: command line, ``listen_file``, ``Waveform.read``).
DEFAULT_FULL_SCALE_DB = 100.0


def _level(name: str, level_db: float) -> float:
    if not np.isfinite(level_db):
        raise InputError(f"{name}: must be finite, got {level_db!r}")
    return float(db_spl_to_amplitude(level_db))


def level_scale(rms: float, db_spl: float, name: str = "at_level") -> float:
    """The factor that takes samples of RMS ``rms`` to the RMS level ``db_spl`` (``Waveform.at_level``);
    ``name``: what the errors name."""
    target = _level("db_spl" if name == "at_level" else name, db_spl) / np.sqrt(2.0)
    if rms == 0.0:
        raise InputError(f"{name}: the sound is all zeros, so it cannot be calibrated to a level")
    return target / rms


def _grid(duration_s: float, sample_rate_hz: float) -> np.ndarray:
    if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise InputError(f"sample_rate_hz: must be finite and positive, got {sample_rate_hz!r}")
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"duration_s: must be finite and positive, got {duration_s!r}")
    n = int(round(duration_s * sample_rate_hz))
    if n < 1:
        raise InputError(f"duration_s: {duration_s:g} s is shorter than one sample at {sample_rate_hz:g} Hz")
    return np.arange(n) / sample_rate_hz


def _ramp(x: np.ndarray, ramp_s: float, sample_rate_hz: float) -> np.ndarray:
    """Raised-cosine onset and offset ramps of ``ramp_s`` seconds each."""
    if not (np.isfinite(ramp_s) and ramp_s >= 0):
        raise InputError(f"ramp_s: must be finite and >= 0, got {ramp_s!r}")
    m = int(round(ramp_s * sample_rate_hz))
    if 2 * m > x.size:  # (the two ramps would overlap: the sound would never reach its level)
        raise InputError(f"ramp_s: two ramps of {ramp_s:g} s are longer than the sound ({x.size / sample_rate_hz:g} "
                         f"s); give ramp_s <= {x.size / sample_rate_hz / 2:g} s, or 0")
    if m > 0:
        r = 0.5 - 0.5 * np.cos(np.pi * (np.arange(m) + 0.5) / m)
        x = x.copy()
        x[:m] *= r
        x[-m:] *= r[::-1]
    return x


@dataclass(frozen=True, eq=False)
class Waveform:
    """A real sound ``p(t)`` sampled at ``sample_rate_hz``, in the model's amplitude units (see the module).

    ``full_scale_db``: for a sound read from a file, the level (dB SPL) its digital full-scale sine has in these
    samples (``read``'s calibration; None for sounds made here, whose samples are model units from the start).
    """

    samples: np.ndarray
    sample_rate_hz: float
    full_scale_db: float | None = None

    def __post_init__(self) -> None:
        if np.iscomplexobj(self.samples):  # (numpy would drop the imaginary part with only a warning)
            raise InputError("samples: need real numbers, got complex ones (a sound is real: take .real, or "
                             "abs() for an envelope)")
        try:
            x = np.array(self.samples, dtype=float)
        except (TypeError, ValueError):
            raise InputError("samples: need real numbers") from None
        if x.ndim != 1:
            raise InputError(f"samples: need a 1-D array (one channel), got shape {x.shape}")
        if x.size == 0:
            raise InputError("samples: the waveform is empty (zero length)")
        bad = ~np.isfinite(x)
        if bad.any():
            raise InputError(f"samples: {int(bad.sum())} non-finite value(s) (NaN or inf), first at sample "
                             f"{int(np.argmax(bad))}")
        fs = float(self.sample_rate_hz)
        if not (np.isfinite(fs) and fs > 0):
            raise InputError(f"sample_rate_hz: must be finite and positive, got {self.sample_rate_hz!r}")
        if self.full_scale_db is not None:
            _level("full_scale_db", self.full_scale_db)
            object.__setattr__(self, "full_scale_db", float(self.full_scale_db))
        x.setflags(write=False)
        object.__setattr__(self, "samples", x)
        object.__setattr__(self, "sample_rate_hz", fs)

    def _scaled(self, factor: float) -> Waveform:
        """The samples times ``factor``, the file's full scale moved with them."""
        fs_db = None if self.full_scale_db is None else self.full_scale_db + 20.0 * float(np.log10(factor))
        return Waveform(self.samples * factor, self.sample_rate_hz, fs_db)

    @property
    def n_samples(self) -> int:
        return int(self.samples.size)

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz

    @property
    def time_s(self) -> np.ndarray:
        return np.arange(self.n_samples) / self.sample_rate_hz

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.samples**2)))

    @property
    def level_db(self) -> float:
        """RMS level in dB SPL by the package's calibration (a sine of peak 1e-4 is 0 dB SPL): the level of the sine
        with this RMS, over every sample (ramps and silence included)."""
        with np.errstate(divide="ignore"):
            return float(20.0 * np.log10(np.sqrt(2.0) * self.rms / 1e-4))

    @property
    def peak_level_db(self) -> float:
        """Peak-equivalent level, dB SPL: the level of the sine whose peak is this waveform's largest magnitude
        (the level :meth:`click` is given in; a sine's peak and RMS levels are equal)."""
        with np.errstate(divide="ignore"):
            return float(20.0 * np.log10(np.max(np.abs(self.samples)) / 1e-4))

    def active_level_db(self, floor_db: float = 10.0, window_s: float = 0.01) -> float:
        """RMS level (as :attr:`level_db`) of the sound's active part: the samples of the ``window_s`` blocks whose
        own RMS is within ``floor_db`` of the loudest block's: for a ramped tone in silence its steady part, not the
        silence around it (the blocks that straddle the ramps count too: with :meth:`tone`'s 5 ms ramps, 0.14 dB
        below the steady level for a 0.2 s tone, 0.03 dB for 1 s)."""
        n = active_window(self.sample_rate_hz, window_s)
        x = self.samples[: self.n_samples // n * n].reshape(-1, n) if self.n_samples >= n else self.samples[None]
        return active_level(np.mean(x * x, axis=1), floor_db)

    # -- calibration -------------------------------------------------------------------------------------------
    def at_level(self, db_spl: float) -> Waveform:
        """Scaled so that its RMS level is ``db_spl`` (a sine then has peak ``1e-4 * 10**(L/20)``)."""
        return self._scaled(level_scale(self.rms, db_spl))

    def at_full_scale(self, db_spl: float) -> Waveform:
        """Scaled so that a digital full-scale sine is ``db_spl``: for a sound read from a file, relative to the
        full scale it was read at (:attr:`full_scale_db`); for one made here, its samples taken as digital values
        (full scale = 1)."""
        factor = _level("db_spl", db_spl) / (1.0 if self.full_scale_db is None else _level("full_scale_db",
                                                                                            self.full_scale_db))
        return self._scaled(factor)

    # -- files -------------------------------------------------------------------------------------------------
    @classmethod
    def read(cls, path: str | os.PathLike, channel: int | str | None = None, *, level_db: float | None = None,
             full_scale_db: float | None = None) -> Waveform:
        """A WAV, FLAC or OGG file through soundfile, calibrated one way for the whole package: to the RMS level
        ``level_db`` (dB SPL), or with a digital full-scale sine at ``full_scale_db`` dB SPL, **100 by default**
        (as ``hopfcochlea listen`` and :func:`~hopfcochlea.listen_file`; the Waveform's :attr:`full_scale_db`
        says which was used). Multichannel files need ``channel``: an index or ``"mean"``."""
        from .audio import AudioFile

        if level_db is not None and full_scale_db is not None:
            raise InputError("level_db and full_scale_db: give one of them")
        src = AudioFile.open(path, channel)
        # the digital values (full scale 1) as model units: a full-scale sine is then amplitude_to_db_spl(1) = 80 dB
        digital = cls(src.read(), src.sample_rate_hz, amplitude_to_db_spl(1.0))
        if level_db is not None:
            return digital.at_level(level_db)
        return digital.at_full_scale(DEFAULT_FULL_SCALE_DB if full_scale_db is None else full_scale_db)

    def write(self, path: str | os.PathLike, full_scale_db: float | None = None) -> None:
        """Write the samples (``full_scale_db``: the level of a digital full-scale sine; None: the Waveform's own
        :attr:`full_scale_db` for a sound read from a file, so that it is written back as it was read, else the
        model's amplitude units as they are), atomically: 32-bit float WAV, 24-bit FLAC or Vorbis OGG by the extension
        (the last two hold digital values in [-1, 1] only)."""
        import soundfile as sf

        from ..io import atomic_path

        if full_scale_db is None:
            full_scale_db = self.full_scale_db
        scale = 1.0 if full_scale_db is None else 1.0 / _level("full_scale_db", full_scale_db)
        path = os.fspath(path)
        kind = os.path.splitext(path)[1].lstrip(".").upper() or "WAV"
        subtype = {"WAV": "FLOAT", "WAVE": "FLOAT", "FLAC": "PCM_24", "OGG": "VORBIS"}.get(kind)
        if subtype is None:
            raise InputError(f"{path!r}: write .wav, .flac or .ogg")
        x = self.samples * scale
        if subtype != "FLOAT" and np.max(np.abs(x)) > 1.0:
            raise InputError(f"{path!r}: the samples reach {np.max(np.abs(x)):.3g} of full scale; {kind} holds "
                             "[-1, 1] only (give a larger full_scale_db, or write WAV)")
        fs = self.sample_rate_hz
        if fs != int(fs) or fs < 1:  # audio files hold whole sample rates: never round one silently
            raise InputError(f"{path!r}: audio files hold a whole number of samples per second, and the sample rate "
                             f"is {fs!r} Hz (resample first, e.g. scipy.signal.resample_poly)")
        with atomic_path(path) as tmp:
            sf.write(tmp, x, int(fs), subtype=subtype, format="WAV" if kind == "WAVE" else kind)

    # -- generators --------------------------------------------------------------------------------------------
    @classmethod
    def tone(cls, freq_hz: float, level_db: float, duration_s: float, sample_rate_hz: float, ramp_s: float = 0.005,
             phase_rad: float = 0.0) -> Waveform:
        """``a cos(2 pi f t + phi)`` with ``a = 1e-4 * 10**(L/20)`` and raised-cosine ramps."""
        return cls.tones([freq_hz], [level_db], duration_s, sample_rate_hz, ramp_s, [phase_rad])

    @classmethod
    def tones(cls, freq_hz: ArrayLike, level_db: ArrayLike, duration_s: float, sample_rate_hz: float,
              ramp_s: float = 0.005, phase_rad: ArrayLike | None = None) -> Waveform:
        """A sum of tones (e.g. probe + suppressor), each calibrated as :meth:`tone`."""
        t = _grid(duration_s, sample_rate_hz)
        f = np.atleast_1d(reals("freq_hz", freq_hz))
        if f.ndim != 1 or f.size == 0:
            raise InputError(f"freq_hz: need one or more frequencies, got shape {np.shape(freq_hz)}")
        lev = per_tone("level_db", level_db, f.size)
        ph = np.zeros_like(f) if phase_rad is None else per_tone("phase_rad", phase_rad, f.size)
        if not (np.all(np.isfinite(f)) and np.all(f > 0) and np.all(f < sample_rate_hz / 2)):
            raise InputError(f"freq_hz: need finite frequencies in (0, {sample_rate_hz / 2:g}) Hz (below Nyquist)")
        amp = np.array([_level("level_db", v) for v in lev])
        x = np.sum(amp[:, None] * np.cos(2 * np.pi * f[:, None] * t[None, :] + ph[:, None]), axis=0)
        return cls(_ramp(x, ramp_s, sample_rate_hz), sample_rate_hz)

    @classmethod
    def click(cls, level_db: float, duration_s: float, sample_rate_hz: float, delay_s: float = 0.0,
              click_s: float | None = None) -> Waveform:
        """A rectangular click of ``click_s`` (default one sample) after ``delay_s``, its peak at the peak of a sine
        of ``level_db``: peak-equivalent SPL, which :attr:`peak_level_db` reads back (:attr:`level_db` is the RMS
        level over the whole waveform, far lower for a click in silence)."""
        t = _grid(duration_s, sample_rate_hz)
        width = 1 if click_s is None else int(round(click_s * sample_rate_hz))
        start = int(round(delay_s * sample_rate_hz))
        if width < 1 or start < 0 or start + width > t.size:
            raise InputError("click: delay_s and click_s must place at least one sample inside the duration")
        x = np.zeros(t.size)
        x[start : start + width] = _level("level_db", level_db)
        return cls(x, sample_rate_hz)

    @classmethod
    def noise(cls, level_db: float, duration_s: float, sample_rate_hz: float, color: str = "white", seed: int = 0,
              ramp_s: float = 0.005) -> Waveform:
        """Gaussian noise, ``color="white"`` (flat spectrum) or ``"pink"`` (power ~ 1/f above the lowest
        frequency bin), reproducible from ``seed``, at the RMS level ``level_db``."""
        t = _grid(duration_s, sample_rate_hz)
        if color not in ("white", "pink"):
            raise InputError(f"color: 'white' or 'pink', got {color!r}")
        if t.size < 2:  # a spectrum needs two samples, a level (RMS over a random draw) at least two as well
            raise InputError(f"duration_s: noise needs at least 2 samples; {duration_s:g} s at {sample_rate_hz:g} Hz "
                             f"gives {t.size}")
        x = np.random.default_rng(seed).standard_normal(t.size)
        if color == "pink":
            X = np.fft.rfft(x)
            f = np.fft.rfftfreq(t.size, 1.0 / sample_rate_hz)
            X[1:] /= np.sqrt(f[1:] / f[1])
            X[0] = 0.0
            x = np.fft.irfft(X, t.size)
        return cls(_ramp(x, ramp_s, sample_rate_hz), sample_rate_hz).at_level(level_db)

    # -- combining ---------------------------------------------------------------------------------------------
    def __add__(self, other: Waveform) -> Waveform:
        """Sample by sample sum (the shorter padded with silence); the sample rates must agree."""
        if not isinstance(other, Waveform):
            return NotImplemented
        self._same_rate(other)
        n = max(self.n_samples, other.n_samples)
        return Waveform(np.pad(self.samples, (0, n - self.n_samples)) + np.pad(other.samples, (0, n - other.n_samples)),
                        self.sample_rate_hz, _common_full_scale([self, other]))

    @classmethod
    def concat(cls, waves: list[Waveform]) -> Waveform:
        """One after the other (same sample rate)."""
        if not waves:
            raise InputError("concat: need at least one waveform")
        for w in waves[1:]:
            waves[0]._same_rate(w)
        return cls(np.concatenate([w.samples for w in waves]), waves[0].sample_rate_hz, _common_full_scale(waves))

    def _same_rate(self, other: Waveform) -> None:
        if other.sample_rate_hz != self.sample_rate_hz:
            raise InputError(f"sample rates differ: {self.sample_rate_hz!r} Hz and {other.sample_rate_hz!r} Hz")


def _common_full_scale(waves: list[Waveform]) -> float | None:
    """The full scale of sounds combined: theirs if they all share one, else None (no single file's)."""
    levels = {w.full_scale_db for w in waves}
    return levels.pop() if len(levels) == 1 else None


def active_window(sample_rate_hz: float, window_s: float = 0.01) -> int:
    """Samples per block of :meth:`Waveform.active_level_db`."""
    return max(1, int(round(window_s * sample_rate_hz)))


def active_level(block_power: np.ndarray, floor_db: float = 10.0) -> float:
    """The level (dB SPL, as a sine's RMS) of the blocks whose mean square ``block_power`` is within ``floor_db``
    of the largest."""
    p = np.asarray(block_power, dtype=float)
    keep = p >= p.max() * 10 ** (-floor_db / 10)
    with np.errstate(divide="ignore"):
        return float(20.0 * np.log10(np.sqrt(2.0 * np.mean(p[keep])) / 1e-4))
