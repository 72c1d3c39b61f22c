# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The multiple-scales results against the paper's numbers (docs/model.md section 6)."""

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


def test_hopf_envelope_grows_from_rest_as_eq47():
    """z_cr = 0, r_ic = 0: Eq. 32 from rest is Eq. 47 (not 0: the flow changes at any z)."""
    t = np.linspace(0.0, 10.0, 101)
    env = a.Envelope(0.0, 3.0, 0.03, DT, 0.0)
    assert np.allclose(env(t), a.initial_growth(t, 3.0, 0.03, DT), rtol=1e-12, atol=1e-15)
    assert [env.at(float(x)) for x in t] == pytest.approx(env(t), rel=1e-12, abs=1e-15)
    assert round(env.at(4.0) / env.r_lc, 2) == 0.90                 # Fig. 10
    assert float(a.amplitude_rate(0.0, 3.0, 0.03, DT, 0.0)) == pytest.approx(
        0.03 * 2 * math.pi * 3.0 * env.r_lc)                         # rest is no equilibrium
    assert float(a.amplitude_rate(0.0, F, ZETA, DT, ZCR)) == 0.0     # but it is for z_cr > 0


def test_rest_damping_is_eq46a_at_the_quoted_amplitude():
    """At exact rest with z_cr = 0 the damping is Eq. 46a at r = dt (r -> 0+ is singular)."""
    r_lc = 2 * F * DT / ZETA
    assert a.hopf_rest_amplitude(0.0, DT) == DT and a.hopf_rest_amplitude(None, DT) == DT
    assert a.hopf_rest_amplitude(0.3, DT) == 0.3
    zeta_e = a.effective_damping_at_rest(F, ZETA, DT, 0.0)
    assert zeta_e == pytest.approx(ZETA * (1 - r_lc / DT))           # Eq. 46a
    assert zeta_e == pytest.approx(float(a.effective_damping(DT, F, ZETA, DT, 0.0)))  # = Eq. 42
    assert a.effective_damping_at_rest(F, ZETA, DT, ZCR) == ZETA     # Eq. 44: free vibration
    at_zero = a.eigenvalues_at_rest(F, ZETA, DT, 0.0, r=0.0)
    assert at_zero == a.eigenvalues_at_rest(F, ZETA, DT, 0.0) == a.eigenvalues_at_rest(
        F, ZETA, DT, 0.0, r=DT)
    assert at_zero[0].real == pytest.approx(-zeta_e * 2 * math.pi * F) and at_zero[0].real > 0


@pytest.mark.parametrize('r_ic,z_cr,dt', [
    (3.0, 0.5, 0.001),   # z_cr > f dt / zeta = 0.2: no limit cycle (u imaginary)
    (0.8, 0.5, 0.001),
    (3.0, 2.0, 0.01),    # z_cr = f dt / zeta: the two limit cycles merge (u = 0), from above
    (1.5, 2.0, 0.01),    # ... and from below: to z_cr, then free decay
    (6.0, 0.5, 0.01), (0.51, 0.5, 0.01), (0.6, 0.5, 0.01)])
def test_envelope_closed_forms_against_an_integration_of_eq23a(r_ic, z_cr, dt):
    """
    Eq. 25 and its u = 0 and imaginary-u forms against solve_ivp on Eq. 23a itself.

    The ODE is integrated to rtol 1e-11 on r, so 1e-8 absolute is far above its error and far
    below any mistake in a closed form (a wrong sign or coefficient is percent-sized).
    """
    from scipy.integrate import solve_ivp
    t = np.linspace(0.0, 60.0, 241)
    sol = solve_ivp(lambda _, r: a.amplitude_rate(r, F, ZETA, dt, z_cr), (0.0, 60.0), [r_ic],
                    t_eval=t, rtol=1e-11, atol=1e-13, method='DOP853')
    env = a.Envelope(r_ic, F, ZETA, dt, z_cr)
    assert np.max(np.abs(env(t) - sol.y[0])) < 1e-8
    assert np.max(np.abs(np.array([env.at(float(x)) for x in t]) - env(t))) < 1e-12


def test_envelope_on_a_limit_cycle_stays_there():
    """r_ic on Eq. 30 or Eq. 31 is an equilibrium of Eq. 25: the envelope is constant."""
    t = np.linspace(0.0, 100.0, 11)
    for r in (a.limit_cycle_amplitude(F, ZETA, DT, ZCR),
              a.unstable_limit_cycle_amplitude(F, ZETA, DT, ZCR)):
        env = a.Envelope(r, F, ZETA, DT, ZCR)
        assert np.allclose(env(t), r, rtol=1e-12) and env.at(50.0) == pytest.approx(r)
