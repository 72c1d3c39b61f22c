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
# the modules that once named Mach and angle of attack themselves (issue 14 item 0)
READERS = ['ros/node.py', 'ros/replay.py', 'cli.py', 'storage/run_bag.py',
           'storage/run_bag_read.py']


def test_rows():
    names = [spec.name for spec in inputs.INPUTS]
    assert names == ['mach', 'angle_of_attack', 'gimbal_command', 'faults', 'rigid_imu']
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
