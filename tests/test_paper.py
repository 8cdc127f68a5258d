"""The paper's claims (DESIGN Sec. 6, claims 1-3), asserted on data computed by the full chain."""

import numpy as np
import pytest

from hopfcochlea import Cochlea
from hopfcochlea.experiments import claims, fig1b, fig2, fig3


def test_fig3_grid_shape_and_reference(fig3_hb):
    ds = fig3_hb
    assert ds.probe_amplitude.dims == ("sup_ratio", "sup_db", "oscillator")
    assert list(ds.sup_ratio.values) == [8.0, 4.0, 0.25, 0.125]
    assert bool(ds.converged.all()) and bool(ds.stable.all())
    np.testing.assert_allclose(ds.probe_rel_db.sel(sup_db=30.0), 0.0, atol=1e-12)
    # at a 30 dB suppressor the probe place responds with the compressed gain of a 30 dB tone at CF
    a = float(ds.probe_amplitude.sel(sup_ratio=0.125, sup_db=30.0, oscillator=5))
    assert 0.1 < a < 0.2


def test_claim1_suppression_domain(fig3_hb, paper):
    d2 = fig2.from_steady(paper, fig3_hb)
    assert int(d2.probe_place) == 5 and list(d2.sup_place.values) == [8, 2]
    found = claims.fig2_claims(d2)
    assert len(found) == 4 and all(c.holds for c in found), [c.as_dict() for c in found if not c.holds]
    s = d2.suppression_db.sel(sup_db=100.0)
    assert int(s.sel(sup_ratio=0.125).argmin("oscillator")) + 1 >= 6
    assert int(s.sel(sup_ratio=8.0).argmin("oscillator")) + 1 <= 4


def test_claim2_and_3_probe_place(fig3_hb):
    found = claims.fig3_claims(fig3_hb)
    assert len(found) == 4 and all(c.holds for c in found), [c.as_dict() for c in found if not c.holds]
    a = fig3_hb.probe_rel_db.sel(sup_db=100.0)
    assert float(a.sel(sup_ratio=4.0)) < float(a.sel(sup_ratio=8.0)) < 0
    assert float(a.sel(sup_ratio=0.25)) < float(a.sel(sup_ratio=0.125)) < float(a.sel(sup_ratio=8.0))


def test_claims_move_with_the_model():
    """Claims are measured, not typed: a model far from the paper's (mu = -0.5, weak coupling) changes them."""
    c = Cochlea.geometric(10, 1e5, 2.0, mu=-0.5, coupling=0.5)
    ds = fig3.compute(c, np.arange(30.0, 101.0, 5.0))
    base = fig3.compute(Cochlea.paper(), np.arange(30.0, 101.0, 5.0))
    m1 = {c.claim: c.measured for c in claims.fig3_claims(ds)}
    m0 = {c.claim: c.measured for c in claims.fig3_claims(base)}
    assert m1 != m0


def test_fig1b_curves():
    ds = fig1b.compute(mu=-0.05, levels_db=(0.0, 100.0), rel_freq=np.array([0.5, 1.0, 2.0]))
    R = ds.amplitude.sel(level_db=0.0, rel_freq=1.0).item()
    assert abs(R**2 * (0.05 + R**2) ** 2 / 1e-8 - 1) < 1e-12  # Eq. of DESIGN Sec. 2 at CF, a = 1e-4
    assert abs(R / 1e-4 - 20.0) < 2e-3  # nearly the linear gain 1/|mu|
    # strong input: compression flattens the tuning curve
    hi = ds.amplitude.sel(level_db=100.0)
    assert float(hi.max() / hi.min()) < 1.2


def test_plots_render(fig3_hb, paper):
    for fig in (fig3.plot(fig3_hb), fig2.plot(fig2.from_steady(paper, fig3_hb)), fig1b.plot(fig1b.compute())):
        assert len(fig.axes) >= 1
        fig.canvas.draw()


def test_distortion_product_growth_matches_cubic_scaling():
    """c_{-1} ~ f^2 conj(g) at low levels: 2 and 1 dB/dB (amplitude convention); exact where linear."""
    from hopfcochlea.experiments import dp_growth

    ds = dp_growth.compute(levels_db=np.arange(-20.0, 21.0, 2.0))
    found = claims.dp_claims(ds, lo=-20.0, hi=0.0)
    assert all(c.holds for c in found)
    assert abs(found[0].measured - 2.0) < 0.02 and abs(found[1].measured - 1.0) < 0.01
    assert ds.attrs["dp_rad_s"] == pytest.approx(0.8 * 6250.0)
    # at a basal oscillator (CF 4x the primaries) the response is nearly linear: the scaling is ~exact
    basal = dp_growth.compute(levels_db=np.arange(-20.0, 21.0, 2.0), at_oscillator=3)
    s1, s2 = (c.measured for c in claims.dp_claims(basal, lo=-20.0, hi=0.0))
    assert abs(s1 - 2.0) < 1e-4 and abs(s2 - 1.0) < 1e-4
