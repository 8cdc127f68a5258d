"""The two-oscillator theory (paper Sec. IV) against its own equations, the exact cascade, harmonic
balance of the reduced model and the paper's stated slopes."""

import json

import numpy as np
import pytest

from hopfcochlea import Cochlea, single_tone_response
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
        assert np.all(n >= 1)


def test_two_mode_without_suppressor_is_the_exact_single_tone():
    c = Cochlea(cf_rad_s=[1.0], mu=-0.05)
    for lev in (0.0, 50.0, 100.0):
        A, B, _ = th.two_mode(1e-4 * 10 ** (lev / 20), 0.0, 1.2, 3.0, 1.0, -0.05)
        R = single_tone_response(c, 1.2, lev).amplitude.item()
        assert A.item() == pytest.approx(R, rel=1e-13) and B.item() == 0.0


@pytest.mark.parametrize(("ratio", "expected"), [(0.125, -1.0), (0.25, -1.0), (4.0, -1 / 3), (8.0, -1 / 3)])
def test_asymptotic_slopes(ratio, expected):
    ds = th.probe_response(ratio, np.arange(100.0, 161.0, 2.0))
    s = th.asymptotic_slope(ds)
    assert abs(s["paper"] - expected) <= 0.01
    assert s["amplitude"] == pytest.approx(2 * s["paper"], rel=1e-12)


def test_approximations_match_exact_where_valid():
    """LSS (Eqs. 9-10): A within 1% of the exact two-mode solution up to 60 dB SPL (B^2 << |1 - r|);
    HSS (Eq. 16): B_sup = g^(1/3) within 1% from 90 dB SPL on (B_sup^2 >> |mu|)."""
    lev = np.arange(30.0, 161.0, 5.0)
    for r in (0.125, 0.25):
        ds = th.probe_response(r, lev)
        err = np.abs(ds.probe_approx / ds.probe_exact - 1)
        assert float(err.sel(sup_db=slice(30, 60)).max()) < 0.01
        assert float(err.sel(sup_db=slice(100, 160)).min()) > 0.5  # and fails beyond (B^2 ~ |1 - r|)
    for r in (4.0, 8.0):
        ds = th.probe_response(r, lev)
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
    rc = [c for c in found if "Rhode" in c.claim][0]
    assert "amplitude (20 log10)" in rc.quantity and rc.measured == pytest.approx(-2.0, abs=0.01)


def test_theory_cli_json(capsys):
    code, out, err = run(["theory", "--ratio", "8", "--sup-db", "30:140:5", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    for key in ("sup_db", "probe_amplitude_exact", "probe_amplitude_approx", "asymptotic_slope"):
        assert key in rec
    assert len(rec["sup_db"]) == 23 and rec["sup_db"][-1] == 140.0
    assert abs(rec["asymptotic_slope"] + 1 / 3) < 0.01
    ref = th.probe_response(8.0, np.arange(30.0, 141.0, 5.0))
    np.testing.assert_allclose(rec["probe_amplitude_exact"], ref.probe_exact.values, rtol=1e-14)
    code, out, err = run(["theory", "--ratio", "0.125", "--json", "--sup-db", "30:140:5"], capsys)
    assert abs(json.loads(out)["asymptotic_slope"] + 1) < 0.01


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


def test_single_oscillator_dataset_matches_two_mode():
    ds = th.single_oscillator([20.0, 40.0], [30.0, 70.0, 100.0], ratio=0.25)
    assert ds.A.dims == ("probe_db", "sup_db") and ds.A.shape == (2, 3)
    A, B, _ = th.two_mode(1e-4 * 10 ** (40 / 20), 1e-4 * 10 ** (70 / 20), 1.0, 0.25, 1.0, -0.05)
    assert float(ds.A.sel(probe_db=40.0, sup_db=70.0)) == pytest.approx(float(A), rel=1e-15)
    assert float(ds.B.sel(probe_db=40.0, sup_db=70.0)) == pytest.approx(float(B), rel=1e-15)
    with pytest.raises(ValueError, match="ratio"):
        th.single_oscillator(30.0, 30.0, ratio=-1.0)
