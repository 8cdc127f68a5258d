"""Any sound through the cochlea: a sampled sine reproduces the paper's tone, chunking changes nothing, and the
two-tone and impulse responses agree with the steady-state solvers and the linear chain."""

import numpy as np
import pytest

from hopfcochlea import Cochlea, InputError, Stream, TwoTone, Waveform, run, single_tone_response, steady_state

FS = 16000.0


def _tree() -> Cochlea:
    """A cochlea that is not layered chains (two branches from one basal section): the engine's generic kernel."""
    cf = 2 * np.pi * np.array([6000.0, 3000.0, 2500.0, 1500.0, 1200.0, 700.0])
    return Cochlea(cf_rad_s=cf, mu=-0.05, feeds=[-1, 0, 0, 1, 2, 3])


@pytest.mark.parametrize("model", ["paper", "greenwood", "interleaved", "tree"])
@pytest.mark.parametrize("level", [20.0, 80.0])
def test_a_sine_from_a_wav_file_settles_at_the_exact_cascade(tmp_path, model, level):
    """The analytic input of a sampled sine is the paper's tone: every oscillator's |z| settles at the exact
    single-tone response (1e-4 relative)."""
    c, j = {"paper": (Cochlea.paper(), 4), "greenwood": (Cochlea.greenwood(12, 300.0, 6000.0, chains=3), 6),
            "interleaved": (Cochlea.greenwood(30, 100.0, 6000.0, chains=10), 14), "tree": (_tree(), 3)}[model]
    f = float(c.cf_hz[j])
    Waveform.tone(f, level, 1.5, FS, ramp_s=0.01).write(tmp_path / "sine.wav", full_scale_db=100.0)
    ds = run(c, Waveform.read(tmp_path / "sine.wav").at_full_scale(100.0))
    exact = single_tone_response(c, freq_hz=f, level_db=level).amplitude.values
    settled = ds.envelope.isel(time=slice(-1600, -800)).mean("time").values
    np.testing.assert_allclose(settled, exact, rtol=1e-4)
    assert ds.response.dims == ("time", "oscillator") and ds.sizes["time"] == 24000
    np.testing.assert_allclose(ds.time_s.values[[0, -1]], [0.0, 23999 / FS])


def _feed(stream: Stream, samples: np.ndarray, sizes) -> list:
    """``stream``'s outputs for ``samples`` fed in chunks of ``sizes`` (the rest in one chunk), then ``finish()``."""
    parts, start = [], 0
    for n in sizes:
        if start >= samples.size:
            break
        parts.append(stream.process(samples[start : start + n]))
        start += n
    if start < samples.size:
        parts.append(stream.process(samples[start:]))
    return parts + [stream.finish()]


def _round_off(stream: Stream) -> float:
    """Relative round-off of ``stream``'s lanes: a chunk boundary changes the analytic filter's sums in their last
    bits, which float32 lanes (``precision="single"``) carry as ~1e-7 of the largest response."""
    return 1e-6 if stream.arithmetic.startswith("float32") else 1e-12


def _full(c: Cochlea, w: Waveform, generic: bool) -> np.ndarray:
    """The one-shot full-rate response of ``run``'s stream, through the generic kernel if ``generic``."""
    from hopfcochlea.sound.listen import peak_db

    stream = Stream(c, w.sample_rate_hz, peak_db=peak_db(w))
    if generic:
        stream._state["layers"] = 0
    return np.concatenate([stream.process(w.samples).response.values, stream.finish().response.values])


def test_any_chunking_equals_the_one_shot_run():
    c = Cochlea.greenwood(8, 200.0, 5000.0, chains=2)
    w = Waveform.tone(1000.0, 60.0, 0.05, FS) + Waveform.noise(40.0, 0.05, FS, seed=1)
    from hopfcochlea.sound.listen import peak_db

    one = run(c, w)
    stream = Stream(c, FS, peak_db=peak_db(w))  # what run() declares
    parts = _feed(stream, w.samples, [1, 1, 2, *np.random.default_rng(0).integers(1, 200, 400)])
    z = np.concatenate([p.response.values for p in parts])
    tol = _round_off(stream)
    np.testing.assert_allclose(z, one.response.values, rtol=tol, atol=tol * np.abs(one.response.values).max())
    t = np.concatenate([p.time_s.values for p in parts])
    np.testing.assert_array_equal(t, one.time_s.values)


@pytest.mark.parametrize(("precision", "atol"), [("double", 1e-12), ("single", 1e-6)])
def test_the_layered_kernel_is_the_generic_one(precision, atol):
    """Interleaved chains go through ``solvers.wavefront`` (vectorised over the layers); at one rate for every
    layer the generic complex-valued kernel of ``solvers.chain`` (double precision) takes the same steps and gives
    the same numbers: to round-off in float64 lanes, to single precision's rounding in float32 ones (8e-8 of the
    largest measured)."""
    from hopfcochlea.sound.listen import peak_db

    c = Cochlea.greenwood(22, 100.0, 7000.0, chains=4)  # a partial last layer
    w = Waveform.noise(75.0, 0.08, FS, seed=3) + Waveform.click(90.0, 0.08, FS, delay_s=0.03)
    fast = Stream(c, FS, peak_db=peak_db(w), precision=precision)
    slow = Stream(c, FS, peak_db=peak_db(w), precision=precision)
    assert fast._state["layers"] == 4 and not fast._state["multirate"]
    slow._state["layers"] = 0
    out = fast.process(w.samples)
    assert out.attrs["arithmetic"].startswith("float32" if precision == "single" else "float64")
    a = np.concatenate([out.response.values, fast.finish().response.values])
    b = np.concatenate([slow.process(w.samples).response.values, slow.finish().response.values])
    assert fast.steps_per_sample == slow.steps_per_sample > 1
    np.testing.assert_allclose(a, b, rtol=0, atol=atol * np.abs(b).max())


def test_two_tones_from_a_wav_file_match_the_steady_state(tmp_path):
    """A two-tone WAV (probe at a CF, suppressor at r = 0.5): demodulated over whole beat periods at the end of the
    sound, the probe and suppressor components equal harmonic balance's (1e-4 relative)."""
    c = Cochlea.from_hz([4000.0, 2000.0, 1000.0, 500.0, 250.0, 125.0])
    fp, fs_ = 1000.0, 500.0  # the beat period is 32 samples: demodulation over whole periods is exact
    Waveform.tones([fp, fs_], [50.0, 60.0], 1.0, FS, ramp_s=0.01).write(tmp_path / "two.wav", full_scale_db=100.0)
    ds = run(c, Waveform.read(tmp_path / "two.wav").at_full_scale(100.0))
    beat = FS / (fp - fs_)  # samples per beat period
    n = int(beat * np.floor(4000 / beat))
    seg = ds.response.isel(time=slice(-n - 800, -800))
    t = seg.time_s.values
    ref = steady_state(c, TwoTone.from_hz(50.0, 60.0, 0.5, probe_oscillator=3), method="hb")
    for f_, var in ((fp, "probe"), (fs_, "suppressor")):
        amp = np.abs(np.mean(seg.values * np.exp(-2j * np.pi * f_ * t)[:, None], axis=0))
        np.testing.assert_allclose(amp, np.abs(ref[var].values), rtol=1e-4)


def test_a_click_gives_the_linear_impulse_response():
    """At low level each oscillator is a linear filter: the spectrum of its click response is the chain's exact
    small-signal transfer times the spectrum of the (analytic) click, over the band the click excites."""
    c = Cochlea.greenwood(6, 400.0, 4000.0, chains=2)
    w = Waveform.click(0.0, 0.5, FS, delay_s=0.01)
    ds = run(c, w)
    Z = np.fft.fft(ds.response.values, axis=0)
    f = np.fft.fftfreq(ds.sizes["time"], 1.0 / FS)
    X = 2.0 * np.fft.fft(w.samples)  # the analytic signal's spectrum: twice the positive frequencies
    band = (f > 300.0) & (f < 6000.0)
    T = c.small_signal_gain(f[band]).transfer.values
    pred = T * X[band, None]
    assert np.max(np.abs(Z[band] - pred)) < 1e-3 * np.max(np.abs(pred))


def test_bad_input_to_the_engine():
    c = Cochlea.paper()
    with pytest.raises(InputError, match="sample_rate_hz"):
        Stream(c, 0.0)
    with pytest.raises(InputError, match="output_rate_hz"):
        Stream(c, FS, output_rate_hz=2 * FS)
    with pytest.raises(InputError, match="non-finite"):
        Stream(c, FS).process([0.0, np.nan])
    with pytest.raises(InputError, match="peak level"):
        Stream(c, FS, peak_db=40.0).process(np.full(10000, 10.0))
    with pytest.raises(InputError, match="Waveform"):
        run(c, np.zeros(10))


def test_decimated_envelope_is_the_block_rms():
    c = Cochlea.greenwood(4, 500.0, 4000.0)
    w = Waveform.noise(50.0, 0.05, FS, seed=2)
    full = run(c, w)
    dec = run(c, w, output_rate_hz=1000.0)
    blocks = np.sqrt((np.abs(full.response.values[:800]) ** 2).reshape(50, 16, 4).mean(axis=1))
    np.testing.assert_allclose(dec.envelope.values, blocks, rtol=1e-12)
    assert "response" not in dec and dec.sizes["time"] == 50


@pytest.mark.parametrize("generic", [False, True], ids=["layered", "generic"])
def test_a_round_output_rate_that_does_not_divide_the_sample_rate(generic):
    """1 kHz at 44.1 kHz: frame b is the block RMS of the full-rate |z| over samples [441 b // 10, 441 (b + 1) // 10)
    (44 or 45 of them), in any chunking (1e-12), at those blocks' mean times."""
    from hopfcochlea.sound.listen import peak_db

    fs = 44100.0
    c = Cochlea.greenwood(8, 200.0, 8000.0, chains=2)
    w = Waveform.tone(1733.0, 65.0, 0.03, fs) + Waveform.noise(40.0, 0.03, fs, seed=5)
    z = _full(c, w, generic)
    edges = np.array([b * 441 // 10 for b in range(z.shape[0] * 10 // 441 + 1)])
    blocks = np.array([np.sqrt(np.mean(np.abs(z[a:b]) ** 2, axis=0)) for a, b in zip(edges[:-1], edges[1:],
                                                                                    strict=True)])
    assert set(np.diff(edges)) == {44, 45}
    for sizes in ([w.n_samples], list(np.random.default_rng(1).integers(0, 200, 60))):
        stream = Stream(c, fs, peak_db=peak_db(w), output_rate_hz=1000.0)
        if generic:
            stream._state["layers"] = 0
        parts = _feed(stream, w.samples, sizes)
        env = np.concatenate([p.envelope.values for p in parts])
        tol = _round_off(stream)
        np.testing.assert_allclose(env, blocks[: env.shape[0]], rtol=tol, atol=tol * blocks.max())
        assert env.shape[0] >= blocks.shape[0] - 1
        t = np.concatenate([p.time_s.values for p in parts])
        np.testing.assert_allclose(t, 0.5 * (edges[:-1] + edges[1:] - 1)[: t.size] / fs, rtol=1e-12)
    assert parts[-1].attrs["output_rate_hz"] == 1000.0


@pytest.mark.parametrize("generic", [False, True], ids=["layered", "generic"])
def test_decimation_in_the_kernel_in_any_chunking(generic):
    """Decimated streams sum |z|^2 over blocks inside the kernels, the open block carried across chunks (down to
    one sample) and the filters' delay left out: every chunking gives the block RMS of the one-shot full-rate
    response (1e-12), at the same times."""
    from hopfcochlea.sound.listen import peak_db

    c = Cochlea.greenwood(12, 200.0, 5000.0, chains=3)
    w = Waveform.tone(1000.0, 70.0, 0.04, FS) + Waveform.noise(45.0, 0.04, FS, seed=4)
    full = run(c, w)
    d = 16
    nb = full.sizes["time"] // d
    z = _full(c, w, generic)
    blocks = np.sqrt((np.abs(z[: nb * d]) ** 2).reshape(nb, d, c.n).mean(axis=1))
    for sizes in ([w.n_samples], [1, 0, 1, 2, 3, *np.random.default_rng(3).integers(0, 90, 300)]):
        stream = Stream(c, FS, peak_db=peak_db(w), output_rate_hz=FS / d)
        if generic:
            stream._state["layers"] = 0
        parts = _feed(stream, w.samples, sizes)
        assert all(p.envelope.dtype == np.float64 for p in parts)  # an empty chunk too
        env = np.concatenate([p.envelope.values for p in parts])
        tol = _round_off(stream)
        np.testing.assert_allclose(env, blocks, rtol=tol, atol=tol * blocks.max())
        t = np.concatenate([p.time_s.values for p in parts])
        np.testing.assert_allclose(t, full.time_s.values[: nb * d].reshape(nb, d).mean(axis=1), rtol=1e-12)


def test_tones_near_nyquist_and_clipped_sounds():
    """0.45 fs at 44.1 kHz is still the paper's tone (the interpolator holds to 1.3e-7 up to 0.465 fs), and a
    square wave (its analytic envelope well above its sample peak) is accepted: the peak comes from the envelope."""
    c = Cochlea.from_hz([20000.0, 19000.0])
    w = Waveform.tone(19845.0, 60.0, 0.1, 44100.0, ramp_s=0.005)
    settled = run(c, w).envelope.isel(time=slice(-1500, -500)).mean("time").values
    exact = single_tone_response(c, freq_hz=19845.0, level_db=60.0).amplitude.values
    np.testing.assert_allclose(settled, exact, rtol=1e-4)
    square = Waveform(np.sign(np.sin(2 * np.pi * 50.0 * np.arange(8000) / FS)) * 0.1 + 1e-9, FS)
    assert run(Cochlea.greenwood(4, 200.0, 2000.0), square).sizes["time"] == 8000


def test_a_real_input_is_half_the_drive_plus_a_mirror():
    """``input="real"`` feeds p itself: at low level the response is the linear chain's to (a/2) e^{iwt} plus
    (a/2) e^{-iwt} (transfer at +w and at -w)."""
    from hopfcochlea.linear import transfer

    c = Cochlea.greenwood(4, 300.0, 3000.0)
    f, a = 1000.0, 1e-4 * 10 ** (-20 / 20)
    w = Waveform.tone(f, -20.0, 0.5, FS, ramp_s=0.01)
    ds = run(c, w, input="real")
    t = ds.time_s.values[-1200:-400]
    wr = 2 * np.pi * f
    T = transfer(c.cf_rad_s, c.mu, c.coupling, c.feeds, [wr, -wr])
    pred = 0.5 * a * (T[0][None, :] * np.exp(1j * wr * t)[:, None] + T[1][None, :] * np.exp(-1j * wr * t)[:, None])
    got = ds.response.values[-1200:-400]
    assert np.max(np.abs(got - pred)) < 1e-4 * np.max(np.abs(pred))


def test_edge_cases_of_the_stream(tmp_path):
    c = Cochlea.greenwood(4, 300.0, 3000.0)
    s = Stream(c, FS)
    assert s.process([]).sizes["time"] == 0
    with pytest.raises(InputError, match="output_rate_hz"):
        Stream(c, FS, output_rate_hz=0.0)
    with pytest.raises(InputError, match="output_rate_hz"):
        Stream(c, FS, output_rate_hz=float("nan"))
    Waveform.tone(1000.0, 60.0, 0.2, FS).write(tmp_path / "t.wav")
    data = (tmp_path / "t.wav").read_bytes()
    (tmp_path / "cut.wav").write_bytes(data[: len(data) // 2])  # cut mid-data: the header says more
    with pytest.raises(InputError, match="truncated"):
        Waveform.read(tmp_path / "cut.wav")


def test_progress_follows_the_sound():
    calls = []
    run(Cochlea.greenwood(4, 300.0, 3000.0), Waveform.noise(40.0, 2.5, FS), progress=lambda d, t: calls.append((d, t)))
    assert calls == [(16000, 40000), (32000, 40000), (40000, 40000)]


def test_layer_width():
    from hopfcochlea.model import interleaved
    from hopfcochlea.solvers.layered import layer_width

    assert layer_width(np.arange(-1, 9)) == 1 and layer_width(interleaved(100, 10)) == 10
    assert layer_width(interleaved(23, 5)) == 5 and layer_width(np.full(4, -1)) == 4
    assert layer_width(_tree().feeds) == 0 and layer_width(np.array([-1, -1, 0, 0])) == 0


def test_the_rate_cube_root_bounds_numpy_cbrt_from_above():
    """The step rule's cube root (``chain.cube_root_above``, Newton from above so that it vectorises) is never
    below ``numpy.cbrt`` and within 0.1 % of it for 1e-15 <= d <= 1e8."""
    from hopfcochlea.solvers.chain import cube_root_above

    d = np.concatenate([[0.0], np.geomspace(1e-15, 1e8, 4001)])
    got = np.array([cube_root_above(x) for x in d])
    exact = np.cbrt(d)
    assert np.all(got >= exact * (1 - 1e-15))
    assert np.all(got[1:] <= exact[1:] * 1.001)
    assert got[0] < 1e-30


def test_the_shift_factor_is_numpy_exp():
    """The decay ``e^{-w shift h / 2}`` that the sampled-sound kernels multiply into their integrating factors
    (``chain.exp_decay``, a polynomial so that it vectorises) equals ``numpy.exp`` to 1e-14 on [0, 2] and 2e-13 up
    to 4 (the step rule keeps its argument below c_h / 2 = 0.2)."""
    from hopfcochlea.solvers.chain import exp_decay

    x = np.linspace(0.0, 4.0, 4001)
    got = np.array([exp_decay(v) for v in x])
    np.testing.assert_allclose(got[x <= 2], np.exp(-x[x <= 2]), rtol=1e-14, atol=0)
    np.testing.assert_allclose(got, np.exp(-x), rtol=2e-13, atol=0)
    assert exp_decay(100.0) == exp_decay(4.0)  # bounded beyond its range, never growing


@pytest.mark.parametrize("precision", ["single", "double"])
def test_slower_apical_layers_keep_the_exact_cascade(precision):
    """A loud tone through 4 interleaved chains at 44.1 kHz: the basal layers' nonlinear rates need more steps than
    the apical ones, so the layers from some b on take half the steps (``layered._plan``), fewer in all than one
    rate for every layer, and every oscillator still settles at the exact single-tone response (1e-4). Float32
    lanes (``precision="single"``) hold that here down to 100 dB below the loudest; the apex, 120 dB down (7.6e-7
    of it), sits at their drives' rounding, amplified by the apical places' gain (2.3e-3 measured; 1e-2
    asserted)."""
    fs = 44100.0
    c = Cochlea.greenwood(40, 100.0, 16000.0, chains=4)
    f = float(c.cf_hz[9])
    w = Waveform.tone(f, 85.0, 0.6, fs, ramp_s=0.01)
    from hopfcochlea.sound.listen import peak_db

    steps = {}
    exact = single_tone_response(c, freq_hz=f, level_db=85.0).amplitude.values
    deep = exact < 1e-5 * exact.max()
    for multirate in (True, False):
        s = Stream(c, fs, peak_db=peak_db(w), precision=precision)
        s._state["multirate"] = multirate
        parts = [s.process(w.samples), s.finish()]
        env = np.concatenate([p.envelope.values for p in parts])
        settled = env[-int(0.3 * fs) : -int(0.2 * fs)].mean(axis=0)  # before the Hilbert filter meets the end
        single = parts[0].attrs["arithmetic"].startswith("float32")
        assert single == (precision == "single") and deep.any()
        shown = ~deep if single else np.ones(c.n, bool)
        np.testing.assert_allclose(settled[shown], exact[shown], rtol=1e-4)
        np.testing.assert_allclose(settled, exact, rtol=1e-2)
        steps[multirate] = s.steps_per_sample
    assert steps[True] < 0.9 * steps[False]


def _loud(fs: float) -> tuple[Cochlea, Waveform]:
    """4 chains at 44.1 kHz under loud noise and a click: the basal layers' rates outgrow the apical ones'."""
    c = Cochlea.greenwood(40, 100.0, 16000.0, chains=4)
    return c, Waveform.noise(80.0, 0.12, fs, seed=5) + Waveform.click(95.0, 0.12, fs, delay_s=0.06)


def test_slower_apical_layers_follow_the_fine_step_response():
    """With apical layers at half the steps, the complex response to loud noise and a click stays within 1e-3 of
    each oscillator's RMS of the one-rate engine at rtol = 1e-9 (2.5e-4 measured, at the click) and no further from
    it than the one-rate engine at the same rtol (a drive one step late in the slower layers is off by ~30 %): the
    timing of their drive, not only the envelope."""
    from hopfcochlea.sound.listen import peak_db

    fs = 44100.0
    c, w = _loud(fs)
    runs = {}
    for multirate, rtol in ((True, 1e-4), (False, 1e-4), (False, 1e-9)):
        s = Stream(c, fs, peak_db=peak_db(w), rtol=rtol)
        s._state["multirate"] = multirate
        runs[multirate, rtol] = (np.concatenate([s.process(w.samples).response.values,
                                                 s.finish().response.values]), s.steps_per_sample)
    z, steps = runs[True, 1e-4]
    ref = runs[False, 1e-9][0]
    assert steps < 0.9 * runs[False, 1e-4][1]  # the slower layers were used
    rms = np.sqrt(np.mean(np.abs(ref) ** 2, axis=0))
    err = np.max(np.abs(z - ref), axis=0)
    assert np.all(err <= 1e-3 * rms)
    assert np.all(err <= 1.5 * np.max(np.abs(runs[False, 1e-4][0] - ref), axis=0) + 1e-6 * rms)


def test_any_chunking_equals_the_one_shot_run_with_slower_layers():
    from hopfcochlea.sound.listen import peak_db

    fs = 44100.0
    c, w = _loud(fs)
    out = []
    for sizes in ([w.n_samples], [1, 1, 2, *np.random.default_rng(1).integers(1, 400, 200)]):
        s = Stream(c, fs, peak_db=peak_db(w))
        s._state["multirate"] = True
        parts = _feed(s, w.samples, sizes)
        out.append((np.concatenate([p.response.values for p in parts]), s.steps_per_sample))
    (one, steps_one), (chunked, steps_chunked) = out
    assert steps_one == steps_chunked and steps_one % 1 != 0  # the same plan, with slower layers in it
    np.testing.assert_allclose(chunked, one, rtol=0, atol=_round_off(s) * np.abs(one).max())


def test_a_looser_rtol_takes_longer_steps_and_stays_within_it():
    """rtol above 1e-4 is not ignored: the step constant grows as rtol^(1/4) (``sound_step_constant``), so rtol =
    1e-3 and 1e-2 take fewer steps per sample than 1e-4, and the complex response to loud noise and a click stays
    within rtol of each oscillator's RMS (against rtol = 1e-9), its error growing with rtol. Measured: 1.8e-5,
    1.8e-4 and 1.6e-3 of the RMS at 11.3, 6.6 and 3.9 steps per sample."""
    from hopfcochlea.solvers.time_domain import step_size_constant
    from hopfcochlea.sound.listen import peak_db, sound_step_constant

    assert sound_step_constant(1e-4) == step_size_constant(1e-4) == 0.4
    assert sound_step_constant(1e-2) == pytest.approx(0.4 * 100 ** 0.25)  # 1.26, inside RK4's stability (2.8)
    fs = 44100.0
    c, w = _loud(fs)

    def response(rtol):
        s = Stream(c, fs, peak_db=peak_db(w), rtol=rtol)
        parts = [s.process(w.samples), s.finish()]
        return np.concatenate([p.response.values for p in parts]), s.steps_per_sample

    ref, _ = response(1e-9)
    rms = np.sqrt(np.mean(np.abs(ref) ** 2, axis=0))
    err, steps = {}, {}
    for rtol in (1e-4, 1e-3, 1e-2):
        z, steps[rtol] = response(rtol)
        err[rtol] = np.max(np.sqrt(np.mean(np.abs(z - ref) ** 2, axis=0)) / rms)
        assert err[rtol] <= rtol
    assert err[1e-4] < err[1e-3] < err[1e-2]
    assert steps[1e-3] < 0.75 * steps[1e-4] and steps[1e-2] < 0.45 * steps[1e-4]


def test_step_level_is_the_fewest_steps_that_meet_the_rule():
    """``step_level`` against its definition by a search from one step: the first level with h rate <= c_h, else
    the last, for rates across and beyond the table (and at its boundaries)."""
    from hopfcochlea.solvers.chain import step_level
    from hopfcochlea.sound.listen import step_counts

    fs, c_h = 44100.0, 0.4
    rng = np.random.default_rng(7)
    for m_max in (1, 5, 16, 17, 40, 300):
        counts = step_counts(m_max)
        rates = np.r_[0.0, rng.uniform(0, 1.3 * counts[-1] * fs * c_h, 3000), fs * c_h * counts, 1e12]
        for rate in rates:
            ok = [k for k in range(counts.size) if not rate / (fs * counts[k]) > c_h]
            assert step_level(rate, fs, c_h, counts) == (ok[0] if ok else counts.size - 1)


def test_what_a_new_user_tripped_over():
    """A stereo array is refused, not flattened into one interleaved sound; a level whose step plan would be absurd
    is refused before anything is allocated; CFs typed in kHz (below the analytic filter) and levels beyond the
    sine's physical limit in air are said."""
    c = Cochlea.paper()
    x = Waveform.tone(1000.0, 60.0, 0.05, FS).samples
    with pytest.raises(InputError, match=r"shape \(800, 2\); pick a channel"):
        Stream(c, FS).process(np.stack([x, 0 * x], 1))
    with pytest.raises(InputError, match="shape"):
        Stream(c, FS).process(np.array(0.5))
    with pytest.raises(InputError, match=r"200 dB SPL.*8192"):
        Stream(c, FS, peak_db=200.0)
    with pytest.raises(InputError, match="peak level 201 dB SPL"):  # (its peak: the level + 1 dB)
        run(c, Waveform.tone(1000.0, 200.0, 0.01, FS))
    with pytest.warns(UserWarning, match="below the analytic filter's lower edge"):
        Stream(Cochlea.greenwood(8, 0.02, 20.0), FS)
    with pytest.warns(UserWarning, match="194 dB SPL"):
        steady_state(c, TwoTone(200.0, 60.0, 4.0))
    with pytest.warns(UserWarning, match="194 dB SPL"):
        single_tone_response(c, freq_hz=1000.0, level_db=[60.0, 220.0])


def test_the_layer_steps_the_docs_state():
    """docs/cli.md: the small-signal gain at CF of the interleaved Greenwood cochlea steps at the layer boundaries by
    the figures stated there, and five lead-in layers of the same map shrink the first two steps to 0.46 / 0.27 dB."""
    from pathlib import Path

    from hopfcochlea.model import interleaved

    text = " ".join((Path(__file__).parents[1] / "docs" / "cli.md").read_text().split())
    for K, at in ((10, (10, 20, 30, 40)), (6, (6, 12, 18))):
        c = Cochlea.greenwood(100, 20.0, 20000.0, chains=K)
        g = np.diag(c.small_signal_gain(c.cf_hz).gain_db.values)
        steps = [f"{g[j] - g[j - 1]:.1f}" for j in at]
        assert all(s in text for s in steps), (steps, K)
    A, a, k = 165.4, 2.1, 0.88  # the human Greenwood map, continued above 20 kHz for the lead-in layers
    x = np.linspace(np.log10(20000 / A + k) / a, np.log10(20 / A + k) / a, 100)
    xall = np.concatenate([x[0] + (x[0] - x[1]) * np.arange(50, 0, -1), x])
    c = Cochlea(cf_rad_s=2 * np.pi * A * (10 ** (a * xall) - k), mu=-0.05, feeds=interleaved(150, 10))
    g = np.diag(c.small_signal_gain(c.cf_hz[50:]).gain_db.values[:, 50:])
    assert f"{g[10] - g[9]:.2f} and {g[20] - g[19]:.2f} dB at 10/11 and 20/21" in text


def test_the_default_tolerance_keeps_the_listen_envelope_within_1e_3():
    """The issue's accuracy for the defaults: the worst oscillator's RMS envelope error (within 80 dB of the
    loudest) of the ``listen`` default cochlea at 44.1 kHz, at the default rtol, against rtol = 1e-7, on hard
    sounds: an 80 dB tone at 0.45 fs, a 90 dB tone at 0.44 fs and a 95 dB click (7.5e-5, 4.0e-4 and 6.6e-5 at
    1e-4; the 90 dB tone is 6.2e-3 at 5e-4, which is why the default is not looser; ``plan.SOUND_RTOL``)."""
    from hopfcochlea.sound.listen import peak_db
    from hopfcochlea.sound.plan import SOUND_RTOL

    fs = 44100.0
    c = Cochlea.greenwood(100, chains=10, high_hz=0.45 * fs)
    assert Stream(c, fs).rtol == SOUND_RTOL == 1e-4
    for w in (Waveform.tone(0.45 * fs, 80.0, 0.12, fs, ramp_s=0.005), Waveform.tone(0.44 * fs, 90.0, 0.12, fs),
              Waveform.click(95.0, 0.12, fs, delay_s=0.03)):
        env = {}
        for rtol in (None, 1e-7):
            s = Stream(c, fs, peak_db=peak_db(w), output_rate_hz=1050.0, **({} if rtol is None else {"rtol": rtol}))
            env[rtol] = np.concatenate([s.process(w.samples).envelope.values, s.finish().envelope.values])
        rms = np.sqrt(np.mean(env[1e-7] ** 2, axis=0))
        shown = rms >= rms.max() * 1e-4
        err = np.sqrt(np.mean((env[None] - env[1e-7]) ** 2, axis=0))[shown] / rms[shown]
        assert err.max() <= 1e-3


def test_float32_lanes_round_like_float64_ones():
    """The ``listen`` default's 100 channels under two tones (2000/2400 Hz at 70/80 dB; a sound whose apical
    envelopes float32 lanes without the compensated update missed by 1e-3): float32 lanes take float64's plan and
    stay within 2e-5 of its envelope at every oscillator (5.9e-6 measured at the apex; 7.5e-5 with the update's
    compensation removed; with E^2 rounded as well, the apex was 1.0e-3 off an rtol = 1e-7 run)."""
    from hopfcochlea.sound.listen import peak_db

    fs = 44100.0
    c = Cochlea.greenwood(100, 100.0, 0.45 * fs, chains=10)
    w = Waveform.tones([2000.0, 2400.0], [70.0, 80.0], 0.3, fs)
    envs, steps = [], []
    for lanes in (np.float32, np.float64):
        s = Stream(c, fs, peak_db=peak_db(w), output_rate_hz=1050.0)
        s._state["lanes"] = np.empty(0, lanes)
        envs.append(np.concatenate([s.process(w.samples).envelope.values, s.finish().envelope.values]))
        steps.append(s.steps_per_sample)
    assert steps[0] == steps[1]
    rms = np.sqrt(np.mean(envs[1] ** 2, axis=0))
    assert np.all(np.sqrt(np.mean((envs[0] - envs[1]) ** 2, axis=0)) <= 2e-5 * rms)


def test_double_lanes_hold_a_steady_tone_deep_in_the_window():
    """The ``listen`` default under a 4 kHz tone at 40 dB: every place within 80 dB of the loudest settles at the
    exact single-tone response to 1e-4 in the default (double) lanes (1.9e-6 measured). A black-box review found
    float32 lanes 1.1e-4 off at place 80 (52 dB down) and 1.2e-3 at place 89 (79 dB down), whatever the rtol:
    their drives round to ~1e-7 of the loudest response (docs/numerics.md Sec. 4.7), hence double by default."""
    fs = 44100.0
    c = Cochlea.greenwood(100, chains=10, high_hz=0.45 * fs)
    w = Waveform.tone(4000.0, 40.0, 0.5, fs)
    ds = run(c, w)
    assert ds.attrs["arithmetic"] == "float64"
    t = ds.time_s.values
    settled = ds.envelope.values[(t > 0.3) & (t < 0.42)]
    exact = single_tone_response(c, freq_hz=4000.0, level_db=40.0).amplitude.values
    shown = exact >= 1e-4 * exact.max()
    assert shown[[79, 88]].all()
    assert np.max(np.abs(settled[:, shown] / exact[shown] - 1)) <= 1e-4


def test_run_says_its_step_plan():
    """``run``'s dataset carries the mean steps a sample and the plan's most, as the ``listen`` summary does: a
    louder sound takes more steps, never more than the most."""
    c = Cochlea.greenwood(12, 200.0, 4000.0, chains=3)
    quiet, loud = (run(c, Waveform.tone(1000.0, lev, 0.02, FS)) for lev in (20.0, 90.0))
    for ds in (quiet, loud):
        assert 1 <= ds.attrs["steps_per_sample"] <= ds.attrs["max_steps_per_sample"]
    assert loud.attrs["steps_per_sample"] > quiet.attrs["steps_per_sample"]


def test_single_precision_where_the_generic_kernel_runs_says_it_runs_double():
    """``precision="single"`` only changes the layered kernel's lanes: on a cochlea that is not interleaved chains
    the stream warns, its attrs say float64, and its numbers are the double run's, bit for bit."""
    x = Waveform.tone(1000.0, 60.0, 0.02, FS).samples
    with pytest.warns(UserWarning, match="precision='single' needs interleaved chains"):
        single = Stream(_tree(), FS, peak_db=70.0, precision="single")
    out = single.process(x)
    assert out.attrs["arithmetic"] == "float64"
    ref = Stream(_tree(), FS, peak_db=70.0).process(x)
    assert np.array_equal(out.response.values, ref.response.values)


@pytest.mark.parametrize("bad", ["quad", "Double", 1, None, ["single"]])
def test_a_bad_precision_is_refused(bad):
    with pytest.raises(InputError, match="precision: 'double' or 'single'"):
        Stream(Cochlea.greenwood(6, 200.0, 4000.0, chains=2), FS, precision=bad)
