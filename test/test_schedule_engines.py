# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A scheduled vehicle with a gimballed engine against the continuous reference (docs/model.md 11).

The solver applies the schedule piecewise constant (each update interval's midpoint values,
q and q' continuous); test/reference_engines.py interpolates it continuously in flight time
and integrates the modes with the engine's forcing phi_i(x_e) T delta + (phi_i(x_e) m l -
phi_i'(x_e) I) delta'' per unit generalized mass at those values. The vehicle is
hil_example.yaml (its engine, noiseless IMUs) for 3 s from flight time 60 s, outside the flow
regime (the reference has no flow state); the rows ramp the values far faster than an ascent
does, so that the error shows. Errors are of each column's largest value, at the IMUs' 400 Hz
grid; the gimbal angle is the reference's to 1e-10 in every run (the actuator does not depend
on the schedule).

Why the commands' times matter. Within an update interval of length dt a coefficient c held at
its midpoint value is off by c' (t - t_mid): zero on average, so a smooth forcing gets no
first-order impulse and the error is O(dt^2). delta is continuous, so the thrust term T delta
is smooth; but delta'' jumps at every command and at every entry into the rate limit, and a
jump J at t_mid + d inside an interval leaves an impulse error c' J ((dt/2)^2 - d^2) / 2 in the
swinging term's coefficient c = (phi(x_e) m l - phi'(x_e) I) / M: still O(dt^2), but its
constant depends on where the jumps fall in the intervals, which changes as dt halves.

* Commands at update times (``on_grid``: as lockstep sends them at frame starts with
  commensurate rates) and within the rate limit: clean second order for everything scheduled.
* Off-grid commands that touch the rate limit (``off_grid``, 32 % of the run rate-limited):
  the ratios per halving scatter (BOTH: q 2.44e-5, 1.11e-5, 2.19e-6, 8.5e-7 at 100, 200, 400
  and 800 Hz, ratios 2.2, 5.1, 2.6; MODAL alone 1.9, 2.9, 3.7; GIMBAL alone 2.0, 2.3, 3.7): an
  envelope of second order (a 4 s variant fell 830x from 100 to 3200 Hz, 1.94 a halving), but no
  ratio to assert; the test asserts the accuracy at the default 100 Hz instead. Scheduling only
  thrust or frequencies stays clean with off-grid commands too (4.06 and 4.01 at 100 -> 200 Hz
  in a 4 s variant): it is the swinging term's coefficient (M, phi(x_e), phi'(x_e)) that jumps.
* The accelerometers read phi q'' with q'' from the modal equation, whose coefficients are the
  interval's midpoint values: off by O(dt) at a reading's time, first order (ratio 2) in every
  case; the gyros read phi' q' (sensor slopes constant here), second order like q'.
"""

import copy
import math

from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
import numpy as np
import pytest
from reference_engines import reference_engines

OFFSET = 60.0               # flight time at t = 0 (flight_time_offset_s)
DURATION = 3.0
TIMES = np.arange(int(DURATION * 400.0)) / 400.0   # the IMUs' own 400 Hz grid
ROWS = [59.0, 61.5, 64.5]   # flight times: one row before the run, one in it, one after
#: frequency, damping and generalized mass of both modes and the thrust (throttled from 620 to
#: 460 kN and back up to 600 kN; bending_1 from 1.7 to 2.6 Hz): shapes constant
MODAL = {
    'modes': {'bending_1': {'frequency_hz': [1.7, 2.1, 2.6],
                            'damping_ratio': [0.01, 0.015, 0.02],
                            'generalized_mass_kg': [8200.0, 7200.0, 6000.0]},
              'bending_2': {'frequency_hz': [5.0, 5.6, 6.2],
                            'generalized_mass_kg': [5200.0, 4600.0, 4000.0]}},
    'engines': {'main': {'thrust_n': [6.2e5, 4.6e5, 6.0e5]}},
}
#: only the shapes and slopes at the gimbal station (15-30 % over the rows)
GIMBAL = {
    'modes': {'bending_1': {'shape': {'gimbal': [0.95, 0.8, 0.7]},
                            'slope': {'gimbal': [-0.06, -0.08, -0.09]}},
              'bending_2': {'shape': {'gimbal': [-0.75, -0.6, -0.5]},
                            'slope': {'gimbal': [0.22, 0.26, 0.3]}}},
}
#: both at once
BOTH = {'modes': {m: dict(MODAL['modes'][m], **GIMBAL['modes'][m]) for m in MODAL['modes']},
        'engines': MODAL['engines']}
RATES = (100.0, 200.0)


def vehicle(schedule: dict, rate: float) -> dict:
    data = copy.deepcopy(load_vehicle_mapping(config_dir() / 'vehicles' / 'hil_example.yaml'))
    data['schedule'] = dict(copy.deepcopy(schedule), time_s=list(ROWS), update_rate_hz=rate)
    return data


def on_grid() -> list:
    """Return a 0.5 deg, 2.5 Hz sine held at 50 Hz from t = 0: each command at an update time."""
    return [(k / 50.0, {'main': math.radians(0.5) * math.sin(2 * math.pi * 2.5 * k / 50.0)})
            for k in range(int(DURATION * 50.0))]


def off_grid() -> list:
    """Return a 1.5 deg sine held every 20 ms off every grid (rate-limited at times), 2 steps."""
    out = [(0.0137 + 0.02 * k, {'main': math.radians(1.5) * math.sin(5 * math.pi * 0.02 * k)})
           for k in range(100)]
    return out + [(2.1531, {'main': math.radians(2.0)}), (2.6519, {'main': 0.0})]


def flight(commands: list) -> Flight:
    return Flight(np.array([0.0]), np.array([0.5]), np.array([0.0]), source='test',
                  commands={'main': np.array([c['main'] for _, c in commands])},
                  command_time_s=np.array([t for t, _ in commands]))


def relative(got, want) -> float:
    """Return the worst column's largest error (of the column's largest value)."""
    got, want = np.atleast_2d(got.T).T, np.atleast_2d(want.T).T
    return float(np.max(np.abs(got - want).max(axis=0) / np.abs(want).max(axis=0)))


def errors(schedule: dict, commands: list, rates=RATES) -> dict:
    """Return per update rate the errors of q, q', the gimbal angle, gyros, accelerometers."""
    # rtol 1e-10: the reference's own error is 5e-11 of q, far below the errors measured
    ref = reference_engines(vehicle(schedule, rates[0]), commands, TIMES, rtol=1e-10,
                            flight_time_offset_s=OFFSET)
    params = make_parameters({'flight_time_offset_s': OFFSET})
    out = {'limited_fraction': float(ref['limited_fraction'][0])}
    for rate in rates:
        v = vehicle_from_mapping(vehicle(schedule, rate), 'scheduled')
        run = Simulation(params, vehicle=v, always_active=False).run(times=TIMES,
                                                                     flight=flight(commands))
        assert not run.regime_active.any()
        names = [m.name for m in v.modes]
        e = {'q': relative(np.column_stack([run.extra[f'q_{m}'] for m in names]), ref['q']),
             'qdot': relative(np.column_stack([run.extra[f'qdot_{m}'] for m in names]),
                              ref['qdot']),
             'delta': relative(run.extra['gimbal_main_rad'], ref['delta'][:, 0])}
        for s, imu in run.imu.items():
            assert np.array_equal(imu.time_s, TIMES)
            # the pitch plane: the gyro on y, the accelerometer on z (docs/model.md)
            e[f'gyro_{s}'] = relative(imu.angular_velocity[:, 1], ref[f'rate_{s}'])
            e[f'accel_{s}'] = relative(imu.linear_acceleration[:, 2], ref[f'accel_{s}'])
        out[rate] = e
    return out


@pytest.fixture(scope='module')
def modal():
    return errors(MODAL, on_grid())


@pytest.fixture(scope='module')
def gimbal():
    return errors(GIMBAL, on_grid())


@pytest.fixture(scope='module')
def limited():
    return errors(BOTH, off_grid(), rates=(100.0,))


def ratio(errs: dict, key: str) -> float:
    """Return the error's fall from the coarse to the fine update rate (4: second order)."""
    return errs[RATES[0]][key] / errs[RATES[1]][key]


def test_modal_data_and_thrust_converge_at_second_order(modal):
    """
    MODAL (shapes constant), commands on the grid: q, q', gyros O(dt^2), accelerometers O(dt).

    Measured at 100, 200, 400 and 800 Hz: q 2.42e-4, 6.10e-5, 1.53e-5, 3.82e-6 (ratios 3.97,
    4.00, 4.00), q' ratios 3.93, 4.40, 4.00, gyros 3.78 and 3.92 at 100 -> 200 Hz; 3.5
    required (4 less round-off in the max-norm's location). The accelerometers' ratios 1.94,
    1.94, 1.97 (fwd) and 2.04, 1.76, 2.01 (aft): (1.7, 2.3) required at 100 -> 200 Hz.
    """
    for rate in RATES:
        assert modal[rate]['delta'] <= 1e-9, (rate, modal)   # the actuator is the reference's
    for key in ('q', 'qdot', 'gyro_imu_fwd', 'gyro_imu_aft'):
        assert ratio(modal, key) > 3.5, (key, modal)
    assert modal[RATES[1]]['q'] < 1e-4, modal
    for key in ('accel_imu_fwd', 'accel_imu_aft'):
        assert 1.7 < ratio(modal, key) < 2.3, (key, modal)


def test_gimbal_shapes_converge_at_second_order(gimbal):
    """
    GIMBAL, commands on the grid: second order, like the modal data.

    The shape and slope at the gimbal enter only the forcing (no readout reads them), whose
    coefficient held at its midpoint is off by zero on average over each interval: measured
    q 2.45e-4, 6.19e-5, 1.55e-5, 3.88e-6 at 100, 200, 400, 800 Hz (ratios 3.96, 3.99, 4.00),
    q' 3.98, 3.99, 4.00: 3.5 required. The gyros' max-norm ratios 3.71 (fwd, then 4.79, 4.00)
    and 3.92 at 100 -> 200 Hz: 3.3 required. (Not first order, as a scheduled shape at a
    readout is: the midpoint shape is off by dt/2 |phi'| at an interval's ends, which a reading
    there shows, but the forcing integrates that error to zero over the interval.)
    """
    for rate in RATES:
        assert gimbal[rate]['delta'] <= 1e-9, (rate, gimbal)
    for key in ('q', 'qdot'):
        assert ratio(gimbal, key) > 3.5, (key, gimbal)
    for key in ('gyro_imu_fwd', 'gyro_imu_aft'):
        assert ratio(gimbal, key) > 3.3, (key, gimbal)
    assert gimbal[RATES[1]]['q'] < 1e-4, gimbal


def test_rate_limited_off_grid_commands_at_the_default_rate(limited):
    """
    BOTH with off_grid() commands at the default 100 Hz: the rate limit held, and the accuracy.

    The rate-limit events of the actuator are those of the reference through the updates
    (the gimbal angle to 1e-10); q within 2.4e-5 and q' within 6.1e-5 of their largest
    values (measured): 5e-5 and 1.2e-4 required.
    """
    assert limited['limited_fraction'] > 0.2, limited   # the rate limit was really hit
    assert limited[100.0]['delta'] <= 1e-9, limited
    assert limited[100.0]['q'] < 5e-5 and limited[100.0]['qdot'] < 1.2e-4, limited
