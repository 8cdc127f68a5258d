"""The protocols' summary numbers against independent computations (issue: summaries read off grids, NaN where
the maximum or threshold exists, mislabelled attributes).

References here are written separately from the package: a forward cascade solved section by section with
``scipy.optimize.brentq`` on the cubic, levels root-found on it, tips by ``scipy.optimize.minimize_scalar``;
the best f2/f1 by scipy's bounded minimiser on the public ``steady_state``; and the values an independent review
computed with its own harmonic balance (quoted in the issue)."""

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import hopfcochlea as hc
from hopfcochlea import Cochlea, InputError


def _geometric(mu):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # mu = 0 and the sharp chains warn of their gain (tested below)
        return Cochlea.geometric(10, 1e5, 2, mu, 1)


def _response(c, j, f_hz, level_db):
    """|u_j| by brentq on x [(x - mu)^2 + d^2] = |F|^2, section by section along the chain (x <= |F|^(2/3))."""
    F = 1e-4 * 10 ** (level_db / 20)
    for k in range(j):
        d, m = 2 * np.pi * f_hz / c.cf_rad_s[k] - 1, c.mu[k]
        x = brentq(lambda x, d=d, m=m, F=F: x * ((x - m) ** 2 + d * d) - F * F, 0.0, F ** (2 / 3) * (1 + 1e-12),
                   xtol=1e-300, rtol=1e-15)
        F = c.coupling * np.sqrt(x)
    return F / c.coupling


def _level(c, j, f_hz, criterion_db):
    target = 1e-4 * 10 ** (criterion_db / 20)
    return brentq(lambda L: np.log(_response(c, j, f_hz, L) / target), -150.0, 200.0, xtol=1e-9)


def _reference_tuning(c, j, criterion_db):
    cf = float(c.cf_hz[j - 1])
    scan = np.geomspace(0.8 * cf, 1.25 * cf, 301)
    lev = np.array([_level(c, j, f, criterion_db) for f in scan])
    k = int(np.argmin(lev))
    tip = minimize_scalar(lambda x: _level(c, j, np.exp(x), criterion_db), method="bounded",
                          bounds=(np.log(scan[k - 1]), np.log(scan[k + 1])), options={"xatol": 1e-11})
    bf, thr = float(np.exp(tip.x)), float(tip.fun)
    lo = brentq(lambda f: _level(c, j, f, criterion_db) - thr - 10, 0.3 * bf, bf, xtol=1e-12 * bf)
    hi = brentq(lambda f: _level(c, j, f, criterion_db) - thr - 10, bf, 1.25 * bf, xtol=1e-12 * bf)
    return bf, thr, bf / (hi - lo)


@pytest.mark.parametrize("mu", [0.0, -1e-3, -0.05])
def test_q10_best_frequency_and_threshold_are_not_read_off_the_grid(mu):
    c = _geometric(mu)
    ds = hc.characterize(c, 5)
    bf, thr, q10 = _reference_tuning(c, 5, 40.0)
    assert ds.attrs["best_freq_hz"] == pytest.approx(bf, rel=1e-5)
    assert ds.attrs["threshold_db"] == pytest.approx(thr, abs=1e-3)
    assert ds.attrs["q10"] == pytest.approx(q10, rel=1e-3)
    assert list(ds.summary_status.values[:2]) == [0, 0]


def test_the_review_s_values():
    """The issue's independently computed values: Q10 1667 / 151.5 / 79.35 at mu = 0, -1e-3, -2e-3; the paper
    chain's best frequency 998.57 Hz and threshold 3.8202 dB."""
    for mu, q10 in ((0.0, 1667), (-1e-3, 151.5), (-2e-3, 79.35)):
        assert hc.characterize(_geometric(mu), 5).attrs["q10"] == pytest.approx(q10, rel=5e-4)
    ds = hc.characterize(Cochlea.paper(), 5)
    assert ds.attrs["best_freq_hz"] == pytest.approx(998.57, abs=0.01)
    assert ds.attrs["threshold_db"] == pytest.approx(3.8202, abs=1e-4)


def test_every_tip_and_the_best_frequency_jump_are_reported():
    """The paper chain's curve has a second tip at the basal neighbour's CF (4.40 dB near 2 kHz), and the
    iso-level best frequency jumps from near CF to near 2 CF between 44 and 45 dB SPL (both from the forward
    cascade here)."""
    c = Cochlea.paper()
    ds = hc.characterize(c, 5)
    second = float(ds.tip_hz[1])
    assert 1900 < second < 2050
    assert float(ds.tip_db[1]) == pytest.approx(_level(c, 5, second, 40.0), abs=1e-6)
    assert "44 -> 45 dB" in ds.attrs["best_freq_jumps"]
    resp = [[_response(c, 5, f, L) for f in (1037.0, 1830.0)] for L in (44.0, 45.0)]
    assert resp[0][0] > resp[0][1] and resp[1][1] > resp[1][0]
    # the axis runs on past twice the highest CF, until the curve is well above its tips (here above max_db)
    top = float(ds.freq_hz[-1])
    assert top >= 2 * c.cf_hz[0] and np.isnan(ds.tuning_curve_db[-1])
    assert _response(c, 5, top, ds.attrs["threshold_db"] + 50) < 1e-4 * 10 ** (40 / 20)


def test_no_threshold_gives_no_best_frequency():
    ds = hc.characterize(Cochlea.paper(), 5, criterion_db=100)
    assert np.isnan(ds.attrs["best_freq_hz"]) and np.isnan(ds.attrs["threshold_db"]) and np.isnan(ds.attrs["q10"])
    assert list(ds.summary_status.values) == [1, 1, 1]
    assert ds.summary_status.attrs["flag_meanings"].split()[1] == "no_threshold"


def _dp(c, ratio, l1, l2):
    w2 = float(c.cf_rad_s[4])
    st = hc.TwoTone(l1, l2, ratio, probe_rad_s=w2 / ratio)
    return float(np.abs(hc.steady_state(c, st).spectrum.sel(component=-1, oscillator=5)))


def test_best_f2_f1_between_an_end_and_its_neighbour():
    """The maxima near the range's lower end (grid step 0.053): 1.0324 and 1.0458 (the review's), and scipy's
    bounded minimiser on ``steady_state``."""
    c = Cochlea.paper()
    ds = hc.distortion(c, 5, f2_f1=np.linspace(1.02, 1.6, 12), l2_db=[40, 60], paradigm="l1=l2+10")
    np.testing.assert_allclose(ds.best_f2_f1.values, [1.0324, 1.0458], atol=1e-4)
    ref = minimize_scalar(lambda r: -_dp(c, r, 70.0, 60.0), bounds=(1.02, 1.0727), method="bounded",
                          options={"xatol": 1e-6})
    assert float(ds.best_f2_f1[1]) == pytest.approx(ref.x, rel=1e-4)
    assert float(ds.best_dp_db[1]) == pytest.approx(20 * np.log10(-ref.fun / 1e-4), abs=1e-4)


def test_best_f2_f1_at_an_end_is_nan():
    """Where 2f1-f2 falls from the range's lowest ratio on (low levels), the maximum is not inside it."""
    c = Cochlea.paper()
    ds = hc.distortion(c, 5, f2_f1=[1.1, 1.2, 1.3], l2_db=[10.0], paradigm="l1=l2+10")
    assert _dp(c, 1.1, 20.0, 10.0) > _dp(c, 1.1 + 1e-3, 20.0, 10.0)
    assert np.isnan(ds.best_f2_f1.values).all()


def test_a_loud_probe_has_its_threshold():
    """probe_db = 100, r = 0.25: the threshold is 97.5004 dB (the review's, HB and time domain); the scan point
    sup_db = probe_db needs more than 256 harmonics. S there is -1 dB by ``steady_state`` with 1024."""
    c = Cochlea.paper()
    tc = hc.suppression_tuning(c, probe_db=100, sup_ratio=[0.25])
    assert int(tc.status[0]) == 0
    thr = float(tc.threshold_db[0])
    assert thr == pytest.approx(97.5004, abs=1e-3)
    ds = hc.steady_state(c, hc.TwoTone(100, [-np.inf, thr], 0.25), max_harmonics=1024)
    a = ds.probe_amplitude.sel(oscillator=5).values
    assert 20 * np.log10(a[1] / a[0]) == pytest.approx(-1.0, abs=1e-4)


def test_attributes_describe_the_user_s_cochlea():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = Cochlea.greenwood(30, 100, 10000, chains=3)
    tc = hc.suppression_tuning(c, probe_oscillator=14, sup_ratio=[0.5, 2.0])
    assert tc.attrs["n_oscillators"] == 30 and tc.attrs["probe_oscillator"] == 14
    assert "graph" in tc.attrs["topology"] and "coordinate" not in tc.attrs["topology"]
    np.testing.assert_array_equal(tc.attrs["feeds"], np.maximum(np.arange(30) - 3, -1) + 1)
    np.testing.assert_allclose(tc.attrs["oscillator_cf_hz"], c.cf_hz, rtol=1e-15)
    assert tc.attrs["probe_hz"] == pytest.approx(c.cf_hz[13], rel=1e-15)
    assert hc.suppression_tuning(Cochlea.paper(), sup_ratio=[2.0]).attrs["n_oscillators"] == 10
    varied = Cochlea.geometric(10, 1e5, 2, np.linspace(-0.05, -0.1, 10), 1)
    np.testing.assert_array_equal(hc.characterize(varied, 5).attrs["mu"], varied.mu)


def test_growth_slopes_are_called_what_they_are():
    """The slopes are finite differences over the grid, and say so: on a coarse grid far from the derivative
    (1.61 at L1 = 40 on [0, 40, 70]), on a fine one the low-level derivative, 2 dB/dB (2f1-f2 grows as a1^2 a2)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = Cochlea.greenwood(30, 100, 10000, chains=3)
    ds = hc.distortion(c, 14, l1_db=[0.0, 40.0, 70.0], l2_db=[0.0])
    name = ds.slope_l1.attrs["long_name"]
    assert "finite difference" in name and "not the derivative at the point" in name
    assert abs(float(ds.slope_l1.sel(dp="2f1-f2", oscillator=14, l1_db=40.0).squeeze()) - 2.0) > 0.2
    fine = hc.distortion(c, 14, l1_db=[-0.01, 0.0, 0.01], l2_db=[0.0])
    assert float(fine.slope_l1.sel(dp="2f1-f2", oscillator=14, l1_db=0.0).squeeze()) == pytest.approx(2.0, abs=1e-3)


def test_mu_zero_warns_and_reports_an_infinite_gain():
    with pytest.warns(UserWarning, match="mu = 0 at oscillator"):
        c = Cochlea.geometric(10, 1e5, 2, 0.0, 1)
    g = c.small_signal_gain([c.cf_hz[3]])
    gain = g.gain_db.values[0]
    assert np.isinf(gain[3:]).all() and (gain[3:] > 0).all()
    # upstream of it: the product of the sections' linear gains 1 / |w / w_k - 1|
    d = c.cf_hz[3] / c.cf_hz[:3] - 1
    np.testing.assert_allclose(gain[:3], -20 * np.cumsum(np.log10(np.abs(d))), rtol=1e-12)
    assert g.attrs["infinite_gain"] == 7


def test_best_f2_f1_where_the_lowest_ratio_needs_more_harmonics():
    """Equal primaries at 65-75 dB: at f2/f1 = 1.02 the state needs more than 256 harmonics (the review found
    finite, wrong best ratios there). Solved again with more, every point converges; 2f1-f2 falls from the
    lowest ratio on (scipy's bounded minimiser on ``steady_state`` with 1024 harmonics finds the end), so there
    is no maximum inside the range: NaN, both the ratio and its level."""
    c = Cochlea.paper()
    ds = hc.distortion(c, 5, f2_f1=np.linspace(1.02, 1.2, 5), l2_db=[70.0], paradigm="equal")
    assert int((ds.status != 0).sum()) == 0
    assert np.isnan(ds.best_f2_f1.values).all() and np.isnan(ds.best_dp_db.values).all()
    w2 = float(c.cf_rad_s[4])

    def dp(r):
        st = hc.TwoTone(70.0, 70.0, r, probe_rad_s=w2 / r)
        return float(np.abs(hc.steady_state(c, st, max_harmonics=1024).spectrum.sel(component=-1, oscillator=5)))

    ref = minimize_scalar(lambda r: -dp(r), bounds=(1.02, 1.065), method="bounded", options={"xatol": 1e-5})
    assert ref.x < 1.0201
    assert float(ds.dp_db.sel(dp="2f1-f2", oscillator=5).isel(f2_f1=0).squeeze()) == pytest.approx(
        20 * np.log10(dp(1.02) / 1e-4), abs=1e-8)


def test_a_threshold_below_the_range_searched_is_not_reported():
    """With min_db = 30 the criterion is already exceeded at the first level (the threshold is 23.508 dB SPL,
    below the range): NaN with status below_min, not min_db with status ok."""
    tc = hc.suppression_tuning(Cochlea.paper(), sup_ratio=[2.0], min_db=30)
    assert np.isnan(float(tc.threshold_db[0]))
    assert tc.status.attrs["flag_meanings"].split()[int(tc.status[0])] == "below_min"
    assert float(hc.suppression_tuning(Cochlea.paper(), sup_ratio=[2.0]).threshold_db[0]) == pytest.approx(
        23.508, abs=1e-3)


@pytest.mark.parametrize("call, name", [
    (lambda: hc.distortion(Cochlea.paper(), 5, f2_f1=1.2 + 0j), "f2_f1"),
    (lambda: hc.distortion(Cochlea.paper(), 5, l1_db=[40 + 1j], l2_db=[40]), "l1_db"),
    (lambda: hc.suppression_tuning(Cochlea.paper(), sup_ratio=[2 + 1j]), "sup_ratio"),
    (lambda: hc.suppression_tuning(Cochlea.paper(), criterion_db=1j), "criterion_db"),
    (lambda: hc.suppression_tuning(Cochlea.paper(), probe_db=[30, 40]), "probe_db"),
    (lambda: hc.characterize(Cochlea.paper(), 5, criterion_db=1j), "criterion_db"),
    (lambda: hc.characterize(Cochlea.paper(), 5, fit_db=(40,)), "fit_db"),
    (lambda: hc.characterize(Cochlea.paper(), 5, freq_hz=np.linspace(500, 2000, 50) + 0j), "freq_hz"),
    (lambda: hc.small_signal_gain(Cochlea.paper(), [1000 + 1j]), "freq_hz"),
    (lambda: hc.single_tone_response(Cochlea.paper(), freq_hz=994.7, level_db=[1j]), "level_db"),
    (lambda: Cochlea.from_hz("1000"), "cf_hz"),
    (lambda: hc.steady_state(Cochlea.paper(), hc.TwoTone(30, 60, 8), max_harmonics=8.5), "max_harmonics"),
    (lambda: hc.Waveform.noise(60, 1 / 44100, 44100, color="pink"), "duration_s"),
    (lambda: hc.suppression_tuning(Cochlea.paper(), scan_step_db=0), "scan_step_db"),
    (lambda: hc.suppression_tuning(Cochlea.paper(), scan_step_db=-5), "scan_step_db"),
    (lambda: hc.Waveform.tones([1000, 2000], [60, 70, 80], 0.01, 44100), "level_db"),
    (lambda: hc.Waveform.tones([], [], 0.01, 44100), "freq_hz"),
    (lambda: Cochlea.geometric(10, 1e5, 2, -0.05 + 0.01j, 1), "mu"),
    (lambda: Cochlea.geometric(10, 1e5, 2, -0.05, 1 + 1j), "coupling"),
    (lambda: Cochlea.geometric(10, 1e5, 2, -0.05, [1.0, 1.0]), "coupling"),
    (lambda: hc.Tones([1.0, 2.0], amplitude=[1 + 1j, 1.0]), "amplitude"),
    (lambda: hc.Waveform(np.ones(10), 1000.9).write("/nonexistent/x.wav"), "sample rate"),
    (lambda: hc.Waveform(np.ones(10), 0.5).write("/nonexistent/x.wav"), "sample rate"),
    (lambda: hc.Waveform(np.ones(4), 44100) + hc.Waveform(np.ones(4), 44100.0000001), "44100.0000001"),
])
def test_bad_arguments_are_one_input_error_naming_them(call, name):
    with pytest.raises(InputError, match=name):
        call()


def test_no_input_reaches_the_place():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = Cochlea.geometric(10, 1e5, 2, -0.05, 0.0)
    for call in (lambda: hc.characterize(c, 5), lambda: hc.suppression_tuning(c, 30, 5),
                 lambda: hc.distortion(c, 5)):
        with pytest.raises(InputError, match="receives no input"):
            call()


def test_the_time_budget_is_a_budget():
    """No oscillator reports more simulated time than ``max_time_s``; one that needed more is not ok."""
    c = Cochlea.paper()
    ds = hc.steady_state(c, hc.TwoTone(30, 60, 1.01), method="time", max_time_s=0.05, strict=False)
    assert (ds.simulated_time_s.values <= 0.05).all()
    assert (ds.status.values != 0).any()


def test_a_long_time_domain_run_is_announced():
    """20 points at w_p = 1e6 rad/s, far above every CF: the estimate (within 2x of the steps actually taken
    on small cases here) says so before the work starts (the warning made an error stops the call there)."""
    import warnings

    from hopfcochlea.solvers.time_domain import step_size_constant, two_tone_work

    c = Cochlea.paper()
    for st, budget in ((hc.TwoTone(30, np.linspace(40, 90, 16), [8, 0.25]), 30.0),
                       (hc.TwoTone(30, [40, 60], [1.1], probe_rad_s=1e6), 0.1)):
        wp = st.probe_frequency(c)
        r, f, g = st.grid()
        est = two_tone_work(c.cf_rad_s, c.mu, np.full(r.shape, wp), (r - 1) * wp, f, g, 1e-6,
                            step_size_constant(1e-6), budget)
        done = float(hc.steady_state(c, st, method="time", strict=False, max_time_s=budget).n_steps.sum())
        assert 0.4 < est / done < 2.5
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        with pytest.raises(UserWarning, match="integration steps ahead"):
            hc.steady_state(c, hc.TwoTone(30, np.linspace(40, 90, 10), [8, 0.25], probe_rad_s=1e6), method="time")
