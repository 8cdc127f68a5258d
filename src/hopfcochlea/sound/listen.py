"""Any sound through the cochlea (paper Eq. 1 driven by a sampled waveform), streaming with carried state.

Input. Eq. 1 is complex and the paper drives it with ``f e^{i w t}``; a real sound ``p(t)`` enters as its analytic
signal ``p + i H[p]`` (``input="analytic"``, the default): a sine ``a cos(w t)`` becomes exactly the paper's tone
``a e^{i w t}``. ``H`` is a causal linear-phase FIR Hilbert transformer (Kaiser-windowed ideal response, stop
ripple ~1e-6) whose passband starts at ``low_hz``; its delay of D samples is compensated in the time axis, so
that there the analytic input, like the ideal Hilbert transform (whose response to a click is 1 / (pi t)), starts
before an onset: 0.5, 2 and 5 ms before a click some place is already 11, 14 and 19 dB below its peak (with
``input="real"`` only the interpolator's 1.45 ms window reaches ahead: 31 dB at 0.5 ms; docs/numerics.md
Sec. 4.7).
``input="real"`` feeds ``p`` itself: half the drive at +w plus a mirror drive at -w that intermodulates with it.
Between samples the input is interpolated band-limited (Kaiser-windowed sinc, 2Q = 128 taps; error <= 1.3e-7 up
to 0.465 fs) at the half steps of the integrator; this adds a delay of Q samples, also compensated.

Integration. Lawson RK4 in the lab frame (``solvers.wavefront`` for interleaved chains, else
``solvers.chain.integrate_sampled``): ``w_j (mu_j + i - s_j)`` is exact, ``s_j = 1.5 |u_j|^2`` at each sample's
start (``chain.SHIFT``: the cubic's stiffness at most half once |u_j|^2 is steady), so the step is set by the
model and the input, not by the sample rate: each sample takes ``m = 1, 2, 3, ...`` steps, the fewest with
``h Lambda <= c_h`` for the rate at its start, Lambda the largest detuning of an input frequency in (0, pi fs) from
a CF plus the nonlinear rate ``w_j (|mu_j| + max(s_j, 3 X_j - s_j))``, X_j the larger of ``|u_j|^2`` and
``|F_j|^(2/3)``; at most the bound for the declared peak level (``|u_j|^3 <= |F_j|`` along the chain). Layers of
at least 64 chains may give their apical layers half the steps of the basal ones (docs/numerics.md Sec. 4.7).
Interleaved chains compute in float64 lanes, or in float32 ones with ``precision="single"`` (1.3-1.8x faster;
their drives round to ~1e-7 of the loudest response, which places 60-80 dB below it show: ``attrs["arithmetic"]``
says which ran). ``Stream.process`` carries every state (filter histories, interpolator, integrator,
decimation), so any chunking equals the one-shot run to round-off (in float32 lanes ~1e-7 of the largest
response), and memory does not grow with the length of the sound.

Unlike ``steady_state``, mu > 0 is allowed: the time course is well defined, and self-oscillation is a real
phenomenon (spontaneous otoacoustic emissions). CFs above the input's Nyquist frequency are allowed and reported.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from ..errors import InputError, NotConvergedError
from ..model import Cochlea
from ..solvers.chain import integrate_sampled
from ..solvers.layered import MULTIRATE_LANES, layer_width
from ..solvers.noise import noise_scales
from ..solvers.wavefront import LANE_TYPES, integrate_wavefront, wavefront_fits
from ..units import AMPLITUDE_UNITS, HZ, RAD_S, db_spl_to_amplitude
from .analytic import INTERP_HALF, AnalyticFilter, analytic_peak, check_low_hz, default_low_hz, interpolator
from .plan import (
    MAX_STEPS_PER_SAMPLE,
    SOUND_RTOL,
    detuning,
    noise_intensity,
    sound_step_constant,
    step_counts,
    substeps,
)
from .waveform import Waveform


@dataclass
class Stream:
    """Feed a sound in chunks: ``process(chunk)`` returns the outputs that became available (they lag the input by
    the filters' delay), ``finish()`` the rest. Chunks are real samples in the model's amplitude units (calibrate
    with :class:`Waveform` first).

    ``peak_db``: the largest input level (dB SPL of a sine of that peak) the step must resolve; input more than
    6 dB above it is an error rather than a silently inaccurate result (up to 6 dB above, the step stays at the
    limit set for ``peak_db``). ``output_rate_hz``: the envelope as block RMS over each output frame's input
    samples, and no complex response; any rate up to the sample rate, on the exact rational grid
    ``fs / output_rate_hz = p / d`` (frame b holds samples ``b p // d`` to ``(b + 1) p // d``: 44 or 45 samples
    for 1 kHz at 44.1 kHz). ``noise`` (D, a scalar or one per oscillator) and ``seed``: complex white noise in each
    section's forcing (:func:`run`); the same seed gives the same noise in any chunking. ``rtol``: 1e-4 unless
    told (``plan.SOUND_RTOL``: the envelope errors measured at it, and at looser ones, are listed there).
    ``precision``: ``"double"``, or ``"single"`` for float32 lanes in interleaved chains (any other ``feeds`` run
    in double): 1.31-1.78x faster on the ``listen`` default, but their drives round to ~1e-7 of the loudest
    response at every place, so a place 60-80 dB below it is off by 1e-4 to 7e-3 of its own envelope at any rtol,
    in the full-rate response and, where the place responds near its own CF, in block RMS too (docs/numerics.md
    Sec. 4.7): for views within ~60 dB.
    """

    cochlea: Cochlea
    sample_rate_hz: float
    peak_db: float = 100.0
    input: str = "analytic"
    low_hz: float | None = None
    output_rate_hz: float | None = None
    rtol: float = SOUND_RTOL
    noise: ArrayLike = 0.0
    seed: int = 0
    precision: str = "double"
    _state: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        fs = float(self.sample_rate_hz)
        if not (np.isfinite(fs) and fs > 0):
            raise InputError(f"sample_rate_hz: must be finite and positive, got {self.sample_rate_hz!r}")
        if self.input not in ("analytic", "real"):
            raise InputError(f"input: 'analytic' or 'real', got {self.input!r}")
        if not np.isfinite(self.peak_db):
            raise InputError(f"peak_db: must be finite, got {self.peak_db!r}")
        if not (np.isfinite(self.rtol) and 1e-10 <= self.rtol <= 1e-2):
            raise InputError(f"rtol: must lie in [1e-10, 1e-2], got {self.rtol!r}")
        if not isinstance(self.precision, str) or self.precision not in LANE_TYPES:
            raise InputError(f"precision: 'double' or 'single', got {self.precision!r}")
        intensity = noise_intensity(self.noise, self.cochlea.n)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or not 0 <= self.seed < 2**63:
            raise InputError(f"seed: need an integer in 0..2**63 - 1, got {self.seed!r}")
        low = default_low_hz(fs) if self.low_hz is None else float(self.low_hz)
        check_low_hz(fs, low)
        self.low_hz = low
        grid = None  # (p, d): fs / output_rate_hz = p / d exactly; block b is input samples [b p // d, (b+1) p // d)
        if self.output_rate_hz is not None:
            rate = float(self.output_rate_hz)
            if not (np.isfinite(rate) and 0 < rate <= fs):
                raise InputError(f"output_rate_hz: must be finite, positive and at most the sample rate {fs:g} Hz, "
                                 f"got {self.output_rate_hz!r}")
            q = Fraction(fs) / Fraction(rate)
            grid = None if q == 1 else (q.numerator, q.denominator)
        above = self.cochlea.cf_hz > fs / 2
        if above.any():  # allowed: they respond (below their CF) to what the sound holds
            warnings.warn(f"Stream: {int(above.sum())} oscillator(s) have CFs above the input's Nyquist frequency "
                          f"{fs / 2:g} Hz (the highest {self.cochlea.cf_hz.max():.5g} Hz): they respond only to the "
                          "sound's content below it", UserWarning, stacklevel=3)
        below = self.cochlea.cf_hz < low * (1.0 - 1e-12)  # (a map that ends at the edge: at it, not below)
        if self.input == "analytic" and below.any():  # (e.g. kHz typed for Hz: --low-hz 0.02 --high-hz 20)
            warnings.warn(f"Stream: {int(below.sum())} oscillator(s) have CFs below the analytic filter's lower edge "
                          f"low_hz = {low:g} Hz (the lowest {self.cochlea.cf_hz.min():.4g} Hz): the filter removes "
                          "the sound near their CFs (CFs are in Hz)", UserWarning, stacklevel=3)
        peak = float(db_spl_to_amplitude(self.peak_db))
        m_max = substeps(self.cochlea, fs, peak, self.rtol, real_input=self.input == "real", noise=intensity)
        if m_max > MAX_STEPS_PER_SAMPLE:  # (a 200 dB tone asked for 28 GiB of tables and days of integration)
            noisy = f" with noise up to D = {intensity.max():.3g}" if np.any(intensity > 0) else ""
            raise InputError(f"peak level {self.peak_db:.4g} dB SPL{noisy}: its step plan needs {m_max} steps per "
                             f"input sample, more than the {MAX_STEPS_PER_SAMPLE} allowed (the nonlinear rate grows "
                             "as the level's amplitude^(2/3)); lower the level, the sound's calibration or the noise")
        steps = step_counts(m_max)
        m = int(steps[-1])
        W = np.zeros((steps.size, 2 * m, 2 * INTERP_HALF))  # (level, half step, tap): a dot product per half step
        for lev, k in enumerate(steps):
            W[lev, : 2 * k] = interpolator(int(k)).T
        w = self.cochlea.cf_rad_s
        detune = detuning(w, fs, self.input == "real")
        E = np.exp(np.outer(0.5 / (fs * steps), w * (self.cochlea.mu + 1j)))
        analytic = AnalyticFilter(fs, low) if self.input == "analytic" else None
        layers = layer_width(self.cochlea.feeds)
        if layers and not wavefront_fits(self.cochlea.n, layers):  # beyond the vectorised kernel's rows
            layers = 0
        if self.precision == "single" and not layers:  # (attrs["arithmetic"] says so too; a user asked otherwise)
            warnings.warn("Stream: precision='single' needs interleaved chains that fit the layered kernel; this "
                          f"cochlea ({self.cochlea.n} oscillators) is not, or has too many lanes, and runs the "
                          "generic kernel in float64", UserWarning, stacklevel=3)
        sigma = (noise_scales(w, self.cochlea.mu, intensity, 1.0 / (fs * steps)) if np.any(intensity > 0)
                 else np.empty((0, 0)))
        D = 0 if analytic is None else analytic.delay
        self._state.update(
            fs=fs, m=m, step_counts=steps, layers=layers, analytic=analytic, D=D, W=W, E=E, detune=detune,
            multirate=layers >= MULTIRATE_LANES, step_unit=1, intensity=intensity, sigma=sigma,
            c_h=sound_step_constant(self.rtol), steps=0, samples=0, peak=peak, grid=grid,
            a_hist=np.zeros(2 * INTERP_HALF - 1, complex), u=np.zeros(self.cochlea.n, complex),
            comp=np.zeros(2 * self.cochlea.n), lanes=np.empty(0, LANE_TYPES[self.precision]),
            emitted=-(D + INTERP_HALF), acc=np.zeros(self.cochlea.n), in_block=0, n_blocks=0, done=False)

    @property
    def delay_samples(self) -> int:
        """Input samples by which the output lags the input (compensated in ``time_s``)."""
        return self._state["D"] + INTERP_HALF

    @property
    def steps_per_sample(self) -> float:
        """Mean steps per input sample so far (each sample takes ``step_counts`` steps, by the state's rates;
        averaged over the layers where apical layers take half as many)."""
        st = self._state
        return st["steps"] / (st["step_unit"] * st["samples"]) if st["samples"] else 0.0

    @property
    def decimation(self) -> float:
        """Input samples per output frame on average (``fs / output_rate_hz``; 1 without decimation); frames
        hold ``floor`` or ``ceil`` of it, on the exact grid of :meth:`frames_in`."""
        grid = self._state["grid"]
        return 1.0 if grid is None else grid[0] / grid[1]

    def frames_in(self, n_samples: int) -> int:
        """Complete output frames in the first ``n_samples`` input samples."""
        grid = self._state["grid"]
        return int(n_samples) if grid is None else int(n_samples) * grid[1] // grid[0]

    def _block_edges(self, first: int, count: int) -> np.ndarray:
        """Input-sample edges of output frames ``first .. first + count`` (count + 1 edges, exact integers)."""
        p, d = self._state["grid"]
        return np.array([b * p // d for b in range(first, first + count + 1)], dtype=np.int64)

    @property
    def arithmetic(self) -> str:
        """What the integration computes in: float32 lanes only for interleaved chains with ``precision="single"``
        (any other ``feeds`` take the generic kernel, in float64)."""
        st = self._state
        if st["layers"] and st["lanes"].dtype == np.float32:
            return "float32 lanes, compensated state update (docs/numerics.md Sec. 4.7)"
        return "float64"

    @property
    def max_steps_per_sample(self) -> int:
        """The steps a sample takes at the declared peak level (the most any sample takes)."""
        return self._state["m"]

    def process(self, chunk: ArrayLike) -> xr.Dataset:
        """The outputs that ``chunk`` (1-D real samples, model amplitude units) made available."""
        st = self._state
        if st["done"]:
            raise InputError("Stream: finish() was called; start a new Stream")
        try:
            x = np.asarray(chunk, dtype=float)
        except (TypeError, ValueError):
            raise InputError("chunk: need real samples") from None
        if x.ndim != 1:  # (flattening an (N, 2) array would interleave the channels into one sound)
            hint = (f"; pick a channel, e.g. chunk[:, 0], or chunk.mean(axis=1) for the mean of {x.shape[1]}"
                    if x.ndim == 2 else "")
            raise InputError(f"chunk: need a 1-D array of samples (one channel), got shape {x.shape}{hint}")
        if not np.all(np.isfinite(x)):
            raise InputError(f"chunk: {int((~np.isfinite(x)).sum())} non-finite sample(s)")
        if x.size == 0:
            empty = np.zeros((0, self.cochlea.n), complex if st["grid"] is None else float)  # (block sums: real)
            return self._dataset(empty, max(st["emitted"], 0))
        return self._run(x)

    def finish(self) -> xr.Dataset:
        """Flush the filters with silence so that every input sample has come out (an incomplete last
        decimation block is dropped)."""
        if self._state["done"]:
            raise InputError("Stream: finish() was called already")
        out = self._run(np.zeros(self.delay_samples))
        self._state["done"] = True
        return out

    def _run(self, x: np.ndarray) -> xr.Dataset:
        st = self._state
        c = self.cochlea
        analytic = st["analytic"]
        saved = None if analytic is None else analytic.history
        a = x.astype(complex) if analytic is None else analytic(x)
        if np.max(np.abs(a), initial=0.0) > 2.0 * st["peak"]:  # refused before any state moves
            if analytic is not None:
                analytic.history = saved
            raise InputError(f"the input exceeds the declared peak level (peak_db = {self.peak_db:g} dB SPL) by more "
                             "than 6 dB; give a larger peak_db")
        abuf = np.concatenate([st["a_hist"], a])
        Q = INTERP_HALF
        rows = max(abuf.size - 2 * Q + 1, 0)  # positions p with a[p - Q + 1 .. p + Q] available
        full = st["grid"] is None
        # decimated: the kernel sums |z|^2 over blocks itself, from t = 0 on (the first outputs are the filters'
        # delay), and the full-rate response is never stored
        out = np.empty((rows if full else 0, c.n), complex)
        if full:
            lengths = np.empty(0, dtype=np.int64)
        else:  # the lengths of every block that can close in this chunk
            shortest = st["grid"][0] // st["grid"][1]
            lengths = np.diff(self._block_edges(st["n_blocks"], (st["in_block"] + rows) // shortest + 1))
        power = np.empty((lengths.size, c.n))
        tally = np.array([st["in_block"], 0])
        if rows > 0:
            used = np.zeros(rows, dtype=np.int64)
            args = (abuf, 2 * Q, st["step_counts"], st["W"], st["E"], st["fs"], st["c_h"], st["detune"], out, used,
                    lengths, max(0, -st["emitted"]), power, st["acc"], tally, st["sigma"], np.uint64(self.seed),
                    st["samples"])
            if st["layers"]:  # interleaved chains (the paper's is one): vectorised, swept as a wavefront
                # steps summed over the layers in half steps (integers: the same sum in any chunking)
                st["step_unit"] = 2 * -(-c.n // st["layers"])
                bad = integrate_wavefront(st["u"], st["layers"], c.cf_rad_s, c.mu, c.coupling, *args,
                                          st["multirate"], st["comp"], st["lanes"])
            else:
                bad = integrate_sampled(st["u"], c.cf_rad_s, c.mu, c.coupling, c.feeds, *args)
            st["steps"] += int(used.sum())
            st["samples"] += rows
            if bad >= 0:
                t = (st["emitted"] + bad) / st["fs"]
                j = int(np.flatnonzero(~np.isfinite(st["u"]))[0]) + 1
                raise NotConvergedError(f"the state became non-finite at t = {t:.6g} s, oscillator {j}")
        st["a_hist"] = abuf[abuf.size - (2 * Q - 1):]
        first = st["emitted"]
        st["emitted"] += rows
        st["in_block"] = int(tally[0])
        if full:
            return self._dataset(out[max(0, -first):], max(first, 0))  # outputs before t = 0: the filters' delay
        return self._dataset(power[: tally[1]], 0)

    def _dataset(self, z: np.ndarray, start: int) -> xr.Dataset:
        """The chunk's Dataset from the response ``z`` from sample ``start`` on, or (decimated) from the sums of
        ``|z|^2`` over the blocks completed in this chunk (the open block is carried in the state)."""
        st = self._state
        c = self.cochlea
        fs = st["fs"]
        coords = {k: xr.Variable(*v) for k, v in c.coords().items()}
        full = st["grid"] is None
        if full:
            env = np.abs(z)
            t = (start + np.arange(z.shape[0])) / fs
            data = {"response": (("time", "oscillator"), z, {"long_name": "z_j(t)", "units": AMPLITUDE_UNITS})}
        else:  # block RMS over each frame's samples
            nb = z.shape[0]
            edges = self._block_edges(st["n_blocks"], nb)
            n = np.diff(edges)
            env = np.sqrt(z / n[:, None])
            t = (edges[:-1] + 0.5 * (n - 1)) / fs
            st["n_blocks"] += nb
            data = {}
        with np.errstate(divide="ignore"):
            env_db = 20.0 * np.log10(env / 1e-4)
        data["envelope"] = (("time", "oscillator"), env, {"long_name": "|z_j|" if full else
                            "block RMS of |z_j|", "units": AMPLITUDE_UNITS})
        data["envelope_db"] = (("time", "oscillator"), env_db, {"long_name": "20 log10(|z_j| / 1e-4)",
                               "units": "dB re the amplitude of 0 dB SPL"})
        ds = xr.Dataset(data, coords={"time_s": ("time", t, {"units": "s", "long_name": "input time (filter delay "
                                                          "compensated)"}), **coords})
        ds.attrs.update(c.attrs(), sample_rate_hz=fs, input=self.input, max_steps_per_sample=st["m"],
                        delay_samples=self.delay_samples, low_hz=self.low_hz, peak_db=self.peak_db,
                        frequency_units=f"{HZ}, {RAD_S}", rtol=self.rtol, arithmetic=self.arithmetic)
        if st["sigma"].size:
            D = st["intensity"]
            ds.attrs.update(noise=D if np.ptp(D) else float(D[0]), seed=int(self.seed),
                            noise_convention="E[eta_j(t) eta_j(s)*] = 2 D_j delta(t - s) in F_j (docs/numerics.md "
                            "Sec. 4.9)")
        if not full:
            p, d = st["grid"]
            ds.attrs.update(output_rate_hz=fs * d / p, output_grid=f"frame b: input samples [b {p} // {d}, (b + 1) "
                            f"{p} // {d}), {p // d} or {-(-p // d)} samples each (block RMS of |z_j| over them)")
        return ds


def peak_db(waveform: Waveform, low_hz: float | None = None) -> float:
    """The level (dB SPL of a sine of that peak) of the largest magnitude of the analytic signal that
    :class:`Stream` computes from ``waveform`` (``AnalyticFilter``, flushed), +1 dB: what it is told to resolve."""
    fs = waveform.sample_rate_hz
    return level_of_peak(analytic_peak([waveform.samples], fs, default_low_hz(fs) if low_hz is None else low_hz))


def level_of_peak(peak: float) -> float:
    """``peak_db`` of an analytic-signal peak: its level + 1 dB (floored at a peak of 1e-12)."""
    return float(20 * np.log10(max(peak, 1e-12) / 1e-4)) + 1.0


@contextmanager
def progress_reporter(progress: bool | Callable[[int, int], None], total: int) -> Iterator[Callable[[int], None]]:
    """``report(done)`` for ``progress``: ``True`` draws a rich progress bar, a callable is called as
    ``progress(done, total)``, anything else does nothing."""
    if progress is True:
        from rich.progress import Progress

        with Progress(transient=True) as bar:
            task = bar.add_task("listening", total=total)
            yield lambda done: bar.update(task, completed=done)
    elif callable(progress):
        yield lambda done: progress(done, total)
    else:
        yield lambda done: None


def run(cochlea: Cochlea, waveform: Waveform, output_rate_hz: float | None = None,
        progress: bool | Callable[[int, int], None] = False, *,
        input: str = "analytic", low_hz: float | None = None, rtol: float = SOUND_RTOL, noise: ArrayLike = 0.0,
        seed: int = 0, precision: str = "double") -> xr.Dataset:
    """The response of every oscillator to ``waveform`` (one :class:`Stream`, the peak level taken from the
    sound): ``response`` (complex z_j(t)), ``envelope`` and ``envelope_db`` over ``time`` x ``oscillator``.
    ``progress``: ``True`` for a rich progress bar, or a callable ``progress(done, total)`` (samples), called once a
    second of sound. ``noise``: the intensity D (scalar, or one per oscillator) of complex white noise added to
    every section's forcing, ``F_j + eta_j(t)`` with ``E[eta_j(t) eta_j(s)*] = 2 D_j delta(t - s)`` (real and
    imaginary parts independent, D each), reproducible from ``seed`` in any chunking (docs/numerics.md Sec. 4.9).
    ``precision``: :class:`Stream`'s. ``attrs`` give the input's level, the tolerance and arithmetic, and the step
    plan (``steps_per_sample``, the mean; ``max_steps_per_sample``, its bound at the sound's peak)."""
    if not isinstance(waveform, Waveform):
        raise InputError(f"waveform: need a Waveform, got {type(waveform).__name__}")
    stream = Stream(cochlea, waveform.sample_rate_hz, peak_db=peak_db(waveform, low_hz), input=input, low_hz=low_hz,
                    output_rate_hz=output_rate_hz, rtol=rtol, noise=noise, seed=seed, precision=precision)
    step = max(1, int(round(waveform.sample_rate_hz)))
    parts = []
    with progress_reporter(progress, waveform.n_samples) as report:
        for start in range(0, waveform.n_samples, step):
            parts.append(stream.process(waveform.samples[start : start + step]))
            report(min(start + step, waveform.n_samples))
        parts.append(stream.finish())
    ds = xr.concat(parts, "time", data_vars="minimal", coords="minimal", compat="override",
                   combine_attrs="override")
    ds.attrs.update(input_level_db=waveform.level_db, input_level="dB SPL of the sine with the sound's RMS over "
                    "the whole waveform", steps_per_sample=stream.steps_per_sample)
    if waveform.full_scale_db is not None:
        ds.attrs["full_scale_db"] = waveform.full_scale_db
    return ds
