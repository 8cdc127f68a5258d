"""The compiled time-domain engine against exact solutions and harmonic balance."""

import re

import numpy as np
import pytest

from hopfcochlea import (
    Cochlea,
    InputError,
    NotConvergedError,
    Status,
    Tones,
    TwoTone,
    single_tone_response,
    steady_state,
)
from hopfcochlea.solvers import chain
from hopfcochlea.solvers.single_tone import single_tone_cascade
from hopfcochlea.units import db_spl_to_amplitude

from .invariants import power_balance

MODELS = [
    Cochlea.paper(),
    Cochlea.geometric(6, 4e4, 1.6, mu=-0.15, coupling=1.0),
    # non-geometric CF array, per-oscillator mu, lossy coupling
    Cochlea(cf_rad_s=[5e4, 3.1e4, 2.9e4, 1.2e4, 4.4e3], mu=[-0.02, -0.08, -0.05, -0.2, -0.01], coupling=0.9),
]


@pytest.mark.parametrize("model", range(len(MODELS)))
def test_single_tone_matches_exact_cascade(model):
    c = MODELS[model]
    for w in (c.cf_rad_s[1], 0.7 * c.cf_rad_s[-1], 1.3 * c.cf_rad_s[0]):
        for lev in (10.0, 60.0, 100.0):
            exact = single_tone_response(c, w, lev).response.values
            ds = steady_state(c, Tones([w], level_db=[lev]), method="time", rtol=1e-6)
            got = ds.response.isel(tone=0).values
            assert bool(ds.converged.all())
            assert np.max(np.abs(got - exact) / np.abs(exact)) < 1e-6, (model, w, lev)


def test_linear_gain_and_critical_point():
    c = Cochlea(cf_rad_s=[3e3], mu=-0.05)
    ds = steady_state(c, Tones([3e3], amplitude=[1e-8]), method="time")
    assert ds.amplitude.item() / 1e-8 == pytest.approx(20.0, rel=1e-6)
    c0 = Cochlea(cf_rad_s=[3e3], mu=0.0)
    ds0 = steady_state(c0, Tones([3e3], amplitude=[1e-2]), method="time", max_time_s=60.0)
    assert ds0.amplitude.item() == pytest.approx(1e-2 ** (1 / 3), rel=1e-6)


def test_convergence_order_is_four():
    """Global error of the Lawson RK4 chain integrator vs the exact single-tone solution, lab frame."""
    c = Cochlea(cf_rad_s=[2e3, 1e3, 5e2], mu=-0.1)
    w = 1.2e3
    a = db_spl_to_amplitude(80.0)
    u_exact = single_tone_cascade(c.cf_rad_s, c.mu, 1.0, w, a)
    T = 0.05
    hs, errs = [], []
    for n in (250, 500, 1000, 2000):
        h = T / n
        u = u_exact.astype(complex).copy()  # z(0) on the exact periodic orbit
        chain.integrate_chain(u, c.cf_rad_s, c.mu, 1.0, c.feeds, 0.0, np.array([a + 0j]), np.array([w]), 0.0, h, n, 0,
                           np.empty((0, 3), complex))
        errs.append(np.max(np.abs(u - u_exact * np.exp(1j * w * T))))
        hs.append(h)
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 3.8 < slope < 4.3, (slope, errs)


def test_two_tone_matches_hb_on_paper_points(paper):
    st = TwoTone(30.0, [30.0, 65.0, 100.0], [8.0, 0.125])
    ref = steady_state(paper, st, method="hb")
    got = steady_state(paper, st, method="time", rtol=1e-6)
    for var in ("probe_amplitude", "suppressor_amplitude"):
        a, b = got[var].values, ref[var].values
        keep = b > 1e-9 * b.max()
        assert np.max(np.abs(a - b)[keep] / b[keep]) < 1e-6, var


def test_three_tones_windowed_demodulation(paper):
    """Quasi-periodic input through the whole-chain engine: a third tone of negligible level leaves the
    two-tone harmonic-balance response unchanged to the demodulation accuracy."""
    w = np.array([6250.0, 6250.0 * 2.0, 6250.0 * 3.3])
    lev = np.array([40.0, 40.0, -200.0])
    ds = steady_state(paper, Tones(w, level_db=lev), method="time", rtol=1e-4)
    ref = steady_state(paper, Tones(w[:2], level_db=lev[:2]), method="hb")
    got = ds.response.isel(tone=slice(0, 2)).values
    exp = ref.response.values
    keep = np.abs(exp) > 1e-2 * np.abs(ref.spectrum).max("component").values
    assert bool(ds.converged.all())
    assert np.max(np.abs(got - exp)[keep] / np.abs(exp)[keep]) < 1e-4


def test_not_converged_is_reported():
    with pytest.warns(UserWarning, match="small-signal gain 120 dB"):  # 1/|mu| = 1e6: a true warning
        c = Cochlea(cf_rad_s=[1e3], mu=-1e-6)  # settles in ~ 1e3 s
    with pytest.raises(NotConvergedError) as info:
        steady_state(c, TwoTone(0.0, 0.0, 2.0, probe_rad_s=1e3), method="time", max_time_s=0.01)
    ds = info.value.dataset
    assert not bool(ds.converged.all()) and ds.status.values.item() == Status.TIME_BUDGET
    assert np.all(np.isfinite(ds.probe_amplitude.values))  # what was computed is kept, flagged
    ds2 = steady_state(c, TwoTone(0.0, 0.0, 2.0, probe_rad_s=1e3), method="time", max_time_s=0.01, strict=False)
    assert "time_budget x1" in ds2.attrs["problems"]


def test_beat_period_beyond_the_budget_is_not_integrated(paper):
    """r = 1 + 1e-7: the beat period 2 pi / |w_s - w_p| = 1e4 s exceeds the 30 s budget; no number is made up."""
    ds = steady_state(paper, TwoTone(30.0, 60.0, 1.0000001), method="time", strict=False)
    assert ds.status.values[0] == Status.TIME_BUDGET and bool(ds.probe_amplitude.isnull().all())
    assert bool(ds.suppressor_amplitude.isnull().all()) and bool(ds.spectrum.isnull().all())
    assert bool((ds.status.values[1:] == Status.INPUT_NOT_CONVERGED).all())  # the cause is named once, upstream
    assert "beat period" in ds.attrs["problems"] and "method='hb'" in ds.attrs["problems"]
    assert int(ds.n_steps.max()) == 0
    hb = steady_state(paper, TwoTone(30.0, 60.0, 1.0000001), method="hb")  # harmonic balance has no such limit
    assert bool(hb.converged.all())


def test_self_oscillation_rejected(paper):
    c = Cochlea(cf_rad_s=paper.cf_rad_s, mu=0.02)
    with pytest.raises(ValueError, match="mu > 0 at oscillator"):
        steady_state(c, Tones(np.array([5e3, 6e3, 7e3]), level_db=[30.0, 30.0, 30.0]), method="time")


def test_chain_integrator_carries_state_across_chunks():
    """Integrating in chunks (state and time carried over) is the same computation as one long call."""
    c = Cochlea.paper()
    amp = np.array([1e-2 + 0j, 3e-3j])
    nu = np.array([0.0, 1.7e4])
    h = 2e-7
    u1 = np.zeros(c.n, complex)
    chain.integrate_chain(u1, c.cf_rad_s, c.mu, 1.0, c.feeds, 6250.0, amp, nu, 0.0, h, 3000, 0,
                       np.empty((0, c.n), complex))
    u2 = np.zeros(c.n, complex)
    t = 0.0
    for n in (1000, 1500, 500):
        t = chain.integrate_chain(u2, c.cf_rad_s, c.mu, 1.0, c.feeds, 6250.0, amp, nu, t, h, n, 0,
                               np.empty((0, c.n), complex))
    assert t == pytest.approx(3000 * h, rel=1e-14)
    np.testing.assert_allclose(u2, u1, rtol=1e-12, atol=1e-18)


def test_time_domain_invariants():
    """Phase covariance and power balance (docs/numerics.md Sec. 5) hold for the time-domain spectra."""
    c = Cochlea.geometric(5, 5e4, 2.0, mu=-0.08)
    kw = {"probe_rad_s": 1.25e4}
    base = steady_state(c, TwoTone(50.0, 80.0, 2.7, **kw), method="time", rtol=1e-7)
    a, b = 1.1, -0.4
    rot = steady_state(c, TwoTone(50.0, 80.0, 2.7, probe_phase_rad=a, sup_phase_rad=b, **kw), method="time",
                       rtol=1e-7)
    n = base.component
    expect = base.spectrum * np.exp(1j * (a + n * (b - a)))
    scale = np.abs(base.spectrum).max("component")
    assert float((np.abs(rot.spectrum - expect) / scale).max()) < 1e-6
    # power balance per oscillator: mu <|u|^2> - <|u|^4> + Re <conj(u) F> = 0
    spec = base.spectrum.values
    K = spec.shape[1] // 2
    F = np.zeros(2 * K + 1, complex)
    F[K], F[K + 1] = db_spl_to_amplitude(50.0), db_spl_to_amplitude(80.0)
    for j in range(c.n):
        assert power_balance(spec[j], F, c.mu[j]) < 1e-6
        F = c.coupling * spec[j]


def test_progress_callback_follows_the_grid(paper):
    calls = []
    st = TwoTone(30.0, np.arange(30.0, 101.0, 10.0), [8.0, 0.125])
    ds = steady_state(paper, st, method="time", progress=lambda done, total: calls.append((done, total)))
    # (point, oscillator) solves: 16 points x 10 oscillators
    assert calls[-1] == (160, 160) and all(a <= b for (a, _), (b, _) in zip(calls, calls[1:], strict=False))
    ref = steady_state(paper, st, method="hb")
    assert np.max(np.abs(ds.probe_amplitude / ref.probe_amplitude - 1)).item() < 1e-6


def test_verify_step_estimates_the_discretisation_error(paper):
    """Halving the step: the change estimates the coarse error (4th order: ~15/16 of it) and the returned
    finer solution is an order of magnitude better; all measured against harmonic balance."""
    st = TwoTone(30.0, [30.0, 65.0, 100.0], [8.0, 0.125])
    ref = steady_state(paper, st, method="hb")
    coarse = steady_state(paper, st, method="time", rtol=1e-4)
    fine = steady_state(paper, st, method="time", rtol=1e-4, verify_step=True)

    def err(ds):
        return max(float(np.abs(ds[v] - ref[v]).max() / np.abs(ref[v]).max()) for v in ("probe", "suppressor"))

    est = float(fine.step_change.max())
    assert err(coarse) / 3 < est < 3 * err(coarse)
    assert err(fine) < est / 5
    assert bool(fine.converged.all())


def test_bad_solver_arguments(paper):
    for kwargs, field in (({"max_time_s": 0.0, "method": "time"}, "max_time_s"), ({"rtol": 0.5}, "rtol"),
                          ({"method": "rk4"}, "method"), ({"stability": "maybe"}, "stability"),
                          ({"max_harmonics": 2000}, "harmonics")):
        with pytest.raises(InputError, match=field):
            steady_state(paper, TwoTone(30, 60, 8), **kwargs)


@pytest.mark.parametrize(("stim", "kwargs", "option"), [
    ("two", {"method": "hb", "verify_step": True}, "verify_step"),
    ("two", {"method": "hb", "max_time_s": 5.0}, "max_time_s"),
    ("two", {"method": "time", "verify_harmonics": True}, "verify_harmonics"),
    ("two", {"method": "time", "stability": "hill"}, "stability='hill'"),
    ("two", {"method": "time", "max_harmonics": 64}, "max_harmonics"),
    ("three", {"method": "time", "verify_harmonics": True}, "verify_harmonics"),
    ("three", {"method": "auto", "verify_step": True}, "verify_step"),
    ("three", {"stability": "hill"}, "stability='hill'"),
    ("three", {"min_harmonics": 8}, "min_harmonics"),
])
def test_options_that_do_not_apply_are_errors(paper, stim, kwargs, option):
    s = TwoTone(30, 60, 8) if stim == "two" else Tones([6250.0, 12500.0, 20000.0], level_db=40.0)
    with pytest.raises(InputError, match=re.escape(option) + ": does not apply to"):
        steady_state(paper, s, **kwargs)


def test_method_is_case_insensitive(paper):
    assert steady_state(paper, TwoTone(30, 60, 8), method="HB").attrs["method"] == "hb"


def test_three_tones_against_solve_ivp():
    """A genuine three-tone case on a two-oscillator chain: the whole-chain engine's demodulated amplitudes
    against scipy's DOP853 (rtol 1e-10) integrated to steady state and demodulated with the same window."""
    from scipy.integrate import solve_ivp

    c = Cochlea(cf_rad_s=[2.0e3, 1.0e3], mu=-0.2)
    w = np.array([1.0e3, 1.3e3, 1.75e3])
    a = db_spl_to_amplitude(np.array([70.0, 75.0, 72.0]))
    ds = steady_state(c, Tones(w, amplitude=a), method="time", rtol=1e-7)
    assert bool(ds.converged.all()) and bool(ds.stable.all())

    def rhs(t, y):
        z = y[:2] + 1j * y[2:]
        forcing = np.array([np.sum(a * np.exp(1j * w * t)), z[0]])
        dz = c.cf_rad_s * ((c.mu + 1j) * z - np.abs(z) ** 2 * z + forcing)
        return np.concatenate([dz.real, dz.imag])

    T = 2 * np.pi / 50.0  # every tone difference is a multiple of 50 rad/s: T is a common period
    t_end = 0.2 + 4 * T  # decay rate >= |mu| w_2 = 200 1/s: transients below 1e-17 by then
    n = 4096
    t_eval = t_end - 4 * T + 4 * T * np.arange(n) / n
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(4), method="DOP853", rtol=1e-10, atol=1e-14, t_eval=t_eval)
    z = sol.y[:2] + 1j * sol.y[2:]
    ref = np.array([[np.mean(zj * np.exp(-1j * wk * t_eval)) for zj in z] for wk in w])  # exact over 4 periods
    got = ds.response.values
    assert np.max(np.abs(got - ref) / np.abs(ref)) < 1e-5


def test_one_result_whatever_the_core_count(monkeypatch):
    """The time domain's points are chunked by the core count (a sweep's workers use one kernel thread): the
    result of every point is the same bits with one kernel thread or two (before, each chunk dropped the harmonics
    below 1e-16 of its own largest point, so a point's input to the next oscillator depended on its chunk
    partners: 285 of 1536 probe values differed on this grid)."""
    import warnings

    warnings.simplefilter("ignore")
    for kappa in (0.7, 1.3):
        c = Cochlea.geometric(8, 2 * np.pi * 16000, 2.0, -0.08, kappa)
        st = TwoTone(probe_db=[15.0, 50.0], sup_db=np.linspace(40, 90, 6), sup_ratio=[4.0, 0.25], probe_oscillator=4)
        res = []
        for n in ("2", "1"):
            monkeypatch.setenv("HOPFCOCHLEA_THREADS", n)
            res.append(steady_state(c, st, method="time", strict=False))
        for name in ("spectrum", "n_harmonics", "n_steps", "simulated_time_s", "status"):
            assert np.array_equal(res[0][name].values, res[1][name].values, equal_nan=True), (kappa, name)


def test_dp_growth_in_the_time_domain_needs_only_the_place():
    """The distortion-product growth read at the probe place solves that place and the oscillators feeding it
    (the time domain could not settle the apical oscillator 10 within its 30 s budget at 68 dB, which failed
    ``reproduce --method time`` once the budget was kept); it agrees with harmonic balance to 1e-6."""
    from hopfcochlea.experiments import dp_growth

    td = dp_growth.compute(levels_db=[30.0, 68.0], method="time")
    hb = dp_growth.compute(levels_db=[30.0, 68.0], method="hb")
    assert td.attrs["problems"] == "none"
    np.testing.assert_allclose(td.dp_vs_f1.values, hb.dp_vs_f1.values, rtol=1e-6)
    np.testing.assert_allclose(td.dp_vs_f2.values, hb.dp_vs_f2.values, rtol=1e-6)
