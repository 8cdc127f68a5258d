"""One Dataset for every method, labels built from the values used, and what a new user trips over."""

import pydoc

import numpy as np
import pytest

from hopfcochlea import Cochlea, InputError, Status, TwoTone, steady_state
from hopfcochlea.experiments import fig2, fig3
from hopfcochlea.io import open_dataset, to_netcdf

from .test_cli_io import run


def test_both_methods_return_the_same_variables(paper):
    stim = TwoTone(30.0, [40.0, 80.0], [8.0, 0.125])
    hb = steady_state(paper, stim, method="hb")
    td = steady_state(paper, stim, method="time")
    assert set(hb.data_vars) == set(td.data_vars) and set(hb.coords) == set(td.coords)
    for name in hb.data_vars:
        assert hb[name].dims == td[name].dims, name
    # what a method cannot know is NaN / -1 with the reason
    assert bool(td.residual.isnull().all()) and "harmonic balance only" in td.residual.attrs["missing_reason"]
    assert bool((hb.n_steps == -1).all()) and "time domain only" in hb.n_steps.attrs["missing_reason"]
    # and what both know agrees: the contraction bound from each method's own coefficients
    np.testing.assert_allclose(td.floquet_max_real, hb.floquet_max_real, rtol=1e-5)
    assert hb.status.attrs["flag_meanings"].split() == [s.name.lower() for s in Status]
    np.testing.assert_array_equal(hb.status.attrs["flag_values"], [int(s) for s in Status])


def test_suppression_is_relative_to_the_probe_alone(paper):
    ds = steady_state(paper, TwoTone(30.0, [-np.inf, 60.0], 0.125))
    np.testing.assert_allclose(ds.suppression_db.sel(sup_db=-np.inf), 0.0, atol=1e-12)
    assert float(ds.suppression_db.sel(sup_db=60.0, oscillator=5)) < -1.0
    assert "20 log10" in ds.suppression_db.attrs["long_name"]


def test_provenance_survives_netcdf(tmp_path):
    c = Cochlea.geometric(4, 2e4, 1.5, mu=[-0.05, -0.1, -0.02, -0.07])
    ds = steady_state(c, TwoTone.from_hz(40.0, 60.0, 2.0, probe_oscillator=2))
    back = open_dataset(to_netcdf(ds, tmp_path / "x.nc"))
    np.testing.assert_array_equal(back.mu.values, [-0.05, -0.1, -0.02, -0.07])
    assert back.attrs["probe_oscillator"] == 2 and back.attrs["hopfcochlea_version"]
    np.testing.assert_allclose(back.cf_hz.values, c.cf_rad_s / (2 * np.pi))


def test_fig2_takes_any_ratio_and_fig3_any_reference():
    d2 = fig2.compute(levels_db=np.arange(30.0, 101.0, 10.0), ratios=[0.7])
    assert list(d2.sup_ratio.values) == [0.7]
    d3 = fig3.compute(levels_db=np.arange(40.0, 101.0, 10.0))  # no 30 dB level: the lowest is the reference
    assert d3.attrs["reference_db"] == 40.0 and "40 dB SPL" in d3.probe_rel_db.attrs["long_name"]
    assert fig3.compute(levels_db=np.arange(0.1, 40.0, 0.1)).attrs["reference_db"] == pytest.approx(30.0)
    with pytest.raises(InputError, match="reference_db"):
        fig3.compute(levels_db=np.arange(40.0, 101.0, 10.0), reference_db=45.0)


def test_figure_modules_document_themselves():
    text = pydoc.render_doc(fig2, renderer=pydoc.plaintext)
    assert "Fig. 2" in text and "ndarray(shape" not in text and "ndarray: " not in text


def test_cli_errors_name_the_option_typed(capsys):
    code, _, err = run(["reproduce", "--levels", "30:x:5"], capsys)
    assert code == 2 and "--levels" in err
    code, _, err = run(["steady", "--sup-db", "30:100:0"], capsys)
    assert code == 2 and "--sup-db" in err
    code, _, err = run(["steady", "--n", "0"], capsys)
    assert code == 2 and "--n" in err
