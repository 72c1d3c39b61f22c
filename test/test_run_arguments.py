# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The core from a plain script, used carelessly: bad run arguments and times are refused.

A NaN or infinite time never reaches the solver (an infinite one would spin for ever taking
IMU readings or building segments), a run's duration and rate are checked as the command line
checks them, sample times must be finite and in order, a run too big to hold at once
points to the bounded-memory blocks, and a change with one bad value changes nothing.
"""

import math

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.sensors import SensorFault
from lv_aeroelastic.core.simulation import RUN_MAX_SAMPLES, Simulation
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.storage.config import load_vehicle
import numpy as np
import pytest
from ros_helpers import CONFIG

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'


@pytest.mark.parametrize('duration, rate, words', [
    (-1.0, 100.0, 'duration'), (math.nan, 100.0, 'duration'), (math.inf, 100.0, 'duration'),
    (True, 100.0, 'duration'), (1.0, 0.0, 'rate'), (1.0, -5.0, 'rate'), (1.0, math.nan, 'rate'),
    (1.0, math.inf, 'rate'), (1.0, 1e12, 'blocks()')])
def test_bad_duration_or_rate_is_refused_with_its_name(duration, rate, words):
    with pytest.raises(ParameterError, match=words.replace('(', r'\(').replace(')', r'\)')):
        Simulation(make_parameters()).run(duration, rate)


def test_blocks_check_the_same_and_a_zero_duration_is_one_sample():
    with pytest.raises(ParameterError, match='rate'):
        next(Simulation(make_parameters()).blocks(1.0, 0.0))
    assert Simulation(make_parameters()).run(0.0, 100.0).time_s.tolist() == [0.0]
    assert RUN_MAX_SAMPLES >= 1e7   # a long high-rate run (1000 s at 10 kHz) still fits


@pytest.mark.parametrize('times', [[0.2, 0.1], [0.0, math.nan], [0.0, math.inf],
                                   [[0.0, 0.1]]])
def test_sample_times_must_be_finite_and_in_order(times):
    with pytest.raises(ParameterError, match='finite and non-decreasing'):
        Simulation(make_parameters()).run(times=np.array(times))


@pytest.mark.parametrize('call', [
    lambda s: s.take_imu(math.inf), lambda s: s.take_imu_rows(math.nan),
    lambda s: s.apply_inputs(math.inf, 0.9, 0.0), lambda s: s.apply_inputs(math.nan, 0.9, 0.0),
    lambda s: s.change(math.inf, {'fault_frequency_scale': 1.1}),
    lambda s: s.leave_regime(math.nan), lambda s: s.advance(math.inf),
    lambda s: s.solver.advance(math.nan)])
def test_a_non_finite_time_never_reaches_the_solver(call):
    sim = Simulation(make_parameters(), vehicle=load_vehicle(HIL), always_active=False)
    sim.go_live()
    sim.apply_inputs(0.0, 0.9, 0.0)
    sim.take_imu(0.01)
    before = (sim.solver.t, sim.solver.q.copy(), sim.solver.qd.copy())
    with pytest.raises(ValueError, match='not a finite time'):
        call(sim)
    assert sim.solver.t == before[0]
    np.testing.assert_array_equal(sim.solver.q, before[1])
    np.testing.assert_array_equal(sim.solver.qd, before[2])
    sim.take_imu(0.02)   # and the run goes on
    assert sim.solver.t == 0.02


@pytest.mark.parametrize('changes', [
    {'fault_imu_fwd': 'bias:0.01', 'fault_frequency_scale': 9.0},
    {'fault_frequency_scale': 1.1, 'fault_imu_fwd': 'bias:x'},
    {'fault_frequency_scale': 1.1, 'fault_imu_fwd': 'off', 'fault_imu_nose': 'off'},
    {'reset': 'yes', 'fault_frequency_scale': 1.1}])
def test_a_change_with_one_bad_value_changes_nothing(changes):
    sim = Simulation(make_parameters(), vehicle=load_vehicle(HIL), always_active=False)
    sim.apply_inputs(0.0, 0.9, 0.0)
    sim.advance(0.1)
    faults, params = dict(sim.sensor_faults), sim.params
    with pytest.raises(ParameterError):
        sim.change(0.5, changes)
    assert sim.solver.t == 0.1 and sim.sensor_faults == faults and sim.params is params


@pytest.mark.parametrize('text, words', [
    ('noise:1e308', 'within [0, 1000000]'), ('noise:-1', 'within [0, 1000000]'),
    ('bias:-1e300', 'within [-1000000, 1000000]'), ('bias:nan', 'within'),
    ('noise:inf', 'within'),
])
def test_a_sensor_fault_beyond_any_sensor_is_refused(text, words):
    """``noise:1e308`` was taken and gave inf readings (the flight computer's input)."""
    with pytest.raises(ParameterError) as err:
        SensorFault.parse(text, 'fault_imu_fwd')
    assert words in str(err.value) and 'fault_imu_fwd' in str(err.value)
    assert SensorFault.parse('noise:1e6').value == 1e6
