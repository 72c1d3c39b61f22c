# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The buffet force generator (docs/model.md section 8): block invariance, statistics, oscillator RMS.

Statistical tolerances are derived from the estimators' own variance and stated as bounds that
a correct generator violates for fewer than about 1 seed in 1000 (seeds are fixed, so the tests
are deterministic; the bounds say how much they may be loosened or tightened honestly).
"""

import math

from lv_aeroelastic.core.buffet import (BuffetGenerator, BuffetSpec, filter_length,
                                        oscillator_rms)
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_params_file
import numpy as np
import pytest

RATE = 200.0
# realistic: flat 1-10 Hz, then falling like f^-2 to 100 Hz (the Nyquist frequency at 200 Hz)
REALISTIC = BuffetSpec(seed=11, rate_hz=RATE, psd_frequency_hz=(1.0, 10.0, 100.0),
                       psd=(1e-3, 1e-3, 1e-5))
# flat 5-50 Hz: steps to zero at both ends, well inside (0, Nyquist)
FLAT = BuffetSpec(seed=12, rate_hz=RATE, psd_frequency_hz=(5.0, 50.0), psd=(2e-4, 2e-4))
N_LONG = 2 ** 22       # 5.8 h at 200 Hz: ~0.3 s to generate
ALPHA = 1e-3           # family-wise false-failure probability of each statistical bound


@pytest.fixture(scope='module')
def long_runs():
    """Return one long run of each spec (generated once: the tests read the same samples)."""
    return {name: BuffetGenerator(spec).unit_samples(0, N_LONG)
            for name, spec in (('realistic', REALISTIC), ('flat', FLAT))}


# -- the table -----------------------------------------------------------------------------

def test_psd_is_log_log_linear_and_zero_outside():
    s = BuffetSpec(seed=0, rate_hz=RATE, psd_frequency_hz=(1.0, 4.0, 16.0, 20.0, 30.0),
                   psd=(1.0, 0.25, 1.0, 0.0, 2.0))
    f = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 18.0, 25.0, 30.0, 31.0])
    # geometric midpoints get geometric means (log-log straight lines); next to a 0: zero
    expected = [0.0, 1.0, 0.5, 0.25, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(s.psd_at(f), expected, rtol=1e-14, atol=0)
    assert s.band == (1.0, 16.0)


def test_rms_closed_form_against_quadrature():
    """Closed-form log-log integrals (including S ~ 1/f, k = -1) against adaptive quadrature."""
    from scipy.integrate import quad
    s = BuffetSpec(seed=0, rate_hz=RATE, psd_frequency_hz=(0.5, 1.0, 10.0, 20.0, 80.0),
                   psd=(1e-4, 3e-3, 3e-4, 1.5e-4, 1e-7))        # 10-20 Hz: exactly 1/f
    numeric = sum(quad(lambda f: float(s.psd_at(f)), a, b, epsrel=1e-12, limit=200)[0]
                  for a, b in zip(s.psd_frequency_hz, s.psd_frequency_hz[1:]))
    assert s.rms ** 2 == pytest.approx(numeric, rel=1e-10)
    assert s.power_between(10.0, 20.0) == pytest.approx(3e-4 * 10.0 * math.log(2.0), rel=1e-14)
    assert s.power_between(0.0, 1e9) == pytest.approx(s.rms ** 2, rel=1e-14)
    assert REALISTIC.rms == pytest.approx(math.sqrt(9e-3 + 9e-3), rel=1e-14)
    assert REALISTIC.with_gain(3.0).rms == pytest.approx(3.0 * REALISTIC.rms, rel=1e-14)


def test_scale_interpolates_holds_and_defaults_to_one():
    s = dataclass_with(REALISTIC, mach=(0.7, 0.9, 1.1), rms_scale=(0.2, 1.0, 0.4))
    assert s.scale(0.8) == pytest.approx(0.6)
    assert s.scale(1.0) == pytest.approx(0.7)
    assert s.scale(0.3) == 0.2 and s.scale(2.5) == 0.4           # held at the ends
    assert s.scale(math.nan) == 1.0                               # no Mach input
    np.testing.assert_allclose(s.scale(np.array([0.7, math.nan, 1.1])), [0.2, 1.0, 0.4])
    assert REALISTIC.scale(0.9) == 1.0 and REALISTIC.scale(math.nan) == 1.0   # no table


def dataclass_with(spec, **changes):
    """Return ``spec`` with fields replaced (validated again)."""
    import dataclasses
    return dataclasses.replace(spec, **changes)


# -- configuration -------------------------------------------------------------------------

def test_from_parameters_and_from_mapping_agree():
    assert BuffetSpec.from_parameters(make_parameters()) is None          # off by default
    table = {'seed': 5, 'rate_hz': 250.0, 'psd_frequency_hz': [1.0, 50.0],
             'psd': [1e-3, 1e-4], 'mach': [0.8, 1.0], 'rms_scale': [0.5, 1.0]}
    from_params = BuffetSpec.from_parameters(
        make_parameters({'buffet_' + k: v for k, v in table.items()}))
    assert from_params == BuffetSpec.from_mapping(table, 'vehicle.yaml')
    assert from_params.psd == (1e-3, 1e-4) and from_params.seed == 5
    assert not BuffetSpec.from_mapping({}).enabled
    assert not BuffetSpec.from_mapping(None).enabled


@pytest.mark.parametrize('changes,words', [
    ({'colour': 1}, ["'colour'", 'unknown', 'psd_frequency_hz']),
    ({'psd': [1e-3, -1e-3]}, ['v.yaml: buffet.psd[1]', '-0.001', '[0, 1e+12]']),
    ({'psd': [1e-3, math.nan]}, ['buffet.psd[1]', 'finite']),
    ({'psd_frequency_hz': [1.0, math.inf]}, ['buffet.psd_frequency_hz[1]', 'finite']),
    ({'psd_frequency_hz': [10.0, 5.0]}, ['buffet.psd_frequency_hz', 'increase', '[10.0, 5.0]']),
    ({'psd': [1e-3]}, ['buffet.psd_frequency_hz', '2 values', 'buffet.psd', '1']),
    ({'rate_hz': 0.0}, ['buffet.rate_hz', '0.0', '[1, 10000] Hz']),
    ({'rate_hz': 50.0}, ['buffet.psd_frequency_hz', '80 Hz', 'Nyquist', 'buffet.rate_hz >= 160']),
    ({'seed': 1.5}, ['buffet.seed', 'integer', '1.5']),
    ({'seed': -1}, ['buffet.seed', '-1', '[0, 9.22337e+18]']),
    ({'mach': [0.8, 0.9], 'rms_scale': [1.0]}, ['buffet.mach', 'buffet.rms_scale', '1']),
    ({'mach': [0.9, 0.8], 'rms_scale': [1.0, 1.0]}, ['buffet.mach', 'increase']),
    ({'rms_scale': [-1.0]}, ['buffet.rms_scale[0]', '-1.0', '[0, 1e+06]']),
    ({'psd': [0.0, 1e-3]}, ['buffet.psd', 'no two adjacent positive']),
    ({'psd_frequency_hz': [1e-4, 80.0]}, ['buffet.psd_frequency_hz', '0.0001 Hz', 'too low',
                                          'allowed >= 0.00305']),
])
def test_invalid_buffet_sections_name_the_key(changes, words):
    data = {'seed': 1, 'rate_hz': 200.0, 'psd_frequency_hz': [1.0, 80.0], 'psd': [1e-3, 1e-4]}
    data.update(changes)
    with pytest.raises(ParameterError) as err:
        BuffetSpec.from_mapping(data, 'v.yaml')
    for word in words:
        assert word in str(err.value), str(err.value)


def test_parameter_errors_use_the_parameter_names():
    p = make_parameters({'buffet_psd_frequency_hz': [1.0, 150.0], 'buffet_psd': [1.0, 1.0]})
    with pytest.raises(ParameterError, match=r'buffet_psd_frequency_hz .*buffet_rate_hz >= 300'):
        BuffetSpec.from_parameters(p)
    with pytest.raises(ParameterError, match='gain'):
        REALISTIC.with_gain(-1.0)


def test_shipped_example_is_a_plausible_transonic_buffet():
    p = make_parameters(load_params_file(config_dir() / 'buffet_example.yaml'))
    spec = BuffetSpec.from_parameters(p)
    assert spec is not None and 0.05 <= spec.rms <= 0.15          # force in units of F0
    assert spec.band[0] >= 0.5 and spec.band[1] <= 60.0
    mach = np.linspace(0.5, 1.3, 161)
    assert mach[np.argmax(spec.scale(mach))] == pytest.approx(0.9)
    assert max(spec.scale(mach)) == 1.0


# -- the generator -------------------------------------------------------------------------

def test_block_invariance_is_bitwise():
    """One call, random blocks of 1..5000, and out-of-order overlapping requests: same bytes."""
    n = 100_000
    reference = BuffetGenerator(REALISTIC).unit_samples(0, n)
    rng = np.random.default_rng(1)
    gen = BuffetGenerator(REALISTIC)
    edges = np.concatenate(([0], np.cumsum(rng.integers(1, 5001, size=n // 1000))))
    edges = edges[edges < n].tolist() + [n]
    blocks = [gen.unit_samples(a, b) for a, b in zip(edges, edges[1:])]
    assert np.concatenate(blocks).tobytes() == reference.tobytes()
    # a fresh generator: blocks in random order, then random overlapping windows
    gen = BuffetGenerator(REALISTIC)
    pieces = {}
    for i in rng.permutation(len(edges) - 1):
        pieces[i] = gen.unit_samples(edges[i], edges[i + 1])
    assert np.concatenate([pieces[i] for i in sorted(pieces)]).tobytes() == reference.tobytes()
    for _ in range(200):
        a = int(rng.integers(0, n - 1))
        b = min(n, a + int(rng.integers(1, 5001)))
        assert gen.unit_samples(a, b).tobytes() == reference[a:b].tobytes()
    # a far page first, then sample by sample near the start (the live node's pattern)
    gen = BuffetGenerator(REALISTIC)
    assert gen.unit_samples(n - 3, n).tobytes() == reference[-3:].tobytes()
    live = np.concatenate([gen.unit_samples(k, k + 1) for k in range(9000)])
    assert live.tobytes() == reference[:9000].tobytes()
    assert gen.unit_samples(5, 5).size == 0
    with pytest.raises(ValueError, match='k1'):
        gen.unit_samples(5, 4)


def test_seeds():
    """Same seed: same samples; other seed: uncorrelated (|r| < 5 / sqrt(effective samples))."""
    a = BuffetGenerator(REALISTIC).unit_samples(0, 200_000)
    assert BuffetGenerator(REALISTIC).unit_samples(0, 200_000).tobytes() == a.tobytes()
    b = BuffetGenerator(dataclass_with(REALISTIC, seed=12)).unit_samples(0, 200_000)
    assert not np.array_equal(a, b)
    # the sample correlation of two independent series has variance sum_n rho_n^2 / N
    taps = BuffetGenerator(REALISTIC).taps
    rho = np.correlate(taps, taps, 'full') / np.dot(taps, taps)
    bound = 5.0 * math.sqrt(np.sum(rho ** 2) / a.size)
    assert abs(np.corrcoef(a, b)[0, 1]) < bound
    # the gain only scales: same white noise
    c = BuffetGenerator(REALISTIC.with_gain(4.0)).unit_samples(0, 1000)
    np.testing.assert_allclose(c, 4.0 * a[:1000], rtol=1e-12, atol=1e-15)


def design_error(spec):
    """Return the largest relative error of the FIR's exact PSD vs the table, away from steps."""
    gen = BuffetGenerator(spec)
    f, realized = gen.realized_psd()
    low, high = band_under_test(spec)
    band = (f >= low) & (f <= high)
    return float(np.max(np.abs(realized[band] / spec.psd_at(f[band]) - 1.0)))


def band_under_test(spec):
    """
    Return the band where the PSD must match: the table, minus twice the FIR smoothing width.

    The Hann-windowed FIR blurs a step to zero over +-2 rate / taps (main lobe); a step to zero
    cannot be matched there by any finite filter. The top of a table at Nyquist is no step (the
    sampled PSD is symmetric about it) but the Welch Nyquist bin is one-sided: stop 1 % below.
    """
    low, high = spec.band
    margin = 4.0 * spec.rate_hz / filter_length(spec.rate_hz, low)
    nyquist = 0.5 * spec.rate_hz
    return low + margin, (0.99 * nyquist if high >= nyquist else high - margin)


@pytest.mark.parametrize('spec', [REALISTIC, FLAT], ids=['realistic', 'flat'])
def test_filter_design_matches_the_table(spec):
    """The exact PSD of the shaping filter, no randomness: within 0.5 % across the band."""
    assert design_error(spec) < 5e-3
    assert np.sum(BuffetGenerator(spec).taps ** 2) == pytest.approx(spec.rms ** 2, rel=1e-12)


@pytest.mark.parametrize('name,spec', [('realistic', REALISTIC), ('flat', FLAT)])
def test_welch_psd_matches_the_table(long_runs, name, spec):
    """
    Welch PSD of 2^22 samples against the table, per bin and in bands.

    Welch with a Hann window, nperseg 4096, 50 % overlap averages K = 2047 segments; its
    estimate is about S chi^2_nu / nu with nu = 2K / (1 + 2 c^2), c the overlap correlation of
    the window (Percival & Walden 1993, Eq. 292b; nu ~ 3880). Per bin, the chi-square
    quantiles at ALPHA / (2 M) (Bonferroni over the M bins tested) bound the ratio. Averaging n
    adjacent bins divides the variance by n / g, g = N sum w^4 / (sum w^2)^2 = 35/18 for Hann
    (the correlation of neighbouring bins): bands of 64 bins are held to about +-2 %. Both
    bounds are widened by the filter's deterministic design error (< 0.5 %, tested above).
    """
    from scipy.signal import welch
    from scipy.stats import chi2, norm
    nperseg = 4096
    f, p = welch(long_runs[name], fs=RATE, window='hann', nperseg=nperseg, detrend=False)
    low, high = band_under_test(spec)
    band = (f >= low) & (f <= high)
    ratio = p[band] / spec.psd_at(f[band])
    window = np.hanning(nperseg + 1)[:-1]            # scipy's periodic Hann
    segments = (N_LONG - nperseg) // (nperseg // 2) + 1
    c = np.dot(window[:nperseg // 2], window[nperseg // 2:]) / np.dot(window, window)
    nu = 2.0 * segments / (1.0 + 2.0 * c * c)
    bias = design_error(spec)
    m = ratio.size
    lo = chi2.ppf(ALPHA / (2 * m), nu) / nu * (1.0 - bias)
    hi = chi2.ppf(1.0 - ALPHA / (2 * m), nu) / nu * (1.0 + bias)
    assert lo < ratio.min() and ratio.max() < hi, (ratio.min(), ratio.max(), lo, hi)
    n_bins = 64
    g = nperseg * np.sum(window ** 4) / np.sum(window ** 2) ** 2
    bands = ratio[:ratio.size // n_bins * n_bins].reshape(-1, n_bins).mean(axis=1)
    sigma = math.sqrt(2.0 / nu * g / n_bins)
    z = norm.isf(ALPHA / (2 * bands.size))
    assert np.all(np.abs(bands - 1.0) < z * sigma + bias), (np.abs(bands - 1).max(), z * sigma)


@pytest.mark.parametrize('name,spec', [('realistic', REALISTIC), ('flat', FLAT)])
def test_rms_and_mean(long_runs, name, spec):
    """
    Sample variance within 5 standard deviations of spec.rms^2, sample mean within 5 of 0.

    For a zero-mean Gaussian process with autocovariance R_n (exact from the taps: the
    autocorrelation of h) the sample mean of N values has variance sum_n (N - |n|) R_n / N^2 and
    the sample mean square about (2 / N) sum_n R_n^2; 5 sigma is a false-failure rate of 6e-7.
    The mean square resolves the RMS to 0.35 % (5 sigma; 0.07 % standard deviation).
    """
    u = long_runs[name]
    taps = BuffetGenerator(spec).taps
    r = np.correlate(taps, taps, 'full')
    lags = np.abs(np.arange(r.size) - (taps.size - 1))
    sd_square = math.sqrt(2.0 * np.sum(r ** 2) / u.size)
    sd_mean = math.sqrt(np.sum((u.size - lags) * r)) / u.size
    assert abs(np.mean(u * u) - spec.rms ** 2) < 5.0 * sd_square
    assert abs(np.mean(u)) < 5.0 * sd_mean
    assert 5.0 * sd_square / spec.rms ** 2 < 0.01


def test_live_requests_reuse_the_cached_pages(monkeypatch):
    """
    A live 1-2 sample request is a slice of a cached page: no FFT per tick, one per page.

    Counted, not timed (the speed of an hour at 200 Hz and of a live request is
    ``tools/bench.py --sections buffet``): an hour of samples computes exactly the pages it
    spans, each once, and 20000 live requests within a cached page compute none.
    """
    gen = BuffetGenerator(REALISTIC)
    ffts = []
    real_rfft = np.fft.rfft

    def counted(*args, **kwargs):
        ffts.append(1)
        return real_rfft(*args, **kwargs)
    monkeypatch.setattr(np.fft, 'rfft', counted)
    hour = gen.unit_samples(0, 720_000)
    pages = -(-720_000 // gen.page_size)
    assert len(ffts) == pages and hour.size == 720_000
    gen.unit_samples(0, 4096)         # the live node's page, evicted by the hour's later ones
    del ffts[:]
    live = [gen.unit_samples(k % 4000, k % 4000 + 2) for k in range(20_000)]
    assert ffts == []
    assert all(np.array_equal(chunk, hour[k % 4000:k % 4000 + 2]) for k, chunk in
               zip(range(0, 20_000, 997), live[::997]))


# -- the linear interpolation and the oscillator --------------------------------------------

def test_interpolated_psd_integral_is_the_variance_of_the_linear_force():
    """
    The integral of interpolated_psd_at is the variance of the force held linear.

    That time-averaged variance is exactly (2 R_0 + R_1) / 3 (the mean of
    ((1-a) u_k + a u_{k+1})^2 over a in [0, 1]), R_n the autocovariance of the samples.
    The filter's design error (< 0.5 % of the PSD) cannot enter R_0 (normalized exactly) and
    enters R_1 only through its cosine-weighted integral: measured 2e-4, held to 1e-3, while a
    sinc^2 (amplitude instead of power) transfer would be 7 % and 15 % off for these tables.
    """
    for spec in (REALISTIC, FLAT):
        taps = BuffetGenerator(spec).taps
        r0, r1 = np.dot(taps, taps), np.dot(taps[:-1], taps[1:])
        f = np.linspace(0.0, 20.0 * RATE, 1_000_001)     # sinc^4 tail beyond: 1e-6
        s = spec.interpolated_psd_at(f)
        integral = np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(f))
        assert integral == pytest.approx((2.0 * r0 + r1) / 3.0, rel=1e-3)
    np.testing.assert_allclose(REALISTIC.interpolated_psd_at([2.0, 50.0, 150.0]),
                               [np.sinc(0.01) ** 4 * 1e-3, np.sinc(0.25) ** 4 * 4e-5,
                                np.sinc(0.75) ** 4 * 4e-5], rtol=1e-12)   # 150 Hz folds to 50


def test_oscillator_rms_against_the_white_noise_closed_form():
    """
    A flat PSD S from 0.01 to 100 Hz against the white-noise closed form, minus its tails.

    White noise gives var = S g^2 / (8 zeta w^3) exactly (any zeta); the table lacks the band
    below 0.01 Hz, S g^2 0.01 / w^4 to leading order (relative 0.08 zeta / w), and above 100 Hz,
    S g^2 / (3 (2 pi)^4 100^3). What remains is second order in those (< 1e-8 relative):
    the quadrature is held to 1e-7. zeta = 0.1 % checks the refinement around the narrow peak.
    """
    spec = BuffetSpec(seed=0, rate_hz=RATE, psd_frequency_hz=(0.01, 100.0), psd=(1e-3, 1e-3))
    w = 2.0 * math.pi * 2.0
    for zeta in (0.2, 0.01, 0.001):
        white = 1e-3 * w ** 4 / (8.0 * zeta * w ** 3)
        tails = 1e-3 * 0.01 + 1e-3 * w ** 4 / (3.0 * (2.0 * math.pi) ** 4 * 100.0 ** 3)
        rms = oscillator_rms(spec, 2.0, zeta, gain=w * w)
        assert rms == pytest.approx(math.sqrt(white - tails), rel=1e-7)


def exact_step(f_hz, zeta, gain, tau):
    """
    Return (Phi, G_u, G_d): x(t + tau) = Phi x + G_u u + G_d (u_next - u) for the state [q, q'].

    Exact for a force linear over the step (first-order hold): the matrix exponential of the
    oscillator augmented with the force and its slope (u' = (u_next - u) / step, 1/RATE).
    """
    from scipy.linalg import expm
    w = 2.0 * math.pi * f_hz
    a = np.zeros((4, 4))
    a[0, 1], a[1, 0], a[1, 1], a[1, 2], a[2, 3] = 1.0, -w * w, -2 * zeta * w, gain, RATE
    e = expm(a * tau)
    return e[:2, :2], e[:2, 2], e[:2, 3]


def exact_states(u, f_hz, zeta, gain):
    """
    Return q_k, q'_k at the sample times, from rest, driven by u held linear between samples.

    x_{k+1} = Phi x_k + v_k with v_k = (G_u - G_d) u_k + G_d u_{k+1}: two second-order
    recursions (the adjugate of zI - Phi over its determinant) run by scipy.signal.lfilter.
    """
    from scipy.signal import lfilter
    phi, g_u, g_d = exact_step(f_hz, zeta, gain, 1.0 / RATE)
    v = np.outer(u[:-1], g_u - g_d) + np.outer(u[1:], g_d)
    v = np.vstack((v, np.zeros(2)))               # lfilter's y_n is x_n: x_0 = 0 ... x_{N-1}
    den = [1.0, -np.trace(phi), np.linalg.det(phi)]
    q = lfilter([0, 1, -phi[1, 1]], den, v[:, 0]) + lfilter([0, 0, phi[0, 1]], den, v[:, 1])
    dq = lfilter([0, 0, phi[1, 0]], den, v[:, 0]) + lfilter([0, 1, -phi[0, 0]], den, v[:, 1])
    return q, dq


def simulated_rms(u, f_hz, zeta, gain, phases=8):
    """
    Return the time-averaged RMS of q in the exact response to u held linear between samples.

    q is sampled at phases j/8 of every step, not only at the samples: the response to a
    linearly interpolated force is cyclostationary (its variance varies within a step), and
    the RMS that oscillator_rms predicts is the time average. The first 50 decay times
    (1 / (zeta w) each) are dropped so that the start from rest is forgotten (e^-50).
    """
    q, dq = exact_states(u, f_hz, zeta, gain)
    skip = int(50.0 / (zeta * 2.0 * math.pi * f_hz) * RATE)
    q, dq, u0, u1 = q[skip:-1], dq[skip:-1], u[skip:-1], u[skip + 1:]
    total = 0.0
    for j in range(phases):
        p, g_u, g_d = exact_step(f_hz, zeta, gain, j / phases / RATE)
        at = p[0, 0] * q + p[0, 1] * dq + g_u[0] * u0 + g_d[0] * (u1 - u0)
        total += np.mean(at * at)
    return math.sqrt(total / phases)


def test_exact_states_agree_with_lsim():
    """The recursion of the simulation against scipy.signal.lsim (linear interpolation)."""
    from scipy.signal import lsim
    u = BuffetGenerator(REALISTIC).unit_samples(0, 4001)
    w = 2.0 * math.pi * 7.0
    a, b = np.array([[0, 1], [-w * w, -2 * 0.03 * w]]), np.array([[0], [w * w]])
    _, _, x = lsim((a, b, np.eye(2), np.zeros((2, 1))), u, np.arange(u.size) / RATE,
                   interp=True)
    q, dq = exact_states(u, 7.0, 0.03, w * w)
    scale = np.abs(x).max(axis=0)
    np.testing.assert_allclose(q, x[:, 0], rtol=0, atol=1e-9 * scale[0])
    np.testing.assert_allclose(dq, x[:, 1], rtol=0, atol=1e-9 * scale[1])


@pytest.mark.parametrize('f_hz,zeta', [(2.0, 0.05), (40.0, 0.02)])
def test_oscillator_rms_against_simulation(long_runs, f_hz, zeta):
    """
    oscillator_rms(interpolated=True) against the exact response to the generated force.

    Over a duration T the sample variance of a lightly damped mode has a relative standard
    deviation of about 1 / sqrt(zeta w T) (its correlation time is 1 / (zeta w)): 0.87 % of the
    variance (0.44 % of the RMS) at 2 Hz, 0.15 % of the RMS at 40 Hz. The tolerance is 5 of
    those plus the filter's design error (0.5 % of the PSD, 0.25 % of the RMS). At 40 Hz (rate/5)
    the linear interpolation removes 12 % of the RMS: the table RMS must then be refused.
    """
    gain = (2.0 * math.pi * f_hz) ** 2                   # Eq. (1) form: w^2 xi
    simulated = simulated_rms(long_runs['realistic'], f_hz, zeta, gain)
    duration = N_LONG / RATE
    sd = 0.5 / math.sqrt(zeta * 2.0 * math.pi * f_hz * duration)
    tolerance = 5.0 * sd + 0.5 * design_error(REALISTIC)
    predicted = oscillator_rms(REALISTIC, f_hz, zeta, gain, interpolated=True)
    assert simulated == pytest.approx(predicted, rel=tolerance)
    table = oscillator_rms(REALISTIC, f_hz, zeta, gain)
    if f_hz > 20.0:
        assert abs(simulated / table - 1.0) > 3.0 * tolerance
        assert predicted / table < 0.92
    else:
        assert predicted == pytest.approx(table, rel=1e-3)


@pytest.mark.parametrize('tiny', [5e-324, 1e-308, 1e-300])
@pytest.mark.parametrize('where', [0, 1, 2])
def test_a_table_value_next_to_the_doubles_limit_stays_finite(tiny, where):
    """A positive PSD value whose ratio to its neighbour leaves the doubles: the same line."""
    freq, psd = (1.0, 10.0, 50.0), [3000.0, 3000.0, 120.0]
    psd[where] = tiny
    spec = BuffetSpec(seed=3, rate_hz=200.0, psd_frequency_hz=freq, psd=tuple(psd))
    s = spec.psd_at(np.linspace(1.0, 50.0, 2001))
    assert np.isfinite(s).all() and (s >= 0.0).all() and s.max() <= 3000.0 * (1 + 1e-12)
    # log-log: halfway (in log f) between two table points, the geometric mean of their values
    for a in (0, 1):
        mid = spec.psd_at(np.array([math.sqrt(freq[a] * freq[a + 1])]))[0]
        expected = math.exp(0.5 * (math.log(psd[a]) + math.log(psd[a + 1])))
        assert mid == pytest.approx(expected, rel=1e-9)
    assert math.isfinite(spec.rms) and spec.rms > 0.0   # was: math domain error at 5e-324
    samples = BuffetGenerator(spec).unit_samples(0, 4096)
    assert np.isfinite(samples).all() and samples.std() > 0.1   # was: NaN at 1e-308
