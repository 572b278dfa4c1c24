"""Injury criteria against closed forms."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.signal import freqz_sos

from active_airbag.injury import cfc_filter, cfc_sos, clip_3ms, head_ais3_risk, hic, hic15, hic36

G = 9.81


def test_hic_of_constant_pulse():
    """A constant a for at least T gives HIC = a^2.5 T (the thesis's 286 m/s^2 -> 166)."""
    t = np.arange(0.0, 0.2, 1e-4)
    a = np.where((t >= 0.04) & (t <= 0.094), -286.0, 0.0)
    r = hic36(t, a)
    assert r.value == pytest.approx((286 / G) ** 2.5 * 0.036, rel=1e-9)
    assert r.value == pytest.approx(166, abs=1.0)
    assert r.t2_s - r.t1_s == pytest.approx(0.036, abs=1e-9)
    assert 0.04 - 1e-9 <= r.t1_s and r.t2_s <= 0.094 + 1e-9
    assert hic15(t, a).value == pytest.approx((286 / G) ** 2.5 * 0.015, rel=1e-9)


def _half_sine_reference(amplitude_g, duration, window):
    """Continuous HIC of a half-sine, by the analytic integral and a 1-D search."""

    def integral(t1, t2):
        w = math.pi / duration
        return amplitude_g / w * (math.cos(w * t1) - math.cos(w * t2))

    def neg_hic(width):
        t1 = 0.5 * (duration - width)  # the best window of a symmetric pulse is centred
        return -(width * (integral(t1, t1 + width) / width) ** 2.5)

    res = minimize_scalar(neg_hic, bounds=(1e-6, min(window, duration)), method="bounded", options={"xatol": 1e-12})
    return -res.fun


@pytest.mark.parametrize(("amp_g", "dur"), [(60.0, 0.02), (40.0, 0.05), (80.0, 0.010)])
def test_hic_of_half_sine(amp_g, dur):
    dt = 2e-6
    t = np.arange(0.0, dur + 0.01, dt)
    a = np.where(t <= dur, amp_g * G * np.sin(np.pi * np.clip(t / dur, 0, 1)), 0.0)
    for window in (0.036, 0.015):
        expected = _half_sine_reference(amp_g, dur, window)
        assert hic(t, a, window_s=window).value == pytest.approx(expected, rel=2e-4)


def test_hic_scaling_and_shift_invariance():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 0.12, 1e-4)
    a = -np.convolve(rng.random(t.size), np.ones(80) / 80, mode="same") * 600
    base = hic36(t, a)
    assert hic36(t, 1.7 * a).value == pytest.approx(1.7**2.5 * base.value, rel=1e-10)
    shifted = hic36(t + 0.37, a)
    assert shifted.value == pytest.approx(base.value, rel=1e-10)
    assert shifted.t1_s == pytest.approx(base.t1_s + 0.37)
    assert hic36(t, -a).value == pytest.approx(base.value, rel=1e-12)


def test_hic_rejects_bad_input():
    with pytest.raises(ValueError, match="strictly increase"):
        hic36(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        hic36(np.array([0.0, 1.0]), np.array([np.nan, 0.0]))


def test_clip_3ms():
    t = np.arange(0.0, 0.1, 1e-4)
    a = np.where((t > 0.02) & (t < 0.026), 500.0, 100.0)
    a[(t > 0.05) & (t < 0.0515)] = 900.0  # shorter than 3 ms: does not count
    assert clip_3ms(t, a) == pytest.approx(500.0)


@pytest.mark.parametrize("cfc", [60, 180, 600, 1000])
def test_cfc_coefficients_match_sae_j211(cfc):
    """SciPy's design equals the J211-1 difference equation's coefficients."""
    fs = 20000.0
    T = 1 / fs
    wd = 2 * math.pi * cfc * 2.0775
    wa = math.sin(wd * T / 2) / math.cos(wd * T / 2)
    den = 1 + math.sqrt(2) * wa + wa**2
    a0 = wa**2 / den
    b1 = -2 * (wa**2 - 1) / den
    b2 = (-1 + math.sqrt(2) * wa - wa**2) / den
    sos = cfc_sos(cfc, fs)[0]
    np.testing.assert_allclose(sos[:3] / sos[3], [a0, 2 * a0, a0], rtol=1e-10)
    np.testing.assert_allclose(sos[4:] / sos[3], [-b1, -b2], rtol=1e-10)


def test_cfc_filter_passes_dc_and_is_phaseless():
    fs = 10000.0
    t = np.arange(0, 0.2, 1 / fs)
    x = 3.0 + np.sin(2 * np.pi * 20 * t)
    y = cfc_filter(x, fs, 600)
    np.testing.assert_allclose(y[200:-200], x[200:-200], atol=1e-3)
    _w, h = freqz_sos(cfc_sos(1000, 20000.0), worN=[1650.0], fs=20000.0)
    assert 20 * np.log10(abs(h[0]) ** 2) == pytest.approx(-3.0, abs=0.6)  # two passes: -3 dB near 1.65 CFC


def test_head_risk_curve():
    assert head_ais3_risk(math.exp(7.45231)) == pytest.approx(0.5)
    assert head_ais3_risk(0.0) == 0.0
    risks = [head_ais3_risk(h) for h in (100, 300, 700, 1000)]
    assert risks == sorted(risks)
    with pytest.raises(ValueError):
        head_ais3_risk(-1.0)


def _hic_brute_force(t, a, window):
    """Every sample pair, the definition written out (trapezoidal area)."""
    g = np.abs(a) / G
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(t))))
    best = 0.0
    for i in range(t.size - 1):
        d = t[i + 1 :] - t[i]
        ok = d <= window + 1e-12 * max(1.0, window)
        if not np.any(ok):
            continue
        area = cum[i + 1 :][ok] - cum[i]
        best = max(best, float(np.max(d[ok] * (area / d[ok]) ** 2.5)))
    return best


def _random_signal(rng, kind, n):
    if kind == "noise":
        return rng.normal(0.0, 400.0, n)
    if kind == "spikes":
        return rng.exponential(300.0, n) * (rng.random(n) < 0.08)
    if kind == "smooth":
        return -600.0 * np.convolve(rng.random(n), np.ones(25) / 25)[:n]
    if kind == "flat":
        return np.full(n, -250.0)
    if kind == "tiny":  # the squared bounds' fifth powers leave the normal range: no pruning, still exact
        return 1e-58 * rng.normal(0.0, 400.0, n)
    if kind == "huge":
        return 1e45 * rng.exponential(300.0, n)
    return 800.0 * rng.random(n) ** 6  # rare large values


@pytest.mark.parametrize("kind", ["noise", "spikes", "smooth", "flat", "peaky", "tiny", "huge"])
def test_hic_equals_the_brute_force_on_random_signals(kind):
    """The branch and bound prunes only windows that cannot win: the same maximum as every pair."""
    rng = np.random.default_rng(abs(hash(kind)) % 2**32)
    for trial in range(12):
        n = int(rng.integers(2, 400))
        t = np.cumsum(rng.uniform(5e-5, 1e-3, n)) if trial % 2 else np.arange(n) * 2e-4
        a = _random_signal(rng, kind, n)
        window = float(rng.uniform(5e-4, 0.05))
        r = hic(t, a, window_s=window)
        assert r.value == pytest.approx(_hic_brute_force(t, a, window), rel=1e-12, abs=1e-300)
        if r.value > 0:  # the reported window is admissible and gives the value
            assert 0 < r.t2_s - r.t1_s <= window * (1 + 1e-9)
            sel = (t >= r.t1_s) & (t <= r.t2_s)
            area = np.trapezoid(np.abs(a[sel]) / G, t[sel])
            d = r.t2_s - r.t1_s
            assert d * (area / d) ** 2.5 == pytest.approx(r.value, rel=1e-9)


def test_hic_of_a_baseline_crash_equals_the_brute_force():
    from active_airbag.crash import CrashModel
    from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario

    run = CrashModel(get_scenario(DEFAULT_SCENARIO)).simulate()
    for window in (0.036, 0.015):
        expected = _hic_brute_force(run.time_s, run.head_accel_mps2, window)
        assert hic(run.time_s, run.head_accel_mps2, window_s=window).value == pytest.approx(expected, rel=1e-12)


def test_hic_window_shorter_than_the_sampling_gives_zero():
    t = np.array([0.0, 0.01, 0.02])
    r = hic(t, np.full(3, -500.0), window_s=0.005)
    assert r.value == 0.0


def test_clip_is_the_largest_window_minimum_on_random_signals():
    rng = np.random.default_rng(11)
    for n, dt in ((31, 1e-4), (100, 1e-4), (1501, 1e-4), (400, 5e-5), (60, 1e-3)):
        t = np.arange(n) * dt
        a = rng.normal(size=n) * 300.0
        width = round(0.003 / dt) + 1
        if width > n:
            continue
        expected = np.max(np.lib.stride_tricks.sliding_window_view(np.abs(a), width).min(axis=1))
        assert clip_3ms(t, a) == expected


def test_head_risk_is_the_lognormal_of_scipy():
    from scipy.stats import norm

    for h in (10.0, 150.0, 585.0, 1000.0, 3000.0):
        assert head_ais3_risk(h) == pytest.approx(norm.cdf((math.log(h) - 7.45231) / 0.73998), rel=1e-12)


def test_importing_the_injury_criteria_loads_neither_the_crash_model_nor_numba_nor_scipy():
    code = (
        "import sys, active_airbag.injury; "
        "print(','.join(m for m in ('numba', 'scipy', 'active_airbag.crash', 'matplotlib') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""


def test_us_ncap_risks_follow_their_curves_and_the_stars_their_bounds():
    import math

    from active_airbag.injury.ratings import fmvss208_verdict, ncap_stars, us_ncap_rating

    zero = {"hic15": 0.0, "nij": 0.0, "neck_tension_n": 0.0, "neck_compression_n": 0.0, "femur_n": 0.0}
    half_chest = (10.5456 / 1.568) ** (1 / 0.4612) * 1e-3  # where the chest curve crosses 50 %
    r = us_ncap_rating(**zero, chest_deflection_m=half_chest)
    assert r.chest == pytest.approx(0.5, abs=1e-12) and r.head == 0.0
    assert r.neck == pytest.approx(1 / (1 + math.exp(3.2269)))  # Nij's curve is not zero at Nij = 0
    assert r.femur == pytest.approx(1 / (1 + math.exp(5.7949)))
    assert r.joint == pytest.approx(1 - (1 - r.neck) * (1 - r.chest) * (1 - r.femur), rel=1e-12)
    assert r.relative_risk == pytest.approx(r.joint / 0.15) and r.stars == 1
    femur = us_ncap_rating(**{**zero, "femur_n": 5794.9 / 0.5196}, chest_deflection_m=0.0)
    assert femur.femur == pytest.approx(0.5)
    neck = us_ncap_rating(**{**zero, "nij": 3.2269 / 1.9688, "neck_tension_n": 1000.0}, chest_deflection_m=0.0)
    assert neck.neck == pytest.approx(0.5)  # the largest of the three neck curves
    for rrs, stars in ((0.0, 5), (0.669, 5), (0.67, 4), (0.999, 4), (1.0, 3), (1.33, 2), (2.669, 2), (2.67, 1)):
        assert ncap_stars(rrs) == stars
    verdict = fmvss208_verdict({"hic15": 0.5, "nij": 1.2, "femur_n": 1.0})
    assert not verdict.passes and verdict.exceeded == {"nij": 1.2}
    assert fmvss208_verdict({"hic15": 1.0}).passes  # at the limit passes
