"""Noise in the sound path: complex white noise in every section's forcing (docs/numerics.md Sec. 4.9), against the
exact stationary law of a noisy Stuart-Landau section, its linear limit, phase diffusion, and itself in any
chunking and either kernel."""

import numpy as np
import pytest
from scipy.integrate import quad

import hopfcochlea as hc
from hopfcochlea.sound.listen import Stream

FS = 4000.0
W = 2 * np.pi * 200.0


def _exact_power(mu: float, D: float) -> float:
    """E|z|^2 of dz = w [(mu + i) z - |z|^2 z] dt + w d eta: the stationary density is
    p(r) ~ exp((mu r^2 - r^4 / 2) / (w D)) (a gradient drift plus a rotation, isotropic noise)."""
    p = lambda r: np.exp((mu * r * r - r**4 / 2) / (W * D))  # noqa: E731
    top = 10 * max(np.sqrt(max(mu, 0.0)), (W * D) ** 0.25, np.sqrt(W * D / max(abs(mu), 1e-12)))
    return quad(lambda r: r**3 * p(r), 0, top, limit=200)[0] / quad(lambda r: r * p(r), 0, top, limit=200)[0]


def _power(c, D, seconds, seed, rtol=1e-4, settle=1.0):
    stream = Stream(c, FS, rtol=rtol, noise=D, seed=seed, peak_db=0.0)
    n = int(FS * seconds)
    z = np.concatenate([stream.process(np.zeros(n)).response.values, stream.finish().response.values])
    return np.mean(np.abs(z[int(FS * settle):, 0]) ** 2), stream.steps_per_sample


def test_a_linear_section_has_the_ornstein_uhlenbeck_power():
    """mu < 0, small D: E|z|^2 = w D / |mu| (the linear part's noise integral is exact)."""
    c = hc.Cochlea(cf_rad_s=[W], mu=[-0.05])
    D = 1e-9
    got = np.mean([_power(c, D, 10.0, s)[0] for s in range(3)])
    assert got == pytest.approx(W * D / 0.05, rel=0.03)  # ~ 1500 independent samples a run
    assert got == pytest.approx(_exact_power(-0.05, D), rel=0.03)


def test_the_integrator_converges_at_first_order_to_the_exact_stationary_power():
    """A strongly noisy self-oscillating section (w D / mu^2 ~ 1000): E|z|^2 from the exact density, and the
    discretisation error falls with the step at order ~1 (weak order 1 of the splitting)."""
    mu, D = 0.05, 2e-3
    c = hc.Cochlea(cf_rad_s=[W], mu=[mu])
    exact = _exact_power(mu, D)
    errs, steps = [], []
    for rtol in (1e-2, 1e-4, 1e-6):
        runs = [_power(c, D, 8.0, s, rtol) for s in range(2)]
        errs.append(abs(np.mean([r[0] for r in runs]) - exact))
        steps.append(np.mean([r[1] for r in runs]))
    order = -np.polyfit(np.log(steps), np.log(errs), 1)[0]  # err ~ h^order, h ~ 1 / steps
    assert 0.7 < order < 1.5, (errs, steps)
    assert errs[-1] < 0.05 * exact


def _exact_mean(mu: float, D: float, f) -> float:
    """E f(x), x = |z|^2, under the stationary density in x: exp((mu x - x^2 / 2) / (w D)) (see _exact_power)."""
    wd = W * D
    lo, hi = max(mu - 12 * np.sqrt(wd), 1e-9 * mu), mu + 12 * np.sqrt(wd)
    p = lambda x: np.exp((mu * x - x * x / 2 - (mu * mu / 2)) / wd)  # noqa: E731
    return quad(lambda x: f(x) * p(x), lo, hi, limit=200)[0] / quad(p, lo, hi, limit=200)[0]


def test_phase_diffusion_of_a_noisy_emission():
    """mu > 0, small D (w D / (4 mu^2) = 0.005): the emission's phase diffuses with D_phi = (w^2 D / 2) E[1/|z|^2]
    (tangential noise w D / |z|^2, independent of the amplitude), ~ w^2 D / (2 mu): the Lorentzian line's half width
    w^2 D / (4 pi mu) Hz to leading order; E|z|^2 from the exact density."""
    mu = 0.02
    D = 0.005 * 4 * mu * mu / W
    c = hc.Cochlea(cf_rad_s=[W], mu=[mu])
    stream = Stream(c, FS, noise=D, seed=3, peak_db=0.0)
    z = stream.process(np.zeros(int(FS * 60))).response.values[int(FS * 2):, 0]
    t = np.arange(z.size) / FS
    phase = np.unwrap(np.angle(z * np.exp(-1j * W * t)))
    lag = int(0.002 * FS)
    inc = phase[lag:] - phase[:-lag]
    d_phi = np.var(inc) / (2 * lag / FS)
    exact = W * W * D / 2 * _exact_mean(mu, D, lambda x: 1 / x)
    assert exact == pytest.approx(W * W * D / (2 * mu), rel=0.03)  # the leading order
    assert d_phi == pytest.approx(exact, rel=0.04)
    assert np.mean(np.abs(z) ** 2) == pytest.approx(_exact_mean(mu, D, lambda x: x), rel=0.01)


@pytest.mark.parametrize("precision", ["single", "double"])
def test_noise_in_any_chunking_and_either_kernel(precision):
    """The same seed, the same noise: in any chunking (to the lanes' round-off: a chunk boundary changes the
    analytic filter's sums in their last bits, which float32 lanes carry as ~1e-7 of the largest response), and
    through the generic kernel (double precision; its draws bit for bit, so the two differ by the lanes'
    rounding only). The sections self-oscillate (mu > 0), so such a difference stays in their phase instead of
    decaying: 2.7e-6 of the largest after 0.2 s at float32 measured, 1e-5 asserted."""
    c = hc.Cochlea.greenwood(12, 200.0, 1500.0, chains=3, mu=0.01)
    x = hc.Waveform.tone(700.0, 30.0, 0.2, FS).samples
    one = Stream(c, FS, noise=1e-8, seed=7, precision=precision)
    ref = np.concatenate([one.process(x).response.values, one.finish().response.values])
    tol = 1e-5 if precision == "single" else 1e-12
    rng = np.random.default_rng(0)
    for generic in (False, True):
        s = Stream(c, FS, noise=1e-8, seed=7, precision=precision)
        if generic:
            s._state["layers"] = 0
        parts, at = [], 0
        while at < x.size:
            k = int(rng.integers(0, 300))
            parts.append(s.process(x[at : at + k]).response.values)
            at += k
        parts.append(s.finish().response.values)
        np.testing.assert_allclose(np.concatenate(parts), ref, rtol=0, atol=tol * np.abs(ref).max())
    other = Stream(c, FS, noise=1e-8, seed=8)
    z8 = np.concatenate([other.process(x).response.values, other.finish().response.values])
    assert z8.shape == ref.shape and not np.allclose(z8, ref)  # another seed, other noise


@pytest.mark.parametrize(("kw", "says"), [({"noise": -1e-3}, "noise"), ({"noise": np.nan}, "noise"),
                                          ({"noise": [1e-3, 1e-3]}, "one per oscillator"), ({"seed": 1.5}, "seed"),
                                          ({"seed": -1}, "seed"), ({"seed": True}, "seed"),
                                          ({"noise": "loud"}, "noise")])
def test_bad_noise(kw, says):
    with pytest.raises(hc.InputError, match=says):
        Stream(hc.Cochlea.paper(), FS, **kw)


def test_the_noisy_emission_spectrum():
    """``spontaneous(..., noise=D)``: the emission's line at the source's CF, its power (the spectrum summed) the
    section's E|z|^2 from the exact density."""
    mu, D = 0.02, 1e-8
    c = hc.Cochlea(cf_rad_s=2 * np.pi * np.array([400.0, 300.0, 200.0]), mu=[-0.1, mu, -0.1])
    ds = hc.spontaneous(c, noise=[0.0, D, 0.0], duration_s=20.0, seed=1)  # (noise above would drive it too)
    p = ds.psd.isel(oscillator=1)
    assert abs(float(ds.freq_hz[int(p.argmax())]) - 300.0) <= 2 * ds.attrs["resolution_hz"]
    w = 2 * np.pi * 300.0
    p_of_x = lambda x: np.exp((mu * x - x * x / 2 - mu * mu / 2) / (w * D))  # noqa: E731
    lo, hi = mu - 12 * np.sqrt(w * D), mu + 12 * np.sqrt(w * D)
    power = quad(lambda x: x * p_of_x(x), lo, hi)[0] / quad(p_of_x, lo, hi)[0]
    assert float(p.sum()) * ds.attrs["resolution_hz"] == pytest.approx(power, rel=0.02)
    assert ds.amplitude.values[0, 1] == pytest.approx(np.sqrt(mu))  # the exact state alongside
    with pytest.raises(hc.InputError, match="duration_s"):
        hc.spontaneous(c, noise=D)


def test_the_draws_are_box_muller_of_splitmix_keys():
    """The vectorisable logarithm, cosine and sine (``solvers.noise``) against numpy's on a million points, and
    the draws against Box-Muller computed by numpy from the same SplitMix64 keys (written out here from Steele,
    Lea & Flood 2014); the draws' moments are those of independent standard normals."""
    from numba import njit

    from hopfcochlea.solvers.noise import cos_sin_turn, gaussian_pair, log_unit

    x = np.random.default_rng(0).random(1_000_000)
    u = np.concatenate([x, 2.0 ** -np.arange(1, 60.0), [1.0]])

    @njit
    def logs(v):
        return np.array([log_unit(t) for t in v])

    @njit
    def turns(v):
        out = np.empty((2, v.size))
        for i in range(v.size):
            out[0, i], out[1, i] = cos_sin_turn(v[i])
        return out

    np.testing.assert_allclose(logs(u), np.log(u), rtol=5e-16, atol=5e-16)
    c, s = turns(x)
    np.testing.assert_allclose(c, np.cos(2 * np.pi * x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(s, np.sin(2 * np.pi * x), rtol=0, atol=1e-15)

    M = (1 << 64) - 1

    def mix(v):
        v = (v + 0x9E3779B97F4A7C15) & M
        v = ((v ^ (v >> 30)) * 0xBF58476D1CE4E5B9) & M
        v = ((v ^ (v >> 27)) * 0x94D049BB133111EB) & M
        return v ^ (v >> 31)

    draws = []
    for sample in range(2000):
        for step, osc in ((0, 0), (3, 7)):
            k1 = mix(mix(mix(mix(5) ^ sample) ^ step) ^ osc)
            k2 = mix(k1)
            u1, u2 = ((k1 >> 11) + 0.5) / 2.0**53, (k2 >> 11) / 2.0**53
            r = np.sqrt(-2 * np.log(u1))
            n1, n2 = gaussian_pair(5, sample, step, osc)
            np.testing.assert_allclose([n1, n2], [r * np.cos(2 * np.pi * u2), r * np.sin(2 * np.pi * u2)], atol=1e-14)
            draws += [n1, n2]
    d = np.array(draws)
    assert abs(d.mean()) < 4 / np.sqrt(d.size) and abs(d.var() - 1) < 4 * np.sqrt(2 / d.size)
    assert abs(np.corrcoef(d[::2], d[1::2])[0, 1]) < 4 / np.sqrt(d.size / 2)


def test_strong_noise_sets_the_step_plan_whatever_the_declared_peak():
    """Silence and strong noise (w D / mu^2 = 1000): a section's |z|^2 is then a Gaussian of mean mu and standard
    deviation sqrt(w D) cut at 0 (docs/numerics.md Sec. 4.9), far above the declared peak's bound, which used to
    cap the steps at 8.0 a sample (the result 10.5 % off in E|z|^2 instead of 7.2 %, and depending on peak_db).
    The plan's cap now includes 5 sqrt(w D): the steps follow the noise-driven state, the same for any peak_db."""
    w, mu = 2 * np.pi * 1000.0, 0.05
    c = hc.Cochlea(cf_rad_s=[w] * 4, mu=mu, feeds=[-1] * 4)
    x = np.zeros(1600)
    out = {}
    for peak in (-50.0, 140.0):
        s = Stream(c, 16000.0, peak_db=peak, noise=1000 * mu**2 / w, seed=11)
        out[peak] = (np.concatenate([s.process(x).response.values, s.finish().response.values]), s.steps_per_sample)
    assert out[-50.0][1] == out[140.0][1] > 10
    assert np.array_equal(out[-50.0][0], out[140.0][0])
