import numpy as np
import pytest

from hopfcochlea import Cochlea, Tones, TwoTone, amplitude_to_db_spl, db_spl_to_amplitude, hz_to_rad_s, rad_s_to_hz


def test_db_spl_reference_and_roundtrip():
    assert db_spl_to_amplitude(0.0) == 1e-4
    assert db_spl_to_amplitude(20.0) == pytest.approx(1e-3, rel=1e-15)
    assert db_spl_to_amplitude(100.0) == pytest.approx(10.0, rel=1e-15)
    lev = np.linspace(-20, 140, 33)
    np.testing.assert_allclose(amplitude_to_db_spl(db_spl_to_amplitude(lev)), lev, rtol=0, atol=1e-12)


def test_hz_rad_s():
    assert hz_to_rad_s(1.0) == pytest.approx(2 * np.pi)
    # the paper's probe: CF of oscillator 5, 6250 rad/s = 994.72 Hz (paper rounds to 994.7)
    assert rad_s_to_hz(6250.0) == pytest.approx(994.7184, abs=1e-4)


def test_paper_chain():
    c = Cochlea.paper()
    assert c.n == 10
    np.testing.assert_allclose(c.cf_rad_s, 1e5 * 2.0 ** -np.arange(10), rtol=1e-15)
    assert c.cf_rad_s[4] == 6250.0
    np.testing.assert_array_equal(c.mu, -0.05)
    assert c.coupling == 1.0
    np.testing.assert_allclose(c.cf_hz[4], 994.7184, atol=1e-4)


def test_equality_and_hash_follow_the_values():
    a = Cochlea(cf_rad_s=[2e3, 1e3], mu=-0.05)
    b = Cochlea(cf_rad_s=np.array([2000.0, 1000.0]), mu=[-0.05, -0.05])
    assert a == b and hash(a) == hash(b)
    assert a != Cochlea(cf_rad_s=[2e3, 1e3], mu=[-0.05, -0.06]) and a != Cochlea(cf_rad_s=[2e3, 1e3], coupling=0.9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"cf_rad_s": []}, "cf_rad_s"),
        ({"cf_rad_s": [1e3, -1.0]}, "cf_rad_s"),
        ({"cf_rad_s": [1e3, np.inf]}, "cf_rad_s"),
        ({"cf_rad_s": [1e3, 2e3], "mu": [np.nan, -0.1]}, "mu"),
        ({"cf_rad_s": [1e3, 2e3], "mu": [-0.1, -0.1, -0.1]}, "mu"),
        ({"cf_rad_s": [1e3], "coupling": np.nan}, "coupling"),
    ],
)
def test_cochlea_rejects_bad_values(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Cochlea(**kwargs)


def test_geometric_rejects_bad_n():
    with pytest.raises(ValueError, match="n:"):
        Cochlea.geometric(0, 1e5, 2.0)


def test_cochlea_is_frozen():
    c = Cochlea.paper()
    with pytest.raises(AttributeError):
        c.mu = -0.1
    with pytest.raises(ValueError):
        c.cf_rad_s[0] = 1.0


def test_two_tone_validation_and_grid():
    with pytest.raises(ValueError, match="sup_ratio"):
        TwoTone(30, 60, 1.0)
    with pytest.raises(ValueError, match="sup_ratio"):
        TwoTone(30, 60, -2.0)
    with pytest.raises(ValueError, match="probe_db"):
        TwoTone(np.nan, 60, 2.0)
    st = TwoTone(30, [40, 50, 60], [8, 0.125])
    assert st.array_dims() == ("sup_ratio", "sup_db")
    r, f, g = st.grid()
    assert r.shape == (6,)
    np.testing.assert_allclose(np.abs(g[:3]), [1e-2, 0.0316227766016838, 0.1], rtol=1e-14)
    assert np.abs(TwoTone(30, -np.inf, 8).grid()[2]).item() == 0.0  # -inf dB SPL: no suppressor
    with pytest.raises(ValueError, match="probe_db"):
        TwoTone(-np.inf, 60, 2.0)
    with pytest.raises(ValueError, match="probe_oscillator"):
        st.probe_frequency(Cochlea.geometric(3, 1e5, 2.0))


def test_tones_validation():
    with pytest.raises(ValueError, match="exactly one"):
        Tones([1e3])
    with pytest.raises(ValueError, match="distinct"):
        Tones([1e3, 1e3], level_db=[10, 10])
    t = Tones([1e3, 2e3], level_db=[20.0, 40.0], phase_rad=[0.0, 1.0])
    np.testing.assert_allclose(np.abs(t.complex_amplitudes()), [1e-3, 1e-2])


def test_hz_constructors():
    c = Cochlea.from_hz([1000.0, 500.0], mu=-0.1)
    np.testing.assert_allclose(c.cf_rad_s, 2 * np.pi * np.array([1000.0, 500.0]))
    t = Tones.from_hz([994.7184], level_db=[30.0])
    assert t.freq_rad_s[0] == pytest.approx(6250.0, rel=1e-7)
    s = TwoTone.from_hz(30, 60, 8, probe_hz=994.7184)
    assert s.probe_rad_s == pytest.approx(6250.0, rel=1e-7)
    with pytest.raises(ValueError, match="probe_hz"):
        TwoTone.from_hz(30, 60, 8, probe_hz=-1.0)


def test_rising_cfs_warn_that_the_chain_runs_base_to_apex():
    with pytest.warns(UserWarning) as record:
        Cochlea.from_hz(np.geomspace(100, 1e4, 30))
    assert any("oscillator 1 is the base" in str(w.message) for w in record)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Cochlea.from_hz(np.geomspace(1e4, 100, 8))  # falling CFs, neighbour ratio 1.9: no warning at all
