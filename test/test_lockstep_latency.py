# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Sensor latency in a live lockstep run (docs/model.md 11), with real nodes over DDS.

The node delivers the reading sampled at s at the first frame t_j >= s + latency; the example
flight software, told the latency, answers each frame from the readings delivered by then.
So the command of frame t_j is gain times the gyro reading stamped t_j - latency, exactly,
and frames before the first delivery are answered with the held command 0; the readings are
recorded at their delivery times.
"""

import sys

from lv_aeroelastic.storage.bags import read_bag
from lv_aeroelastic.storage.cdr_layouts import imu_angular_velocity
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.storage.flights import read_bag_commands
import pytest
from ros_helpers import ROOT
import yaml

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100  (tools/hil.py: the bench's own functions)

pytestmark = pytest.mark.ros
LAYER = 'ros'   # its nodes start in tools/hil.py, where test/suite_layers.py does not look
LATENCY_NS = 12_500_000   # five 400 Hz frames
DURATION = 1.0


def test_the_flight_software_sees_each_reading_exactly_the_latency_later(tmp_path):
    data = load_vehicle_mapping(hil.VEHICLE)
    data['sensors'][0]['latency_s'] = LATENCY_NS * 1e-9
    assert data['sensors'][0]['name'] == 'imu_fwd'
    vehicle = tmp_path / 'latency.yaml'
    vehicle.write_text(yaml.safe_dump(data))
    bag = tmp_path / 'run'
    fsw = hil.fsw_args(hil.GAIN, None) + ['-p', f'imu_latency_s:={LATENCY_NS * 1e-9}']
    hil.run_lockstep(bag, hil.node_args(vehicle, hil.FLIGHT, DURATION, bag), fsw, timeout=300)
    contents = read_bag(bag)
    assert contents.complete
    readings = {}
    for topic, log_ns, _, payload in contents.messages:
        if topic == '/imu/imu_fwd':
            stamp, rates = imu_angular_velocity(payload)
            assert log_ns == stamp + LATENCY_NS   # recorded at its delivery
            readings[stamp] = rates[1]
    _, commands, stamps = read_bag_commands(bag, 0)
    frame_ns = int(1e9 / hil.FRAME_HZ)
    assert stamps.size >= DURATION * hil.FRAME_HZ
    assert stamps.tolist() == [k * frame_ns for k in range(stamps.size)]   # one per frame
    for stamp, command in zip(stamps.tolist(), commands['main'].tolist()):
        if stamp < LATENCY_NS:
            assert command == 0.0, stamp   # no reading delivered yet: the held command
        else:
            assert command == hil.GAIN * readings[stamp - LATENCY_NS], stamp
    assert max(abs(c) for c in commands['main'].tolist()) > 0.0
