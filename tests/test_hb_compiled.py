"""The compiled harmonic-balance solve (``hb_point``: each point's whole adaptive solve) against the numpy path, and
its float32 factors against float64 ones."""

import numpy as np
import pytest
import scipy.linalg as sla

from hopfcochlea import Cochlea, Status
from hopfcochlea.solvers import harmonic_balance as hb
from hopfcochlea.solvers import hb_chain, hb_kernel, hb_point, hb_settings
from hopfcochlea.solvers.cubic import cubic_root_status


def _map_points(n_extra_nan: bool = True):
    """Distortion-map points of the paper chain (f2 at oscillator 5, f2/f1 1.05-1.5, L1, L2 0-85 dB SPL), and
    one point with a NaN primary."""
    c = Cochlea.paper()
    w2 = float(c.cf_rad_s[4])
    r, l1, l2 = (x.ravel() for x in np.meshgrid([1.05, 1.2, 1.5], [0.0, 40.0, 70.0, 85.0], [30.0, 80.0],
                                                  indexing="ij"))
    f, g = (1e-4 * 10 ** (l1 / 20)).astype(complex), (1e-4 * 10 ** (l2 / 20)).astype(complex)
    if n_extra_nan:
        r, f, g = np.r_[r, 1.2], np.r_[f, np.nan], np.r_[g, 1e-2]
    return c, w2 / r, w2 - w2 / r, f, g


def _solve(c, wp, D, f, g, K_max=256, components=None):
    return hb_chain.solve(c.cf_rad_s, c.mu, c.coupling, wp, D, f, g, 4, K_max, 1, components=components)


@pytest.mark.parametrize("components", [None, np.array([-2, -1, 0, 1, 2, 40])], ids=["spectra", "components"])
def test_the_compiled_solve_is_the_numpy_solve(monkeypatch, components):
    """Every oscillator's points through the compiled solve, and through numpy: the same statuses (a NaN input is
    non_finite, its oscillators below input_not_converged), the same states to 1e-12 of each state's largest
    coefficient (measured 3e-15), the same contraction bounds (to their sampling of min |u|^2); and the compiled
    path is the one taken."""
    c, wp, D, f, g = _map_points()
    calls = []
    compiled = hb_point.solve_oscillator_compiled

    def counted(*args):
        calls.append(1)
        return compiled(*args)

    monkeypatch.setattr(hb, "_kernel", lambda whole=False, inner=hb._kernel: counted if whole else inner(False))
    monkeypatch.setattr(hb, "COMPILED_WORK", np.inf)
    ref = _solve(c, wp, D, f, g, components=components)
    assert not calls
    monkeypatch.setattr(hb, "COMPILED_WORK", 0.0)
    got = _solve(c, wp, D, f, g, components=components)
    assert len(calls) == c.n
    np.testing.assert_array_equal(got[4], ref[4])
    assert got[4][-1, 0] == Status.NON_FINITE and np.all(got[4][-1, 1:] == Status.INPUT_NOT_CONVERGED)
    ok = ref[4] == Status.OK
    assert ok.sum() == (wp.size - 1) * c.n
    width = max(got[0].shape[-1], ref[0].shape[-1]) // 2
    a, b = (x if components is not None else hb.pad(x, width) for x in (got[0], ref[0]))
    scale = np.abs(b).max(axis=-1)
    assert np.max(np.abs(a - b).max(axis=-1)[ok] / scale[ok]) < 1e-12
    # no state where there was no input: NaN at every oscillator, as on the numpy path (over each one's own width)
    assert np.isnan(a[-1]).any(axis=-1).all() and np.isnan(b[-1]).any(axis=-1).all()
    # min_t |u|^2 is sampled on a grid set by each state's own K, which the two paths choose differently
    np.testing.assert_allclose(got[6][ok], ref[6][ok], rtol=1e-4)
    assert np.all(got[5][ok] <= hb.TOL_K) and int(got[1].max()) >= 64  # loud points: many harmonics


def test_points_beyond_the_compiled_sizes_are_finished_by_numpy(monkeypatch):
    """With the compiled solve limited to 24 harmonics, the points needing more are handed back with their starts
    and finished on the numpy path: the same states as numpy alone (1e-12), no status of the hand-over left."""
    c, wp, D, f, g = _map_points(False)
    monkeypatch.setattr(hb, "COMPILED_WORK", np.inf)
    ref = _solve(c, wp, D, f, g)
    monkeypatch.setattr(hb, "COMPILED_WORK", 0.0)
    monkeypatch.setattr(hb, "COMPILED_K", 24)
    got = _solve(c, wp, D, f, g)
    assert int(got[1].max()) > 24 and np.all(got[4] == Status.OK)
    width = max(got[0].shape[-1], ref[0].shape[-1]) // 2
    a, b = hb.pad(got[0], width), hb.pad(ref[0], width)
    assert np.max(np.abs(a - b).max(axis=-1) / np.abs(b).max(axis=-1)) < 1e-12


def test_the_linear_misfit_and_float32_directions_on_the_map():
    """``_linear_misfit`` (J applied through its structure) against the dense complex Newton system of
    harmonic_balance's docstring, ``J1 = diag(a) + 2 toeplitz(P)``, ``J2 = hankel(S)`` (scipy.linalg), to 1e-12; and
    at the solved states of loud map points (every oscillator of the paper chain, K up to 80) the float32 LU's
    direction (scipy's sgetrf/sgetrs on the kernel's matrix) solves the Newton system to 1e-5, far inside
    SINGLE_TOL: there the kernels keep float32 factors."""
    c, wp, D, f, g = _map_points(False)
    coef = _solve(c, wp, D, f, g)[0]
    rng = np.random.default_rng(1)
    misfits = []
    for p in range(0, wp.size, 3):
        for j in range(c.n):
            K = int(hb.significant_k(coef[p, j][None], 1e-16)[0])
            u = hb.pad(coef[p, j][None], K)[0]
            a = hb.detuning(K, c.cf_rad_s[j], c.mu[j], wp[p : p + 1], D[p : p + 1])[0]
            P, S, Q = (x[0] for x in hb.products(u[None], centre=True))
            R = a * u + Q - rng.standard_normal(u.size) * 1e-3  # some residual
            n = np.arange(2 * K + 1)
            J1 = np.diag(a) + 2.0 * sla.toeplitz(P[2 * K :], P[2 * K :: -1])  # J1[n, m] = 2 P_{n-m}
            J2 = sla.hankel(S[: 2 * K + 1], S[2 * K :])  # J2[n, m] = S_{n+m}
            dc = rng.standard_normal(u.size) + 1j * rng.standard_normal(u.size)
            dense = np.max(np.abs(J1 @ dc + J2 @ np.conj(dc) + R)) / np.max(np.abs(R))
            assert hb_kernel._linear_misfit(a, P, S, dc, R, np.empty_like(R)) == pytest.approx(dense, rel=1e-12)
            M = np.empty((n.size * 2, n.size * 2))
            hb_kernel._build(a, P, S, M)  # column-major: M[col, row]
            lu, piv, info = sla.lapack.sgetrf(M.T.astype(np.float32))
            x = sla.lapack.sgetrs(lu, piv, np.r_[-R.real, -R.imag].astype(np.float32))[0].astype(float)
            misfits.append(hb_kernel._linear_misfit(a, P, S, x[: n.size] + 1j * x[n.size :], R, np.empty_like(R)))
    assert int(coef.shape[-1]) > 2 * 64 and max(misfits) < 1e-5, max(misfits)  # measured 2e-7


def test_float32_directions_that_miss_are_taken_again_in_float64():
    """A Newton matrix of condition 5e7 (made by hand: one a_n just off the value that makes it singular at the
    solution): the float32 direction misses the Newton system by far more than SINGLE_TOL, so the kernel takes the
    float64 one, and its iterates are exactly those of float64 factors alone; without the check (SINGLE_TOL
    infinite) they are not."""
    a = np.array([[1.0, -2.0 + (1.0 + 1e-7) * 1j, 1.0]])
    star = np.array([[0.0, 1.0, 0.0]], complex)
    F = a * star + hb.products(star, centre=True)[2]  # star solves it
    start = star + np.array([[0.0, 1e-8 * (1 + 1j), 0.0]])
    P, S, Q = (x[0] for x in hb.products(start, centre=True))
    R = a[0] * start[0] + Q - F[0]
    M = np.empty((6, 6))
    hb_kernel._build(a[0], P, S, M)
    assert np.linalg.cond(M) > 1e7
    lu, piv, _ = sla.lapack.sgetrf(M.T.astype(np.float32))
    x = sla.lapack.sgetrs(lu, piv, np.r_[-R.real, -R.imag].astype(np.float32))[0].astype(float)
    assert hb_kernel._linear_misfit(a[0], P, S, x[:3] + 1j * x[3:], R, np.empty_like(R)) > 100 * hb_settings.SINGLE_TOL
    rules = (hb.TOL, hb.MAX_ITER, True, hb.CHORD_BUDGET, hb.CHORD_CONTRACTION)
    double = hb_kernel.newton_compiled(start, F, a, *rules, single_tol=0.0)
    checked = hb_kernel.newton_compiled(start, F, a, *rules)
    unchecked = hb_kernel.newton_compiled(start, F, a, *rules, single_tol=np.inf)
    assert double[3][0] == Status.OK and checked[3][0] == Status.OK
    np.testing.assert_array_equal(checked[0], double[0])
    assert not np.array_equal(unchecked[0], double[0])


def test_the_kernel_keeps_float32_factors_where_they_serve():
    """On loud map points (K = 64) the kernel's default keeps float32 factors: its iterates differ in the last
    bits from those of float64 factors (so float32 was used), and the states agree to 1e-13, both ok."""
    c = Cochlea.paper()
    K = 64
    w2 = c.cf_rad_s[4]
    F = np.zeros((3, 2 * K + 1), complex)
    F[:, K] = F[:, K + 1] = 1e-4 * 10 ** (np.array([70.0, 80.0, 90.0]) / 20)
    a = hb.detuning(K, c.cf_rad_s[0], c.mu[0], np.full(3, w2 / 1.1), np.full(3, w2 - w2 / 1.1))
    start, _ = hb.mean_field_guess(F, a)
    rules = (hb.TOL, hb.MAX_ITER, True, hb.CHORD_BUDGET, hb.CHORD_CONTRACTION)
    single = hb_kernel.newton_compiled(start, F, a, *rules)
    double = hb_kernel.newton_compiled(start, F, a, *rules, single_tol=0.0)
    assert np.all(single[3] == Status.OK) and np.all(double[3] == Status.OK)
    assert not np.array_equal(single[0], double[0])
    assert np.max(np.abs(single[0] - double[0])) < 1e-13 * np.max(np.abs(double[0]))


def test_max_abs_is_numpys():
    """``max_abs`` against ``numpy.max(numpy.abs(.))`` on moduli from 1e-200 to 1e200, NaN and infinite parts,
    and the empty vector (0)."""
    cases = [np.array([0.0, 1e-170]), np.array([1e-200, 1e-170j]), np.array([3 + 4j, -5.0]), np.array([1e200, 1j]),
             np.array([np.inf, 1.0]), np.array([complex(np.inf, np.nan), 1.0]), np.array([complex(1.0, np.nan), 2.0]),
             np.array([complex(np.nan, 0.0), np.inf]), np.zeros(3, complex),
             np.random.default_rng(0).standard_normal(9)]
    for v in cases:
        v = v.astype(complex)
        ref = np.max(np.abs(v))
        got = hb_kernel.max_abs(v)
        assert (np.isnan(got) and np.isnan(ref)) or got == ref, (v, got, ref)
    assert hb_kernel.max_abs(np.zeros(0, complex)) == 0.0
    rng = np.random.default_rng(5)  # general complex vectors: to an ulp or two (hypot's rounding, near ties)
    for scale in (1e-160, 1e-20, 1.0, 1e20, 1e154):
        v = scale * (rng.standard_normal(50) + 1j * rng.standard_normal(50))
        assert hb_kernel.max_abs(v) == pytest.approx(np.max(np.abs(v)), rel=1e-15)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the numpy path's divisions by zero, on purpose
def test_the_start_underflowing_at_resonance_is_numpys(monkeypatch):
    """Inputs so small (1e-100, 1e-170) that their power underflows, at mu = 0 exactly on resonance: the compiled
    start divides as numpy does (inf or NaN, never numba's ZeroDivisionError), with the numpy path's statuses."""
    wp, D = np.full(1800, 1e3), np.full(1800, 1e2)
    for amp in (1e-100, 1e-170):
        f, g = np.full(1800, amp, complex), np.zeros(1800, complex)
        runs = []
        for work in (np.inf, 0.0):
            monkeypatch.setattr(hb, "COMPILED_WORK", work)
            runs.append(hb_chain.solve(np.array([1e3, 5e2]), np.zeros(2), 1.0, wp, D, f, g, 4, 64, 0))
        (ref, got) = runs
        np.testing.assert_array_equal(got[4], ref[4])  # singular_jacobian (1e-100), non_finite (1e-170), below
        assert not np.any(ref[4] == Status.OK)
        finite = np.isfinite(ref[0]).all(axis=-1)  # the iterate each failure kept: finite on both paths or on none
        np.testing.assert_array_equal(np.isfinite(got[0]).all(axis=-1), finite)
        assert np.max(np.abs(got[0][finite] - ref[0][finite]), initial=0.0) <= 1e-12 * amp
    # the cubic's Newton step at a Cardano start that underflows to 0 divides by 0: numpy's inf, as cubic.py gives
    assert hb_point.cubic_root(0.0, 0.0, 1e-170, 100) == tuple(x.item() for x in cubic_root_status(0.0, 0.0, 1e-170))


def test_compiled_start_is_numpys():
    """The compiled start (cubic roots, mean-field sweeps) against the numpy one, point by point: roots to a few
    ulps over 12 orders of magnitude of drive, starts to 1e-13 on map inputs."""
    rng = np.random.default_rng(3)
    p, d2, a2 = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50), 10 ** rng.uniform(-12, 0, 50)
    x, ok = cubic_root_status(p, d2, a2)
    for i in range(50):
        y, good = hb_point.cubic_root(p[i], d2[i], a2[i], 100)
        assert good and ok[i] and abs(y - x[i]) <= 4e-16 * x[i]
    c, wp, D, f, g = _map_points(False)
    K = 12
    F = np.zeros((wp.size, 2 * K + 1), complex)
    F[:, K], F[:, K + 1], F[:, K - 1] = f, g, 0.3 * f * g / np.abs(g)  # a third, intermodulation-like component
    a = hb.detuning(K, c.cf_rad_s[1], c.mu[1], wp, D)
    for i in range(wp.size):
        ref, good = hb.mean_field_guess(F[i : i + 1], a[i : i + 1])
        got, ok = hb_point._mean_field(F[i], a[i], hb_settings.BIG, hb_settings.MEAN_FIELD_SWEEPS, 100)
        assert ok and good[0]
        assert np.max(np.abs(got - ref[0])) <= 1e-13 * np.max(np.abs(ref[0]))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the numpy path's divisions by zero, on purpose
@pytest.mark.parametrize("case", ["uncoupled", "beyond COMPILED_K", "silent at resonance"])
def test_compiled_edge_cases_are_numpys(monkeypatch, case):
    """A chain with kappa = 0 (every oscillator but the first undriven: the states 0 at K_min, as on the numpy
    path); K_min above COMPILED_K (no point for the compiled solve: the numpy path's states); and no input at all
    to oscillators with mu = 0, one harmonic exactly at CF (a_n = 0: the start divides by zero, numpy's NaN,
    non_finite, not an exception): the compiled dispatch gives the numpy path's statuses, sizes and states."""
    c, wp, D, f, g = _map_points(False)
    sel = slice(0, wp.size, 4)
    cf, mu, wp, D, f, g = c.cf_rad_s, c.mu, wp[sel], D[sel], f[sel], g[sel]
    kappa, K_min, K_max = (0.0, 4, 256) if case == "uncoupled" else (1.0, 300, 300) if case != "silent at resonance" \
        else (1.0, 4, 64)
    if case == "silent at resonance":
        cf, mu = np.array([1e3, 5e2]), np.zeros(2)
        wp, D = np.full(wp.size, 1e3), np.full(wp.size, 1e2)
        f, g = np.zeros_like(f), np.zeros_like(g)
    runs = []
    for work in (np.inf, 0.0):
        monkeypatch.setattr(hb, "COMPILED_WORK", work)
        runs.append(hb_chain.solve(cf, mu, kappa, wp, D, f, g, K_min, K_max, 0))
    (ref, got) = runs
    np.testing.assert_array_equal(got[4], ref[4])
    np.testing.assert_array_equal(got[1], ref[1])
    assert got[0].shape == ref[0].shape
    np.testing.assert_array_equal(np.isnan(got[0]), np.isnan(ref[0]))
    ok = np.isfinite(ref[0]).all(axis=-1)
    scale = np.abs(ref[0][ok]).max(axis=-1, keepdims=True)
    assert np.max(np.abs(got[0][ok] - ref[0][ok]) / np.maximum(scale, 1e-300), initial=0.0) < 1e-12
    if case == "uncoupled":
        assert np.all(ref[0][:, 1:] == 0) and np.all(ref[1][:, 1:] == 4)
    if case == "silent at resonance":
        assert np.all(ref[4][:, 0] == Status.NON_FINITE) and np.all(ref[4][:, 1] == Status.INPUT_NOT_CONVERGED)
