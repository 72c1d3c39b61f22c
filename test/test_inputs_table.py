# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The inputs table (storage/inputs.py): one row per input, and every layer reads it."""

import math
from pathlib import Path
import re

from lv_aeroelastic.errors import InputError
from lv_aeroelastic.storage import inputs
import pytest

ROOT = Path(__file__).resolve().parent.parent / 'lv_aeroelastic'
# the modules that read Mach and angle of attack: through the table, never by name
READERS = ['ros/node.py', 'ros/replay.py', 'cli.py', 'storage/run_bag.py',
           'storage/run_bag_read.py']


def test_rows():
    names = [spec.name for spec in inputs.INPUTS]
    assert names == ['mach', 'angle_of_attack', 'gimbal_command', 'faults', 'rigid_imu',
                     'altitude', 'dynamic_pressure']
    assert len({spec.topic for spec in inputs.INPUTS}) == len(names)
    assert inputs.GIMBAL_COMMAND.type_name == 'sensor_msgs/msg/JointState'
    # lockstep applies a command from its stamp; Float64 inputs have none, so none in lockstep
    assert inputs.GIMBAL_COMMAND.live == (inputs.Applied.ARRIVAL, inputs.Applied.STAMP)
    assert inputs.MACH.live[1] is None and inputs.ANGLE_OF_ATTACK.live[1] is None
    assert inputs.RIGID_IMU.topic_of('imu_fwd') == 'imu/imu_fwd/rigid'
    assert inputs.FAULTS.qos(True)['durability'] == 'transient_local'
    assert inputs.MACH.qos(True)['reliability'] == 'best_effort'
    assert inputs.MACH.qos(False)['reliability'] == 'reliable'
    assert inputs.GIMBAL_COMMAND.qos(True)['reliability'] == 'reliable'
    assert all(spec.offline for spec in inputs.INPUTS)


def test_flight_csv_header_and_units():
    assert inputs.flight_csv_header() == ('time_s', 'mach', 'aoa_deg')
    assert inputs.flight_csv_header(['main', 'vernier']) == (
        'time_s', 'mach', 'aoa_deg', 'gimbal_main_rad', 'gimbal_vernier_rad')
    assert inputs.to_topic_unit(inputs.ANGLE_OF_ATTACK, 180.0) == math.pi
    assert inputs.to_topic_unit(inputs.MACH, 0.9) == 0.9
    topics = inputs.flight_topics({'mach': 'ns/m'})
    assert topics == {'mach': 'ns/m', 'angle_of_attack': 'angle_of_attack'}


def test_checks_are_the_cores():
    from lv_aeroelastic.core.flow_state import check_aoa, check_mach
    assert inputs.MACH.check is check_mach and inputs.ANGLE_OF_ATTACK.check is check_aoa
    for value in (math.nan, math.inf, -0.1):
        with pytest.raises(InputError):
            inputs.MACH.check(value)


@pytest.mark.parametrize('names,positions,words', [
    (['main'], [0.1, 0.2], '1 names but 2 positions'),
    (['vernier'], [0.1], "'vernier' is not an engine"),
    (['main', 'main'], [0.1, 0.2], 'twice'),
    (['main'], [math.nan], 'not finite'),
    (['main'], [-math.inf], 'not finite'),
])
def test_gimbal_command_refusals(names, positions, words):
    with pytest.raises(InputError, match=words):
        inputs.check_gimbal_command(names, positions, ['main'])


def test_gimbal_command_accepted():
    assert inputs.check_gimbal_command(['main'], [0.01], ['main']) == {'main': 0.01}
    assert inputs.check_gimbal_command([], [], []) == {}  # a lockstep answer without engines


@pytest.mark.parametrize('module', READERS)
def test_no_input_literals_outside_the_table(module):
    path = ROOT / module
    if not path.exists():
        pytest.skip(f'{module} not in this tree')
    text = path.read_text()
    for literal in ("'mach'", "'angle_of_attack'", "'/mach'", "'/angle_of_attack'",
                    "'gimbal_command'"):
        assert literal not in text, f'{module} names {literal} itself'
    assert not re.search(r"create_subscription\(\s*Float64,\s*'", text)


def test_flight_csv_gimbal_columns_hold_from_their_row(tmp_path):
    """``gimbal_<engine>_rad`` after time_s,mach,aoa_deg: commands held from the row's time."""
    from lv_aeroelastic.core.flight import Flight
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from lv_aeroelastic.resources import config_dir
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.flights import read_flight
    import numpy as np
    path = tmp_path / 'commanded.csv'
    path.write_text(','.join(inputs.flight_csv_header(['main'])) + '\n'
                    '0.0,0.6,0.5,0.0\n0.5,0.6,0.5,0.01\n1.0,0.6,0.5,-0.02\n')
    flight = read_flight(path)
    assert list(flight.commands) == ['main']
    np.testing.assert_array_equal(flight.command_times, [0.0, 0.5, 1.0])
    vehicle = load_vehicle(config_dir() / 'vehicles' / 'hil_example.yaml')
    run = Simulation(make_parameters(), vehicle=vehicle, always_active=False).run(
        2.0, 100.0, flight=flight)
    # the same commands given by hand, as Flight arrays
    hand = Flight([0.0], [0.6], [math.radians(0.5)], commands={'main': [0.0, 0.01, -0.02]},
                  command_time_s=[0.0, 0.5, 1.0], source='hand')
    ref = Simulation(make_parameters(), vehicle=vehicle, always_active=False).run(
        2.0, 100.0, flight=hand)
    np.testing.assert_array_equal(run.extra['gimbal_main_rad'], ref.extra['gimbal_main_rad'])
    delta = run.extra['gimbal_main_rad']
    assert delta[run.time_s <= 0.5].max() == 0.0          # held at 0 until the second row
    # a 0.7-damped actuator overshoots by exp(-pi 0.7 / sqrt(1 - 0.49)) = 4.6 %
    assert 0.005 < delta[(run.time_s > 0.5) & (run.time_s <= 1.0)].max() <= 0.0105
    assert delta[-1] < -0.015                              # then toward -0.02


def test_simulate_out_records_gimbal_state(tmp_path):
    """A bag from ``simulate --out`` carries gimbal_state: delta, delta', T delta."""
    from lv_aeroelastic.resources import config_dir
    from lv_aeroelastic.storage.bags import Decoder, read_bag
    from lv_aeroelastic.storage.runfiles import read_run
    import numpy as np
    from ros_helpers import run_cli
    flight = tmp_path / 'commanded.csv'
    # below the rate limit (a rate-limited step at a flight row's time hangs h14c's solver
    # at this writing; reported)
    flight.write_text('time_s,mach,aoa_deg,gimbal_main_rad\n0.0,0.6,0.5,0.0\n0.2,0.6,0.5,0.002\n')
    vehicle = str(config_dir() / 'vehicles' / 'hil_example.yaml')
    run_cli('simulate', '--vehicle', vehicle, '--flight', str(flight), '--duration', '1',
            '--rate', '100', '--csv', str(tmp_path / 'run.csv'), '--out', str(tmp_path / 'bag'))
    csv, bag = read_run(tmp_path / 'run.csv'), read_run(tmp_path / 'bag')
    for column in ('gimbal_main_rad', 'gimbal_main_rate_rad_s'):
        np.testing.assert_array_equal(bag.extra[column], csv.extra[column])
    contents = read_bag(tmp_path / 'bag')
    decode = Decoder(contents)
    last = [decode(t, d) for t, _, _, d in contents.messages if t == '/gimbal_state'][-1]
    assert list(last.name) == ['main']
    assert last.effort[0] == 6.0e5 * last.position[0] and last.position[0] > 0.0019
