# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Lockstep outputs go onto DDS only while subscribed, and nothing changes for it.

aeroelastic_node in lockstep with flight_software_example, real processes over DDS. A
subscriber the node's graph knows of at frame 0 (the test starts the flight software, without
which frame 0 cannot begin, once the listener is matched) gets every frame's sample of the
outputs it takes (the node skips the publish of an output nobody subscribes to, as gz-sim
does, and then records it after ``/clock``); and the recording is the same bits with that
subscriber and without.
"""

from pathlib import Path
import struct
import sys
import time

from lv_aeroelastic.storage.bags import read_bag
import pytest
from ros_helpers import Listener, relative_topic, ROOT, start, stop

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100

pytestmark = pytest.mark.ros
DURATION = 1.0
FRAMES = int(DURATION * hil.FRAME_HZ) + 1
OUTPUTS = ('/displacement', '/force', '/envelope', '/amplitude', '/bending_mode',
           '/fairing_deflection', '/flow_state', '/imu/imu_fwd', '/imu/imu_aft',
           '/gimbal_state', '/gimbal_command', '/mach', '/angle_of_attack', '/faults')


def lockstep_run(bag: Path, subscriptions=()) -> str:
    """Run the lockstep node and the example; frame 0 once ``subscriptions`` are matched."""
    node = start('lv_aeroelastic.ros.node', *hil.node_args(hil.VEHICLE, hil.FLIGHT, DURATION,
                                                           bag))
    fsw = None
    try:
        # the node cannot begin before a gimbal_command publisher: the flight software
        # starts once the node's outputs have matched the listener (known to its graph)
        deadline = time.monotonic() + 60
        while not all(sub.get_publisher_count() for sub in subscriptions):
            assert time.monotonic() < deadline, 'the listener never matched the node'
            time.sleep(0.05)
        fsw = start('lv_aeroelastic.ros.flight_software_example',
                    *hil.fsw_args(hil.GAIN, None))
        node.wait(timeout=120)
    finally:
        out = stop(node)
        if fsw is not None:
            stop(fsw)
    assert bag.exists(), out
    return out


def recorded(bag: Path) -> list:
    contents = read_bag(bag)
    assert contents.complete
    return [(relative_topic(topic), log_ns, data) for topic, log_ns, _, data
            in contents.messages if relative_topic(topic) in OUTPUTS]


def test_a_known_subscriber_gets_every_frame_and_the_bag_is_the_same(tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    listener = Listener('lockstep_outputs_listener')
    try:
        subs = (listener.listen(Float64, 'displacement', qos=2 * FRAMES),
                listener.listen(JointState, 'gimbal_state', qos=2 * FRAMES))
        lockstep_run(tmp_path / 'watched', subs)
        listener.wait_for('gimbal_state', FRAMES, timeout=10)
        displacement = [msg.data for _, msg in listener.got('displacement')]
        gimbal = listener.got('gimbal_state')
    finally:
        listener.close()
    assert len(displacement) == FRAMES and len(gimbal) == FRAMES   # none lost, none twice
    period_ns = int(1e9 / hil.FRAME_HZ)
    stamps = [msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
              for _, msg in gimbal]
    assert stamps == [j * period_ns for j in range(FRAMES)]   # on the frame grid
    watched = recorded(tmp_path / 'watched')
    # what the subscriber got is what was recorded
    bag_displacement = [data for topic, _, data in watched if topic == '/displacement']
    assert displacement == [struct.unpack('<d', data[4:])[0] for data in bag_displacement]
    # without subscribers the outputs are recorded after /clock: the same bits, same order
    lockstep_run(tmp_path / 'unwatched')
    assert recorded(tmp_path / 'unwatched') == watched
