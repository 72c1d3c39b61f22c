# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""An IMU's range, resolution and latency (docs/model.md 11): exact on a noiseless vehicle."""

import copy

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.storage.bags import read_bag
from lv_aeroelastic.storage.cdr_layouts import imu_angular_velocity
from lv_aeroelastic.storage.run_bag import BagRunWriter
import numpy as np
import pytest

PARAMS = make_parameters()
RANGE, RESOLUTION = 0.004, 2.5e-4   # rad/s: the ringing mode saturates and is quantized
A_RANGE, A_RESOLUTION = 0.5, 0.01   # m/s^2
VEHICLE = {
    'fairing_station': 'fairing',
    'flow': {'force_n': 4000.0, 'critical_deflection_m': 0.002, 'flow_lag_s': 0.01},
    'modes': [{'name': 'bending_1', 'frequency_hz': 2.0, 'damping_ratio': 0.01,
               'generalized_mass_kg': 8000.0, 'initial_displacement': 0.01,
               'shape': {'fairing': 1.0, 'imu': 0.8}, 'slope': {'fairing': 0.06, 'imu': 0.07}}],
    'sensors': [{'name': 'imu', 'rate_hz': 400.0}],
}


def vehicle(**sensor):
    data = copy.deepcopy(VEHICLE)
    data['sensors'][0].update(sensor)
    return vehicle_from_mapping(data)


def effects():
    return vehicle(gyro_range_rad_s=RANGE, gyro_resolution_rad_s=RESOLUTION,
                   accel_range_m_s2=A_RANGE, accel_resolution_m_s2=A_RESOLUTION)


@pytest.mark.parametrize('key,value,reason', [
    ('gyro_range_rad_s', -1.0, 'outside the allowed range'),
    ('accel_resolution_m_s2', -0.1, 'outside the allowed range'),
    ('latency_s', -0.01, 'outside the allowed range'),
    ('latency_s', 10.5, 'outside the allowed range'),
])
def test_bad_sensor_effects_are_refused(key, value, reason):
    with pytest.raises(ParameterError, match=f'sensors\\[0\\].{key} = .*{reason}'):
        vehicle(**{key: value})


def test_a_resolution_larger_than_the_range_is_refused():
    with pytest.raises(ParameterError, match='gyro_resolution_rad_s = 0.2 is larger than '
                                             'gyro_range_rad_s = 0.1'):
        vehicle(gyro_range_rad_s=0.1, gyro_resolution_rad_s=0.2)
    vehicle(gyro_resolution_rad_s=0.2)   # no range: any resolution


def test_readings_are_clamped_then_rounded_exactly():
    out = Simulation(PARAMS, vehicle=effects()).run(1.0, 400.0)
    clean = Simulation(PARAMS, vehicle=vehicle()).run(1.0, 400.0)
    w = out.imu['imu'].angular_velocity[:, 1]
    a = out.imu['imu'].linear_acceleration[:, 2]
    # the outputs' grid is the IMU's: the bending signals at the reading times, by hand
    np.testing.assert_array_equal(out.imu['imu'].time_s, out.time_s)
    rate, accel = clean.extra['imu_rate_rad_s'], clean.extra['imu_accel_m_s2']
    np.testing.assert_array_equal(clean.imu['imu'].angular_velocity[:, 1], rate)
    expected_w = np.round(np.clip(rate, -RANGE, RANGE) / RESOLUTION) * RESOLUTION
    expected_a = np.round(np.clip(accel, -A_RANGE, A_RANGE) / A_RESOLUTION) * A_RESOLUTION
    np.testing.assert_array_equal(w, expected_w)
    np.testing.assert_array_equal(a, expected_a)
    assert np.abs(rate).max() > 2 * RANGE and np.abs(w).max() == RANGE   # it saturates
    assert np.abs(accel).max() > 2 * A_RANGE and np.abs(a).max() == A_RANGE
    steps = w / RESOLUTION
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)       # and is quantized
    assert len(np.unique(w)) < len(np.unique(rate)) / 10
    # the live path gives the same bits
    live = Simulation(PARAMS, vehicle=effects())
    live.go_live()
    rows = [r for k in range(1, 1001) for r in live.take_imu_rows(k / 1000.0).get('imu', [])]
    np.testing.assert_array_equal([r[1][1] for r in rows], w[:len(rows)])
    np.testing.assert_array_equal([r[1][5] for r in rows], a[:len(rows)])


def test_faults_apply_on_top_of_the_instrument():
    sim = Simulation(PARAMS, vehicle=effects())
    sim.change(0.0, {'fault_imu': 'bias:0.001'})
    w = sim.run(0.5, 400.0).imu['imu'].angular_velocity[:, 1]
    ref = Simulation(PARAMS, vehicle=effects()).run(0.5, 400.0).imu['imu'].angular_velocity[:, 1]
    # (a bias fault adds where the bending signal is not 0: not at t = 0, at rest)
    np.testing.assert_allclose(w[1:], ref[1:] + 0.001, rtol=0, atol=1e-15)
    assert np.abs(w).max() > RANGE   # the fault is not clamped: it is on top


@pytest.mark.parametrize('latency,tick_hz', [
    (0.0125, 1000.0), (0.0101, 1000.0), (0.02, 333.0)])
def test_free_running_readings_are_delivered_at_the_first_tick_after_the_latency(
        latency, tick_hz):
    ticks = np.arange(1, int(1.0 * tick_hz) + 1) / tick_hz
    delayed = Simulation(PARAMS, vehicle=vehicle(latency_s=latency))
    prompt = Simulation(PARAMS, vehicle=vehicle())
    delayed.go_live()
    prompt.go_live()
    got, ref = [], []
    for t in ticks:
        got += [(t, s, row) for s, row in delayed.take_imu_rows(float(t)).get('imu', [])]
        ref += [(s, row) for s, row in prompt.take_imu_rows(float(t)).get('imu', [])]
    assert [(s, row) for _, s, row in got] == ref[:len(got)]   # same samples, same values
    for t, s, _ in got:
        first = ticks[np.searchsorted(ticks, s + latency - 1e-9)]
        assert t == first, (t, s)
    assert got[0][1] == 0.0 and got[0][0] >= latency


def test_an_offline_bag_logs_each_reading_at_its_delivery_with_its_stamp(tmp_path):
    latency = 0.0125
    sim = Simulation(PARAMS, vehicle=vehicle(latency_s=latency))
    writer = BagRunWriter.for_simulation(tmp_path / 'run', sim)
    for block in sim.blocks(0.5, 400.0, block_samples=37):   # readings cross blocks in transit
        writer.write(block)
    writer.close()
    contents = read_bag(writer.folder)
    imu = [(log_ns, data) for topic, log_ns, _, data in contents.messages
           if topic == '/imu/imu']
    stamps = [imu_angular_velocity(data)[0] for _, data in imu]
    assert [log for log, _ in imu] == [s + 12_500_000 for s in stamps]
    # sampled at k / 400 from 0; those still in transit at the end (0.4875 .. 0.5) not written
    assert stamps == [round(k * 2.5e6) for k in range(len(stamps))]
    assert max(log for log, _ in imu) <= 500_000_000 and len(stamps) == 196
