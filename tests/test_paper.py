"""The paper's claims (docs/numerics.md Sec. 6), asserted on data computed by the full chain, and the claim
logic itself on synthetic data with hand-derived outcomes."""

import numpy as np
import pytest
import xarray as xr

from hopfcochlea import Cochlea, TwoTone, single_tone_response, steady_state
from hopfcochlea.experiments import claims, fig1b, fig2, fig3


def test_fig3_grid_and_the_probe_alone(fig3_hb, paper):
    ds = fig3_hb
    assert ds.probe_amplitude.dims == ("sup_ratio", "sup_db", "oscillator")
    assert bool(ds.converged.all()) and bool(ds.stable.all())
    # a 30 dB suppressor far below CF barely touches the probe: A_5 is the exact single-tone response
    alone = single_tone_response(paper, 6250.0, 30.0).amplitude.sel(oscillator=5).item()
    assert alone == pytest.approx(0.1439012, rel=1e-6)
    assert float(ds.probe_amplitude.sel(sup_ratio=0.125, sup_db=30.0, oscillator=5)) == pytest.approx(alone, rel=1e-3)
    # probe_alone (the cascade) against harmonic balance of the probe with no suppressor: another solver
    hb_alone = steady_state(paper, TwoTone(30.0, -np.inf, 8.0), method="hb").probe_amplitude
    np.testing.assert_allclose(ds.probe_alone, hb_alone, rtol=1e-12)


def test_claim1_suppression_domain(fig3_hb, paper):
    d2 = fig2.from_steady(paper, fig3_hb)
    assert int(d2.probe_place) == 5 and list(d2.sup_place.values) == [8, 2]
    found = claims.fig2_claims(d2)
    assert len(found) == 4 and all(c.holds for c in found), [c.as_dict() for c in found if not c.holds]
    s = d2.probe_rel_db.sel(sup_db=100.0)
    assert int(s.sel(sup_ratio=0.125).argmin("oscillator")) + 1 >= 6
    assert int(s.sel(sup_ratio=8.0).argmin("oscillator")) + 1 <= 4


def test_claim2_and_3_probe_place(fig3_hb):
    found = claims.fig3_claims(fig3_hb)
    assert len(found) == 4 and all(c.holds for c in found), [c.as_dict() for c in found if not c.holds]
    a = fig3_hb.probe_rel_db.sel(sup_db=100.0)
    assert float(a.sel(sup_ratio=4.0)) < float(a.sel(sup_ratio=8.0)) < 0
    assert float(a.sel(sup_ratio=0.25)) < float(a.sel(sup_ratio=0.125)) < float(a.sel(sup_ratio=8.0))


@pytest.mark.parametrize("model", ["paper", "lossy"])
def test_claim_numbers_are_the_numbers_they_summarise(model):
    """The decay claim's slopes and verdict, recomputed here from A_5 with numpy's polyfit, for the paper chain
    and for one far from it (mu = -0.5, coupling 0.5)."""
    c = Cochlea.paper() if model == "paper" else Cochlea.geometric(10, 1e5, 2.0, mu=-0.5, coupling=0.5)
    lev = np.arange(30.0, 101.0, 5.0)
    ds = fig3.compute(c, lev)
    decay = [k for k in claims.fig3_claims(ds) if "decays much more slowly" in k.claim][0]
    m = lev >= 80.0
    slope = {}
    for r in (8.0, 4.0, 0.25, 0.125):
        a = ds.probe_amplitude.sel(sup_ratio=r, oscillator=5).values
        slope[r] = np.polyfit(lev[m], 10 * np.log10(a[m] / a[0]), 1)[0]
    text = (f"HSS {min(slope[8.0], slope[4.0]):.3f}..{max(slope[8.0], slope[4.0]):.3f}, "
            f"LSS {min(slope[0.25], slope[0.125]):.3f}..{max(slope[0.25], slope[0.125]):.3f}")
    assert decay.measured == text
    assert decay.holds == (min(slope[8.0], slope[4.0]) > max(slope[0.25], slope[0.125]))
    assert "80-100 dB SPL (5 levels" in decay.quantity


def _synthetic_rel(slopes):
    """-0.5 dB/dB up to 80 dB SPL, then ``slopes[r]`` (paper-convention dB/dB) per ratio r = 8, 4, 0.25, 0.125."""
    lev = np.arange(30.0, 101.0, 10.0)
    rows = [-0.5 * (np.minimum(lev, 80) - 30) + s * (np.maximum(lev, 80) - 80) for s in slopes]
    return xr.Dataset({"rel_approx": (("sup_ratio", "sup_db"), np.array(rows))},
                      coords={"sup_ratio": [8.0, 4.0, 0.25, 0.125], "sup_db": lev}, attrs={"reference_db": 30.0})


def test_ordering_and_decay_on_hand_derived_data():
    # at 100 dB: -25 + 20 s = -27, -29, -41, -37 for s = -0.1, -0.2, -0.8, -0.6
    hss, lss, decay = claims.theory_shape_claims(_synthetic_rel([-0.1, -0.2, -0.8, -0.6]))
    assert hss.measured == pytest.approx(-2.0) and hss.holds
    assert lss.measured == pytest.approx(-4.0) and lss.holds
    assert decay.measured == "HSS -0.200..-0.100, LSS -0.800..-0.600" and decay.holds
    assert "HSS -0.400..-0.200, LSS -1.600..-1.200" in decay.quantity and "(3 levels" in decay.quantity
    hss, lss, decay = claims.theory_shape_claims(_synthetic_rel([-0.7, -0.2, -0.8, -0.6]))
    assert hss.measured == pytest.approx(10.0) and not hss.holds and lss.holds
    assert decay.measured == "HSS -0.700..-0.200, LSS -0.800..-0.600" and not decay.holds
    # a fit range with one level, and a ratio set without LSS: not measurable, never dropped
    found = claims.theory_shape_claims(_synthetic_rel([-0.1, -0.2, -0.8, -0.6]), fit_lo=95.0)
    assert len(found) == 3 and not found[2].measurable and "fewer than two levels in [95, 100]" in found[2].measured
    found = claims.theory_shape_claims(_synthetic_rel([-0.1, -0.2, -0.8, -0.6]).sel(sup_ratio=[8.0, 4.0]),
                                       ratios=(8.0, 4.0))
    assert len(found) == 3 and found[0].holds and not found[1].measurable and not found[2].measurable
    assert len(claims.theory_shape_claims(None)) == 3


def test_faithful_range_on_hand_derived_data():
    lev = np.arange(30.0, 101.0, 10.0)
    cds = xr.Dataset({"gap_exact_db": (("sup_ratio", "sup_db"), [(lev - 30) / 20, np.full(8, 0.3)]),
                      "gap_approx_db": (("sup_ratio", "sup_db"), [-(lev - 30) / 8, np.where(lev == 50, 2.0, 0.0)])},
                     coords={"sup_ratio": [8.0, 0.125], "sup_db": lev})
    assert claims.faithful_range(cds, 1.0) == {8.0: {"gap_exact_db": 60.0, "gap_approx_db": 40.0},
                                               0.125: {"gap_exact_db": None, "gap_approx_db": 50.0}}
    assert claims.faithful_range(cds, 2.0) == {8.0: {"gap_exact_db": 80.0, "gap_approx_db": 50.0},
                                               0.125: {"gap_exact_db": None, "gap_approx_db": None}}
    cds["gap_exact_db"][0, 2] = np.nan  # a failed point is not faithful
    assert claims.faithful_range(cds, 1.0)[8.0]["gap_exact_db"] == 50.0


def test_every_claim_is_listed_when_steps_fail():
    found = claims.all_claims({}, {"fig3": "Fig. 3 did not converge"})
    assert len(found) == 17 and not any(c.measurable for c in found)
    assert sum("Fig. 3 did not converge" in c.measured for c in found) >= 5


def test_fig1b_curves():
    ds = fig1b.compute(mu=-0.05, levels_db=(0.0, 100.0), rel_freq=np.array([0.5, 1.0, 2.0]))
    R = ds.amplitude.sel(level_db=0.0, rel_freq=1.0).item()
    assert abs(R**2 * (0.05 + R**2) ** 2 / 1e-8 - 1) < 1e-12  # the single-tone cubic at CF, a = 1e-4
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
    two = steady_state(Cochlea.paper(), TwoTone(20.0, 20.0, 1.2))  # component n = -1 of the solver's lattice
    assert ds.attrs["dp_rad_s"] == pytest.approx(float(two.component_rad_s.sel(component=-1)), rel=1e-15)
    # at a basal oscillator (CF 4x the primaries) the response is nearly linear: the scaling is ~exact
    basal = dp_growth.compute(levels_db=np.arange(-20.0, 21.0, 2.0), at_oscillator=3)
    s1, s2 = (c.measured for c in claims.dp_claims(basal, lo=-20.0, hi=0.0))
    assert abs(s1 - 2.0) < 1e-4 and abs(s2 - 1.0) < 1e-4
