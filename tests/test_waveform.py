"""Sampled sounds: calibration against the paper's level convention, audio files, generators, bad input."""

import numpy as np
import pytest
import soundfile as sf
from scipy import signal

from hopfcochlea import InputError, Waveform


def test_a_sine_at_a_level_is_the_papers_tone_of_that_level():
    """RMS level L dB SPL <=> peak 1e-4 10^(L/20), the amplitude of the paper's tone (Sec. II)."""
    w = Waveform.tone(1000.0, 60.0, 0.1, 48000.0, ramp_s=0.0)
    assert np.max(np.abs(w.samples)) == pytest.approx(0.1, rel=1e-6)
    assert w.level_db == pytest.approx(60.0, abs=1e-9)
    raw = Waveform(np.sin(2 * np.pi * 1000.0 * np.arange(4800) / 48000.0), 48000.0)
    np.testing.assert_allclose(raw.at_level(30.0).samples, raw.samples * 1e-4 * 10**1.5, rtol=1e-12)
    np.testing.assert_allclose(raw.at_full_scale(80.0).samples, raw.samples, rtol=1e-12)  # 80 dB SPL: peak 1


def test_files_round_trip_and_channels(tmp_path):
    fs = 16000
    t = np.arange(1600) / fs
    stereo = np.stack([0.5 * np.sin(2 * np.pi * 440 * t), 0.25 * np.sin(2 * np.pi * 880 * t)], axis=1)
    sf.write(tmp_path / "s.wav", stereo, fs, subtype="FLOAT")
    with pytest.raises(InputError, match="2 channels"):
        Waveform.read(tmp_path / "s.wav")
    # read uncalibrated: a digital full-scale sine is 100 dB SPL, i.e. peak 1e-4 * 10^(100/20) = 10
    np.testing.assert_allclose(Waveform.read(tmp_path / "s.wav", channel=1).samples, 10 * stereo[:, 1], atol=1e-6)
    np.testing.assert_allclose(Waveform.read(tmp_path / "s.wav", channel="mean").samples, 10 * stereo.mean(1),
                               atol=1e-6)
    with pytest.raises(InputError, match="channel: 2 is not one of 0..1"):
        Waveform.read(tmp_path / "s.wav", channel=2)
    w = Waveform.tone(500.0, 70.0, 0.05, fs)
    w.write(tmp_path / "t.wav", full_scale_db=100.0)
    back = Waveform.read(tmp_path / "t.wav").at_full_scale(100.0)
    np.testing.assert_allclose(back.samples, w.samples, rtol=1e-6, atol=1e-12)


def test_one_calibration_convention_for_files(tmp_path):
    """``Waveform.read`` calibrates as the command line and ``listen_file`` do: full scale = 100 dB SPL unless told
    otherwise, and the Waveform says so; rescaling is relative to the full scale it was read at."""
    fs = 8000
    x = 0.5 * np.sin(2 * np.pi * 440 * np.arange(800) / fs)  # a sine at half of full scale: 100 - 6.02 dB SPL
    sf.write(tmp_path / "h.wav", x, fs, subtype="FLOAT")
    w = Waveform.read(tmp_path / "h.wav")
    assert w.full_scale_db == 100.0
    assert w.level_db == pytest.approx(100.0 + 20 * np.log10(0.5), abs=1e-4)
    assert Waveform.read(tmp_path / "h.wav", full_scale_db=90.0).level_db == pytest.approx(90 + 20 * np.log10(0.5),
                                                                                          abs=1e-4)
    quiet = Waveform.read(tmp_path / "h.wav", level_db=40.0)
    assert quiet.level_db == pytest.approx(40.0, abs=1e-9)
    assert quiet.full_scale_db == pytest.approx(40.0 - 20 * np.log10(0.5), abs=1e-4)
    np.testing.assert_allclose(w.at_full_scale(80.0).samples, x, atol=1e-7)  # 80 dB SPL: full scale = amplitude 1
    np.testing.assert_allclose(quiet.at_full_scale(100.0).samples, w.samples, rtol=1e-6)
    quiet.write(tmp_path / "back.wav")  # written back at the full scale it was read at
    np.testing.assert_allclose(sf.read(tmp_path / "back.wav")[0], x, atol=1e-7)
    with pytest.raises(InputError, match="give one of them"):
        Waveform.read(tmp_path / "h.wav", level_db=40.0, full_scale_db=90.0)


@pytest.mark.parametrize("content", [None, b"", b"RIFF\x00\x00\x00\x00WAVEfmt garbage", b"not audio at all"])
def test_unreadable_files_are_one_clear_error(tmp_path, content):
    path = tmp_path / "bad.wav"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(InputError, match="bad.wav"):
        Waveform.read(path)


@pytest.mark.parametrize(("samples", "fs", "field"), [([], 8000.0, "empty"), ([0.0, np.nan], 8000.0, "non-finite"),
                                                      ([0.0, np.inf], 8000.0, "non-finite"), ([0.0], 0.0, "sample"),
                                                      ([0.0], -1.0, "sample"), ([[0.0, 1.0]], 8000.0, "1-D"),
                                                      (np.array([0.0, 1j]), 8000.0, "complex")])
def test_bad_samples(samples, fs, field):
    with pytest.raises(InputError, match=field):
        Waveform(samples, fs)


def test_ramps_longer_than_the_sound_are_refused():
    """Two 5 ms ramps fit a 10 ms tone exactly; on an 8 ms one they would overlap and the tone would never reach
    its level, so they are refused, naming the longest ramp that fits."""
    assert Waveform.tone(1000.0, 60.0, 0.01, 16000.0).n_samples == 160
    with pytest.raises(InputError, match="ramp_s: two ramps of 0.005 s are longer than the sound"):
        Waveform.tone(1000.0, 60.0, 0.008, 16000.0)


def test_silence_cannot_be_calibrated_and_levels_must_be_finite():
    with pytest.raises(InputError, match="all zeros"):
        Waveform(np.zeros(100), 8000.0).at_level(60.0)
    with pytest.raises(InputError, match="finite"):
        Waveform(np.ones(100), 8000.0).at_level(np.nan)
    with pytest.raises(InputError, match="Nyquist"):
        Waveform.tone(5000.0, 60.0, 0.1, 8000.0)


def test_noise_is_seeded_calibrated_and_coloured():
    fs = 32000.0
    a = Waveform.noise(50.0, 2.0, fs, seed=3)
    assert a.level_db == pytest.approx(50.0, abs=1e-9)
    np.testing.assert_array_equal(a.samples, Waveform.noise(50.0, 2.0, fs, seed=3).samples)
    assert not np.array_equal(a.samples, Waveform.noise(50.0, 2.0, fs, seed=4).samples)
    for color, slope in (("white", 0.0), ("pink", -1.0)):  # power spectral density ~ f^slope (scipy's Welch)
        f, p = signal.welch(Waveform.noise(50.0, 4.0, fs, color=color).samples, fs, nperseg=4096)
        band = (f > 100) & (f < 10000)
        assert np.polyfit(np.log10(f[band]), np.log10(p[band]), 1)[0] == pytest.approx(slope, abs=0.1)


def test_clicks_sums_and_concatenation():
    c = Waveform.click(80.0, 0.01, 10000.0, delay_s=0.002)
    assert np.flatnonzero(c.samples).tolist() == [20] and c.samples[20] == pytest.approx(1e-4 * 10**4)
    two = Waveform.tone(1000.0, 40.0, 0.02, 10000.0) + Waveform.tone(2000.0, 60.0, 0.01, 10000.0)
    assert two.n_samples == 200
    both = Waveform.concat([c, two])
    assert both.n_samples == 300 and both.duration_s == pytest.approx(0.03)
    with pytest.raises(InputError, match="sample rates differ"):
        c + Waveform.tone(1000.0, 40.0, 0.01, 8000.0)


def test_peak_and_active_levels():
    """A click is given in peak-equivalent SPL, which ``peak_level_db`` reads back; a ramped tone in silence has
    its steady part's level as ``active_level_db`` (its RMS over the whole waveform is lower)."""
    click = Waveform.click(60.0, 0.1, 16000.0, delay_s=0.01)
    assert click.peak_level_db == pytest.approx(60.0, abs=1e-12) and click.level_db < 35.0
    fs = 16000.0
    tone = Waveform.tone(1000.0, 40.0, 0.5, fs, ramp_s=0.02)
    padded = Waveform.concat([Waveform(np.zeros(8000), fs), tone, Waveform(np.zeros(8000), fs)])
    assert padded.level_db == pytest.approx(40.0 + 10 * np.log10((0.46 + 0.04 * 3 / 8) / 1.5), abs=2e-3)
    assert padded.active_level_db() == pytest.approx(40.0, abs=0.1)  # (blocks straddling the ramps count)
    assert tone.peak_level_db == pytest.approx(40.0, abs=1e-9)
