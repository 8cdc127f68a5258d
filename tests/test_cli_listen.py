"""``hopfcochlea listen``: a sound file in, a Dataset, a cochleagram and a summary out; every bad input one line,
exit code 2 and no file written."""

import json

import numpy as np
import pytest
import soundfile as sf

from hopfcochlea import Waveform, single_tone_response
from hopfcochlea.io import open_dataset

from .test_cli_io import run

FS = 16000


@pytest.fixture()
def sine_wav(tmp_path):
    path = tmp_path / "sine.wav"
    Waveform.tone(1000.0, 60.0, 0.6, FS, ramp_s=0.01).write(path, full_scale_db=100.0)
    return path


def test_listen_writes_the_dataset_the_cochleagram_and_a_summary(tmp_path, sine_wav, capsys):
    out, png = tmp_path / "r.nc", tmp_path / "r.png"
    code, stdout, err = run(["listen", str(sine_wav), "--n", "12", "--low-hz", "300", "--high-hz", "6000",
                             "--chains", "3", "--out", str(out), "--plot", str(png), "--json", "--full-rate"], capsys)
    assert code == 0, err
    rec = json.loads(stdout)
    assert rec["n"] == 12 and rec["duration_s"] == pytest.approx(0.6) and rec["sample_rate_hz"] == FS
    # the measured level: the sine's 60 dB SPL less its two 10 ms raised-cosine ramps (mean power 3/8 of the sine's
    # over each ramp: 0.58 s at full power + 0.02 s at 3/8)
    assert rec["input_level_db"] == pytest.approx(60.0 + 10 * np.log10((0.58 + 0.02 * 3 / 8) / 0.6), abs=1e-3)
    assert rec["input_active_level_db"] == pytest.approx(Waveform.read(sine_wav).active_level_db(), abs=1e-9)
    assert rec["input_active_level_db"] == pytest.approx(60.0, abs=0.1)
    ds = open_dataset(out)
    assert ds.response.dims == ("time", "oscillator") and np.iscomplexobj(ds.response.values)
    assert png.stat().st_size > 10_000
    # the file's sine at 60 dB SPL (full scale 100 dB SPL) is the paper's tone: the exact cascade
    from hopfcochlea import Cochlea

    c = Cochlea.greenwood(12, 300.0, 6000.0, chains=3)
    exact = single_tone_response(c, freq_hz=1000.0, level_db=60.0).amplitude.values
    settled = ds.envelope.isel(time=slice(-1600, -800)).mean("time").values
    np.testing.assert_allclose(settled, exact, rtol=1e-4)


def test_a_looser_rtol_takes_fewer_steps(sine_wav, capsys):
    """``--rtol`` reaches the engine: 1e-2 takes fewer than half the steps per sample of 1e-4, and without it the
    run is the one at ``SOUND_RTOL`` (its accuracy: ``test_listen.test_a_looser_rtol_takes_longer_steps_and_
    stays_within_it`` and ``test_the_default_tolerance_keeps_the_listen_envelope_within_1e_3``)."""
    from hopfcochlea.sound.plan import SOUND_RTOL

    steps = {}
    for rtol in ("1e-4", "1e-2", None):
        code, stdout, err = run(["listen", str(sine_wav), "--n", "12", "--low-hz", "300", "--high-hz", "6000",
                                 "--chains", "3", "--json", *(["--rtol", rtol] if rtol else [])], capsys)
        assert code == 0, err
        steps[rtol] = json.loads(stdout)["steps_per_sample"]
    assert steps["1e-2"] < 0.5 * steps["1e-4"]
    assert SOUND_RTOL == 1e-4 and steps[None] == steps["1e-4"]


def _bad(tmp_path, kind):
    p = tmp_path / "in.wav"
    if kind == "missing":
        return tmp_path / "nope.wav"
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "corrupt":
        Waveform.tone(1000.0, 60.0, 0.1, FS).write(p)
        p.write_bytes(p.read_bytes()[:30])
    elif kind == "not audio":
        p.write_text("hello, this is text")
    elif kind == "nan":
        sf.write(p, np.r_[0.0, np.nan, np.full(100, 0.1)], FS, subtype="FLOAT")
    elif kind in ("zeros",):
        sf.write(p, np.zeros(1000), FS, subtype="FLOAT")
    elif kind == "stereo":
        sf.write(p, np.zeros((1000, 2)) + 0.1, FS, subtype="FLOAT")
    elif kind == "no samples":
        sf.write(p, np.zeros(0), FS, subtype="FLOAT")
    elif kind == "tiny":
        sf.write(p, np.full(10, 0.01), FS, subtype="FLOAT")
    elif kind == "cut flac":  # the header declares more samples than the file holds
        p = tmp_path / "in.flac"
        Waveform.tone(1000.0, 60.0, 0.5, FS).write(p, full_scale_db=100.0)
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    else:
        Waveform.tone(1000.0, 60.0, 0.1, FS).write(p, full_scale_db=100.0)
    return p


@pytest.mark.parametrize(("kind", "extra", "says"), [
    ("missing", [], "no such file"), ("empty", [], "not a readable audio file"),
    ("corrupt", [], "in.wav"), ("not audio", [], "not a readable audio file"),
    ("nan", [], "non-finite"), ("zeros", ["--level-db", "60"], "all zeros"), ("no samples", [], "no samples"),
    ("stereo", [], "--channel: "), ("stereo", [], "2 channels; choose one of 0..1, or 'mean'"),
    ("stereo", ["--channel", "5"], "channel"),
    ("good", ["--level-db", "200"], "--level-db: at 200 dB SPL the sound's peak level"),
    ("good", ["--level-db", "nan"], "finite"),
    ("good", ["--n", "0"], "--n"), ("good", ["--cf-map", "bark"], "cf-map"),
    ("good", ["--low-hz", "5000", "--high-hz", "100"], "low"),
    ("good", ["--level-db", "60", "--full-scale-db", "100"], "one of them"),
    ("good", ["--output-rate-hz", "30000"], "--output-rate-hz"),
    ("good", ["--output-rate-hz", "0"], "--output-rate-hz"),
    ("tiny", ["--output-rate-hz", "100"], "no output"), ("cut flac", [], "in.flac"),
    ("good", ["--cf-map", "paper"], "--n: does not apply to --cf-map paper"),
    ("good", ["--rtol", "0.1"], "--rtol"), ("good", ["--rtol", "nan"], "--rtol"),
])
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path, capsys, kind, extra, says):
    out, png = tmp_path / "o.nc", tmp_path / "o.png"
    code, _, err = run(["listen", str(_bad(tmp_path, kind)), "--n", "8", "--low-hz", "300", "--high-hz", "5000",
                        "--chains", "2", *extra, "--out", str(out), "--plot", str(png)], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("hopfcochlea: error:"), err
    assert says in lines[0], lines[0]
    assert not out.exists() and not png.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_an_output_that_is_a_folder_is_refused_before_the_run(tmp_path, sine_wav, capsys):
    (tmp_path / "r.nc").mkdir()
    code, _, err = run(["listen", str(sine_wav), "--n", "4", "--chains", "2", "--low-hz", "300", "--high-hz",
                        "5000", "--out", str(tmp_path / "r.nc")], capsys)
    assert code == 2 and err.count("\n") == 1 and "--out" in err and "folder" in err, err


def test_the_default_highest_cf_follows_the_file(tmp_path, capsys):
    """An 11 025 Hz file: the default cochlea's highest CF is 0.45 fs = 4961 Hz, not 20 kHz (none above Nyquist)."""
    p = tmp_path / "low.wav"
    Waveform.tone(1000.0, 60.0, 0.05, 11025.0).write(p, full_scale_db=100.0)
    code, stdout, err = run(["listen", str(p), "--n", "20", "--chains", "2", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(stdout)
    assert rec["cf_hz_range"][1] == pytest.approx(0.45 * 11025.0) and rec["highest_cf_follows_the_file"]
    code, stdout, err = run(["listen", str(p), "--n", "20", "--chains", "2", "--high-hz", "5500", "--json"], capsys)
    assert code == 0 and json.loads(stdout)["cf_hz_range"][1] == pytest.approx(5500.0)


def test_the_default_output_is_the_envelope_at_a_cochleagrams_rate(tmp_path, sine_wav, capsys):
    """Without options ``listen`` stores the block-RMS envelope at 1 kHz, not the full-rate complex response; a
    round rate that does not divide the sample rate is accepted (1 kHz at 44.1 kHz)."""
    out = tmp_path / "e.nc"
    code, _, err = run(["listen", str(sine_wav), "--n", "6", "--chains", "2", "--out", str(out)], capsys)
    assert code == 0, err
    ds = open_dataset(out)
    assert "response" not in ds and ds.attrs["output_rate_hz"] == 1000.0
    assert ds.sizes["time"] == int(0.6 * 1000)  # 0.6 s of sound, 16 samples per frame
    p = tmp_path / "cd.wav"
    Waveform.tone(1000.0, 60.0, 0.05, 44100.0).write(p, full_scale_db=100.0)
    code, _, err = run(["listen", str(p), "--n", "6", "--chains", "2", "--out", str(tmp_path / "cd.nc")], capsys)
    assert code == 0, err
    assert open_dataset(tmp_path / "cd.nc").sizes["time"] == 50  # 2205 samples: 50 frames of 44 or 45


def test_the_default_cochlea_follows_the_file_at_both_ends(tmp_path, capsys):
    """At 44.1 kHz the analytic filter's edge is fs / 2000 = 22.05 Hz: the default cochlea starts there (not at
    20 Hz, which the filter removes), so the default command warns of nothing; the highest CF is 0.45 fs. The JSON
    says the tolerance and the arithmetic (float64, or float32 lanes with --precision single)."""
    path = tmp_path / "tone.wav"
    Waveform.tone(1000.0, 60.0, 0.2, 44100.0).write(path, full_scale_db=100.0)
    code, stdout, err = run(["listen", str(path), "--json"], capsys)
    assert code == 0 and "warning" not in err, err
    rec = json.loads(stdout)
    assert rec["cf_hz_range"] == pytest.approx([22.05, 0.45 * 44100.0])
    assert rec["rtol"] == 1e-4 and rec["arithmetic"] == "float64"
    code, stdout, err = run(["listen", str(path), "--json", "--precision", "single"], capsys)
    assert code == 0 and json.loads(stdout)["arithmetic"].startswith("float32")


def test_a_silent_file_has_no_peak_level_in_db(tmp_path, capsys):
    """Silence leaves every oscillator at rest: the JSON's peak levels are null (no dB value exists, and JSON has
    no -inf), the summary says so, and a tone's largest peak is the largest over the oscillators, in dB re 1e-4."""
    silent = tmp_path / "silence.wav"
    sf.write(silent, np.zeros(4410), 44100)
    code, stdout, err = run(["listen", str(silent), "--json"], capsys)
    rec = json.loads(stdout)
    assert code == 0 and max(rec["peak_envelope"]) == 0.0 and set(rec["peak_envelope_db"]) == {None}
    code, stdout, err = run(["listen", str(silent)], capsys)
    assert code == 0 and "every envelope zero (silence)" in stdout
    tone = tmp_path / "tone.wav"
    Waveform.tone(1000.0, 60.0, 0.1, 44100.0).write(tone, full_scale_db=100.0)
    code, stdout, err = run(["listen", str(tone), "--json"], capsys)
    rec = json.loads(stdout)
    top = max(rec["peak_envelope_db"])
    assert top == pytest.approx(20 * np.log10(max(rec["peak_envelope"]) / 1e-4)) and top > 0


def test_output_names_say_what_they_hold(tmp_path, capsys):
    """``--out`` writes netCDF and ``--plot`` a PNG: a name that says otherwise is refused before anything runs
    (exit 2, nothing written); the JSON states the envelope's rate (null for the full-rate response)."""
    path = tmp_path / "tone.wav"
    Waveform.tone(1000.0, 60.0, 0.05, 16000.0).write(path, full_scale_db=100.0)
    for option, name in (("--out", "r.txt"), ("--plot", "r.jpg")):
        code, _, err = run(["listen", str(path), "--n", "6", "--chains", "2", option, str(tmp_path / name)], capsys)
        assert code == 2 and option in err and not (tmp_path / name).exists()
    code, stdout, _ = run(["listen", str(path), "--n", "6", "--chains", "2", "--json"], capsys)
    assert code == 0 and json.loads(stdout)["output_rate_hz"] == 1000.0
    code, stdout, _ = run(["listen", str(path), "--n", "6", "--chains", "2", "--json", "--full-rate"], capsys)
    assert code == 0 and json.loads(stdout)["output_rate_hz"] is None
