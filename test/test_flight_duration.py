# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
How long a flight lasts: to its last input, a Mach/AoA sample or a gimbal command.

``simulate --flight F`` without ``--duration`` runs that long; a recorded closed loop whose
commands go on after its last Mach sample is replayed to its last command.
"""

import math

from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.storage import messages
from lv_aeroelastic.storage.bags import BagWriter
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
from ros_helpers import CONFIG, run_cli

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'   # one engine, 'main'
QOS = {'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
       'durability': 'volatile'}


def test_duration_is_the_last_input_of_any_kind():
    rows = Flight([0.0, 1.0], [0.6, 0.6], [0.0, 0.0])
    assert rows.duration == 1.0
    later = Flight([0.0, 1.0], [0.6, 0.6], [0.0, 0.0], commands={'main': [0.0, 0.01, 0.0]},
                   command_time_s=[0.5, 1.5, 2.25])
    assert later.duration == 2.25
    earlier = Flight([0.0, 3.0], [0.6, 0.6], [0.0, 0.0], commands={'main': [0.01]},
                     command_time_s=[0.5])
    assert earlier.duration == 3.0
    # CSV commands share the rows' times
    csv = Flight([0.0, 2.0], [0.6, 0.6], [0.0, 0.0], commands={'main': [0.0, 0.01]})
    assert csv.duration == 2.0


def write_bag(folder, mach_s, command_s):
    """Write a bag as the node records one: Mach samples, gimbal commands going on later."""
    writer = BagWriter(folder)
    writer.set_origin(0)
    writer.add_topic('/mach', 'std_msgs/msg/Float64', QOS)
    writer.add_topic('/gimbal_command', 'sensor_msgs/msg/JointState', QOS)
    events = [(round(t * 1e9), 0) for t in mach_s] + [(round(t * 1e9), 1) for t in command_s]
    for t_ns, kind in sorted(events):
        if kind == 0:
            writer.write('/mach', messages.float64(0.6), t_ns)
        else:
            angle = 0.01 * math.sin(t_ns * 1e-9)
            writer.write('/gimbal_command', messages.encode('sensor_msgs/msg/JointState', {
                'header': {'stamp': messages.stamp(t_ns), 'frame_id': ''},
                'name': ['main'], 'position': [angle]}), t_ns)
    writer.close()


def test_simulate_a_bag_runs_to_its_last_command(tmp_path):
    bag = tmp_path / 'closed_loop'
    write_bag(bag, [0.0, 0.5], np.arange(0.0, 2.0 + 1e-9, 0.1))
    flight = read_flight(bag)
    assert flight.time_s[-1] == 0.5 and flight.duration == 2.0
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(HIL), '--flight', str(bag), '--rate', '100',
            '--csv', str(csv))
    run = read_run(csv)
    assert run.time_s[-1] == 2.0 and run.time_s.size == 201
    # and the last commands were applied: the gimbal follows them after the last Mach row
    assert np.abs(run.extra['gimbal_main_rad'][run.time_s > 1.0]).max() > 5e-3
