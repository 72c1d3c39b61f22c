# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The multiple-scales results against the paper's numbers (MODEL.md section 6)."""

import math

from lv_aeroelastic.core import analytic as a
import numpy as np
import pytest

F, ZETA, DT, ZCR = 2.0, 0.01, 0.01, 0.5


def test_paper_limit_cycles_frequency_and_damping():
    r_lc = a.limit_cycle_amplitude(F, ZETA, DT, ZCR)
    assert round(r_lc, 2) == 3.97                                   # Eq. 30
    assert round(a.unstable_limit_cycle_amplitude(F, ZETA, DT, ZCR), 2) == 0.50   # Eq. 31
    assert round(float(a.frequency_ratio(r_lc, ZCR)), 2) == 1.14    # Eq. 29
    assert round(float(a.effective_damping(1.0, F, ZETA, DT, ZCR)), 3) == -0.025  # Eq. 42
    assert a.critical_deflection_max(F, ZETA, DT) == pytest.approx(2.0)


def test_zero_order_frequency_is_above_first_order():
    r = np.linspace(0.6, 6, 20)
    assert np.all(a.frequency_ratio_zero_order(r, ZCR) > a.frequency_ratio(r, ZCR))
    assert np.all(a.frequency_ratio(r, ZCR) > 1.0)


def test_effective_damping_vanishes_on_both_limit_cycles():
    for r in (a.limit_cycle_amplitude(F, ZETA, DT, ZCR),
              a.unstable_limit_cycle_amplitude(F, ZETA, DT, ZCR)):
        assert float(a.effective_damping(r, F, ZETA, DT, ZCR)) == pytest.approx(0, abs=1e-12)


def test_no_limit_cycle_beyond_the_existence_bound():
    assert math.isnan(a.limit_cycle_amplitude(F, ZETA, DT, 2.01))
    assert a.limit_cycle_amplitude(F, ZETA, DT, 2.0) == pytest.approx(
        a.unstable_limit_cycle_amplitude(F, ZETA, DT, 2.0))


def test_fig10_ninety_percent_in_four_seconds():
    ratio = float(a.initial_growth(4.0, 3.0, 0.03, DT)) / a.limit_cycle_amplitude(
        3.0, 0.03, DT, 0.0)
    assert 0.89 < ratio < 0.91                                       # Fig. 10 / Eq. 47


def test_eq48_and_eq49():
    assert a.time_in_regime(0.1) == pytest.approx(3.1, abs=0.05)    # about 3 s at 1 g
    assert a.growth_rate_bound(2.0, 0.010) * 2.0 > 1.0               # 10 ms lag needed...
    assert a.growth_rate_bound(2.0, 0.009) * 2.0 < 1.0               # ...9 ms is not enough


def test_eq25_tends_to_eq32_as_z_cr_vanishes():
    t = np.linspace(0, 120, 601)
    hopf = a.envelope_hopf(t, 1.0, F, ZETA, DT)
    near = a.Envelope(1.0, F, ZETA, DT, 1e-6)(t)
    assert np.max(np.abs(near - hopf)) < 1e-5
    exact = a.Envelope(1.0, F, ZETA, DT, 0.0)(t)
    assert np.max(np.abs(exact - hopf)) < 1e-9


@pytest.mark.parametrize('r_ic,z_cr,dt', [(1.0, 0.5, 0.01), (6.0, 0.5, 0.01), (0.52, 0.5, 0.01),
                                          (0.503, 0.5, 0.01), (3.0, 0.5, 0.001),
                                          (1.0, 0.0, 0.01)])
def test_envelope_satisfies_the_amplitude_equation(r_ic, z_cr, dt):
    """Eq. 25 (or its quadrature) inverted for r obeys Eq. 23a to the table's accuracy."""
    env = a.Envelope(r_ic, F, ZETA, dt, z_cr)
    t = np.linspace(0.0, 40.0, 40001)
    r = env(t)
    assert r[0] == pytest.approx(r_ic, rel=1e-9)
    rate = np.gradient(r, t)
    expected = a.amplitude_rate(r, F, ZETA, dt, z_cr)
    smooth = np.abs(r - z_cr) > 1e-3  # the kink where r reaches z_cr and decays freely
    scale = np.max(np.abs(expected)) + 1e-12
    assert np.max(np.abs(rate - expected)[smooth][1:-1]) < 2e-3 * scale


def test_envelope_limits():
    r_lc = a.limit_cycle_amplitude(F, ZETA, DT, ZCR)
    assert float(a.Envelope(1.0, F, ZETA, DT, ZCR)(500.0)) == pytest.approx(r_lc, rel=1e-6)
    assert float(a.Envelope(6.0, F, ZETA, DT, ZCR)(500.0)) == pytest.approx(r_lc, rel=1e-6)
    assert float(a.Envelope(0.45, F, ZETA, DT, ZCR)(60.0)) < 1e-3   # below z_cr: free decay
    assert float(a.Envelope(0.503, F, ZETA, DT, ZCR)(60.0)) < 1e-3  # below r_u: to rest
    assert float(a.Envelope(3.0, F, ZETA, 0.001, ZCR)(60.0)) < 1e-2  # no limit cycle


def test_eq43_matches_eq42_along_eq32():
    t = np.linspace(0.1, 30, 50)
    r = a.envelope_hopf(t, 1.0, F, ZETA, DT)
    assert np.allclose(a.effective_damping_hopf(t, 1.0, F, ZETA, DT),
                       a.effective_damping(r, F, ZETA, DT, 0.0), rtol=1e-9)


def test_eigenvalues_at_rest():
    w = 2 * math.pi * F
    lam = a.eigenvalues_at_rest(F, ZETA, DT, ZCR)                    # Eq. 44: stable
    assert lam[0].real == pytest.approx(-ZETA * w)
    assert lam[0].imag == pytest.approx(w * math.sqrt(1 - ZETA ** 2))
    hopf = a.eigenvalues_at_rest(F, ZETA, DT, 0.0, r=1.0)            # Eqs. 45-46
    assert hopf[0].real > 0.0                                        # unstable rest state


@pytest.mark.parametrize('r_ic,z_cr,dt', [(1.0, 0.5, 0.01), (6.0, 0.5, 0.01), (0.503, 0.5, 0.01),
                                          (3.0, 0.5, 0.001), (1.0, 0.0, 0.01), (0.3, 0.5, 0.01)])
def test_scalar_envelope_equals_the_vector_one(r_ic, z_cr, dt):
    env = a.Envelope(r_ic, F, ZETA, dt, z_cr)
    t = np.concatenate((np.linspace(0, 5, 301), np.linspace(5, 400, 100)))
    assert np.allclose([env.at(float(x)) for x in t], env(t), rtol=1e-10, atol=1e-12)
