"""``hopfcochlea listen``: a sound file through the cochlea, as a Dataset, a cochleagram and a summary."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from .app import app, json_text
from .options import JSON_OPT, named


class CfMap(StrEnum):
    greenwood = "greenwood"
    geometric = "geometric"
    paper = "paper"


class Precision(StrEnum):
    double = "double"
    single = "single"


#: listen_file's argument names in its errors, as the options of this command
OPTION_NAMES = {"level_db": "--level-db", "full_scale_db": "--full-scale-db", "output_rate_hz": "--output-rate-hz",
                "channel": "--channel", "out": "--out", "level_db and full_scale_db": "--level-db and --full-scale-db",
                "rtol": "--rtol", "precision": "--precision"}


def _channel(text: str | None):
    if text is None or text == "mean":
        return text
    try:
        return int(text)
    except ValueError:
        raise InputError(f"--channel: an index or 'mean', got {text!r}") from None


#: The default highest CF: 20 kHz, or 0.45 of the file's sample rate if that is lower (sections above the
#: Nyquist frequency hear nothing at their CF: an 11 025 Hz file through CFs to 20 kHz had 27 such sections, 76
#: steps per sample against 9, and ~80 dB of pass-through at the top of its cochleagram).
HIGHEST_CF_HZ, HIGHEST_CF_OF_FS = 20000.0, 0.45


def _header_rate(path: Path) -> float | None:
    """The file's sample rate from its header, or None if it cannot be read (the reader says why later)."""
    import soundfile as sf

    try:
        return float(sf.info(str(path)).samplerate)
    except Exception:
        return None


def _default_high_hz(rate: float | None) -> float:
    """``HIGHEST_CF_HZ``, capped at ``HIGHEST_CF_OF_FS`` of the file's sample ``rate`` (None: unknown)."""
    return HIGHEST_CF_HZ if rate is None else min(HIGHEST_CF_HZ, HIGHEST_CF_OF_FS * rate)


#: The lowest CF unless told (Hz), raised to the analytic filter's lower edge where that lies higher.
LOWEST_CF_HZ = 20.0


def _default_low_hz(rate: float | None) -> float:
    """``LOWEST_CF_HZ``, or the analytic filter's default lower edge for the file's sample ``rate`` where that is
    higher (fs / 2000: 22.05 Hz at 44.1 kHz), so that the default cochlea has no CF the filter removes."""
    from ..sound.analytic import default_low_hz

    return LOWEST_CF_HZ if rate is None else max(LOWEST_CF_HZ, default_low_hz(rate))


#: The envelope's default rate: a cochleagram's (1 ms frames), or the file's sample rate if that is lower.
OUTPUT_RATE_HZ = 1000.0


def _default_output_rate(rate: float | None) -> float | None:
    """``OUTPUT_RATE_HZ``, or None (the full rate) for a file sampled at or below it."""
    return None if rate is not None and rate <= OUTPUT_RATE_HZ else OUTPUT_RATE_HZ


def _cochlea(cf_map: CfMap, n: int | None, low_hz: float | None, high_hz: float | None, chains: int | None,
             mu: float | None, default_high_hz: float = HIGHEST_CF_HZ, default_low_hz: float = LOWEST_CF_HZ):
    import numpy as np

    from ..model import Cochlea, interleaved

    if cf_map is CfMap.paper:  # the paper's chain is fixed: an option that would change it is refused, not ignored
        given = [name for name, v in (("--n", n), ("--low-hz", low_hz), ("--high-hz", high_hz),
                                      ("--chains", chains), ("--mu", mu)) if v is not None]
        if given:
            raise InputError(f"{given[0]}: does not apply to --cf-map paper (the paper's 10-oscillator chain); "
                             "leave it out or choose --cf-map greenwood|geometric")
        return Cochlea.paper()
    n = 100 if n is None else n
    low_hz = default_low_hz if low_hz is None else low_hz
    high_hz = default_high_hz if high_hz is None else high_hz
    chains = 10 if chains is None else chains
    mu = -0.05 if mu is None else mu
    if cf_map is CfMap.greenwood:
        return named(lambda: Cochlea.greenwood(n, low_hz, high_hz, mu=mu, chains=chains),
                     {"n": "--n", "chains": "--chains", "low_hz": "--low-hz", "high_hz": "--high-hz", "mu": "--mu"})
    if not (np.isfinite(low_hz) and np.isfinite(high_hz) and 0 < low_hz < high_hz):
        raise InputError(f"--low-hz, --high-hz: need 0 < low < high, got {low_hz!r}, {high_hz!r}")
    if int(n) < 1:
        raise InputError(f"--n: need an integer >= 1, got {n!r}")
    if not 1 <= int(chains) <= int(n):
        raise InputError(f"--chains: need an integer in 1..--n ({n}), got {chains!r}")
    cf = np.geomspace(high_hz, low_hz, int(n))
    return Cochlea(cf_rad_s=2 * np.pi * cf, mu=mu, feeds=interleaved(int(n), int(chains)))


@app.command()
def listen(
    path: Annotated[Path, typer.Argument(help="a WAV, FLAC or OGG file")],
    level_db: Annotated[float | None, typer.Option("--level-db", help="scale to this RMS level, dB SPL")] = None,
    full_scale_db: Annotated[float | None, typer.Option("--full-scale-db", help="level of a digital full-scale "
                                                       "sine, dB SPL [default: 100]")] = None,
    channel: Annotated[str | None, typer.Option("--channel", help="channel index or 'mean' (multichannel)")] = None,
    n: Annotated[int | None, typer.Option("--n", help="number of oscillators [default: 100]")] = None,
    cf_map: Annotated[CfMap, typer.Option("--cf-map", case_sensitive=False, help="CF map (paper: the paper's "
                                          "chain, which the options below do not change)")] = CfMap.greenwood,
    low_hz: Annotated[float | None, typer.Option("--low-hz", help="lowest CF, Hz [default: 20, or the analytic "
                                                 "filter's edge fs / 2000 where higher: 22.05 at 44.1 kHz]")] = None,
    high_hz: Annotated[float | None, typer.Option("--high-hz", help="highest CF, Hz [default: 20000, or 0.45 of "
                                                  "the file's sample rate if lower]")] = None,
    chains: Annotated[int | None, typer.Option("--chains", help="interleaved chains (oscillator j fed by j - K) "
                                               "[default: 10]")] = None,
    mu: Annotated[float | None, typer.Option("--mu", help="bifurcation parameter (> 0: self-oscillating, allowed) "
                                             "[default: -0.05]")] = None,
    output_rate_hz: Annotated[float | None, typer.Option("--output-rate-hz", help="envelope as block RMS at this "
                                                         "rate, any up to the sample rate [default: 1000, a "
                                                         "cochleagram's]")] = None,
    full_rate: Annotated[bool, typer.Option("--full-rate", help="store the complex response z_j(t) at the sample "
                                            "rate instead of the envelope")] = False,
    rtol: Annotated[float, typer.Option("--rtol", help="relative tolerance of the integration, 1e-10..1e-2 "
                                        "(looser is faster: the step grows as rtol^(1/4))")] = 1e-4,
    precision: Annotated[Precision, typer.Option("--precision", case_sensitive=False,
                                                 help="double, or single: float32 lanes for interleaved chains, "
                                                 "1.3-1.8x faster, rounding to ~1e-7 of the loudest response "
                                                 "(places 60-80 dB below it off by 1e-4 to 7e-3)")] = Precision.double,
    out: Annotated[Path | None, typer.Option("--out", help="netCDF file of the result")] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="PNG cochleagram")] = None,
    as_json: JSON_OPT = False,
) -> None:
    """Put a sound through the cochlea: the response of every oscillator over time (paper Eq. 1 driven by the
    sound's analytic signal), a cochleagram and a summary."""
    from ..sound.streaming import listen_file
    from ..units import amplitude_to_db_spl
    from .app import check_writable

    for target, option, kinds, kind in ((out, "--out", (".nc", ".nc4", ".cdf"), "netCDF"),
                                        (plot, "--plot", (".png",), "a PNG")):
        if target is not None:
            if target.suffix.lower() not in kinds:  # (a .txt or .csv name would hold netCDF or PNG bytes)
                raise InputError(f"{option}: the file is {kind}; name it {' or '.join(kinds)} (got {target.name!r})")
            check_writable(target.parent if str(target.parent) else Path("."))
    if full_rate and output_rate_hz is not None:
        raise InputError("--full-rate and --output-rate-hz: give one of them")
    rate = _header_rate(path)  # the defaults that follow the file, from one read of its header
    if not full_rate and output_rate_hz is None:
        output_rate_hz = _default_output_rate(rate)
    top = _default_high_hz(rate)
    cochlea = _cochlea(cf_map, n, low_hz, high_hz, chains, mu, top, _default_low_hz(rate))
    capped = high_hz is None and cf_map is not CfMap.paper and top < HIGHEST_CF_HZ
    res = named(lambda: listen_file(path, cochlea, channel=_channel(channel), level_db=level_db,
                                    full_scale_db=full_scale_db, output_rate_hz=output_rate_hz, out=out,
                                    progress=_long_sound(path), rtol=rtol,
                                    precision=Precision(precision).value), OPTION_NAMES)
    written = [res.written] if res.written is not None else []
    if plot is not None:
        from ..experiments.render import render_png
        from ..sound import cochleagram

        written.append(render_png(cochleagram.plot, (res.pooled.dataset(), res.pooled.waveform(),
                                                     f"{path.name}: {cochlea.n} oscillators"), plot))
    peak_env = res.peak_envelope
    record = {"file": str(path), "duration_s": res.duration_s, "sample_rate_hz": res.sample_rate_hz,
              "input_level_db": res.level_db, "input_active_level_db": res.active_level_db, "n": cochlea.n,
              "highest_cf_follows_the_file": bool(capped),
              "cf_hz_range": [float(cochlea.cf_hz.min()), float(cochlea.cf_hz.max())],
              "max_steps_per_sample": res.max_steps_per_sample, "steps_per_sample": res.steps_per_sample,
              "rtol": res.rtol, "arithmetic": res.arithmetic, "output_rate_hz": output_rate_hz,
              "peak_envelope": peak_env.tolist(),
              # null where an oscillator never moved (silence): no dB value exists, and JSON has no -inf
              "peak_envelope_db": [amplitude_to_db_spl(e) if e > 0 else None for e in peak_env],
              "units": {"peak_envelope": "input amplitude units (0 dB SPL = 1e-4)",
                        "peak_envelope_db": "dB re 1e-4 (null: zero)",
                        "input_level_db": "dB SPL, the RMS of the whole file (ramps and silence included) as a sine's",
                        "input_active_level_db": "dB SPL, the same over the 10 ms blocks within 10 dB of the loudest",
                        "duration_s": "s", "sample_rate_hz": "Hz", "cf_hz_range": "Hz",
                        "output_rate_hz": "Hz, the envelope's block RMS (null: the full-rate response)"},
              "written": [str(p) for p in written]}
    if as_json:
        typer.echo(json_text(record))
    else:
        typer.echo(f"{path.name}: {res.duration_s:.3g} s at {res.sample_rate_hz:g} Hz, {res.level_db:.2f} dB SPL (the "
                   f"RMS of the whole file; its active part {res.active_level_db:.2f}), through {cochlea.n} "
                   f"oscillators ({record['cf_hz_range'][0]:.4g}-{record['cf_hz_range'][1]:.4g} Hz"
                   f"{', the highest 0.45 of the sample rate' if capped else ''}), "
                   f"{res.steps_per_sample:.2f} steps per sample (at most {res.max_steps_per_sample}) at rtol "
                   f"{res.rtol:g} in {res.arithmetic.split(' (')[0]}; "
                   + (f"largest peak envelope {amplitude_to_db_spl(peak_env.max()):.1f} dB re 1e-4"
                      if peak_env.max() > 0 else "every envelope zero (silence)"))
        for p in written:
            typer.echo(f"wrote {p}")


def _long_sound(path: Path) -> bool:
    """A progress bar for sounds of 3 s or more (the header says how long)."""
    import soundfile as sf

    try:
        return sf.info(str(path)).duration >= 3.0
    except Exception:
        return False  # (the reader says what is wrong with the file)
