"""Above the bifurcation (mu > 0): locked states and their stability, the Arnold tongue, the unlocked limit cycle,
spontaneous emissions and entrainment, against the formulas, finite-difference Jacobians and DOP853 runs."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal.windows import general_cosine

import hopfcochlea as hc
from hopfcochlea.solvers.limit_cycle import unlocked_state
from hopfcochlea.solvers.locked import lock_amplitude, locked_roots, locked_u
from hopfcochlea.status import INPUT_NOT_CONVERGED, INPUT_UNLOCKED, MULTISTABLE, OK, UNLOCKED, UNSTABLE

W0 = 2 * np.pi * 1000.0


def _rhs(mu, delta, F):
    """The rotating-frame equation in units of 1/w: du/dtau = (mu + i delta) u - |u|^2 u + F (real form)."""
    def f(t, y):
        u = y[0] + 1j * y[1]
        du = (mu + 1j * delta) * u - abs(u) ** 2 * u + F
        return [du.real, du.imag]
    return f


def _jacobian_eigs(mu, delta, F, u, h=1e-7):
    f = _rhs(mu, delta, F)
    y = np.array([u.real, u.imag])
    J = np.column_stack([(np.array(f(0, y + h * e)) - np.array(f(0, y - h * e))) / (2 * h) for e in np.eye(2)])
    return np.linalg.eigvals(J)


@pytest.mark.parametrize(("mu", "delta", "F"), [(0.02, 0.005, 0.002), (0.02, 0.011, 0.00155), (0.05, 0.0, 0.01),
                                                (0.02, 0.03, 0.002), (-0.05, 0.1, 0.01), (0.02, 0.0114, 0.001505)])
def test_locked_states_solve_the_cubic_and_their_stability_is_the_jacobians(mu, delta, F):
    x, stable = locked_roots(mu, delta, F * F)
    ref = np.sort(np.roots([1.0, -2 * mu, mu * mu + delta * delta, -F * F]))
    ref = np.sort(ref[(np.abs(ref.imag) < 1e-9) & (ref.real >= 0)].real)[::-1]
    got = x[np.isfinite(x)]
    np.testing.assert_allclose(got, ref, rtol=1e-10)
    for xi, si in zip(got, stable[np.isfinite(x)], strict=True):
        u = locked_u(xi, mu, delta, F)
        du = (mu + 1j * delta) * u - abs(u) ** 2 * u + F  # a fixed point of the rotating frame
        assert abs(du) <= 1e-12 * F
        assert abs(abs(u) ** 2 - xi) <= 1e-12 * xi
        assert si == bool(np.max(_jacobian_eigs(mu, delta, F, u).real) < 0)


def test_the_tongue_edge_is_adlers_for_small_detuning_and_dop853s():
    mu = 0.02
    d = np.array([1e-4, 1e-3])
    assert np.all(np.abs(lock_amplitude(mu, d) / (d * np.sqrt(mu)) - 1) <= (d / mu) ** 2)  # Adler, to O(d^2/mu^2)
    # the saddle-node (|d| < mu / 2) and the Hopf (|d| > mu / sqrt 3) sides (near a Hopf edge the locked state
    # attracts slowly: 5 % above it)
    for delta, by in ((0.005, 0.01), (0.03, 0.05)):
        edge = float(lock_amplitude(mu, delta))
        for F, locks in (((1 + by) * edge, True), ((1 - by) * edge, False)):
            sol = solve_ivp(_rhs(mu, delta, F), (0, 20000.0), [0.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-12,
                            t_eval=np.linspace(19000.0, 20000.0, 200))
            spread = np.ptp(sol.y[0]) + np.ptp(sol.y[1])
            assert (spread < 1e-6) == locks, (delta, F, spread)


def test_the_unlocked_limit_cycle_is_dop853s_orbit():
    mu, W, F = 0.02, 0.97 * W0, 0.002
    c, om, K, st = unlocked_state(W0, mu, W, F)
    assert st == OK
    n = np.arange(-K, K + 1)
    T = 2 * np.pi / abs(om) * W0  # the beat period in units of 1/w
    f = _rhs(mu, 1 - W / W0, F)
    sol = solve_ivp(f, (0, 3 * T), [c.sum().real, c.sum().imag], method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    tau = np.linspace(0, 3 * T, 901)
    u = sol.sol(tau)
    hb = (c[None, :] * np.exp(1j * np.outer(tau / W0, n * om))).sum(1)
    assert np.max(np.abs(u[0] + 1j * u[1] - hb)) < 1e-9
    # and it attracts: from rest, after the transient, the same components over whole beat periods
    sol = solve_ivp(f, (0, 60 * T), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    tau = 50 * T + np.arange(20000) * (10 * T / 20000)
    y = sol.sol(tau)
    z = y[0] + 1j * y[1]
    phase = np.exp(-1j * om * tau / W0)
    c1 = np.mean(z * phase)
    assert abs(np.mean(z) - c[K]) < 1e-6 and abs(abs(c1) - abs(c[K + 1])) < 1e-6


def _chain():
    return hc.Cochlea(cf_rad_s=2 * np.pi * np.array([2000.0, 1500.0, 1000.0, 700.0]), mu=[-0.1, 0.03, -0.1, -0.1])


def test_one_spontaneous_emission_and_the_locked_cascade_below_it():
    c = _chain()
    ds = hc.spontaneous(c)
    assert ds.sizes["component"] == 1 and ds.source.values.tolist() == [2]
    assert ds.component_hz.values.tolist() == [1500.0]
    amp = ds.amplitude.isel(component=0).values
    assert amp[0] == 0.0 and amp[1] == pytest.approx(np.sqrt(0.03), rel=1e-15)
    # DOP853 of the whole chain in the frame rotating at the emission's frequency, from a seed at the source
    w, mu = c.cf_rad_s, c.mu
    ws = w[1]

    def f(t, y):
        z = y[:4] + 1j * y[4:]
        drive = np.concatenate([[0.0], z[:-1]])
        dz = w * ((mu + 1j * (1 - ws / w)) * z - abs(z) ** 2 * z + drive)
        return np.concatenate([dz.real, dz.imag])

    y0 = np.zeros(8)
    y0[1] = 1e-3
    sol = solve_ivp(f, (0, 0.4), y0, method="DOP853", rtol=1e-11, atol=1e-14)
    z = sol.y[:4, -1] + 1j * sol.y[4:, -1]
    np.testing.assert_allclose(np.abs(z), amp, rtol=1e-7, atol=1e-12)
    assert (ds.status.values == OK).all()


def test_single_tone_response_above_the_bifurcation():
    c = hc.Cochlea(cf_rad_s=[W0], mu=[0.02])
    # inside the tongue: locked, and u the fixed point; outside: unlocked, with the cycle's components
    ds = hc.single_tone_response(c, freq_hz=[970.0, 999.0], level_db=[20.0, 40.0])
    st = ds.status.values[..., 0]
    F = hc.db_spl_to_amplitude(np.array([20.0, 40.0]))[:, None]
    edge = lock_amplitude(0.02, 1 - np.array([970.0, 999.0]) / 1000.0)[None, :]
    np.testing.assert_array_equal(st == OK, F > edge)
    assert (st[F <= edge] == UNLOCKED).all()
    assert ds.locked.values[..., 0].tolist() == (F > edge).tolist()
    c1, om, K, _ = unlocked_state(W0, 0.02, 2 * np.pi * 970.0, complex(F[0, 0]))
    assert ds.beat_hz.values[0, 0, 0] == pytest.approx(om / (2 * np.pi), rel=1e-12)
    # two stable locked states: |d| between mu/2 and mu/sqrt(3), |F|^2 between g(x+) and g(x-)
    mu, d = 0.02, 0.0113
    xm, xp = (2 * mu - np.sqrt(mu * mu - 3 * d * d)) / 3, (2 * mu + np.sqrt(mu * mu - 3 * d * d)) / 3
    g = lambda x: x * ((mu - x) ** 2 + d * d)  # noqa: E731
    F2 = 0.5 * (max(g(xp), g(mu / 2)) + g(xm))
    ds = hc.single_tone_response(c, freq_hz=1000.0 * (1 - d), level_db=hc.amplitude_to_db_spl(np.sqrt(F2)))
    assert int(ds.status[0]) == MULTISTABLE and int(ds.n_stable[0]) == 2
    x, ok = locked_roots(mu, d, F2)
    assert float(ds.amplitude[0]) ** 2 == pytest.approx(np.max(x[ok]), rel=1e-9)


def test_entrainment_edge_and_pull():
    one = hc.Cochlea(cf_rad_s=[W0], mu=[0.02])
    e = hc.entrainment(one, 1, [950.0, 1050.0])
    edge = lock_amplitude(0.02, 1 - np.array([950.0, 1050.0]) / 1000.0)
    np.testing.assert_allclose(e.lock_db.values, 20 * np.log10(edge / 1e-4), rtol=1e-13)
    # a lone oscillator is pulled toward the tone: DOP853 beat 1 dB below the edge
    F = float(hc.db_spl_to_amplitude(e.lock_db.values[0] - 1.0))
    W = 2 * np.pi * 950.0
    sol = solve_ivp(_rhs(0.02, 1 - W / W0, F), (0, 30000.0), [0.1, 0.0], method="DOP853", rtol=1e-11, atol=1e-13,
                    dense_output=True)
    tau = np.linspace(20000.0, 30000.0, 400001)
    y = sol.sol(tau)
    ph = np.unwrap(np.angle(y[0] + 1j * y[1] - np.mean(y[0] + 1j * y[1])))
    beat = (ph[-1] - ph[0]) / (tau[-1] - tau[0]) * W0 / (2 * np.pi)
    assert float(e.pull_hz[0]) == pytest.approx(950.0 + beat, abs=0.05)
    assert 950.0 < float(e.pull_hz[0]) < 1000.0 and 1000.0 < float(e.pull_hz[1]) < 1050.0
    # in a chain the edge is the forward cascade's: locked just above lock_db, unlocked just below
    c = _chain()
    e = hc.entrainment(c, 2, [1400.0, 1600.0])
    for k, fz in enumerate([1400.0, 1600.0]):
        L = float(e.lock_db[k])
        ds = hc.single_tone_response(c, freq_hz=fz, level_db=[L - 0.01, L + 0.01])
        assert ds.status.values[:, 1].tolist() == [UNLOCKED, OK]
        assert (ds.status.values[0, 2:] == INPUT_UNLOCKED).all()


def test_bad_input_above_the_bifurcation():
    c = _chain()
    with pytest.raises(hc.InputError, match="does not emit"):
        hc.entrainment(c, 1, 1000.0)
    with pytest.raises(hc.InputError, match="oscillator"):
        hc.entrainment(c, 7, 1000.0)
    with pytest.raises(hc.InputError, match="tone_hz"):
        hc.entrainment(c, 2, [np.nan])
    with pytest.raises(hc.InputError, match="emission's own frequency"):
        hc.entrainment(c, 2, [1400.0, 1500.0])
    with pytest.raises(hc.InputError, match="emission's own frequency"):
        hc.emission_suppression(c, 2, 1500.0)
    with pytest.raises(hc.InputError, match="mu > 0 at oscillator"):
        c.small_signal_gain([1000.0])
    two = hc.Cochlea(cf_rad_s=2 * np.pi * np.array([2000.0, 1500.0]), mu=[0.02, 0.03])
    with pytest.raises(hc.InputError, match="fed by sections with mu > 0"):
        hc.entrainment(two, 2, 1500.0)


def _emission_by_dop853(mu, W, F, om):
    """|c_1| of a DOP853 run of the rotating-frame equation: its projection on e^{i Omega t} over ten beats after
    50 (Omega from the harmonic balance only fixes the projection's frequency; a wrong one would average out)."""
    T = 2 * np.pi / abs(om) * W0
    sol = solve_ivp(_rhs(mu, 1 - W / W0, F), (0, 60 * T), [0.1, 0.0], method="DOP853", rtol=1e-11, atol=1e-13,
                    dense_output=True)
    tau = 50 * T + np.arange(40000) * (10 * T / 40000)
    y = sol.sol(tau)
    return abs(np.mean((y[0] + 1j * y[1]) * np.exp(-1j * om * tau / W0)))


def test_emission_suppression_threshold_and_growth_against_dop853():
    mu = 0.02
    one = hc.Cochlea(cf_rad_s=[W0], mu=[mu])
    ds = hc.emission_suppression(one, 1, [900.0, 1150.0], criterion_db=3.0)
    assert (ds.status.values == 0).all() and (ds.threshold_db < ds.lock_db).all()
    W = 2 * np.pi * 900.0
    L = float(ds.threshold_db[0])
    _, om, _, _ = unlocked_state(W0, mu, W, complex(hc.db_spl_to_amplitude(L)))
    c1 = _emission_by_dop853(mu, W, float(hc.db_spl_to_amplitude(L)), om)
    assert 20 * np.log10(c1 / np.sqrt(mu)) == pytest.approx(-3.0, abs=2e-3)
    S = []
    for dL in (-0.5, 0.5):
        F = float(hc.db_spl_to_amplitude(L + dL))
        _, om, _, _ = unlocked_state(W0, mu, W, complex(F))
        S.append(20 * np.log10(_emission_by_dop853(mu, W, F, om) / np.sqrt(mu)))
    assert float(ds.growth_db_per_db[0]) == pytest.approx(-(S[1] - S[0]) / 1.0, rel=0.05)
    with pytest.raises(hc.InputError, match="criterion_db"):
        hc.emission_suppression(one, 1, 900.0, criterion_db=0.0)


def test_power_spectrum_holds_the_lines_and_parseval():
    c = hc.Cochlea.paper()
    fs = 16000.0
    ds = hc.run(c, hc.Waveform.tones([1000.0, 1300.0], [50.0, 50.0], 0.5, fs, ramp_s=0.01))
    steady = ds.isel(time=slice(1600, 6400))  # three whole 10 Hz segments, clear of the ramps
    ps = hc.power_spectrum(steady, 10.0, window="boxcar", overlap=0.0)
    z = steady.response.values
    np.testing.assert_allclose(ps.psd.sum("freq_hz").values * ps.attrs["resolution_hz"],
                               np.mean(np.abs(z) ** 2, axis=0), rtol=1e-10)
    ps = hc.power_spectrum(steady, 10.0)  # the default Hann window: the two largest lines are the tones
    j = 4
    top = ps.freq_hz.values[np.argsort(ps.psd.isel(oscillator=j).values)[-2:]]
    assert sorted(np.round(top, -1)) == [1000.0, 1300.0]
    with pytest.raises(hc.InputError, match="full rate"):
        hc.power_spectrum(hc.run(c, hc.Waveform.tone(1000.0, 40.0, 0.1, fs), output_rate_hz=1000), 10.0)
    with pytest.raises(hc.InputError, match="resolution_hz"):
        hc.power_spectrum(steady, 0.1)


def test_the_emission_report(tmp_path, capsys):
    from hopfcochlea.protocols.emission_report import line

    from .test_cli_io import run

    # the noisy line against its leading-order asymptotics: half width w^2 D / (4 pi mu), sd|z| / E|z| = sqrt(eps)
    w, mu = W0, 0.02
    for eps in (1e-4, 1e-3):
        D = eps * 4 * mu * mu / w
        half, fluct = line(w, mu, D)
        assert half == pytest.approx(w * w * D / (4 * np.pi * mu), rel=6 * eps)
        assert fluct == pytest.approx(np.sqrt(eps), rel=0.05)
    code, out, err = run(["characterize", "--mu-at", "5=0.02", "--out", str(tmp_path / "c")], capsys)
    assert code == 0, err
    text = (tmp_path / "c" / "emissions.md").read_text()
    assert "| line width against peak height" in text and "width ~ height^-0.50" in text
    assert "Hear. Res. 72:159-170" in text and "doi:10.1121/1.400199" in text
    assert "pulled toward the tone at 100 %" in text  # the chain pulls, where the lizard's emissions are pushed
    for name in ("spontaneous", "entrainment", "emission_suppression"):
        assert (tmp_path / "c" / f"{name}.nc").exists() and (tmp_path / "c" / f"{name}.png").exists()
    assert not (tmp_path / "c" / "physiology.md").exists()


def test_two_tone_entrained_states_by_harmonic_balance_and_hill():
    """mu > 0: steady_state (harmonic balance) gives the entrained periodic state where the Hill exponents say it
    is stable (DOP853 from rest reaches it) and ``unstable`` where they do not (DOP853 started on it leaves it)."""
    mu, fp = 0.02, 990.0
    c = hc.Cochlea(cf_rad_s=[W0], mu=[mu])
    ds = hc.steady_state(c, hc.TwoTone.from_hz([20.0, 40.0], 30.0, 1.1, probe_hz=fp), strict=False)
    assert ds.status.values[:, 0].tolist() == [UNSTABLE, OK]
    wp, D = 2 * np.pi * fp, 2 * np.pi * fp * 0.1
    for i, stable in ((1, True), (0, False)):
        spec = ds.spectrum.isel(probe_db=i, oscillator=0).values
        n = np.arange(spec.size) - (spec.size - 1) // 2
        a_p, a_s = hc.db_spl_to_amplitude(float(ds.probe_db[i])), hc.db_spl_to_amplitude(30.0)

        def f(t, y, a_p=a_p, a_s=a_s):  # the probe's frame: u = z e^{-i wp t}
            u = y[0] + 1j * y[1]
            du = W0 * ((mu + 1j) * u - abs(u) ** 2 * u + a_p + a_s * np.exp(1j * D * t)) - 1j * wp * u
            return [du.real, du.imag]

        T = 2 * np.pi / D
        orbit = lambda t, spec=spec, n=n: (spec * np.exp(1j * n * D * t)).sum()  # noqa: E731
        if stable:
            sol = solve_ivp(f, (0, 120 * T), [0.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
            ts = 119 * T + np.linspace(0, T, 50)
            y = sol.sol(ts)
            gap = max(abs(y[0][k] + 1j * y[1][k] - orbit(ts[k])) for k in range(ts.size))
            assert gap < 1e-7 * np.abs(spec).max()
        else:
            u0 = orbit(0.0) * (1 + 1e-6)
            sol = solve_ivp(f, (0, 60 * T), [u0.real, u0.imag], method="DOP853", rtol=1e-10, atol=1e-13,
                            dense_output=True)
            y = sol.sol(60 * T)
            assert abs(y[0] + 1j * y[1] - orbit(60 * T)) > 1e-3 * np.abs(spec).max()


def test_two_tones_above_the_bifurcation_by_the_time_domain():
    """method="time" with mu > 0: entrained, the lattice is harmonic balance's; unlocked (where harmonic balance's
    periodic state is unstable), the emission and the lattice are a DOP853 run's, projected with the same window
    (a wrong frequency would not be the projection's maximum)."""
    mu, fp = 0.02, 990.0
    c = hc.Cochlea(cf_rad_s=[W0], mu=[mu])
    stim = hc.TwoTone.from_hz([20.0, 40.0], 30.0, 1.1, probe_hz=fp)
    hb = hc.steady_state(c, stim, strict=False)
    td = hc.steady_state(c, stim, method="time")
    assert (td.status.values == OK).all() and td.attrs["solver"].startswith("the time domain above")
    assert td.locked.values[:, 0].tolist() == [False, True] == hb.locked.values[:, 0].tolist()
    a = td.spectrum.isel(probe_db=1, oscillator=0)
    b = hb.spectrum.isel(probe_db=1, oscillator=0).reindex(component=a.component, fill_value=0.0)
    np.testing.assert_allclose(a.values, b.values, rtol=0, atol=1e-7 * np.abs(b.values).max())
    assert np.isnan(td.emission_hz.values[1, 0]) and td.emission_amplitude.values[1, 0, 0] == 0.0
    wp, D = 2 * np.pi * fp, 2 * np.pi * fp * 0.1
    a_p, a_s = hc.db_spl_to_amplitude(20.0), hc.db_spl_to_amplitude(30.0)

    def f(t, y):
        u = y[0] + 1j * y[1]
        du = W0 * ((mu + 1j) * u - abs(u) ** 2 * u + a_p + a_s * np.exp(1j * D * t)) - 1j * wp * u
        return [du.real, du.imag]

    sol = solve_ivp(f, (0, 3.0), [np.sqrt(mu), 0.0], method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
    ts = 1.0 + np.arange(200000) * (2.0 / 200000)
    y = sol.sol(ts)
    wu = general_cosine(ts.size, (0.3125, 0.46875, 0.1875, 0.03125), sym=False) * (y[0] + 1j * y[1])
    proj = lambda nu: np.dot(wu, np.exp(-1j * nu * ts)) / (0.3125 * ts.size)  # noqa: E731
    e = float(td.emission_hz.values[0, 0]) * 2 * np.pi - wp
    amp = float(td.emission_amplitude.values[0, 0, 0])
    assert abs(proj(e)) == pytest.approx(amp, rel=1e-4)
    half_bin = np.pi / 2.0
    assert abs(proj(e - half_bin)) < abs(proj(e)) > abs(proj(e + half_bin))
    assert abs(proj(e - half_bin)) == pytest.approx(abs(proj(e + half_bin)), rel=1e-3)  # the peak, not a slope
    for n in (-1, 0, 1):
        assert abs(proj(n * D) - complex(td.spectrum.isel(probe_db=0, oscillator=0).sel(component=n))) < 1e-4 * amp


def test_the_time_domain_above_the_bifurcation_is_the_limit_cycle_under_a_vanishing_suppressor():
    mu, fp, L = 0.02, 970.0, 20.0
    c = hc.Cochlea(cf_rad_s=[W0], mu=[mu])
    td = hc.steady_state(c, hc.TwoTone.from_hz(L, -200.0, 1.3, probe_hz=fp), method="time")
    one = hc.single_tone_response(c, freq_hz=[fp], level_db=[L])
    cyc, om, K, _ = unlocked_state(W0, mu, 2 * np.pi * fp, complex(hc.db_spl_to_amplitude(L)))
    assert float(td.emission_hz[0]) == pytest.approx(fp + om / (2 * np.pi), rel=1e-9)
    assert float(td.emission_amplitude[0, 0]) == pytest.approx(abs(cyc[K + 1]), rel=1e-6)
    assert abs(complex(td.probe[0]) - complex(one.tone_component.values.ravel()[0])) < 1e-6 * abs(cyc[K + 1])
    assert not bool(td.locked[0])


def test_the_time_domain_above_the_bifurcation_holds_the_spontaneous_emission_down_the_chain():
    c = _chain()
    free = hc.spontaneous(c)
    td = hc.steady_state(c, hc.TwoTone.from_hz([-60.0, -40.0], -60.0, 1.2, probe_hz=700.0), method="time")
    assert td.source.values.tolist() == [2] and not td.locked.values.any()
    np.testing.assert_allclose(td.emission_hz.values[:, 0], 1500.0, rtol=1e-7)
    ref = free.amplitude.isel(component=0).values
    for i in range(2):
        np.testing.assert_allclose(td.emission_amplitude.values[i, 0], ref, rtol=1e-5, atol=0)
    # a second emitter below the first, which it does not entrain: its own, pulled line is spontaneous's (the limit
    # cycle in the first's frame), not the first's emission passing through
    two = hc.Cochlea(cf_rad_s=2 * np.pi * np.array([1000.0, 700.0, 500.0]), mu=[0.02, 0.03, -0.1], coupling=0.2)
    free = hc.spontaneous(two)
    td = hc.steady_state(two, hc.TwoTone.from_hz(-60.0, -80.0, 1.3, probe_hz=410.0), method="time")
    np.testing.assert_allclose(td.emission_hz.values, free.component_hz.values[:2], rtol=1e-9)
    np.testing.assert_allclose(td.emission_amplitude.values, free.amplitude.values[:2], rtol=1e-6, atol=0)
    # every section emitting (mu = 0.1): an independent review kicked each section's phase in a separate RK4 run and
    # found own (free-phase) lines at sections 1 and 4 only; section 5's band holds 2 f_1 - 2 f_4 + 5 f_p - 4 f_s,
    # a product of the lines above, which the frequency rule alone had reported as its emission
    five = hc.Cochlea.geometric(5, 1e5, 2.0, mu=0.1)
    td = hc.steady_state(five, hc.TwoTone(30.0, 60.0, 8.0), method="time")
    assert td.locked.values.tolist() == [False, True, True, False, True]
    assert np.isfinite(td.emission_hz.values).tolist() == [True, False, False, True, False]
    with pytest.raises(hc.InputError, match="verify_step"):
        hc.steady_state(c, hc.TwoTone.from_hz(20.0, 30.0, 1.1, probe_hz=700.0), method="time", verify_step=True)
    with pytest.raises(hc.SelfOscillationError, match="three or more tones"):
        hc.steady_state(c, hc.Tones.from_hz([1000.0, 1100.0, 1200.0], [20.0, 20.0, 20.0]), method="time")


def test_the_emission_commands(tmp_path, capsys):
    import json

    from .test_cli_io import run

    code, out, err = run(["spontaneous", "--mu-at", "5=0.02", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    assert rec["source"] == [5] and rec["amplitude"][0][4] == pytest.approx(np.sqrt(0.02), rel=1e-15)
    code, out, err = run(["spontaneous", "--mu-at", "1=0.02", "--n", "2", "--noise", "1e-12", "--duration-s", "2",
                          "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    assert abs(rec["spectrum_peak_hz"][0] - hc.Cochlea.geometric(2, 1e5, 2.0).cf_hz[0]) <= 2 * rec["resolution_hz"]
    code, out, err = run(["entrainment", "--mu-at", "5=0.02", "--ratios", "0.9:1.1:3", "--json", "--out",
                          str(tmp_path / "e")], capsys)
    assert code == 0, err
    rec = json.loads(out)
    c = hc.Cochlea(cf_rad_s=hc.Cochlea.paper().cf_rad_s, mu=np.where(np.arange(10) == 4, 0.02, -0.05))
    np.testing.assert_allclose(rec["lock_db"], hc.entrainment(c, 5, rec["tone_hz"]).lock_db.values, rtol=1e-12)
    assert (tmp_path / "e" / "entrainment.nc").exists() and (tmp_path / "e" / "entrainment.png").exists()
    code, out, err = run(["emission-suppression", "--mu-at", "5=0.02", "--ratios", "0.5:2:4", "--json"], capsys)
    assert code == 0 and len(json.loads(out)["threshold_db"]) == 4, err
    # two tones beside an emitter by the time domain: the emission as the API gives it
    args = ["--n", "2", "--cf1-hz", "1000", "--mu-at", "1=0.02", "--probe-oscillator", "2", "--probe-db", "0",
            "--sup-db", "-100", "--sup-ratio", "1.3"]
    code, out, err = run(["steady", *args, "--method", "time", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    c = hc.Cochlea.geometric(2, 2 * np.pi * 1000.0, 2.0, mu=[0.02, -0.05])
    api = hc.steady_state(c, hc.TwoTone(0.0, -100.0, 1.3, probe_oscillator=2), method="time")
    assert rec["source"] == [1] and rec["locked"] == [False]
    assert rec["emission_hz"] == [float(api.emission_hz[0])] and rec["emission_hz"][0] == pytest.approx(1000, rel=1e-3)
    code, out, err = run(["steady", *args, "--method", "time"], capsys)
    assert code == 0 and "emission of oscillator 1: " in out and "Hz, amplitude" in out, err
    for args, says in ((["entrainment"], "no section emits"),
                       (["entrainment", "--mu-at", "5=0.02", "--oscillator", "3"], "does not emit"),
                       (["spontaneous", "--mu-at", "5"], "--mu-at"),
                       (["spontaneous", "--mu-at", "5=0.02", "--noise", "-1"], "--noise"),
                       (["emission-suppression", "--mu-at", "5=0.02", "--criterion-db", "0"], "--criterion-db")):
        code, _, err = run(args + ["--out", str(tmp_path / "bad")], capsys)
        assert code == 2 and says in err and err.count("\n") == 1, (args, err)
        assert not (tmp_path / "bad").exists()



def test_below_an_unstable_section_nothing_is_reported_as_settled():
    """The review's case: harmonic balance finds an unstable periodic state at the emitting section 5 (a stable
    one exists too); the sections below it are input_not_converged, not ok."""
    c = hc.Cochlea(cf_rad_s=hc.Cochlea.paper().cf_rad_s, mu=np.where(np.arange(10) == 4, 0.02, -0.05))
    ds = hc.steady_state(c, hc.TwoTone(0.0, 20.0, 1.05), strict=False)
    st = ds.status.values
    assert st[4] == UNSTABLE and (st[5:] == INPUT_NOT_CONVERGED).all() and (st[:4] == OK).all()


def test_the_suppression_tip_near_the_emission_against_dop853():
    """|d| <= mu / 2 (the tuning curve's tip), where a 2 dB continuation had lost the cycle (found by review):
    the threshold, checked with DOP853, 3 dB of emission suppression to 2e-3 dB."""
    mu = 0.02
    one = hc.Cochlea(cf_rad_s=[W0], mu=[mu])
    ds = hc.emission_suppression(one, 1, [995.0, 1004.0])
    assert (ds.status.values == 0).all() and (ds.threshold_db < ds.lock_db).all()
    W = 2 * np.pi * 995.0
    F = float(hc.db_spl_to_amplitude(float(ds.threshold_db[0])))
    _, om, _, _ = unlocked_state(W0, mu, W, complex(F))
    c1 = _emission_by_dop853(mu, W, F, om)
    assert 20 * np.log10(c1 / np.sqrt(mu)) == pytest.approx(-3.0, abs=2e-3)


def test_an_emitter_below_an_emission_that_does_not_entrain_it():
    """Section 1 emits at 1 kHz; section 2 (mu > 0, 700 Hz) is driven by it too weakly to lock: its limit cycle in
    the 1 kHz frame, its own (pulled) emission and the intermodulation products W + n Omega, and section 3 below
    by harmonic balance on that lattice, against a DOP853 run of the chain in the 1 kHz frame."""
    w = 2 * np.pi * np.array([1000.0, 700.0, 500.0])
    mu = np.array([0.02, 0.03, -0.1])
    c = hc.Cochlea(cf_rad_s=w, mu=mu, coupling=0.2)
    ds = hc.spontaneous(c)
    assert ds.source.values.tolist()[:2] == [1, 2] and ds.status.values[0].tolist() == [OK, UNLOCKED, OK]
    f_e = float(ds.component_hz[1])  # section 2's own emission, pulled toward 1 kHz
    assert 700.0 < f_e < 1000.0
    W, om = w[0], 2 * np.pi * (f_e - 1000.0)

    def f(t, y):
        z = y[:3] + 1j * y[3:]
        drive = np.array([0.0, 0.2 * z[0], 0.2 * z[1]])
        dz = w * ((mu + 1j * (1 - W / w)) * z - abs(z) ** 2 * z + drive)
        return np.concatenate([dz.real, dz.imag])

    T = 2 * np.pi / abs(om)
    y0 = np.zeros(6)
    y0[0] = np.sqrt(0.02)
    sol = solve_ivp(f, (0, 80 * T), y0, method="DOP853", rtol=1e-11, atol=1e-14, dense_output=True)
    t = 60 * T + np.arange(20000) * (20 * T / 20000)
    y = sol.sol(t)
    z = y[:3] + 1j * y[3:]
    top = float(np.nanmax(ds.amplitude.values))
    for row in range(ds.sizes["component"]):
        m = round((float(ds.component_hz[row]) - 1000.0) / (f_e - 1000.0))
        got = np.abs(np.mean(z * np.exp(-1j * m * om * t), axis=1))
        np.testing.assert_allclose(ds.amplitude.values[row], got, rtol=0, atol=1e-6 * top)


def test_spontaneous_options_that_need_noise_are_refused_without_it(capsys):
    """``--duration-s`` and ``--seed`` set the noisy spectrum: without ``--noise`` they would do nothing, so they
    are refused (exit 2, one line); a negative scalar noise is named as typed, not as one value per section."""
    from .test_cli_io import run

    for extra in (["--duration-s", "2"], ["--seed", "3"]):
        code, out, err = run(["spontaneous", "--mu-at", "5=0.02", *extra], capsys)
        assert code == 2 and f"{extra[0]}: only with --noise" in err and len(err.strip().splitlines()) == 1
    code, out, err = run(["spontaneous", "--mu-at", "5=0.02", "--noise", "-1"], capsys)
    assert code == 2 and "got -1.0" in err
