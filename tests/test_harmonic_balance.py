"""Harmonic balance against the exact cascade, the time-domain engine, and the model's invariants."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hopfcochlea import Cochlea, NotConvergedError, Status, Tones, TwoTone, single_tone_response, steady_state
from hopfcochlea.solvers import harmonic_balance as hb
from hopfcochlea.solvers import hb_chain

from .invariants import power_balance
from .test_time_domain import MODELS


@pytest.mark.parametrize("model", range(len(MODELS)))
def test_single_tone_exact_to_1e12(model):
    c = MODELS[model]
    for w in (c.cf_rad_s[0] * 1.1, c.cf_rad_s[c.n // 2], c.cf_rad_s[-1] * 0.5):
        for lev in (0.0, 50.0, 110.0):
            exact = single_tone_response(c, w, lev).response.values
            got = steady_state(c, Tones([w], level_db=[lev]), method="hb").response.isel(tone=0).values
            assert np.max(np.abs(got - exact) / np.abs(exact)) < 1e-12


def test_critical_point_cube_root():
    c = Cochlea(cf_rad_s=[1e3], mu=0.0)
    ds = steady_state(c, Tones([1e3], amplitude=[1e-3]), method="hb")
    assert ds.amplitude.item() == pytest.approx(0.1, rel=1e-12)


def _models():
    n = st.integers(1, 5)

    def build(n, mu, cf1, gamma, jitter, kappa):
        cf = cf1 * gamma ** -np.arange(n) * (1 + np.array(jitter[:n]))
        return Cochlea(cf_rad_s=cf, mu=mu, coupling=kappa)

    # lowest CF >= ~300 rad/s and |mu| >= 0.03 keep the slowest settling time near the paper chain's
    return st.builds(build, n, st.floats(-0.3, -0.03), st.floats(5e3, 1e5), st.floats(1.2, 2.0),
                     st.lists(st.floats(-0.1, 0.1), min_size=5, max_size=5), st.floats(0.7, 1.2))


ratios = st.one_of(st.floats(0.1, 0.85), st.floats(1.2, 9.0), st.sampled_from([np.sqrt(2), 1 / np.pi, np.e]))


@settings(max_examples=25)
@given(model=_models(), ratio=ratios, probe_db=st.floats(0.0, 110.0), sup_db=st.floats(0.0, 110.0),
       probe_pos=st.floats(0.0, 1.0))
def test_hb_agrees_with_time_domain(model, ratio, probe_db, sup_db, probe_pos):
    """1e-6 relative on every probe/suppressor amplitude above 1e-9 of the largest, random models."""
    wp = float(np.exp(np.log(model.cf_rad_s[0]) * (1 - probe_pos) + np.log(model.cf_rad_s[-1]) * probe_pos))
    stim = TwoTone(probe_db, sup_db, ratio, probe_rad_s=wp)
    ref = steady_state(model, stim, method="hb")
    got = steady_state(model, stim, method="time", rtol=1e-6, max_time_s=60.0)
    amps = np.concatenate([ref.probe_amplitude.values, ref.suppressor_amplitude.values])
    test = np.concatenate([got.probe_amplitude.values, got.suppressor_amplitude.values])
    keep = amps > 1e-9 * amps.max()
    assert np.max(np.abs(test - amps)[keep] / amps[keep]) < 1e-6


def test_hb_agrees_with_time_domain_dense_spectrum():
    """A strongly nonlinear point with many harmonics (ratio near 1, both tones loud)."""
    c = Cochlea.geometric(4, 2e4, 1.5, mu=-0.05)
    stim = TwoTone(95.0, 95.0, 1.25, probe_rad_s=1.2e4)
    ref = steady_state(c, stim, method="hb")
    got = steady_state(c, stim, method="time", rtol=1e-7)
    assert int(ref.n_harmonics.max()) >= 8
    for n in (-2, -1, 0, 1, 2):
        a, b = got.spectrum.sel(component=n).values, ref.spectrum.sel(component=n).values
        assert np.max(np.abs(a - b) / np.abs(b)) < 1e-6, n


def test_phase_covariance():
    """F -> (f e^{i a}, g e^{i b}) maps c_n -> c_n e^{i (a + n (b - a))} (equivariance + time shift)."""
    c = Cochlea.paper()
    a, b = 0.7, -2.1
    base = steady_state(c, TwoTone(40.0, [50.0, 90.0], [8.0, 0.125]), method="hb")
    rot = steady_state(c, TwoTone(40.0, [50.0, 90.0], [8.0, 0.125], probe_phase_rad=a, sup_phase_rad=b),
                       method="hb")
    n = base.component
    expect = base.spectrum * np.exp(1j * (a + n * (b - a)))
    scale = np.abs(base.spectrum).max("component")
    assert float((np.abs(rot.spectrum - expect) / scale).max()) < 1e-10


def test_power_balance():
    c = Cochlea(cf_rad_s=[5e4, 2e4, 9e3, 4e3], mu=[-0.05, -0.1, -0.02, -0.07], coupling=0.9)
    ds = steady_state(c, TwoTone(60.0, [40.0, 80.0, 105.0], [3.0, 0.3], probe_rad_s=9e3), method="hb")
    for r in ds.sup_ratio.values:
        for lev in ds.sup_db.values:
            spec = ds.spectrum.sel(sup_ratio=r, sup_db=lev).values
            K = (spec.shape[1] - 1) // 2
            F = np.zeros(2 * K + 1, complex)
            F[K] = 1e-4 * 10 ** (60 / 20)
            F[K + 1] = 1e-4 * 10 ** (lev / 20)
            for j in range(c.n):
                assert power_balance(spec[j], F, c.mu[j]) < 1e-10
                F = c.coupling * spec[j]


def test_mu_zero_with_a_component_at_a_cf():
    """mu = 0 (the critical point), the suppressor an octave above the probe of oscillator 4: component 7 lies at
    oscillator 1's CF, where a_n = 0, so the out-of-band estimate that starts the solve at 2K is infinite there.
    It used to make the state non-finite; now the states converge and agree with the time-domain engine
    (rtol 1e-6; measured 3e-8 and 1.5e-7)."""
    c = Cochlea.geometric(5, 1e5, 2.0, mu=0.0)
    for lev in (60.0, 80.0):
        stim = TwoTone(30.0, lev, 2.0, probe_oscillator=4)
        ds = steady_state(c, stim, method="hb")
        td = steady_state(c, stim, method="time")
        for var in ("probe_amplitude", "suppressor_amplitude"):
            np.testing.assert_allclose(ds[var], td[var], rtol=1e-6)


@pytest.mark.parametrize(("ratio", "level"), [(8.0, 100.0), (0.125, 100.0), (1.15, 90.0), (0.9, 110.0), (2.0, 70.0)])
def test_doubling_k_changes_nothing(ratio, level):
    c = Cochlea.paper()
    stim = TwoTone(80.0, level, ratio)
    ds = steady_state(c, stim, method="hb")
    K = int(ds.n_harmonics.max())
    big = steady_state(c, stim, method="hb", min_harmonics=2 * K, max_harmonics=max(2 * K, 8))
    for var in ("probe_amplitude", "suppressor_amplitude"):
        assert np.max(np.abs(big[var] - ds[var]) / ds[var]).item() < 1e-10
    assert int(big.n_harmonics.min()) >= 2 * K


def test_k_follows_the_spectrum_it_needs():
    """Loud two-tone points (distortion-map primaries, up to 80 dB SPL): the K each oscillator is solved at holds
    every harmonic above 1e-15 of its largest, and is at most 1.6 times that extent (the estimate's margin, 1.15,
    times the quarter-octave rounding, 1.25) plus 8 (a point starts at its input's own extent, above 1e-16 of the
    input's largest, which can exceed the response's by a few harmonics): measured on a reference spectrum solved
    at K = 512. Doubling from 4 used up to twice the extent (and 8 times the LU work)."""
    c = Cochlea.paper()
    w2 = float(c.cf_rad_s[4])
    ratio = np.array([1.05, 1.2, 1.4, 1.1])
    lev = np.array([80.0, 70.0, 80.0, 60.0])
    amp = (1e-4 * 10 ** (lev / 20)).astype(complex)
    w1 = w2 / ratio
    got = hb_chain.solve(c.cf_rad_s, c.mu, 1.0, w1, w2 - w1, amp, amp, 4, 256, 0)
    ref = hb_chain.solve(c.cf_rad_s, c.mu, 1.0, w1, w2 - w1, amp, amp, 512, 512, 0)
    assert np.all(got[4] == hb.OK) and np.all(ref[4] == hb.OK)
    mag = np.abs(ref[0])
    n = np.abs(np.arange(-512, 513))
    extent = np.max(np.where(mag > 1e-15 * mag.max(axis=-1, keepdims=True), n, 0), axis=-1)
    k = got[1]
    assert extent.max() >= 100  # loud enough to need many harmonics
    assert np.all(k >= extent) and np.all(k <= 1.6 * extent + 8), np.c_[k.ravel(), extent.ravel()]
    K = (got[0].shape[-1] - 1) // 2
    scale = mag.max(axis=-1)
    dev = np.abs(hb.pad(got[0].reshape(-1, 2 * K + 1), 512).reshape(ref[0].shape) - ref[0]).max(axis=-1) / scale
    assert dev.max() < 1e-12


def test_floquet_exponents_obey_contraction_bound():
    c = Cochlea.paper()
    stim = TwoTone(30.0, [30.0, 70.0, 100.0], [8.0, 4.0, 0.25, 0.125])
    hill = steady_state(c, stim, method="hb", stability="hill")
    bound = steady_state(c, stim, method="hb", stability="bound")
    assert bool(hill.stable.all())
    assert float((hill.floquet_max_real - bound.floquet_max_real).max()) <= 1e-6 * float(c.cf_rad_s.max())
    # linear regime: the slowest exponent is the oscillator's own decay w_j mu_j
    lin = steady_state(c, TwoTone(-60.0, -60.0, 8.0), method="hb", stability="hill")
    np.testing.assert_allclose(lin.floquet_max_real.values, c.cf_rad_s * c.mu, rtol=1e-6)


def test_truncation_limit_is_flagged():
    c = Cochlea.paper()
    stim = TwoTone(100.0, 100.0, 1.3)
    with pytest.raises(NotConvergedError, match="harmonic_limit x") as info:
        steady_state(c, stim, method="hb", min_harmonics=1, max_harmonics=2)
    ds = info.value.dataset
    assert not bool(ds.converged.all())
    limited = ds.status == Status.HARMONIC_LIMIT
    assert bool(limited.any()) and bool((ds.truncation.where(limited) > 1e-13).any())
    assert set(np.unique(ds.status.values)) <= {Status.OK, Status.HARMONIC_LIMIT, Status.INPUT_NOT_CONVERGED}


def test_mu_positive_two_tones_by_either_method_three_refused():
    """mu > 0 at one section: harmonic balance gives the entrained state with the Hill matrix's exponents (tested
    against DOP853 in test_emissions), the whole chain's time domain the same state, entrained (a tone at the
    emitter's CF entrains it); three tones refuse, naming the section."""
    c = Cochlea.geometric(3, 1e4, 2.0, mu=[-0.05, 0.01, -0.05])
    ds = steady_state(c, TwoTone(30, 60, 2.0, probe_oscillator=2), method="hb")
    assert ds.attrs["stability"].startswith("Hill") and bool(ds.locked.all())
    td = steady_state(c, TwoTone(30, 60, 2.0, probe_oscillator=2), method="time")
    assert bool(td.locked.all()) and np.isnan(td.emission_hz.values).all()
    ref = ds.spectrum.reindex(component=td.component, fill_value=0.0)
    np.testing.assert_allclose(td.spectrum.values, ref.values, rtol=0, atol=1e-7 * float(np.abs(ref).max()))
    with pytest.raises(ValueError, match="oscillator\\(s\\) 2"):
        steady_state(c, Tones(np.array([1e3, 2e3, 3e3]), level_db=[30.0, 30.0, 30.0]), method="time")


def test_batched_equals_pointwise():
    """Continuation along the level axis changes nothing against independent solves."""
    c = Cochlea.paper()
    levels = np.array([30.0, 55.0, 80.0, 100.0])
    grid = steady_state(c, TwoTone(30.0, levels, 4.0), method="hb")
    for lev in levels:
        one = steady_state(c, TwoTone(30.0, lev, 4.0), method="hb")
        np.testing.assert_allclose(grid.probe_amplitude.sel(sup_db=lev), one.probe_amplitude, rtol=1e-12)


def test_kernel_status_codes():
    F = np.array([[0, 1e-2, 1e-2]], complex)
    c, K, rn, it, status, tail, _ = hb.solve_oscillator(F, 1e4, -0.05, np.array([1e4]), np.array([2e3]), 4, 256)
    assert status[0] == Status.OK and tail[0] < 1e-15 and rn[0] < 1e-14 * 1e-2 * 10


def test_singular_jacobian_is_a_status_not_an_exception():
    """mu = 0, probe at CF, start u = 0: the Newton matrix is diag(a_n) with a_0 = 0, singular; the other point
    of the same stacked solve is unaffected."""
    K = 4
    F = np.zeros((2, 2 * K + 1), complex)
    F[:, K] = 1e-3
    a = hb.detuning(K, 1e3, 0.0, np.array([1e3, 1e3]), np.array([500.0, 500.0]))
    a[1] -= 0.05  # the second point has mu = -0.05: regular
    c, rn, it, status = hb.newton(np.zeros((2, 2 * K + 1), complex), F, a)
    assert status[0] == Status.SINGULAR_JACOBIAN and status[1] == Status.OK


def test_a_failed_point_does_not_abort_the_grid():
    """Non-finite forcing at one point: that point is non_finite, its downstream oscillators
    input_not_converged, and the other points are solved exactly as alone."""
    cochlea = Cochlea.paper()
    wp = np.full(3, 6250.0)
    f = np.array([1e-2, np.nan, 1e-2], complex)
    g = np.full(3, 1e-1, complex)
    coef, k_used, resid, iters, status, tail, floq = hb_chain.solve(cochlea.cf_rad_s, cochlea.mu, 1.0, wp, 7 * wp, f, g,
                                                              4, 256)
    assert status[1, 0] == Status.NON_FINITE and np.all(status[1, 1:] == Status.INPUT_NOT_CONVERGED)
    assert np.all(status[[0, 2]] == Status.OK)
    ok = steady_state(cochlea, TwoTone(40.0, 60.0, 8.0), method="hb")  # f = 1e-2, g = 1e-1
    K = (coef.shape[-1] - 1) // 2
    np.testing.assert_allclose(coef[2, :, K], ok.probe.values, rtol=1e-12)


def test_spectrum_is_sized_by_the_harmonics_used():
    ds = steady_state(Cochlea.paper(), TwoTone(30.0, [40.0, 80.0], 8.0), method="hb", max_harmonics=1024)
    assert ds.sizes["component"] == 2 * int(ds.n_harmonics.max()) + 1 < 200


def test_memory_follows_the_harmonics_used():
    """Peak resident memory of a 40 x 40 x 10 harmonic-balance grid (ratios 0.1..10), in a fresh process: the
    work arrays are sized by the K reached, not by max_harmonics = 256 (which would need 40*40*10*513*16 B =
    131 MB for the spectrum alone, several times that for the Newton matrices). The 100 x 100 grid is in
    benchmarks/."""
    import subprocess
    import sys

    code = ("import numpy as np, hopfcochlea as hc;"
            "ds = hc.steady_state(hc.Cochlea.paper(), hc.TwoTone(30, np.linspace(30, 100, 40), "
            "np.geomspace(0.1, 10, 41)[np.r_[0:20, 21:41]]), strict=False);"
            "print([int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmHWM')][0],"
            "ds.sizes['component'])")  # VmHWM: ru_maxrss would carry the pytest worker's own peak across exec
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    rss_kb, n_comp = (int(v) for v in out.stdout.split())
    assert rss_kb < 600_000, rss_kb  # measured 246 MB (300 MB compiling the kernel); K_max-sized Newton matrices
    # would need ~13 GB
    assert n_comp <= 2 * 64 + 1


def test_verify_harmonics_reports_k_to_2k_change():
    c = Cochlea.paper()
    ds = steady_state(c, TwoTone(30.0, [30.0, 65.0, 100.0], [8.0, 1.3, 0.125]), method="hb", verify_harmonics=True)
    assert float(ds.doubling_change.max()) < 1e-10
    assert ds.doubling_change.dims == ("sup_ratio", "sup_db", "oscillator")


def test_continuation_along_probe_level_when_suppressor_is_scalar():
    """With a scalar sup_db the probe-level axis is the continuation axis: one line, serial kernel,
    and the same numbers as independent solves."""
    c = Cochlea.paper()
    levels = np.array([0.0, 40.0, 80.0, 100.0, 110.0])
    grid = steady_state(c, TwoTone(levels, 60.0, 1.2), method="hb")
    for lev in levels:
        one = steady_state(c, TwoTone(lev, 60.0, 1.2), method="hb")
        got = grid.spectrum.sel(probe_db=lev, component=one.component).values
        np.testing.assert_allclose(got, one.spectrum.values, rtol=0, atol=1e-13 * float(np.abs(one.spectrum).max()))


def test_fft_jacobian_equals_the_newton_matrix():
    """The FFT Jacobian of the GMRES path against the explicit Toeplitz + Hankel matrix of Sec. 3.2."""
    from hopfcochlea.solvers import hb_directions as hd

    rng = np.random.default_rng(3)
    for K in (1, 7, 40):
        c = (rng.normal(size=2 * K + 1) + 1j * rng.normal(size=2 * K + 1)) / (1 + np.abs(np.arange(-K, K + 1)))
        a = hb.detuning(K, 1e3, -0.05, np.array([900.0]), np.array([70.0]))
        P, S, _ = hb.products(c[None])
        J = hd.newton_matrices(a, P, S)[0]
        v = rng.normal(size=J.shape[0])
        np.testing.assert_allclose(hd.fft_jacobian(c, a[0])[0](v), J @ v, rtol=0, atol=1e-12 * np.abs(J @ v).max())


def _hard_points():
    """Primaries 5 % apart at 70 and 80 dB SPL, f2 at the paper chain's oscillator 5: K reaches 128-256."""
    c = Cochlea.paper()
    w2 = c.cf_rad_s[4]
    f = (1e-4 * 10 ** (np.array([70.0, 80.0]) / 20)).astype(complex)
    return c, f, (c, np.full(2, w2 / 1.05), np.full(2, w2 - w2 / 1.05), f, f)


def test_chord_and_gmres_steps_reach_the_dense_newton_solution(monkeypatch):
    """Where K reaches 128-256 Newton takes chord steps and GMRES directions; the states equal those of dense
    Newton (a fresh LU every step) and balance power. The fast paths must really be taken: GMRES gives
    directions, and factors serve more than one step."""
    from hopfcochlea.solvers import hb_directions as hd
    from hopfcochlea.solvers.hb_directions import CHORD_K
    from hopfcochlea.steady import solve_points

    c, f, args = _hard_points()
    monkeypatch.setattr(hb, "COMPILED_WORK", np.inf)  # the numpy path (the compiled kernel: below)
    calls = {"gmres": 0, "lu": 0, "factored_directions": 0}
    krylov, factor, solve = hd._krylov, hd._factor, hd.Directions.solve

    def counting_krylov(*a):
        x = krylov(*a)
        calls["gmres"] += x is not None
        return x

    def counting_factor(a, P, S, lo, hi):
        calls["lu"] += hi - lo == a.size - 1  # the whole matrix, not a GMRES core block
        return factor(a, P, S, lo, hi)

    def counting_solve(self, idx, c, a, *rest):
        out = solve(self, idx, c, a, *rest)
        calls["factored_directions"] += int(sum(int(b) in self.factors for b in idx))
        return out

    monkeypatch.setattr(hd, "_krylov", counting_krylov)
    monkeypatch.setattr(hd, "_factor", counting_factor)
    monkeypatch.setattr(hd.Directions, "solve", counting_solve)
    fast = solve_points(*args, stability="none")
    assert calls["gmres"] > 0 and int(fast["n_harmonics"].max()) >= 128
    assert calls["factored_directions"] > 1.5 * calls["lu"]  # factors reused: chord steps
    monkeypatch.setattr(hd, "FACTOR_BYTES", 0)  # no factors kept: every LU step fresh, the same states
    unkept = solve_points(*args, stability="none")
    monkeypatch.setattr(hb, "CHORD_K", 10**6)
    dense = solve_points(*args, stability="none")
    monkeypatch.setattr(hb, "CHORD_K", CHORD_K)
    monkeypatch.setattr(hb, "COMPILED_WORK", 0.0)  # every point's whole solve compiled (its own sizes and chord)
    compiled = solve_points(*args, stability="none")
    assert np.all(fast["status"] == Status.OK) and np.all(dense["status"] == Status.OK)
    assert np.all(compiled["status"] == Status.OK)
    np.testing.assert_array_equal(fast["n_harmonics"], dense["n_harmonics"])
    # the compiled solve takes exact sizes, the numpy path quarter octaves: less LU work (its own path of sizes
    # may end a few harmonics above the numpy path's at a point)
    def work(ds):
        return np.sum((4.0 * ds["n_harmonics"] + 2.0) ** 3)

    assert work(compiled) < 0.9 * work(dense)
    scale = np.abs(dense["spectrum"]).max(axis=-1, keepdims=True)
    assert np.max(np.abs(fast["spectrum"] - dense["spectrum"]) / scale) < 1e-12  # measured 8e-15
    assert np.max(np.abs(unkept["spectrum"] - dense["spectrum"]) / scale) < 1e-12
    width = (dense["spectrum"].shape[-1] - 1) // 2
    assert np.max(np.abs(hb.pad(compiled["spectrum"], width) - dense["spectrum"]) / scale) < 1e-12
    K = fast["K"]
    for p in range(2):
        F = np.zeros(2 * K + 1, complex)
        F[K], F[K + 1] = f[p], f[p]
        for j in range(c.n):
            assert power_balance(fast["spectrum"][p, j], F, c.mu[j]) < 1e-10
            F = c.coupling * fast["spectrum"][p, j]


def test_core_block_and_preconditioner_of_the_gmres_path():
    """80 dB SPL primaries 5 % apart (K = 256): the LU of a block of modes solves the principal submatrix of the
    Newton matrix; one section apical of the f2 place the preconditioner (core block + diagonal) brings the
    spectral radius of I - M^-1 J to 0.14 where the diagonal alone leaves 0.38 (measured); at the f2 place,
    where the nonlinearity couples most modes, it declines and the LU is used."""
    from hopfcochlea.solvers import hb_directions as hd
    from hopfcochlea.steady import solve_points

    c, _, args = _hard_points()
    out = solve_points(*(x[1:] if np.ndim(x) else x for x in args), stability="none")
    w2 = c.cf_rad_s[4]
    rng = np.random.default_rng(5)

    def state(j):
        K = int(out["n_harmonics"][0, j])
        u = hb.pad(out["spectrum"][:, j], K)[0]
        a = hb.detuning(K, c.cf_rad_s[j], c.mu[j], np.array([w2 / 1.05]), np.array([w2 - w2 / 1.05]))[0]
        P, S, _ = hb.products(u[None])
        return K, u, a, P[0], S[0], hd.newton_matrices(a[None], P, S)[0]

    K, u, a, P, S, J = state(5)
    assert K == 256
    n2 = 2 * K + 1
    for lo, hi in ((-K, K), (-3, 40), (10, 11)):
        rows = np.r_[K + lo : K + hi + 1, n2 + K + lo : n2 + K + hi + 1]
        rhs = rng.normal(size=rows.size)
        lu, piv = hd._factor(a, P, S, lo, hi)
        np.testing.assert_allclose(hd.getrs(lu, piv, rhs)[0], np.linalg.solve(J[np.ix_(rows, rows)], rhs),
                                   rtol=1e-9, atol=1e-12)
    pre = hd.preconditioner(a, P, S, hd.fft_jacobian(u, a)[1])
    d = a + 2 * P[2 * K].real

    def diagonal(v):
        y = (v[:n2] + 1j * v[n2:]) / d
        return np.concatenate([y.real, y.imag])

    def radius(apply):
        return np.max(np.abs(np.linalg.eigvals(np.eye(2 * n2) - np.column_stack([apply(col) for col in J.T]))))

    assert radius(pre) < 0.2 and radius(diagonal) > 0.3
    K, u, a, P, S, J = state(4)
    assert hd.preconditioner(a, P, S, hd.fft_jacobian(u, a)[1]) is None


def _strong_points(K):
    """Oscillator 1 of the paper chain driven by primaries 5 % apart at 60-100 dB SPL, at K harmonics."""
    c = Cochlea.paper()
    w2 = c.cf_rad_s[4]
    lev = np.linspace(60.0, 100.0, 9)
    F = np.zeros((lev.size, 2 * K + 1), complex)
    F[:, K] = F[:, K + 1] = 1e-4 * 10 ** (lev / 20)
    a = hb.detuning(K, c.cf_rad_s[0], c.mu[0], np.full(lev.size, w2 / 1.05), np.full(lev.size, w2 - w2 / 1.05))
    start, _ = hb.mean_field_guess(F, a)
    return start, F, a


def test_kept_factors_are_accounted_capped_and_freed(monkeypatch):
    """The bytes of kept LU factors equal what is kept, never exceed the cap, and are back to 0 when no point is
    left; a cap of about 3 points' factors changes no state (against dense Newton, 1e-12)."""
    from hopfcochlea.solvers import hb_directions as hd

    start, F, a = _strong_points(32)
    monkeypatch.setattr(hb, "COMPILED_WORK", np.inf)  # the numpy path's factor store
    monkeypatch.setattr(hd, "FACTOR_BYTES", 3 * (4 * 65) ** 2 * 8)
    seen = []
    keep = hd.Directions.keep

    def checked_keep(self, rows):
        keep(self, rows)
        assert self.held == sum(lu.nbytes for lu, _ in self.factors.values()) <= hd.FACTOR_BYTES
        assert set(self.factors) <= {int(b) for b in rows}
        seen.append(self.held)

    monkeypatch.setattr(hd.Directions, "keep", checked_keep)
    c, rn, it, st = hb.newton(start, F, a)
    assert seen[-1] == 0 and max(seen) > 0 and np.all(st == Status.OK)
    monkeypatch.setattr(hb, "CHORD_K", 10**6)
    c0, _, _, st0 = hb.newton(start, F, a)
    assert np.all(st0 == Status.OK)
    assert np.max(np.abs(c - c0)) < 1e-12 * np.max(np.abs(c0))


@pytest.mark.parametrize("work", [0.0, np.inf], ids=["compiled", "numpy"])
def test_chord_steps_go_on_past_the_last_newton_step(monkeypatch, work):
    """A point past its last allowed Newton step still takes chord steps on the factors it holds: with one Newton
    step allowed every point takes two or more steps. With two, the points that converge reach the states of
    the full budget; the rest are newton_failed, none undecided. Both paths: the compiled kernel and numpy."""
    monkeypatch.setattr(hb, "COMPILED_WORK", work)
    start, F, a = _strong_points(32)
    c_full, _, _, st_full = hb.newton(start, F, a)
    assert np.all(st_full == Status.OK)
    assert np.all(hb.newton(start, F, a, max_iter=1)[2] >= 2)
    c, rn, it, st = hb.newton(start, F, a, max_iter=2)
    assert set(np.unique(st)) <= {Status.OK, Status.NEWTON_FAILED}
    ok = st == Status.OK
    assert ok.sum() >= 2 and np.max(np.abs(c[ok] - c_full[ok])) < 1e-12 * np.max(np.abs(c_full))


@pytest.mark.parametrize("K", [4, 20, 128])
def test_compiled_newton_equals_the_numpy_newton(monkeypatch, K):
    """The compiled point-by-point kernel against the vectorised numpy Newton (``numpy.convolve`` sums, stacked
    LAPACK solves, kept factors, GMRES at K = 128): the same statuses, and the same states to 1e-12 of the
    largest coefficient, on points from 60 to 100 dB SPL, a point whose Newton matrix is singular (mu = 0 at
    CF, started at 0) and a non-finite one."""
    start, F, a = _strong_points(K)
    extra = np.zeros((2, 2 * K + 1), complex)
    F = np.vstack([F, extra])
    F[-2, K] = 1e-3
    F[-1, K] = np.nan
    a = np.vstack([a, hb.detuning(K, 1e3, 0.0, np.array([1e3, 1e3]), np.array([500.0, 500.0]))])
    start = np.vstack([start, extra])
    monkeypatch.setattr(hb, "COMPILED_WORK", 0.0)
    got = hb.newton(start, F, a, cubic=True)  # with the kernel's own |u|^2 u spectrum of its final states
    monkeypatch.setattr(hb, "COMPILED_WORK", np.inf)
    ref = hb.newton(start, F, a)
    np.testing.assert_array_equal(got[3], ref[3])
    if K < 128:  # (KRYLOV_K) the same iteration, step for step within one (rounding can flip a chord step's
        # acceptance); at 128 the numpy path takes GMRES directions
        assert np.all(np.abs(got[2] - ref[2]) <= 1)
    assert list(ref[3][-2:]) == [Status.SINGULAR_JACOBIAN, Status.NON_FINITE]
    ok = ref[3] == Status.OK
    assert ok.sum() == F.shape[0] - 2
    assert np.max(np.abs(got[0][ok] - ref[0][ok])) < 1e-12 * np.max(np.abs(ref[0][ok]))
    assert np.all(got[1][ok] <= hb.TOL * np.abs(F[ok]).max(axis=1))
    cubic = hb.products(got[0][ok])[2]  # numpy.convolve sums of the same states
    assert np.max(np.abs(got[4][ok] - cubic)) < 1e-13 * np.max(np.abs(cubic))


def test_the_paper_grids_compile_nothing(monkeypatch, tmp_path):
    """Every harmonic-balance solve of ``hopfcochlea reproduce`` (1 dB steps: Figs. 1B, 2, 3, the theory and the
    distortion-product growth) stays on the numpy path: no batch reaches ``COMPILED_WORK``, so a first run pays
    no compilation for harmonic balance."""
    from hopfcochlea.experiments import reproduce

    def refuse(*args):
        raise AssertionError("compiled kernel called")

    monkeypatch.setattr(hb, "_kernel", lambda *args: refuse)
    res: dict = {}
    for step in reproduce.steps(Cochlea.paper(), np.arange(30.0, 101.0, 1.0), "hb"):
        if step.name not in ("schematics", "report"):
            step.run(res, tmp_path, lambda *args: None)
    assert {"fig1b", "fig3", "fig2", "dp_growth"} <= set(res)


def test_one_result_wherever_the_kernels_run(monkeypatch):
    """A distortion map through the compiled solves (LUs up to n = 700: a two-thread getrf has other bits there)
    is bit-identical run from the main thread, from a worker thread, as two maps at once in two threads, and with
    one or two kernel threads; every BLAS's process-wide thread count is as before."""
    import threading

    from threadpoolctl import threadpool_info

    from hopfcochlea.protocols.distortion import distortion

    c = Cochlea.paper()
    lev = np.arange(0.0, 81.0, 5.0)

    def run():
        return distortion(c, 5, np.linspace(1.05, 1.5, 5), lev, lev, optimal_ratio=False)

    before = [x["num_threads"] for x in threadpool_info()]
    run()  # compiled (or loaded) before anything is compared
    ref = run()
    assert int(ref.attrs["max_harmonics_used"]) > 100
    ref = ref.dp_response.values
    got = {}

    def in_thread(key):
        got[key] = run().dp_response.values

    threads = [threading.Thread(target=in_thread, args=(k,)) for k in ("a", "b")]
    for t in threads:  # two at once
        t.start()
    for t in threads:
        t.join()
    in_thread("worker alone")
    monkeypatch.setenv("HOPFCOCHLEA_THREADS", "1")
    got["one kernel thread"] = run().dp_response.values
    for key, value in got.items():
        assert np.array_equal(value, ref), key
    assert [x["num_threads"] for x in threadpool_info()] == before
