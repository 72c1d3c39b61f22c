# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The reference's schedules (test/reference_modal.py, docs/model.md 11) checked on their own.

A vehicle's ``schedule:`` makes the modal data functions of the flight time tau = t +
flight_time_offset_s, linear between rows and held at the ends, and reference_modal integrates
the frozen-time modal equations with them continuously. Before it can judge a scheduled solver
it is held against: the unscheduled reference (a schedule of constants), the WKB adiabatic
invariant of a free mode whose frequency changes slowly, the quasi-static response of a heavily
damped mode whose mass and shape change, the threshold levels at its own events, and the
refusals of what it does not model (engines).
"""

import copy
import math

import numpy as np
import pytest
from reference_modal import PAPER_MODE, reference_modal, TWO_MODE

TWO_PI = 2.0 * math.pi


def one_mode(f=2.0, zeta=0.0, q0=1.0, schedule=None, **mode):
    """Return one mode at the fairing (shape 1, M 1) with no flow force and thresholds far away."""
    vehicle = {
        'fairing_station': 'fairing',
        'flow': {'force_n': 0.0, 'critical_deflection_m': 1e6, 'flow_lag_s': 0.01},
        'modes': [dict({'name': 'bending_1', 'frequency_hz': f, 'damping_ratio': zeta,
                        'shape': {'fairing': 1.0}, 'initial_displacement': q0}, **mode)],
    }
    if schedule is not None:
        vehicle['schedule'] = schedule
    return vehicle


def constant_schedule(vehicle, rows):
    """Return the vehicle with every value of every mode scheduled at its constant."""
    vehicle = copy.deepcopy(vehicle)
    stations = [vehicle['fairing_station']] + [s['name'] for s in vehicle.get('sensors', [])]
    modes = {}
    for m in vehicle['modes']:
        def column(value):
            return [value] * len(rows)
        modes[m['name']] = {
            'frequency_hz': column(m['frequency_hz']),
            'damping_ratio': column(m['damping_ratio']),
            'generalized_mass_kg': column(m.get('generalized_mass_kg', 1.0)),
            'shape': {s: column(m['shape'][s]) for s in stations},
            'slope': {s: column(m['slope'][s]) for s in stations[1:]},
        }
    vehicle['schedule'] = {'time_s': list(rows), 'update_rate_hz': 100.0, 'modes': modes}
    return vehicle


def assert_same_run(ours, theirs, rel):
    """Every array output agrees to rel of its largest value; the events to rel in time."""
    for key, value in theirs.items():
        if isinstance(value, np.ndarray):
            size = max(float(np.max(np.abs(value))), 1e-300)
            assert np.max(np.abs(ours[key] - value)) <= rel * size, key
    assert [k for _, k in ours['events']] == [k for _, k in theirs['events']]
    assert np.max(np.abs(np.array([t for t, _ in ours['events']])
                         - np.array([t for t, _ in theirs['events']]))) <= rel


@pytest.mark.parametrize('extra', ['plain', 'buffet', 'force_scale'])
def test_a_schedule_of_constants_is_the_unscheduled_run(extra):
    """
    Every value of TWO_MODE scheduled at its constant, rows inside the run: the same run.

    Coupled (about 35 threshold crossings in 3 s), at flight time 9 to 12 s with rows at 10,
    10.8, 11.5 and 13 s. Both runs are DOP853 at rtol 1e-11; the scheduled one restarts at every
    row (three times), which changes its step sequence: the runs then differ by about 1e-12 of
    each output's size (measured), so 1e-9 leaves margin while a value read at the wrong row,
    a wrong offset or a coefficient built differently from the constants shows at 1e-3. The
    buffet and the force scale (held from their times, docs/model.md 11) work with a schedule.
    """
    kwargs = {}
    if extra == 'buffet':
        kwargs['buffet'] = (50.0, 300.0 * np.sin(0.3 * np.arange(151)))
    elif extra == 'force_scale':
        steps = np.arange(0.0, 3.0, 0.7)
        kwargs['force_scale'] = (steps, 1.0 + 0.5 * np.sin(steps))
    plain = reference_modal(TWO_MODE, 3.0, **kwargs)
    scheduled = reference_modal(constant_schedule(TWO_MODE, [10.0, 10.8, 11.5, 13.0]), 3.0,
                                flight_time_offset_s=9.0, **kwargs)
    assert len(plain['events']) > 20
    assert_same_run(scheduled, plain, 1e-9)
    assert scheduled['static_deflection_m'] == pytest.approx(plain['static_deflection_m'],
                                                             rel=1e-15)


def test_a_free_mode_with_a_slow_frequency_ramp_keeps_its_adiabatic_invariant():
    """
    No damping, no force: f held at 2 Hz, linear to 4 Hz over flight time 5-13 s, held again.

    With tau = t + 4 the ramp spans t in [1, 9] of the 10 s run (30 cycles). For q'' + w(t)^2 q
    = 0 and E = (q'^2 + w^2 q^2) / 2, dJ/dt = (w' / w) J cos(2 theta) for J = E / w, so J is an
    adiabatic invariant: with eps = w' / w^2 (9.9e-3 at most here) it oscillates as
    J = J_bar (1 + (eps / 2) sin(2 theta)) (0.50 eps measured), and the corrected
    J / (1 + (eps / 2) sin(2 theta)) is constant to O(eps^2) = 9.9e-5 (0.97 eps^2 measured), the
    phase is theta_0 + int w dt to O(eps) (the WKB start offset eps / 2; 4.9e-3 measured), and E
    doubles with w (to O(eps); 1e-4 measured). The held ends conserve E exactly (integration
    error 1e-11 measured). So the bounds below
    are the theory's orders with a factor about 2; a frequency not scheduled (J would halve),
    interpolated in w^2 instead of f (the phase off by radians), or the offset ignored (the
    ramp starting at t = 5: E would change before it) fails them by orders of magnitude.
    """
    rows, freqs, offset, t_end = [5.0, 13.0], [2.0, 4.0], 4.0, 10.0
    vehicle = one_mode(schedule={'time_s': rows,
                                 'modes': {'bending_1': {'frequency_hz': freqs}}})
    times = np.arange(int(t_end * 200) + 1) / 200.0
    out = reference_modal(vehicle, t_end, times, flight_time_offset_s=offset)
    q, qdot = out['q'][:, 0], out['qdot'][:, 0]
    tau = times + offset
    f = np.interp(tau, rows, freqs)
    w = TWO_PI * f
    ramp = (tau > rows[0]) & (tau < rows[1])
    eps = np.where(ramp, TWO_PI * (freqs[1] - freqs[0]) / (rows[1] - rows[0]) / w ** 2, 0.0)
    eps_max = float(eps.max())
    energy = 0.5 * (qdot ** 2 + w ** 2 * q ** 2)
    action = energy / w
    theta = np.unwrap(np.arctan2(-qdot / w, q))    # q = a cos(theta), q' = -a w sin(theta)

    assert np.max(np.abs(action / action[0] - 1.0)) < 0.6 * eps_max
    corrected = (action / (1.0 + 0.5 * eps * np.sin(2.0 * theta)))[ramp]
    assert np.ptp(corrected) / corrected[0] < 2.0 * eps_max ** 2
    assert energy[-1] / energy[0] == pytest.approx(2.0, abs=eps_max)
    before, after = tau <= rows[0], tau >= rows[1]
    assert np.ptp(energy[before]) < 1e-9 * energy[0]
    assert np.ptp(energy[after]) < 1e-9 * energy[-1]
    # f is piecewise linear with its kinks on the 5 ms grid: the trapezoid rule is exact
    phase = TWO_PI * np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(times))])
    assert np.max(np.abs(theta - theta[0] - phase)) < eps_max
    assert phase[-1] / TWO_PI > 29.0


def test_a_damped_mode_follows_its_scheduled_mass_and_shape_quasi_statically():
    """
    A constant force b at the fairing on a 5 Hz mode with zeta = 0.7; M 1 -> 2, phi(x_f) 1 -> 0.5.

    Over flight time 0-10 s (the run covers 1-6 s). The response to a slowly varying static
    deflection q_s = phi b / (M w^2) is q = q_s - (2 zeta / w) q_s' + ((4 zeta^2 - 1) / w^2)
    q_s'' + ...: the first-order lag is up to 6.2e-3 of q_s here, the first term left out
    about 3e-5 (2.3e-5 measured once the start's transient, e^{-22 t}, has gone). 1e-4 is
    that order with a factor 3; a reference without the mass or the shape schedule in the
    force is off by tens of per cent, one without the shape in y_f by up to 30 %. The sensors
    read the scheduled shape (the IMU's 0.3 -> 0.45) and the constant slope at tau; y_s is the
    first flight time's.
    """
    b, f, zeta, offset, t_end = 3.0, 5.0, 0.7, 1.0, 5.0
    w = TWO_PI * f
    rows, masses, phis, imu = [0.0, 10.0], [1.0, 2.0], [1.0, 0.5], [0.3, 0.45]
    vehicle = one_mode(f, zeta, q0=b / w ** 2, generalized_mass_kg=1.0,
                       shape={'fairing': 1.0, 'imu': 0.3}, slope={'imu': 0.1},
                       schedule={'time_s': rows, 'modes': {'bending_1': {
                           'generalized_mass_kg': masses,
                           'shape': {'fairing': phis, 'imu': imu}}}})
    vehicle['sensors'] = [{'name': 'imu'}]
    vehicle['flow']['force_n'] = 2.0    # xi stays 0 (the thresholds are far): it only sets y_s
    times = np.arange(int(t_end * 100) + 1) / 100.0
    out = reference_modal(vehicle, t_end, times, buffet=(1.0, np.full(int(t_end) + 2, b)),
                          flight_time_offset_s=offset)
    tau = times + offset
    phi, mass = np.interp(tau, rows, phis), np.interp(tau, rows, masses)
    phi_dot = (phis[1] - phis[0]) / (rows[1] - rows[0])
    mass_dot = (masses[1] - masses[0]) / (rows[1] - rows[0])
    q_s = phi * b / (mass * w ** 2)
    q_s_dot = (phi_dot / mass - phi * mass_dot / mass ** 2) * b / w ** 2
    expected = q_s - 2.0 * zeta / w * q_s_dot
    late = times >= 1.0
    q = out['q'][:, 0]
    assert np.max(np.abs(q[late] - expected[late]) / q_s[late]) < 1e-4
    y_f = out['fairing_deflection_m']
    assert np.max(np.abs(y_f[late] - phi[late] * expected[late]) / (phi * q_s)[late]) < 1e-4
    np.testing.assert_allclose(out['accel_imu'], np.interp(tau, rows, imu) * out['qddot'][:, 0],
                               rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(out['rotation_imu'], 0.1 * q, rtol=1e-12)
    # y_s at the first flight time (tau = 1: phi 0.95, M 1.1) under F0 = 2 N
    assert out['static_deflection_m'] == pytest.approx(0.95 ** 2 * 2.0 / (1.1 * w ** 2),
                                                       rel=1e-12)


def test_a_key_left_out_keeps_the_constant():
    """
    Only bending_1's frequency scheduled: the same run as every other key at its constant.

    Coupled TWO_MODE over flight time 2-4 s, bending_1 1.8 -> 2.4 Hz over 0-8 s. The two
    schedules have the same rows (so the same restarts): the runs agree to rounding (1e-12
    allowed), and both differ from the unscheduled run (the schedule acts).
    """
    rows = [0.0, 8.0]
    short = copy.deepcopy(TWO_MODE)
    short['schedule'] = {'time_s': rows, 'modes': {'bending_1': {'frequency_hz': [1.8, 2.4]}}}
    full = constant_schedule(TWO_MODE, rows)
    full['schedule']['modes']['bending_1']['frequency_hz'] = [1.8, 2.4]
    a = reference_modal(short, 2.0, flight_time_offset_s=2.0)
    b = reference_modal(full, 2.0, flight_time_offset_s=2.0)
    assert_same_run(a, b, 1e-12)
    plain = reference_modal(TWO_MODE, 2.0)
    assert np.max(np.abs(a['q'][:, 0] - plain['q'][:, 0])) > 0.1 * np.max(np.abs(plain['q']))


def test_the_threshold_events_cross_the_scheduled_fairing_deflection():
    """
    PAPER_MODE with phi(x_f) 1 -> 1.6 and f 2 -> 2.5 Hz over the 4 s run, hysteresis 0.1.

    At every toggle y_f = phi(x_f, tau) q, with phi interpolated here and q from the reference
    at the event times, is on its level (y_cr on side A's change, y_cr - h on its reversion,
    and the mirror for side B) to 1e-8 (the event is located to rounding in time, the dense
    output carries rtol 1e-11); with the constant phi it would be off by 1e-2 and more. q'' is
    the modal equation's at tau: away from the events (where the force's ramps start and end,
    kinking q'') the central difference of q' at 1 kHz agrees to its truncation error
    dt^2 q'''' / 6 (some 3e-5 of max |q''|; 1e-3 allowed), which a q'' built from the constant
    coefficients (w^2 25 % off by the end) would not.
    """
    vehicle = copy.deepcopy(PAPER_MODE)
    vehicle['flow']['hysteresis_m'] = 0.1
    vehicle['schedule'] = {'time_s': [0.0, 4.0], 'modes': {'bending_1': {
        'frequency_hz': [2.0, 2.5], 'shape': {'fairing': [1.0, 1.6]}}}}
    run = reference_modal(vehicle, 4.0)
    toggles = [(t, k) for t, k in run['events'] if not k.endswith('ramp_end')]
    assert len(toggles) > 20
    t_ev = np.array([t for t, _ in toggles])
    at_events = reference_modal(vehicle, 4.0, times=t_ev)
    phi = np.interp(t_ev, [0.0, 4.0], [1.0, 1.6])
    y_cr, h = 0.5, 0.1
    levels = {'a_changes': y_cr, 'a_reverts': y_cr - h, 'b_changes': -y_cr,
              'b_reverts': -y_cr + h}
    expected = np.array([levels[k] for _, k in toggles])
    q = at_events['q'][:, 0]
    assert np.max(np.abs(phi * q - expected)) < 1e-8
    assert np.max(np.abs(at_events['fairing_deflection_m'] - expected)) < 1e-8
    late = t_ev > 1.0
    assert np.min(np.abs(q[late] - expected[late])) > 1e-2
    dt = 1e-3
    central = (run['qdot'][2:, 0] - run['qdot'][:-2, 0]) / (2.0 * dt)
    qddot = run['qddot'][1:-1, 0]
    t_mid = run['time_s'][1:-1]
    t_all = np.array([t for t, _ in run['events']])
    index = np.searchsorted(t_all, t_mid)
    nearest = np.minimum(np.abs(t_mid - t_all[np.maximum(index - 1, 0)]),
                         np.abs(t_all[np.minimum(index, t_all.size - 1)] - t_mid))
    smooth = nearest > 1.01 * dt    # the difference's window holds no event
    assert np.count_nonzero(smooth) > 0.5 * t_mid.size
    assert np.max(np.abs(central - qddot)[smooth]) < 1e-3 * np.max(np.abs(qddot))


@pytest.mark.parametrize('schedule, match', [
    ({'time_s': [0.0, 1.0], 'engines': {'main': {'thrust_n': [1e5, 2e5]}}}, 'no engines'),
    ({'file': 'modes.csv'}, 'inline schedule only'),
    ({'time_s': [0.0, 1.0], 'modes': {'bending_9': {'frequency_hz': [2.0, 2.0]}}}, 'bending_9'),
    ({'time_s': [0.0, 1.0], 'modes': {'bending_1': {'shape': {'nose': [1.0, 1.0]}}}}, 'nose'),
    ({'time_s': [0.0, 1.0], 'modes': {'bending_1': {'frequency_hz': [2.0]}}}, 'time_s has 2'),
    ({'time_s': [0.0, 0.0], 'modes': {}}, 'increase strictly'),
    ({'time_s': [0.0, 1.0], 'modes': {'bending_1': {'frequency_hz': [2.0, 0.0]}}},
     'frequency_hz'),
    ({'time_s': [0.0, 1.0], 'modes': {'bending_1': {'stiffness': [1.0, 1.0]}}}, 'stiffness'),
    ({'time_s': [0.0, 1.0], 'rows': 3}, 'rows'),
])
def test_what_the_reference_does_not_model_is_refused(schedule, match):
    """A schedule with engines (the reference has none), a CSV schedule, bad names or rows."""
    vehicle = copy.deepcopy(PAPER_MODE)
    vehicle['schedule'] = schedule
    with pytest.raises(ValueError, match=match):
        reference_modal(vehicle, 1.0)


def test_a_non_finite_flight_time_offset_is_refused():
    """flight_time_offset_s must be a finite number."""
    with pytest.raises(ValueError, match='flight_time_offset_s'):
        reference_modal(PAPER_MODE, 1.0, flight_time_offset_s=math.nan)
