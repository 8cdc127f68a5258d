"""The two-oscillator theory (paper Sec. IV) against its own equations, the exact cascade, harmonic
balance of the reduced model and the paper's stated slopes."""

import json

import numpy as np
import pytest

from hopfcochlea import Cochlea, NotConvergedError, single_tone_response
from hopfcochlea import theory as th
from hopfcochlea.experiments import claims, fig5, reduction

from .test_cli_io import run


def test_two_mode_solves_its_equations():
    f = 1e-4 * 10 ** (np.array([20.0, 60.0, 100.0]) / 20)
    g = 1e-4 * 10 ** (np.array([90.0, 40.0, 110.0]) / 20)
    for wc, mu in ((1.0, -0.05), (8.0, -0.2), (0.3, 0.0)):
        A, B, n = th.two_mode(f, g, 1.0, 8.0, wc, mu)
        dp, ds = 1 - 1 / wc, 1 - 8 / wc
        np.testing.assert_allclose(A**2 * ((-mu + A**2 + 2 * B**2) ** 2 + dp**2), f**2, rtol=1e-12)
        np.testing.assert_allclose(B**2 * ((-mu + B**2 + 2 * A**2) ** 2 + ds**2), g**2, rtol=1e-12)
        assert np.all(n == 1)  # for mu <= 0 these points have one solution each (counted by the root scan)


def test_two_mode_without_suppressor_is_the_single_tone_cubic():
    """g = 0: A^2 is the real root of x ((p + x)^2 + d^2) = f^2, here from numpy's companion-matrix roots
    (p = 0.05, d = 1 - 1.2 = -0.2), an algorithm independent of the package's Newton iteration."""
    for lev in (0.0, 50.0, 100.0):
        f = 1e-4 * 10 ** (lev / 20)
        A, B, n = th.two_mode(f, 0.0, 1.2, 3.0, 1.0, -0.05)
        roots = np.roots([1.0, 0.1, 0.05**2 + 0.2**2, -f * f])
        x = max(r.real for r in roots if abs(r.imag) < 1e-12 * abs(r))
        assert A.item() == pytest.approx(np.sqrt(x), rel=1e-10) and B.item() == 0.0 and n.item() == 1
    R = single_tone_response(Cochlea(cf_rad_s=[1.0], mu=-0.05), 1.2, 100.0).amplitude.item()
    assert R == pytest.approx(2.14603437798249, rel=1e-12)  # the same root, by the cascade


@pytest.mark.parametrize(("ratio", "expected"), [(0.125, -1.0), (0.25, -1.0), (4.0, -1 / 3), (8.0, -1 / 3)])
def test_asymptotic_slopes(ratio, expected):
    ds = th.probe_response(30.0, np.arange(100.0, 161.0, 2.0), ratio)
    s = th.asymptotic_slope(ds)
    assert abs(s["paper"] - expected) <= 0.01
    assert s["range"] == [140.0, 160.0] and s["n_points"] == 11


def test_lss_approximation_closed_form():
    """Eqs. 8-9 at high level: A -> f (1 - r)^2 / (2 g^2), so 10 log10 A falls exactly 1 dB per dB of g."""
    f, r = 1e-4 * 10 ** 1.5, 0.125
    g = 1e-4 * 10 ** (np.array([150.0, 160.0]) / 20)
    A, B = th.lss_approximation(f, g, r, -0.05)
    np.testing.assert_allclose(B, g / (1 - r), rtol=1e-15)
    np.testing.assert_allclose(A, f * (1 - r) ** 2 / (2 * g**2), rtol=1e-6)


def test_approximations_match_exact_where_valid():
    """LSS (Eqs. 8-9): A within 1% of the exact two-mode solution up to 60 dB SPL (B^2 << |1 - r|);
    HSS (Eq. 17): B_sup = g^(1/3) within 1% from 90 dB SPL on (B_sup^2 >> |mu|)."""
    lev = np.arange(30.0, 161.0, 5.0)
    for r in (0.125, 0.25):
        ds = th.probe_response(30.0, lev, r)
        err = np.abs(ds.probe_approx / ds.probe_exact - 1)
        assert float(err.sel(sup_db=slice(30, 60)).max()) < 0.01
        assert float(err.sel(sup_db=slice(100, 160)).min()) > 0.5  # and fails beyond (B^2 ~ |1 - r|)
    for r in (4.0, 8.0):
        ds = th.probe_response(30.0, lev, r)
        err = np.abs(ds.sup_osc_sup_approx / ds.sup_osc_sup - 1)
        assert float(err.sel(sup_db=slice(90, 160)).max()) < 0.01
        assert float(err.sel(sup_db=30.0)) > 1.0  # linear regime: B_sup = g / |mu| instead


def test_two_mode_error_is_second_order_in_neglected_components():
    """One oscillator (LSS): |A_tm / A_HB - 1| <= 3 (max neglected component / A)^2, and B to first order."""
    ds = reduction.compute(np.arange(30.0, 121.0, 5.0), ratios=(0.125, 0.25, 0.5))
    bound = 3.0 * ds.im_over_a**2 + 1e-10
    assert bool((ds.err_a <= bound).all())
    assert bool((ds.err_b <= ds.im_over_a + 1e-10).all())
    # the neglected image component grows to half of A at high suppressor levels: the ansatz is then off
    assert float(ds.im_over_a.max()) > 0.3 and float(ds.err_a.max()) > 0.1


def test_theory_claims_hold_and_state_conventions():
    found = claims.theory_claims(fig5.compute())
    slopes = [c for c in found if c.claim.startswith("Theory (")]
    assert len(slopes) == 2 and all(c.holds for c in slopes)
    rc = [c for c in found if c.claim.startswith("Theory: the LSS slope")][0]
    # the paper compares its -1 (10 log10) with -0.9 measured in 20 log10: in one convention it is -2, so no
    assert rc.measured == pytest.approx(-2.0, abs=0.01) and rc.holds is False
    assert len(found) == 4  # the full-chain comparison is listed as not measurable without Fig. 3
    assert not found[-1].measurable and "Fig. 3 was not computed" in found[-1].measured


def test_theory_cli_json(capsys):
    code, out, err = run(["theory", "--ratio", "8", "--sup-db", "30:140:5", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    assert len(rec["sup_db"]) == 23 and rec["sup_db"][-1] == 140.0
    assert abs(rec["asymptotic_slope_approx"] + 1 / 3) < 0.01  # the paper's HSS slope
    # the exact two-mode pair decays faster than the approximation there (Eq. 17 drops B_sup's suppression)
    assert rec["asymptotic_slope_exact"] < rec["asymptotic_slope_approx"] - 0.1
    assert rec["slope_fit_range_db"] == [120.0, 140.0] and rec["slope_fit_points"] == 5
    assert rec["units"]["sup_db"] == "dB SPL"
    code, out, err = run(["theory", "--sup-ratio", "0.125", "--json", "--sup-db", "30:140:5"], capsys)
    assert abs(json.loads(out)["asymptotic_slope_approx"] + 1) < 0.01
    code, out, err = run(["theory", "--sup-ratio", "0.125", "--sup-db", "30:140:5"], capsys)
    assert code == 0 and "exact two-mode" in out and "paper approximation" in out


def test_claims_json_moves_with_mu(tmp_path, capsys):
    """claims.json is measured: a different mu changes the measured values (and the run says so)."""
    recs = []
    for mu in ("-0.05", "-0.1"):
        out = tmp_path / mu
        code, _, err = run(["reproduce", "--out", str(out), "--levels", "30:100:10", "--mu", mu], capsys)
        assert code == 0, err
        recs.append(json.loads((out / "claims.json").read_text()))
    assert [c["claim"] for c in recs[0]] == [c["claim"] for c in recs[1]]
    moved = [a["claim"] for a, b in zip(*recs, strict=True) if a["measured"] != b["measured"]]
    assert len(moved) >= len(recs[0]) // 2


def test_single_oscillator_dataset_solves_eqs_6_7():
    """The Dataset's A, B satisfy the two-mode equations (Eqs. 6-7) at r = 0.25, w_c = w_p."""
    ds = th.single_oscillator([20.0, 40.0], [30.0, 70.0, 100.0], sup_ratio=0.25)
    assert ds.A.dims == ("probe_db", "sup_db") and ds.A.shape == (2, 3)
    f, g = 1e-4 * 10 ** (40 / 20), 1e-4 * 10 ** (70 / 20)
    X, Y = float(ds.A.sel(probe_db=40.0, sup_db=70.0)) ** 2, float(ds.B.sel(probe_db=40.0, sup_db=70.0)) ** 2
    assert X * (0.05 + X + 2 * Y) ** 2 == pytest.approx(f * f, rel=1e-12)
    assert Y * ((0.05 + Y + 2 * X) ** 2 + 0.75**2) == pytest.approx(g * g, rel=1e-12)
    assert np.sqrt(X) == pytest.approx(0.0263774264, rel=1e-8) and np.sqrt(Y) == pytest.approx(0.405226032, rel=1e-8)
    with pytest.raises(ValueError, match="sup_ratio"):
        th.single_oscillator(30.0, 30.0, sup_ratio=-1.0)


def test_helpers_report_failure_instead_of_a_value():
    from hopfcochlea.solvers.cubic import cubic_root, cubic_root_status
    from hopfcochlea.solvers.two_mode import two_mode_array

    x, ok = cubic_root_status([0.05, 0.05, -0.1], [0.04, 0.04, 0.0], [1e-6, np.nan, 1.0])
    assert ok.tolist() == [True, False, False]  # p < 0 is outside the unique-root region
    assert x[0] * ((0.05 + x[0]) ** 2 + 0.04) == pytest.approx(1e-6, rel=1e-14) and np.isnan(x[1:]).all()
    X, Y, n = two_mode_array(np.array([1e-3, 1e-3]), np.array([np.inf, 1e-2]), 0.0, 0.5, -0.05)
    assert n.tolist() == [0, 1] and np.isnan(X[0]) and np.isnan(Y[0]) and np.isfinite(X[1])
    with pytest.raises(NotConvergedError, match="non-finite"):
        cubic_root([0.05, 0.05], 0.0, [1e-6, np.nan])
