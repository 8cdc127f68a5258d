"""Suppression tuning curves against brute-force level scans of the steady state."""

import numpy as np
import pytest

from hopfcochlea import Cochlea, InputError, TwoTone, steady_state
from hopfcochlea.protocols.suppression import TuningStatus, plot, suppression_tuning

RATIOS = np.array([0.25, 0.6, 0.9, 1.15, 1.6, 4.0, 8.0])


@pytest.fixture(scope="module")
def curve():
    return suppression_tuning(Cochlea.paper(), sup_ratio=RATIOS)


def _suppression(ratio, levels):
    d = steady_state(Cochlea.paper(), TwoTone(30.0, levels, ratio), method="hb")
    return d.suppression_db.sel(oscillator=5).values


def test_thresholds_agree_with_a_fine_brute_force_scan(curve):
    """0.001 dB steps around each threshold: the first level suppressing by 1 dB is within 0.01 dB of it."""
    assert bool((curve.status == TuningStatus.OK).all())
    for r, thr in zip(RATIOS, curve.threshold_db.values, strict=True):
        levels = np.round(thr, 3) + np.arange(-0.02, 0.0205, 0.001)
        s = _suppression(r, levels)
        brute = levels[np.argmax(s <= -1.0)]
        assert s[0] > -1.0 and s[-1] <= -1.0 and abs(brute - thr) <= 0.01, (r, thr, brute)


def test_no_threshold_is_missed_or_misplaced(curve):
    """A 1 dB scan from -20 to 120 dB SPL for every ratio: the threshold lies in the scan's first crossing step."""
    grid = np.arange(-20.0, 121.0, 1.0)
    for r, thr in zip(RATIOS, curve.threshold_db.values, strict=True):
        s = _suppression(r, grid)
        k = int(np.argmax(s <= -1.0))
        assert grid[k] - 1.0 < thr <= grid[k] + 1e-9, (r, thr, grid[k])


def test_growth_rate_is_the_slope_above_threshold(curve):
    for r, thr, g in zip(RATIOS, curve.threshold_db.values, curve.growth_db_per_db.values, strict=True):
        s = _suppression(r, np.array([thr, thr + 10.0]))
        assert g == pytest.approx((s[0] - s[1]) / 10.0, rel=1e-9)


def test_no_threshold_below_max_db_is_nan_with_a_reason():
    ds = suppression_tuning(Cochlea.paper(), sup_ratio=[0.25, 1.15], max_db=40.0)
    assert np.isnan(ds.threshold_db.values[0]) and ds.status.values[0] == TuningStatus.NO_THRESHOLD
    assert ds.status.values[1] == TuningStatus.OK
    assert len(plot(ds).axes) == 1


@pytest.mark.parametrize(("kwargs", "field"), [({"criterion_db": 0.0}, "criterion_db"),
                                               ({"criterion_db": 60.0}, "criterion_db"),
                                               ({"sup_ratio": [1.0]}, "sup_ratio"),
                                               ({"sup_ratio": [-2.0]}, "sup_ratio"),
                                               ({"probe_oscillator": 11}, "probe_oscillator"),
                                               ({"max_db": np.nan}, "max_db"), ({"convention": "x"}, "convention")])
def test_bad_arguments(kwargs, field):
    with pytest.raises(InputError, match=field):
        suppression_tuning(Cochlea.paper(), **kwargs)


def test_tuning_command(tmp_path, capsys):
    import json

    from .test_cli_io import run

    code, out, err = run(["tuning", "--ratios", "0.2:8:6", "--json", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    rec = json.loads(out)
    assert len(rec["sup_ratio"]) == 6 and rec["status"] == ["ok"] * 6 and rec["units"]["threshold_db"] == "dB SPL"
    ref = suppression_tuning(Cochlea.paper(), sup_ratio=rec["sup_ratio"])
    np.testing.assert_allclose(rec["threshold_db"], ref.threshold_db.values, rtol=1e-12)
    assert (tmp_path / "tuning.nc").exists() and (tmp_path / "tuning.png").stat().st_size > 10_000
    code, out, _ = run(["tuning", "--ratios", "0.25:0.5:2", "--max-db", "30", "--json"], capsys)
    assert json.loads(out)["threshold_db"] == [None, None]


@pytest.mark.parametrize("argv", [["--criterion-db", "0"], ["--criterion-db", "60"], ["--ratios", "0:2:5"],
                                  ["--ratios", "1:1:1"], ["--ratios", "a:b"], ["--max-db", "nan"],
                                  ["--probe-oscillator", "12"], ["--convention", "loud"], ["--max-db", "-30"],
                                  ["--criterion-db", "0", "--ratios", "0.5:2:3"]])  # no note before the error
def test_tuning_bad_input(argv, capsys, tmp_path):
    from .test_cli_io import run

    code, _, err = run(["tuning", *argv, "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()
    assert argv[0] in err  # the option typed, not the Python argument behind it


def test_tuning_says_it_leaves_r_1_out(capsys):
    import json

    from .test_cli_io import run

    code, out, err = run(["tuning", "--ratios", "0.5:2:3", "--json"], capsys)
    assert code == 0 and "r = 1" in err
    np.testing.assert_allclose(json.loads(out)["sup_ratio"], [0.5, 2.0], rtol=1e-12)
    code, out, err = run(["tuning", "--json"], capsys)  # the default leaves r = 1 out as documented: no note
    assert code == 0 and err == "" and len(json.loads(out)["sup_ratio"]) == 100


def test_low_level_tuning_curve_is_the_linear_chain():
    """At a criterion of -30 dB re 1e-4 the place is linear: the iso-response level at every frequency is the
    criterion minus the exact small-signal gain (to 1e-3 dB), and Q10 follows from that curve."""
    from hopfcochlea.protocols.single_tone import characterize

    c = Cochlea.paper()
    ds = characterize(c, 5, criterion_db=-30.0)
    gain = c.small_signal_gain(ds.freq_hz.values).gain_db.sel(oscillator=5).values
    np.testing.assert_allclose(ds.tuning_curve_db.values, -30.0 - gain, atol=1e-3)
    from scipy.optimize import minimize_scalar

    k = int(np.argmax(gain))
    peak = minimize_scalar(lambda f: -c.small_signal_gain([f]).gain_db.values[0, 4], method="bounded",
                           bounds=(ds.freq_hz.values[k - 1], ds.freq_hz.values[k + 1]), options={"xatol": 1e-9})
    assert ds.attrs["threshold_db"] == pytest.approx(-30.0 + peak.fun, abs=1e-6)
    assert ds.attrs["best_freq_hz"] == pytest.approx(peak.x, rel=1e-6)
    assert ds.attrs["q10"] > 1.0


def test_io_slopes_against_the_cascade():
    """The compression slope at CF is the least-squares slope of the exact cascade's 20 log10 |u| over 40-60 dB;
    an octave below CF the place is nearly linear (slope near 1)."""
    from hopfcochlea import single_tone_response
    from hopfcochlea.protocols.single_tone import characterize

    c = Cochlea.paper()
    ds = characterize(c, 5)
    lev = np.arange(40.0, 61.0)
    a = single_tone_response(c, freq_hz=float(c.cf_hz[4]), level_db=lev).amplitude.sel(oscillator=5).values
    assert ds.attrs["compression_slope_cf"] == pytest.approx(np.polyfit(lev, 20 * np.log10(a), 1)[0], rel=1e-9)
    assert 0.2 < ds.attrs["compression_slope_cf"] < 0.5 and abs(ds.attrs["compression_slope_octave_below"] - 1) < 0.05
    with pytest.raises(InputError, match="oscillator"):
        characterize(c, 11)


def test_excitatory_curve_evokes_the_probe_alone_response(curve):
    """A single tone at ``excitatory_db`` and the suppressor's frequency gives the probe place the amplitude the
    probe alone gives it (both from the exact cascade, to 1e-7 dB); at the probe's own frequency that is the
    probe level."""
    from hopfcochlea import single_tone_response

    c = Cochlea.paper()
    alone = single_tone_response(c, freq_hz=float(c.cf_hz[4]), level_db=30.0).amplitude.sel(oscillator=5)
    finite = np.isfinite(curve.excitatory_db.values)
    assert finite[RATIOS < 2].all()  # where no level up to 160 dB reaches the response: NaN
    for r, lev in zip(RATIOS[finite], curve.excitatory_db.values[finite], strict=True):
        a = single_tone_response(c, freq_hz=float(r * c.cf_hz[4]), level_db=lev).amplitude.sel(oscillator=5)
        assert abs(20 * np.log10(float(a / alone))) < 1e-7, r
    near = suppression_tuning(c, sup_ratio=[1.0 + 1e-9])
    assert float(near.excitatory_db[0]) == pytest.approx(30.0, abs=1e-6)
