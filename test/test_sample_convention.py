# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
One convention for a sample at a command's time, and the vehicle's order of IMUs.

On the noiseless HIL vehicle, every sample of a run file's ``<sensor>_accel_m_s2`` and
``<sensor>_rate_rad_s`` columns equals what that IMU reads at the same time (both are the
left limit at a gimbal command's or a parameter change's time, where q'' jumps). A bag's
IMUs come back, and are plotted, in the vehicle's order, not alphabetically.
"""

from lv_aeroelastic import cli
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.plotting import _sensors
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.run_bag_read import read_bag_run
from lv_aeroelastic.storage.run_csv import read_csv as read_run_csv
import numpy as np
from ros_helpers import CONFIG

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'
GIMBAL_FLIGHT = CONFIG / 'flights' / 'transonic_1g_gimbal.csv'


def reading_along(samples, column: np.ndarray, field: str) -> np.ndarray:
    """Return the IMU's reading on the axis its bending signal lies on (pitch: one axis)."""
    values = getattr(samples, field)
    axis = int(np.argmax(np.abs(values).sum(axis=0)))
    sign = 1.0 if np.dot(values[:, axis], column) >= 0 else -1.0
    return sign * values[:, axis]


def check_columns_equal_readings(extra: dict, imu: dict, time_s: np.ndarray) -> int:
    compared = 0
    for sensor, samples in imu.items():
        rows = np.searchsorted(time_s, samples.time_s)
        inside = rows < time_s.size
        rows, readings = rows[inside], samples.time_s[inside]
        same = time_s[rows] == readings
        assert same.sum() > 1000
        for name, field in (('accel_m_s2', 'linear_acceleration'),
                            ('rate_rad_s', 'angular_velocity')):
            column = np.asarray(extra[f'{sensor}_{name}'])[rows[same]]
            sub = type(samples)(samples.time_s[inside][same],
                                samples.angular_velocity[inside][same],
                                samples.linear_acceleration[inside][same])
            read = reading_along(sub, column, field)
            np.testing.assert_allclose(column, read, rtol=1e-12, atol=1e-12 * np.abs(
                column).max(), err_msg=f'{sensor}_{name}')
            compared += int(same.sum())
    return compared


def test_run_file_accelerations_are_what_the_imus_read(tmp_path, capsys):
    vehicle = load_vehicle(HIL)
    flight = read_flight(GIMBAL_FLIGHT)
    assert flight.commands   # commands at 50 Hz rows, on the 400 Hz output grid
    out = Simulation(make_parameters({}), vehicle=vehicle).run(6.0, 400.0, flight=flight)
    assert check_columns_equal_readings(out.extra, out.imu, out.time_s) > 4000
    # the same through the files: CSV columns and the bag's IMU messages
    csv, bag = tmp_path / 'r.csv', tmp_path / 'bag'
    assert cli.main(['simulate', '--vehicle', str(HIL), '--flight', str(GIMBAL_FLIGHT),
                     '--duration', '6', '--rate', '400', '--csv', str(csv),
                     '--out', str(bag)]) == 0
    capsys.readouterr()
    from_csv = read_run_csv(csv)
    from_bag = read_bag_run(bag)
    check_columns_equal_readings(from_csv.extra, from_bag.imu, from_csv.time_s)


def test_a_parameter_change_at_a_sample_time_keeps_them_equal():
    """A change of the stiffness (fault_frequency_scale) makes q'' jump as a command does."""
    vehicle = load_vehicle(HIL)
    flight = read_flight(GIMBAL_FLIGHT)
    out = Simulation(make_parameters({}), vehicle=vehicle).run(
        4.0, 400.0, flight=flight, changes=[(2.0, {'fault_frequency_scale': 1.5}),
                                            (3.0, {'fault_frequency_scale': 1.0})])
    assert check_columns_equal_readings(out.extra, out.imu, out.time_s) > 3000


def test_a_bag_keeps_the_vehicles_order_of_imus(tmp_path, capsys):
    vehicle = load_vehicle(HIL)
    order = [s.name for s in vehicle.sensors]
    assert order != sorted(order)   # imu_fwd before imu_aft
    bag = tmp_path / 'bag'
    assert cli.main(['simulate', '--vehicle', str(HIL), '--duration', '0.2', '--rate', '100',
                     '--out', str(bag)]) == 0
    capsys.readouterr()
    run = read_bag_run(bag)
    assert list(run.imu) == order
    assert _sensors(run) == order
