"""A sound file through the cochlea block by block: memory does not grow with the length of the sound.

``listen_file`` reads the file twice in blocks (``audio.AudioFile``): once for its calibration (RMS level) and
the peak of its analytic signal (what the :class:`~hopfcochlea.listen.Stream` is told to resolve), once through
the stream, each block's output appended to a netCDF file as it comes (``io.NetCDFAppender``, renamed into place
only when complete) and pooled into a figure-sized cochleagram. Its result equals
``run(cochlea, Waveform.read(path).at_level(L))`` to round-off (tested), without holding either in memory.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..model import Cochlea
from ..units import amplitude_to_db_spl
from .analytic import analytic_peak, default_low_hz
from .audio import AudioFile
from .cochleagram import Pooled
from .listen import Stream, level_of_peak, progress_reporter
from .plan import SOUND_RTOL
from .waveform import DEFAULT_FULL_SCALE_DB, _level, active_level, active_window, level_scale


@dataclass(frozen=True)
class FileResult:
    """What ``listen_file`` measured: the input, the step counts, the largest ``|z_j|`` of every oscillator over
    the output (block RMS if decimated), the file written and the pooled cochleagram."""

    path: str
    sample_rate_hz: float
    n_samples: int
    n_frames: int
    max_steps_per_sample: int
    steps_per_sample: float
    peak_envelope: np.ndarray
    written: Path | None
    pooled: Pooled
    #: the calibrated sound's level: dB SPL of the sine with its RMS, over the whole file (ramps and silence too)
    level_db: float = float("nan")
    #: the level of its active part (``Waveform.active_level_db``: 10 ms blocks within 10 dB of the loudest)
    active_level_db: float = float("nan")
    #: the integration's tolerance and arithmetic (``Stream``'s ``precision``: float64, or float32 lanes)
    rtol: float = float("nan")
    arithmetic: str = ""

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz


def _calibration(src: AudioFile, block: int, level_db: float | None, full_scale_db: float | None,
                 low_hz: float) -> tuple[float, float, float, float]:
    """(scale of the samples, analytic-signal peak of the scaled sound, RMS of the scaled sound, the level of its
    active part as ``Waveform.active_level_db``), from one pass over the file."""
    # a bad level is refused before the file is read
    full = None if level_db is not None else _level("full_scale_db", DEFAULT_FULL_SCALE_DB if full_scale_db is None
                                                    else full_scale_db)
    if level_db is not None:
        _level("level_db", level_db)
    sumsq, done = 0.0, 0
    n = active_window(src.sample_rate_hz)
    windows = np.zeros(src.n_samples // n + 1)  # the sums of squares of Waveform.active_level_db's blocks

    def blocks():
        nonlocal sumsq, done
        for x in src.blocks(block):
            sumsq += float(x @ x)
            first = done // n  # (the block's own windows only: a whole-file bincount per block grew with the file)
            part = np.bincount((done + np.arange(x.size)) // n - first, weights=x * x)
            windows[first : first + part.size] += part[: windows.size - first]
            done += x.size
            yield x

    peak = analytic_peak(blocks(), src.sample_rate_hz, low_hz)
    scale = full if level_db is None else level_scale(np.sqrt(sumsq / src.n_samples), level_db, "level_db")
    whole = windows[: max(src.n_samples // n, 1)] / (n if src.n_samples >= n else src.n_samples)
    active = active_level(whole * scale * scale)
    return scale, peak * scale, np.sqrt(sumsq / src.n_samples) * scale, active


def listen_file(path: str | os.PathLike, cochlea: Cochlea, *, channel: int | str | None = None,
                level_db: float | None = None, full_scale_db: float | None = None,
                output_rate_hz: float | None = None, out: str | os.PathLike | None = None, block_s: float = 1.0,
                progress: bool | Callable[[int, int], None] = False, input: str = "analytic",
                low_hz: float | None = None,
                rtol: float = SOUND_RTOL, precision: str = "double") -> FileResult:
    """The sound in ``path`` (calibrated by ``level_db``, its RMS level in dB SPL, or ``full_scale_db``, the
    level of a digital full-scale sine, default 100) through ``cochlea`` as :func:`hopfcochlea.run` does, in
    blocks of ``block_s`` seconds; the Dataset is written to ``out`` (netCDF) as it goes. ``rtol``: 1e-4 unless
    told, as for ``run`` (``plan.SOUND_RTOL``); ``precision``: :class:`Stream`'s."""
    if level_db is not None and full_scale_db is not None:
        raise InputError("level_db and full_scale_db: give one of them")
    if out is not None and Path(out).is_dir():
        raise InputError(f"out: {os.fspath(out)!r} is a folder; give a file name")
    src = AudioFile.open(path, channel)
    fs = src.sample_rate_hz
    if not (np.isfinite(block_s) and block_s > 0):
        raise InputError(f"block_s: must be finite and positive, got {block_s!r}")
    block = max(1, int(round(block_s * fs)))
    low = default_low_hz(fs) if low_hz is None else float(low_hz)
    # the stream first: its own checks (output rate, rtol, ...) come before the file is read
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the stream that runs says it)
        probe = Stream(cochlea, fs, input=input, low_hz=low, output_rate_hz=output_rate_hz, rtol=rtol,
                       precision=precision)
    decim = probe.decimation
    n_frames = probe.frames_in(src.n_samples)
    if n_frames == 0:
        raise InputError(f"{Path(src.path).name}: {src.n_samples} samples give no output at an output rate of "
                         f"{output_rate_hz:g} Hz (fewer than one block of {decim:g} samples)")
    scale, peak, rms, active = _calibration(src, block, level_db, full_scale_db, low)
    try:
        stream = Stream(cochlea, fs, peak_db=level_of_peak(peak), input=input, low_hz=low,
                        output_rate_hz=output_rate_hz, rtol=rtol, precision=precision)
    except InputError as exc:  # (only the level can fail here: the probe stream took every other argument)
        name, value = (("level_db", level_db) if level_db is not None else
                       ("full_scale_db", DEFAULT_FULL_SCALE_DB if full_scale_db is None else full_scale_db))
        raise InputError(f"{name}: at {value:g} dB SPL the sound's {exc}") from None
    pooled = Pooled(n_frames, decim, fs)
    top = np.zeros(cochlea.n)
    sink = None
    if out is not None:
        from ..io import NetCDFAppender

        # chunks of ~2 MB along time (netCDF's default for an unlimited dimension is one frame a chunk)
        sink = NetCDFAppender(out, chunk=max(1, 2**18 // cochlea.n))
    last = {}

    def emit(ds) -> None:
        nonlocal top
        last.update(ds.attrs)
        if ds.sizes["time"]:
            top = np.maximum(top, ds.envelope.max("time").values)
            pooled.add(ds)
            if sink is not None:
                sink.append(ds)

    try:
        with progress_reporter(progress, src.n_samples) as report:
            done = 0
            for x in src.blocks(block):
                x = x * scale
                emit(stream.process(x))
                pooled.add_input(x)
                done += x.size
                report(done)
            emit(stream.finish())
        written = None
        if sink is not None:
            written = sink.close({**last, "source": str(path), "duration_s": src.duration_s,
                                  "input_level_db": float(amplitude_to_db_spl(np.sqrt(2.0) * rms)),
                                  "input_level": "dB SPL of the sine with the sound's RMS over the whole file",
                                  "steps_per_sample": stream.steps_per_sample})
    finally:
        if sink is not None:
            sink.abort()
    return FileResult(src.path, fs, src.n_samples, n_frames, stream.max_steps_per_sample, stream.steps_per_sample,
                      top, written, pooled, float(amplitude_to_db_spl(np.sqrt(2.0) * rms)), active, float(rtol),
                      stream.arithmetic)


__all__ = ["FileResult", "listen_file"]
