# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Engines, gimbal actuators and commands (docs/model.md section 10): vehicle file and API."""

import copy
import math

from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.errors import FlightError, InputError, ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle, load_vehicle_mapping
import numpy as np
import pytest

EXAMPLE = config_dir() / 'vehicles' / 'two_mode_example.yaml'
DEFAULTS = make_parameters()


def example_mapping():
    return load_vehicle_mapping(EXAMPLE)


def simulation(mapping=None, **kw):
    vehicle = vehicle_from_mapping(mapping or example_mapping())
    return Simulation(DEFAULTS, vehicle=vehicle, always_active=False, **kw)


def test_example_vehicle_has_a_plausible_engine():
    """The example's engine: 600 kN, tail-wags-dog zero at 4 Hz, a 15 Hz actuator."""
    vehicle = load_vehicle(EXAMPLE)
    (engine,) = vehicle.engines
    assert engine.name == 'main' and engine.station == 'gimbal'
    assert engine.zero_frequency_hz == pytest.approx(math.sqrt(6e5 / 960.0) / (2 * math.pi))
    assert engine.actuator.rate_limit == pytest.approx(math.radians(20.0))
    assert engine.actuator.position_limit == pytest.approx(math.radians(5.0))
    c, k = engine.modal_coefficients(vehicle.modes)
    assert c == pytest.approx([0.9 * 6e5 / 8000.0, -0.7 * 6e5 / 5000.0])
    assert k == pytest.approx([(0.9 * 960.0 + 0.07 * 900.0) / 8000.0,
                               (-0.7 * 960.0 - 0.25 * 900.0) / 5000.0])


def _with(path, value, drop=False):
    data = example_mapping()
    node = data
    for part in path[:-1]:
        node = node[part]
    if drop:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize('path, value, drop, message', [
    (('engines', 0, 'thrust_n'), -1.0, False,
     'engines[0].thrust_n = -1.0 is outside the allowed range [0, 1e+09] N'),
    (('engines', 0, 'actuator', 'damping_ratio'), 1.5, False,
     'engines[0].actuator.damping_ratio = 1.5 is outside the allowed range [0.01, 0.99]'),
    (('engines', 0, 'actuator', 'rate_limit_deg_s'), 'fast', False,
     'engines[0].actuator.rate_limit_deg_s: expected a number'),
    (('engines', 0, 'actuator', 'position_limit_deg'), float('nan'), False,
     'engines[0].actuator.position_limit_deg: must be finite'),
    (('engines', 0, 'station'), 'nozzle', False,
     "engines[0].station = 'nozzle' is not a station of modes[0].shape"),
    (('engines', 0, 'name'), '2nd', False, "engines[0].name '2nd' is not a valid name"),
    (('engines', 0, 'thrust'), 1.0, False,
     "engines[0]: unknown key 'thrust'; did you mean 'thrust_n'?"),
    (('engines', 0, 'actuator'), None, True, 'engines[0]: actuator is required'),
    (('engines', 0, 'thrust_n'), None, True, 'engines[0]: thrust_n is required'),
    (('engines',), {'name': 'main'}, False, 'engines must be a list'),
])
def test_bad_engine_values_are_refused_in_one_line(path, value, drop, message):
    with pytest.raises(ParameterError) as err:
        vehicle_from_mapping(_with(path, value, drop), 'v.yaml')
    text = str(err.value)
    assert message in text and '\n' not in text, text


def test_engine_station_needs_every_mode_slope():
    data = example_mapping()
    del data['modes'][1]['slope']['gimbal']
    with pytest.raises(ParameterError, match=r'not a station of modes\[1\]\.slope'):
        vehicle_from_mapping(data)


def test_duplicate_engine_names_are_refused():
    data = example_mapping()
    data['engines'].append(copy.deepcopy(data['engines'][0]))
    with pytest.raises(ParameterError, match='engine names must be unique'):
        vehicle_from_mapping(data)


def test_sensors_with_zero_noise_and_bias_are_allowed():
    """
    A deterministic bench: every noise and bias term 0, the gyro reads the bending rate.

    The rate is docs/model.md's omega_s = sum_i phi_i'(x_s) q_i', from the vehicle file's slopes
    and the run's modal velocities; the other axes read nothing.
    """
    data = example_mapping()
    for sensor in data['sensors']:
        for key in list(sensor):
            if key.startswith(('gyro_', 'accel_')):
                sensor[key] = 0.0
    sim = simulation(data)
    out = sim.run(1.0, 400.0)
    assert sorted(out.imu) == sorted(s['name'] for s in data['sensors'])
    for name, samples in out.imu.items():
        want = sum(mode['slope'][name] * out.extra[f'qdot_{mode["name"]}']
                   for mode in data['modes'])
        gyro = samples.angular_velocity
        assert np.max(np.abs(want)) > 1e-3   # the modes ring: a reading to compare
        np.testing.assert_allclose(gyro[:, 1], want, rtol=1e-12, atol=1e-18)
        assert not np.any(gyro[:, [0, 2]])


def test_an_engine_at_rest_changes_no_bit():
    """Without commands the engine stays at rest: the run equals the engine-less vehicle's."""
    data = example_mapping()
    bare = copy.deepcopy(data)
    del bare['engines']
    a = simulation(data).run(3.0, 500.0)
    b = simulation(bare).run(3.0, 500.0)
    for name, column in zip(b.column_names, b.columns()):
        assert np.array_equal(a.extra.get(name, getattr(a, name, None)), column), name
    assert not np.any(a.extra['gimbal_main_rad'])


def test_gimbal_columns_come_after_the_sensors_before_buffet():
    names = simulation().run(0.1, 100.0).column_names
    assert names[-2:] == ('gimbal_main_rad', 'gimbal_main_rate_rad_s')
    assert names.index('imu_aft_accel_m_s2') == len(names) - 3


def test_command_is_held_clamped_and_reported():
    sim = simulation()
    sim.advance(0.2)
    sim.command(0.2, {'main': math.radians(8.0)})   # beyond the 5 deg limit
    state = sim.gimbal_state()['main']
    assert state.position_limited and state.command_rad == pytest.approx(math.radians(5.0))
    assert state.angle_rad == 0.0 and not state.rate_limited
    sim.advance(0.25)
    state = sim.gimbal_state()['main']
    assert state.rate_limited
    assert state.rate_rad_s == pytest.approx(math.radians(20.0), rel=1e-12)
    assert state.lateral_force_n == pytest.approx(6e5 * state.angle_rad)
    sim.advance(2.0)
    state = sim.gimbal_state()['main']
    assert state.angle_rad == pytest.approx(math.radians(5.0), abs=1e-12)
    assert state.rate_rad_s == pytest.approx(0.0, abs=1e-12) and not state.rate_limited


@pytest.mark.parametrize('t, angles, message', [
    (1.0, {'main': float('nan')}, 'gimbal command main = nan rad is not finite'),
    (1.0, {'main': float('inf')}, 'gimbal command main = inf rad is not finite'),
    (1.0, {'aux': 0.01}, "unknown engine 'aux'; engines: main"),
    (1.0, {'main': '0.1'}, "gimbal command main = '0.1' is not a number"),
    (float('nan'), {'main': 0.01}, 'time nan is not a finite number'),
    (0.1, {'main': 0.01}, 'is before the current time'),
])
def test_bad_commands_are_refused_and_change_nothing(t, angles, message):
    sim = simulation()
    sim.advance(0.5)
    sim.command(0.5, {'main': 0.02})
    before = (sim.solver.t, sim.solver.q.copy(), sim.gimbal_state())
    with pytest.raises(InputError) as err:
        sim.command(t, angles)
    assert message in str(err.value) and '\n' not in str(err.value)
    assert sim.solver.t == before[0] and np.array_equal(sim.solver.q, before[1])
    assert sim.gimbal_state() == before[2]


def test_flight_commands_are_validated():
    t = np.array([0.0, 1.0, 2.0])
    mach = np.full(3, 0.5)
    aoa = np.zeros(3)
    with pytest.raises(FlightError, match='gimbal_main_rad has 2 values for 3 command times'):
        Flight(t, mach, aoa, source='f.csv', commands={'main': [0.0, 0.1]})
    with pytest.raises(FlightError, match=r'gimbal_main_rad at t=1 s is not finite'):
        Flight(t, mach, aoa, source='f.csv', commands={'main': [0.0, math.nan, 0.1]})
    with pytest.raises(FlightError, match='gimbal command time goes backwards'):
        Flight(t, mach, aoa, source='f.csv', commands={'main': [0.0, 0.1]},
               command_time_s=[1.0, 0.5])
    flight = Flight(t, mach, aoa, source='f.csv', commands={'aux': [0.0, 0.1, 0.0]})
    with pytest.raises(FlightError, match="unknown engine 'aux'"):
        simulation().run(2.0, 100.0, flight=flight)
