"""A sound file through the cochlea block by block (``streaming.listen_file``, ``hopfcochlea listen``): the
same numbers as the whole sound in memory, the output written as it goes, a pooled cochleagram."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from hopfcochlea import Cochlea, Waveform, run
from hopfcochlea.errors import InputError
from hopfcochlea.io import NetCDFAppender, open_dataset, to_netcdf
from hopfcochlea.sound.cochleagram import Pooled
from hopfcochlea.sound.streaming import listen_file

FS = 16000


@pytest.fixture(scope="module")
def two_tone_flac(tmp_path_factory):
    path = tmp_path_factory.mktemp("s") / "tt.flac"
    (Waveform.tones([700.0, 1900.0], [55.0, 65.0], 0.35, FS) + Waveform.noise(30.0, 0.2, FS, seed=2)).write(
        path, full_scale_db=100.0)
    return path


@pytest.mark.parametrize("rate", [None, 400.0])
def test_a_file_in_blocks_equals_the_whole_sound_in_memory(tmp_path, two_tone_flac, rate):
    c = Cochlea.greenwood(9, 200.0, 6000.0, chains=3)
    whole = run(c, Waveform.read(two_tone_flac).at_level(62.0), output_rate_hz=rate)
    out = tmp_path / "r.nc"
    res = listen_file(two_tone_flac, c, level_db=62.0, output_rate_hz=rate, out=out, block_s=0.0123)
    got = open_dataset(out)
    assert got.sizes == whole.sizes and res.n_frames == whole.sizes["time"]
    for name in whole.data_vars:  # (dB near 0 dB: an absolute tolerance)
        np.testing.assert_allclose(got[name].values, whole[name].values, rtol=1e-10,
                                   atol=1e-9 if name == "envelope_db" else 1e-300)
    np.testing.assert_array_equal(got.time_s.values, whole.time_s.values)
    np.testing.assert_allclose(res.peak_envelope, whole.envelope.max("time").values, rtol=1e-10)
    assert got.attrs["source"] == str(two_tone_flac) and got.attrs["max_steps_per_sample"] == res.max_steps_per_sample


def _block_rms_db(env: np.ndarray, k: int) -> np.ndarray:
    cols = -(-env.shape[0] // k)
    padded = np.full((cols * k, env.shape[1]), np.nan)
    padded[: env.shape[0]] = env
    return 20 * np.log10(np.sqrt(np.nanmean(padded.reshape(cols, k, -1) ** 2, axis=1)) / 1e-4)


def test_the_pooled_cochleagram_is_the_block_rms_of_the_envelope(two_tone_flac):
    c = Cochlea.greenwood(6, 300.0, 5000.0, chains=2)
    wave = Waveform.read(two_tone_flac).at_full_scale(100.0)
    whole = run(c, wave)
    env = whole.envelope.values
    res = listen_file(two_tone_flac, c, block_s=0.01)
    assert res.pooled.factor == 2  # 5600 frames into at most 4000 columns
    np.testing.assert_allclose(res.pooled.dataset().envelope_db.values, _block_rms_db(env, 2), rtol=1e-9)
    t, lo, hi = res.pooled.waveform()
    np.testing.assert_allclose(lo, wave.samples.reshape(-1, 2).min(axis=1), rtol=1e-12)
    np.testing.assert_allclose(hi, wave.samples.reshape(-1, 2).max(axis=1), rtol=1e-12)
    np.testing.assert_allclose(t, (np.arange(2800) * 2 + 0.5) / FS)
    pooled = Pooled(whole.sizes["time"], 1, FS, max_columns=100)
    for a in range(0, 5600, 1234):  # in uneven chunks
        pooled.add(whole.isel(time=slice(a, a + 1234)))
    assert pooled.factor == 56
    np.testing.assert_allclose(pooled.dataset().envelope_db.values, _block_rms_db(env, 56), rtol=1e-12)


def test_the_appended_file_equals_the_one_written_at_once(tmp_path):
    rng = np.random.default_rng(0)
    z = rng.standard_normal((50, 4)) + 1j * rng.standard_normal((50, 4))

    def part(a, b):
        return xr.Dataset({"response": (("time", "oscillator"), z[a:b]), "envelope": (("time", "oscillator"),
                           np.abs(z[a:b]), {"units": "1"})},
                          coords={"time_s": ("time", np.arange(a, b) / 10.0), "cf_hz": ("oscillator", np.arange(4.0))},
                          attrs={"flag": True})

    with NetCDFAppender(tmp_path / "a.nc") as sink:
        for a, b in [(0, 7), (7, 7), (7, 31), (31, 50)]:
            sink.append(part(a, b))
        sink.close({"done": "yes"})
    to_netcdf(part(0, 50), tmp_path / "b.nc")
    got, want = open_dataset(tmp_path / "a.nc"), open_dataset(tmp_path / "b.nc")
    xr.testing.assert_identical(got.drop_attrs(), want.drop_attrs())
    assert got.attrs["done"] == "yes" and got.attrs["flag"] == 1


def test_a_failure_part_way_leaves_no_file(tmp_path, two_tone_flac, monkeypatch):
    import soundfile as sf

    from hopfcochlea.errors import NotConvergedError
    from hopfcochlea.sound import streaming

    out = tmp_path / "out" / "r.nc"
    out.parent.mkdir()
    with pytest.raises(RuntimeError), NetCDFAppender(out) as sink:
        sink.append(xr.Dataset({"x": ("time", np.arange(3.0))}))
        raise RuntimeError("killed")
    assert not list(out.parent.iterdir())
    c = Cochlea.greenwood(4, 300.0, 5000.0)
    x = np.sin(np.arange(4000) * 0.3) * 0.1
    x[3000] = np.nan  # refused by the first pass, before anything is written
    sf.write(tmp_path / "nan.wav", x, FS, subtype="FLOAT")
    with pytest.raises(InputError, match="non-finite.*sample 3000"):
        listen_file(tmp_path / "nan.wav", c, out=out, block_s=0.05)
    assert not list(out.parent.iterdir())
    calls = []
    process = streaming.Stream.process

    def failing(self, chunk):  # the integrator gives up in the third block, after two were written
        calls.append(1)
        if len(calls) == 3:
            raise NotConvergedError("the state became non-finite")
        return process(self, chunk)

    monkeypatch.setattr(streaming.Stream, "process", failing)
    with pytest.raises(NotConvergedError):
        listen_file(two_tone_flac, c, out=out, block_s=0.05)
    assert len(calls) == 3 and not list(out.parent.iterdir())


def test_the_file_is_chunked_along_time(tmp_path, two_tone_flac):
    """Not netCDF's default of one frame per chunk for an unlimited dimension (millions for a long sound)."""
    import netCDF4

    c = Cochlea.greenwood(8, 300.0, 5000.0, chains=2)
    listen_file(two_tone_flac, c, out=tmp_path / "r.nc")
    with netCDF4.Dataset(tmp_path / "r.nc") as nc:
        assert nc.dimensions["time"].isunlimited()
        assert nc.variables["envelope"].chunking() == [2**18 // 8, 8]
        assert nc.variables["response_real"].chunking() == [2**18 // 8, 8]
