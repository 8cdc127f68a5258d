"""The sound path's step plan: steps per input sample from the model's rates and the input's band, the levels a
stream may declare, and the noise intensities it accepts (docs/numerics.md Secs. 4.7, 4.9)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, reals
from ..model import Cochlea
from ..solvers.time_domain import step_size_constant


def noise_intensity(noise: ArrayLike, n: int) -> np.ndarray:
    """``noise`` as the intensities ``D_j >= 0`` of the N oscillators (a scalar for all, or one each)."""
    D = reals("noise", noise)
    bad = ~(np.isfinite(D) & (D >= 0))
    if (D.ndim and D.shape != (n,)) or bad.any():  # (a scalar judged before it is spread over the oscillators)
        got = f"shape {D.shape}" if D.ndim and D.shape != (n,) else (
            f"{int(bad.sum())} negative or non-finite value(s)" if D.ndim else f"{float(D)!r}")
        raise InputError(f"noise: need finite intensities D >= 0, a scalar or one per oscillator ({n}), got {got}")
    return np.full(n, float(D)) if D.ndim == 0 else D.astype(float)


def detuning(cf_rad_s: np.ndarray, sample_rate_hz: float, real_input: bool = False) -> np.ndarray:
    """The largest detuning of an input frequency from each CF, rad/s: the input band is (0, pi fs) for the
    analytic input, (-pi fs, pi fs) for a real one (the Lawson integrand rotates at the detuning)."""
    band = np.pi * sample_rate_hz
    return cf_rad_s + band if real_input else np.maximum(cf_rad_s, band - cf_rad_s)


def substeps(cochlea: Cochlea, sample_rate_hz: float, peak_amplitude: float, rtol: float,
             real_input: bool = False, noise: np.ndarray | None = None) -> int:
    """Steps per sample: ``h Lambda <= c_h(rtol)`` with Lambda from the nonlinear rates at the peak input
    (``|u|^3 <= |F|`` along the chain; ``|u|^2 ~ mu`` for a self-oscillating mu > 0), plus, under ``noise``
    (intensities D_j), ``5 sqrt(w_j D_j)``: a section's stationary ``|z|^2`` is a Gaussian of mean mu_j and
    standard deviation ``sqrt(w_j D_j)`` cut at 0 (the law of docs/numerics.md Sec. 4.9), so that the plan's cap
    does not hold a noise-driven state below its own rate; and the input's band ((0, pi fs), or (-pi fs, pi fs)
    for a real input)."""
    x = np.empty(cochlea.n)
    w = cochlea.cf_rad_s
    spread = np.zeros(cochlea.n) if noise is None else 5.0 * np.sqrt(w * np.asarray(noise, float))
    for j, src in enumerate(cochlea.feeds):
        drive = peak_amplitude if src < 0 else abs(cochlea.coupling) * np.sqrt(x[src])
        x[j] = max(drive ** (2.0 / 3.0), float(cochlea.mu[j])) + spread[j]
    # the fastest non-exact rate: the detuning plus the nonlinear rate, as in the two-tone engine
    rate = float(np.max(detuning(w, sample_rate_hz, real_input) + w * (np.abs(cochlea.mu) + 3.0 * x)))
    return max(1, int(np.ceil(rate / (sample_rate_hz * sound_step_constant(rtol)))))


#: The most steps per input sample a stream may plan: about 150 dB SPL for the ``listen`` default at 44.1 kHz and
#: 145 dB SPL for the paper's chain at 16 kHz (the interpolation tables then take ~0.7 GiB, and a second of
#: sound hours).
MAX_STEPS_PER_SAMPLE = 8192


#: The sound path's tolerance unless told (``Stream``, ``run``, ``listen_file``, ``hopfcochlea listen``). The
#: worst oscillator's RMS envelope error of the ``listen`` default cochlea (100 Greenwood channels up to 0.45 fs,
#: 10 chains, 44.1 kHz; within 80 dB of the loudest, against rtol = 1e-7) at 1e-4 / 5e-4: 3.4e-4 / 3.3e-3 for a 90 dB
#: tone at 0.40 fs, 4.0e-4 / 6.2e-3 at 0.44 fs, 7.6e-5 / 1.8e-3 at 0.30 fs, 7.5e-5 / 2.9e-4 for an 80 dB tone at
#: 0.45 fs, 6.6e-5 / 3.6e-4 for a 95 dB click, below 1e-4 / 1e-4 on noise, chirps and two tones; 4.8e-3 / 2.2e-2 for
#: a 20 ms burst at 18 kHz and 90 dB (1.5e-3 / 1.2e-2 at 80 dB), at sections 77-80 dB below the loudest (within
#: 60 dB: 7.3e-4), made by the plan switching step counts while the burst sounds (docs/numerics.md Sec. 4.7).
#: 5e-4 would take 1.5x fewer steps, but loud tones near Nyquist put it over 1e-3: the default stays 1e-4
#: (benchmarks/bench_listen.py and an independent review's 17 sounds).
SOUND_RTOL = 1e-4


def sound_step_constant(rtol: float) -> float:
    """``c_h = h Lambda`` of the sound engine: the two-tone engine's ``step_size_constant`` up to rtol = 1e-4
    (0.4 there, its cap), and ``0.4 (rtol / 1e-4)^(1/4)`` above, so that a looser tolerance takes longer steps
    (RK4's error ~ (h Lambda)^4). On 70 dB SPL noise through the 100-channel ``listen`` cochlea the worst
    oscillator's RMS error was 1.4e-5 at c_h = 0.4, 6.3e-5 at 0.6, 2.0e-4 at 0.84 and 6.2e-4 at 1.2 (rtol = 1e-2
    gives 1.26), rtol / 7 to rtol / 13; under 80 dB noise and a 95 dB click, from a stream's start, 1.8e-5,
    1.8e-4 and 1.6e-3 at rtol = 1e-4, 1e-3 and 1e-2, rtol / 5.4 to rtol / 6.3 (tested; docs/numerics.md Sec. 4.7)."""
    return step_size_constant(rtol) if rtol <= 1e-4 else float(0.4 * (rtol / 1e-4) ** 0.25)


def step_counts(m_max: int) -> np.ndarray:
    """The steps a sample may take: every count up to 16, then ~25 % apart, up to at least ``m_max`` (every
    count would need an interpolation table each; powers of two would take up to twice the steps needed)."""
    out = list(range(1, min(int(m_max), 16) + 1))
    while out[-1] < m_max:
        out.append(int(np.ceil(out[-1] * 1.25)))
    return np.array(out, dtype=np.int64)


__all__ = ["SOUND_RTOL", "MAX_STEPS_PER_SAMPLE", "detuning", "noise_intensity", "sound_step_constant", "step_counts",
           "substeps"]
