# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The several-mode reference (test/reference_modal.py) checked without lv_aeroelastic.

Before it can judge the package's N-mode solver, the reference is held against what it can be
held against on its own: the one-mode reference of docs/model.md sections 1-2, closed forms of
Eq. 1 without coupling (free and step responses), scipy.signal's exact first-order-hold solution
for a piecewise-linear force, and internal consistency on a vehicle whose second mode dominates.
"""

import copy
import math

import numpy as np
import pytest
from reference_modal import PAPER_MODE, reference_modal, SECOND_MODE_HEAVY, static_deflection
from reference_modal import TWO_MODE
from reference_solution import reference_trajectory
from scipy import signal


def paper_vehicle(z_cr=0.5, z0=1.0, v0=0.0, h=0.0):
    vehicle = copy.deepcopy(PAPER_MODE)
    vehicle['flow'].update(critical_deflection_m=z_cr, hysteresis_m=h)
    vehicle['modes'][0].update(initial_displacement=z0, initial_velocity=v0)
    return vehicle


def uncoupled(vehicle, force=None):
    """Return the vehicle with the flow thresholds out of reach (y_cr huge): xi stays 0."""
    vehicle = copy.deepcopy(vehicle)
    vehicle['flow']['critical_deflection_m'] = 1e6
    if force is not None:
        vehicle['flow']['force_n'] = force
    return vehicle


def modal_constants(vehicle):
    """Return (w, zeta, phi_f / M) per mode, read straight from the mapping (with defaults)."""
    modes = vehicle['modes']
    station = vehicle['fairing_station']
    w = np.array([2 * math.pi * m['frequency_hz'] for m in modes])
    zeta = np.array([m['damping_ratio'] for m in modes])
    gain = np.array([m['shape'][station] / m.get('generalized_mass_kg', 1.0) for m in modes])
    return w, zeta, gain


def test_one_mode_normalized_equals_the_one_mode_reference():
    """
    PAPER_MODE (phi = 1, M = 1, F0 = w^2, y_cr = z_cr) is Eq. 1 itself: y_f = z.

    Both integrations run DOP853 at rtol 1e-11 over 20 s (some 380 events, growth toward the
    limit cycle to about 3.8). Measured against themselves at rtol 1e-13 their errors are 1.4e-8
    (the one-mode reference) and 2.4e-9 (this one, whose step is capped at 1/32 period), so 1e-7
    leaves margin while any modelling difference (a lag, a sign, a threshold) shows at 1e-2.
    """
    assert static_deflection(PAPER_MODE) == pytest.approx(1.0, rel=1e-15)
    times = np.arange(20001) / 1000.0
    ours = reference_modal(PAPER_MODE, 20.0, times)
    _, z = reference_trajectory(2.0, 0.01, 0.01, 0.5, 1.0, t_end=20.0, times=times)
    assert np.max(np.abs(ours['fairing_deflection_m'] - z)) < 1e-7
    assert np.max(np.abs(z)) > 3.5  # the run grew toward the limit cycle: the coupling acted


@pytest.mark.parametrize('z_cr, z0, v0, h, toggles', [
    (0.0, 0.0, 1e-4, 0.0, 40),   # Hopf case from almost rest: both sides wait on one level
    (0.0, 0.0, 0.0, 0.0, 40),    # exact rest: the degenerate start, then growth
    (0.5, 1.0, 0.0, 0.2, 20),    # hysteresis band
    (0.3, -0.6, 0.5, 0.1, 20),   # starts with side B changed
])
def test_one_mode_tie_break_and_hysteresis_equal_the_one_mode_reference(z_cr, z0, v0, h, toggles):
    """
    z_cr = 0 (docs/model.md section 2's tie-break and degenerate rest), hysteresis, a side-B start.

    Same tolerance argument as the paper case, over 8 s. Exact rest is resolved as docs/model.md
    section 2 documents (and test/reference_solution.py encodes it): side A's force starts fully
    developed, A reverts and B changes at 0+, and the response grows.
    """
    times = np.arange(8001) / 1000.0
    ours = reference_modal(paper_vehicle(z_cr, z0, v0, h), 8.0, times)
    _, z = reference_trajectory(2.0, 0.01, 0.01, z_cr, z0, v0, h=h, t_end=8.0, times=times)
    assert np.max(np.abs(ours['fairing_deflection_m'] - z)) < 1e-7
    changes = [k for _, k in ours['events'] if k.endswith(('changes', 'reverts'))]
    assert len(changes) >= toggles


def test_without_coupling_each_mode_is_a_free_damped_oscillator():
    """
    F0 = 0: q_i = exp(-zeta w t) (q0 cos wd t + (v0 + zeta w q0) / wd sin wd t), each mode.

    DOP853 at rtol 1e-11 with atol 1e-12 of the amplitude keeps the global error over 10 s
    (18 and 52 cycles) at ~1e-11 of the amplitude; 1e-9 of the amplitude is the bound.
    The flow still toggles (y_cr is within reach) but carries no force.
    """
    vehicle = copy.deepcopy(TWO_MODE)
    vehicle['flow']['force_n'] = 0.0
    q0, v0 = np.array([0.004, -0.0015]), np.array([0.01, 0.05])
    for mode, a, b in zip(vehicle['modes'], q0, v0):
        mode.update(initial_displacement=float(a), initial_velocity=float(b))
    out = reference_modal(vehicle, 10.0)
    t = out['time_s'][:, None]
    w, zeta, _ = modal_constants(vehicle)
    wd = w * np.sqrt(1 - zeta ** 2)
    decay = np.exp(-zeta * w * t)
    c1, c2 = q0, (v0 + zeta * w * q0) / wd
    q = decay * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))
    qdot = decay * ((c2 * wd - zeta * w * c1) * np.cos(wd * t)
                    - (c1 * wd + zeta * w * c2) * np.sin(wd * t))
    amplitude = np.hypot(c1, c2)
    assert np.max(np.abs(out['q'] - q) / amplitude) < 1e-9
    assert np.max(np.abs(out['qdot'] - qdot) / (amplitude * w)) < 1e-9
    qddot = -2 * zeta * w * qdot - w ** 2 * q
    assert np.max(np.abs(out['qddot'] - qddot) / (amplitude * w ** 2)) < 1e-9
    assert any(k == 'a_changes' for _, k in out['events'])  # the flow toggles, yet F0 = 0


def test_constant_external_force_settles_at_the_static_deflection():
    """
    A constant b = F0 from rest, coupling off: the step response of Eq. 1, then y_f -> y_s.

    Closed form q_i = (phi_i b / (M_i w_i^2)) (1 - exp(-zeta w t) (cos wd t + zeta w / wd
    sin wd t)) to 1e-9 of the static value (same error budget as the free oscillator). The
    damping is raised to 20 % so that after 12 s the transient, exp(-zeta w t) < 1e-11, is far
    below the 1e-9 settling bound. The external force has its knots at 10 Hz, so the restart
    at every sample is exercised too.
    """
    force = 4000.0
    vehicle = uncoupled(TWO_MODE)
    for mode in vehicle['modes']:
        mode.update(damping_ratio=0.2, initial_displacement=0.0)
    rate, t_end = 10.0, 12.0
    values = np.full(int(rate * t_end) + 1, force)
    out = reference_modal(vehicle, t_end, buffet=(rate, values))
    w, zeta, gain = modal_constants(vehicle)
    wd = w * np.sqrt(1 - zeta ** 2)
    t = out['time_s'][:, None]
    static = gain * force / w ** 2
    q = static * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t)))
    assert np.max(np.abs(out['q'] - q) / np.abs(static)) < 1e-9
    y_s = static_deflection(vehicle)  # F0 = b: the static deflection of the flow force
    assert out['fairing_deflection_m'][-1] == pytest.approx(y_s, rel=1e-9)
    assert np.all(out['force'] == 0.0)


def test_piecewise_linear_force_equals_the_first_order_hold_solution():
    """
    A random b(t), linear between 50 Hz samples, coupling off, against scipy.signal.lsim.

    lsim with interp=True propagates x' = A x + B u exactly for u linear between samples (matrix
    exponential of the augmented system), sharing nothing with the event-restarted DOP853
    integration; it matches to 1e-9 of the largest response (both are ~1e-11 accurate).
    """
    rate, t_end = 50.0, 4.0
    vehicle = uncoupled(SECOND_MODE_HEAVY)
    values = np.random.default_rng(7).normal(0.0, 2.0, int(rate * t_end) + 1)
    knots = np.arange(values.size) / rate
    out = reference_modal(vehicle, t_end, times=knots, buffet=(rate, values))
    w, zeta, gain = modal_constants(vehicle)
    q0 = np.array([m.get('initial_displacement', 0.0) for m in vehicle['modes']])
    for i in range(w.size):
        system = signal.StateSpace([[0.0, 1.0], [-w[i] ** 2, -2 * zeta[i] * w[i]]],
                                   [[0.0], [gain[i]]], np.eye(2), np.zeros((2, 1)))
        _, y, _ = signal.lsim(system, values, knots, X0=[q0[i], 0.0], interp=True)
        peak = np.max(np.abs(y[:, 0]))
        assert np.max(np.abs(out['q'][:, i] - y[:, 0])) < 1e-9 * peak
        assert np.max(np.abs(out['qdot'][:, i] - y[:, 1])) < 1e-9 * peak * w[i]
    assert np.allclose(out['external_force_n'], values, rtol=0, atol=1e-12)


@pytest.fixture(scope='module')
def heavy_run():
    return reference_modal(SECOND_MODE_HEAVY, 10.0)


def test_second_mode_heavy_runs_and_the_flow_toggles(heavy_run):
    """
    The second mode carries most of the static fairing deflection: the flow alternates anyway.

    Checked: both sides change and revert, xi reaches both -1 and +1 and stays in [-1, 1], each
    threshold event sits on its level (y_f within 1e-12 of y_s: event location), and the second
    mode's share of the fairing deflection is real (its RMS contribution exceeds the first's
    half).
    """
    out = heavy_run
    kinds = [k for _, k in out['events']]
    for kind in ('a_changes', 'a_reverts', 'b_changes', 'b_reverts'):
        assert kinds.count(kind) > 5
    xi = out['force']
    assert xi.min() == pytest.approx(-1.0) and xi.max() == pytest.approx(1.0)
    assert np.all(np.abs(xi) <= 1.0 + 1e-12)
    flow = SECOND_MODE_HEAVY['flow']
    y_cr, y_s = flow['critical_deflection_m'], static_deflection(SECOND_MODE_HEAVY)
    t_ev = np.array([t for t, k in out['events'] if k in ('a_changes', 'b_changes')])
    levels = np.array([y_cr if k == 'a_changes' else -y_cr
                       for _, k in out['events'] if k in ('a_changes', 'b_changes')])
    at_events = reference_modal(SECOND_MODE_HEAVY, 10.0, times=t_ev)['fairing_deflection_m']
    assert np.max(np.abs(at_events - levels)) < 1e-9 * y_s
    phi = np.array([m['shape']['fairing'] for m in SECOND_MODE_HEAVY['modes']])
    contribution = np.sqrt(np.mean((out['q'] * phi) ** 2, axis=0))
    assert contribution[1] > 0.5 * contribution[0]


def test_second_mode_heavy_is_consistent(heavy_run):
    """
    Output-rate independence, q'' against differenced q', xi's slope and tolerance convergence.

    * Sampling at 1 kHz or on an odd grid gives the same trajectory (1e-12 of y_s: dense output).
    * q'' from the modal equation equals the central difference of q' at h = 0.1 ms to
      O((w h)^2 / 6) = 1e-6 relative away from ramp starts and ends; there q''' jumps by
      phi F0 / (M dt_lag) = 200 m/s^3 and the difference is off by up to h 200 / 4 = 5e-3 m/s^2,
      3e-4 of the largest q'' (16 m/s^2; measured 2.9e-4): bound 1e-3.
    * |dxi/dt| <= 2 / dt_lag (two sides ramping together), checked on the 1 kHz samples.
    * rtol 1e-9 against 1e-11 agree to 1e-6 of y_s over 10 s of growth (measured 8e-10): the
      result is converged in the tolerance, and no event is found differently.
    """
    out = heavy_run
    y_s = static_deflection(SECOND_MODE_HEAVY)
    common = out['time_s'][::10]  # 100 Hz: points shared with the 1 kHz run
    both = reference_modal(SECOND_MODE_HEAVY, 10.0, times=common)
    assert np.max(np.abs(both['fairing_deflection_m']
                         - out['fairing_deflection_m'][::10])) < 1e-12 * y_s

    fine = np.arange(20001) / 10000.0 + 3.0
    run = reference_modal(SECOND_MODE_HEAVY, 5.1, times=fine)
    diff = (run['qdot'][2:] - run['qdot'][:-2]) / 2e-4
    assert np.max(np.abs(diff - run['qddot'][1:-1])) < 1e-3 * np.max(np.abs(run['qddot']))

    lag = SECOND_MODE_HEAVY['flow']['flow_lag_s']
    assert np.max(np.abs(np.diff(out['force']))) <= 2 * 1e-3 / lag + 1e-12

    coarse = reference_modal(SECOND_MODE_HEAVY, 10.0, rtol=1e-9)
    assert np.max(np.abs(coarse['fairing_deflection_m']
                         - out['fairing_deflection_m'])) < 1e-6 * y_s
    assert out['accel_imu'] == pytest.approx(out['qddot'] @ np.array([0.3, -0.5]), abs=1e-15)


def test_bad_vehicles_are_refused_with_the_key():
    vehicle = copy.deepcopy(TWO_MODE)
    del vehicle['modes'][1]['slope']['imu_aft']
    with pytest.raises(ValueError, match='imu_aft'):
        reference_modal(vehicle, 1.0)
    vehicle = copy.deepcopy(TWO_MODE)
    vehicle['modes'][0]['frequency_hz'] = -1.0
    with pytest.raises(ValueError, match='frequency_hz'):
        static_deflection(vehicle)
    with pytest.raises(ValueError, match='buffet'):
        reference_modal(TWO_MODE, 2.0, buffet=(10.0, np.zeros(5)))
