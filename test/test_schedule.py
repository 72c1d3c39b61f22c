# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Schedules of the vehicle file (docs/model.md 11): parsing, lines of bad input, interpolation."""

import copy
import re
import subprocess
import sys

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.schedule import schedule_from_mapping
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle
import numpy as np
import pytest
import yaml

VEHICLE = {
    'fairing_station': 'fairing',
    'flow': {'force_n': 4000.0, 'critical_deflection_m': 0.002, 'flow_lag_s': 0.01},
    'modes': [{'name': 'bending_1', 'frequency_hz': 2.0, 'damping_ratio': 0.01,
               'shape': {'fairing': 1.0, 'imu': 0.5, 'gimbal': 0.9},
               'slope': {'fairing': 0.1, 'imu': 0.2, 'gimbal': -0.1}}],
    'sensors': [{'name': 'imu'}],
    'engines': [{'name': 'main', 'station': 'gimbal', 'thrust_n': 1e5,
                 'actuator': {'frequency_hz': 15.0, 'damping_ratio': 0.7,
                              'rate_limit_deg_s': 20.0, 'position_limit_deg': 5.0}}],
}
SCHEDULE = {'time_s': [0.0, 10.0, 30.0], 'update_rate_hz': 1.0,
            'modes': {'bending_1': {'frequency_hz': [2.0, 3.0, 5.0],
                                    'shape': {'imu': [0.5, 0.6, 0.4]}}},
            'engines': {'main': {'thrust_n': [1e5, 2e5, 2e5]}}}


def scheduled(schedule=None):
    data = copy.deepcopy(VEHICLE)
    data['schedule'] = copy.deepcopy(schedule or SCHEDULE)
    return data


def test_values_are_linear_between_rows_and_held_at_the_ends():
    s = vehicle_from_mapping(scheduled()).schedule
    assert s.names == ('modes.bending_1.frequency_hz', 'modes.bending_1.shape.imu',
                       'engines.main.thrust_n')
    # by hand: 2 + 5/10 = 2.5; 3 + 2 * 10/20 = 4; held before 0 and after 30
    np.testing.assert_allclose(s.at([5.0, 20.0, -1.0, 40.0])[:, 0], [2.5, 4.0, 2.0, 5.0])
    np.testing.assert_allclose(s.at(25.0), [4.5, 0.45, 2e5])
    times, values = s.arrays()
    assert times.tolist() == [0.0, 10.0, 30.0] and values.shape == (3, 3)


def test_piecewise_values_are_those_at_each_intervals_midpoint():
    s = vehicle_from_mapping(scheduled()).schedule
    t, v = s.piecewise(0.0, 3.0)
    assert t.tolist() == [0.0, 1.0, 2.0]
    np.testing.assert_allclose(v[:, 0], [2.05, 2.15, 2.25])   # f at 0.5, 1.5, 2.5 s
    # flight time = t + 4.5: the row at 10 s falls at t = 5.5 and cuts the interval [5, 6)
    t, v = s.piecewise(0.0, 7.0, offset_s=4.5)
    assert t.tolist() == [0, 1, 2, 3, 4, 5, 5.5, 6]
    np.testing.assert_allclose(v[5:, 0], [2.975, 3.025, 3.0 + 0.1 * 0.5 * 2.25 / 1.125])
    # a span starting inside an interval keeps that whole interval's midpoint
    t, v = s.piecewise(0.25, 2.0)
    assert t.tolist() == [0.25, 1.0]
    np.testing.assert_allclose(v[:, 0], [2.05, 2.15])


BAD = [
    ({'time_s': [0.0, 10.0, 10.0]}, 'time_s[2] = 10 does not increase strictly'),
    ({'modes': {'bending_1': {'frequency_hz': [2.0, 3.0]}}}, 'has 2 values but time_s has 3'),
    ({'modes': {'bending_9': {'frequency_hz': [2.0, 3.0, 4.0]}}}, "no mode 'bending_9'"),
    ({'modes': {'bending_1': {'shape': {'nose': [1, 1, 1]}}}}, "no station 'nose'"),
    ({'engines': {'aux': {'thrust_n': [1, 1, 1]}}}, "no engine 'aux'"),
    ({'modes': {'bending_1': {'frequency_hz': [2.0, 0.0, 4.0]}}}, '(must be positive)'),
    ({'modes': {'bending_1': {'generalized_mass_kg': [1.0, -1.0, 4.0]}}}, '(must be positive)'),
    ({'modes': {'bending_1': {'damping_ratio': [0.01, float('nan'), 0.01]}}}, 'is not finite'),
    ({'update_rate_hz': 0.0}, 'update_rate_hz = 0.0 is outside'),
]


@pytest.mark.parametrize('change,reason', BAD)
def test_bad_schedules_are_refused_with_line_and_key(tmp_path, change, reason):
    schedule = {'time_s': [0.0, 10.0, 30.0], **change}
    data = scheduled(schedule)
    with pytest.raises(ParameterError, match='schedule.*' + re.escape(reason)):
        vehicle_from_mapping(data)
    path = tmp_path / 'v.yaml'
    path.write_text(yaml.safe_dump(data, default_flow_style=False, sort_keys=False))
    with pytest.raises(ParameterError) as err:
        load_vehicle(path)
    text = str(err.value)
    assert reason in text and text.startswith(f'vehicle file {path} line ')
    line = int(text.split(' line ')[1].split(':')[0])
    key = [k for k in ('bending_9', 'nose', 'aux', 'generalized_mass', 'damping_ratio',
                       'update_rate_hz', 'frequency_hz', 'time_s') if k in str(change)][0]
    # the line named holds the key or one of its values (a list item below the key)
    lines = path.read_text().splitlines()
    around = '\n'.join(lines[max(0, line - 5):line])
    assert key in around, (text, around)


def test_a_row_is_named_by_its_own_line_in_the_yaml(tmp_path):
    path = tmp_path / 'v.yaml'
    text = yaml.safe_dump(scheduled({'time_s': [0.0, 10.0, 30.0], 'modes': {
        'bending_1': {'frequency_hz': [2.0, -3.0, 4.0]}}}), default_flow_style=False)
    path.write_text(text)
    number = text.splitlines().index('      - -3.0') + 1
    with pytest.raises(ParameterError, match=f'line {number}: .*frequency_hz\\[1\\] = -3'):
        load_vehicle(path)


def test_a_schedule_csv_beside_the_vehicle_file(tmp_path):
    data = copy.deepcopy(VEHICLE)
    data['schedule'] = {'file': 'modes.csv', 'update_rate_hz': 50.0}
    (tmp_path / 'v.yaml').write_text(yaml.safe_dump(data))
    (tmp_path / 'modes.csv').write_text(
        'time_s,bending_1.frequency_hz,bending_1.slope.imu,main.thrust_n\n'
        '0,2.0,0.2,1e5\n20,4.0,0.3,2e5\n')
    s = load_vehicle(tmp_path / 'v.yaml').schedule
    assert s.update_rate_hz == 50.0
    assert s.names == ('modes.bending_1.frequency_hz', 'modes.bending_1.slope.imu',
                       'engines.main.thrust_n')
    np.testing.assert_allclose(s.at(5.0), [2.5, 0.225, 1.25e5])
    (tmp_path / 'modes.csv').write_text('time_s,bending_1.frequency_hz\n0,2.0\n20,-4.0\n')
    with pytest.raises(ParameterError, match=r'modes.csv line 3: bending_1.frequency_hz'):
        load_vehicle(tmp_path / 'v.yaml')
    (tmp_path / 'modes.csv').write_text('time_s,bending_1.frequency_hz\n0,2.0\n20,x\n')
    with pytest.raises(ParameterError, match=r"modes.csv line 3: bending_1.frequency_hz = 'x'"):
        load_vehicle(tmp_path / 'v.yaml')
    (tmp_path / 'modes.csv').write_text('time_s,bending_7.frequency_hz\n0,2.0\n')
    with pytest.raises(ParameterError, match=r"line 1: .*'bending_7' is no mode or engine"):
        load_vehicle(tmp_path / 'v.yaml')


def test_carried_bytes_read_their_schedule_csv_beside_the_path_as_given(tmp_path):
    """A recording carries the vehicle file's bytes, not its CSV: read beside the path given."""
    data = copy.deepcopy(VEHICLE)
    data['schedule'] = {'file': 'modes.csv'}
    carried = yaml.safe_dump(data).encode()
    (tmp_path / 'modes.csv').write_text('time_s,bending_1.frequency_hz\n0,2.0\n20,4.0\n')
    path = tmp_path / 'gone.yaml'   # the vehicle file itself need not exist any more
    np.testing.assert_allclose(load_vehicle(path, carried).schedule.at(10.0), [3.0])
    (tmp_path / 'modes.csv').unlink()
    with pytest.raises(ParameterError) as err:
        load_vehicle(path, carried)
    assert re.fullmatch(r'cannot read schedule file \S*modes.csv: .*', str(err.value))


def test_the_ascent_example_is_simulated_and_swept(tmp_path):
    import pyarrow.parquet as pq
    path = config_dir() / 'vehicles' / 'ascent_example.yaml'
    vehicle = load_vehicle(path)
    f = vehicle.schedule.at([0.0, 72.0, 140.0])[:, 0]
    np.testing.assert_allclose(f * 2 * np.pi, [16.5, 18.9, 31.8], atol=0.01)  # Greensite's
    run = Simulation(make_parameters({'flight_time_offset_s': 72.0}), vehicle=vehicle).run(
        0.5, 100.0)
    # the frequency in force: the schedule at the midpoint of each 10 ms update interval
    mid = 72.0 + (np.floor(run.time_s * 100.0 + 1e-9) + 0.5) / 100.0
    np.testing.assert_allclose(run.extra['frequency_bending_1_hz'],
                               np.interp(mid, [60.0, 72.0, 80.0], [2.928, 3.008, 3.119]),
                               rtol=1e-12)
    # sweeps run it in the batch kernel (its schedule source: test_batch_schedule)
    spec = tmp_path / 'sweep.yaml'
    spec.write_text(f'base: {{vehicle: {path}, set: {{flight_time_offset_s: 50.0}}}}\n'
                    'cases: 2\nafter_exit_s: 0.2\n'
                    'flight: {mach_start: 0.84, mach_end: 0.97, acceleration_g: 3.0}\n')
    out = tmp_path / 'out'
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', 'sweep', str(spec), '--out',
                           str(out), '--workers', '1', '--no-plot', '--no-progress'],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rows = pq.read_table(out / 'cases.parquet').to_pylist()
    assert {(r['status'], r['solver'], r['scalar_reason']) for r in rows} == {
        ('ok', 'batch', None)}


def test_schedule_from_mapping_is_pure():
    class M:
        name, shape, slope = 'm', {'x': 1.0}, {'x': 0.0}
    s = schedule_from_mapping({'time_s': [1.0], 'modes': {'m': {'frequency_hz': [3.0]}}}, [M])
    assert s.at(0.0).tolist() == [3.0] and s.update_rate_hz == 100.0
