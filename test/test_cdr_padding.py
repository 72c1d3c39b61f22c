# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Recorded JointState and Imu bytes are a function of their values (zeroed CDR padding)."""

import random

from lv_aeroelastic.storage import messages
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState


def random_text(rng, n):
    return ''.join(rng.choice('abcdefg_') for _ in range(rng.randint(0, n)))


def test_zero_padding_gives_the_encoders_bytes():
    """Against the project's own CDR encoder (zero padding), on random layouts."""
    rng = random.Random(1)
    for _ in range(300):
        names = [random_text(rng, 13) or 'x' for _ in range(rng.randint(0, 4))]
        fid = random_text(rng, 11)
        n = len(names)
        pos = [rng.random() for _ in range(n)]
        vel = [rng.random() for _ in range(rng.choice([0, n]))]
        eff = [rng.random() for _ in range(rng.choice([0, n]))]
        js = JointState(name=names, position=pos, velocity=vel, effort=eff)
        js.header.frame_id = fid
        js.header.stamp.sec, js.header.stamp.nanosec = rng.randint(0, 99999), 7
        ref = messages.encode('sensor_msgs/msg/JointState', {
            'header': {'stamp': {'sec': js.header.stamp.sec, 'nanosec': 7}, 'frame_id': fid},
            'name': names, 'position': pos, 'velocity': vel, 'effort': eff})
        assert messages.zero_padding('sensor_msgs/msg/JointState',
                                     serialize_message(js)) == ref
        imu = Imu()
        imu.header.frame_id = fid
        imu.angular_velocity.y = rng.random()
        ref = messages.imu(0, fid, [0, imu.angular_velocity.y, 0], [0, 0, 0], [0.0] * 9,
                           [0.0] * 9, [0.0] * 9)
        assert messages.zero_padding('sensor_msgs/msg/Imu', serialize_message(imu)) == ref


def test_other_types_unchanged():
    assert messages.zero_padding('std_msgs/msg/Float64', b'\x00\x01\x00\x00abcdefgh') == \
        b'\x00\x01\x00\x00abcdefgh'
