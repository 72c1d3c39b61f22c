# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The node's outputs as packed CDR (the lockstep frame path), without DDS.

The packers (FixedLayout.packer), the node's JointState layouts for recorded commands and the
serialized ``/clock`` give exactly the bytes of rclpy's ``serialize_message`` with its padding
zeroed, so a recording and a subscriber see what they saw before; the Recorder writes what is
queued on its own poll and zeroes rclpy's padding on its thread.
"""

import random
import time

from lv_aeroelastic.ros.lockstep import CLOCK_CDR
from lv_aeroelastic.ros.node import Runtime
from lv_aeroelastic.storage import cdr_layouts, messages
from lv_aeroelastic.storage.bags import BagWriter, read_bag, Recorder
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

JOINT = 'sensor_msgs/msg/JointState'


def text(rng, n):
    return ''.join(rng.choice('abcdefg_\u00e9') for _ in range(rng.randint(0, n)))


def rclpy_bytes(msg, type_name):
    return messages.zero_padding(type_name, serialize_message(msg))


def random_joint_state(rng):
    n = rng.randint(0, 4)
    msg = JointState(name=[text(rng, 9) for _ in range(n)],
                     position=[rng.uniform(-1e3, 1e3) for _ in range(rng.choice([0, n, 2]))],
                     velocity=[rng.random() for _ in range(rng.choice([0, n]))],
                     effort=[rng.random() for _ in range(rng.choice([0, n, 1]))])
    msg.header.frame_id = text(rng, 11)
    msg.header.stamp.sec = rng.randint(-3, 2 ** 31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 999_999_999)
    return msg


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_joint_state_packer_gives_rclpy_bytes():
    rng = random.Random(14)
    for _ in range(200):
        msg = random_joint_state(rng)
        counts = (len(msg.position), len(msg.velocity), len(msg.effort))
        pack = cdr_layouts.joint_layout(msg.header.frame_id, msg.name, counts).packer()
        values = [*msg.position, *msg.velocity, *msg.effort]
        assert pack(stamp_ns(msg.header.stamp), values) == rclpy_bytes(msg, JOINT)
    # the default layout: one position, velocity and effort per joint (bending_mode)
    msg = JointState(name=['bending_1', 'bending_2'], position=[1.0, 2.0],
                     velocity=[3.0, 4.0], effort=[5.0, float('nan')])
    msg.header.frame_id = 'bending_mode'
    pack = cdr_layouts.joint_layout('bending_mode', msg.name).packer()
    assert pack(0, [1.0, 2.0, 3.0, 4.0, 5.0, float('nan')]) == rclpy_bytes(msg, JOINT)


def test_imu_packer_gives_rclpy_bytes():
    rng = random.Random(7)
    for _ in range(100):
        gyro_var, accel_var = rng.random() * 1e-4, rng.random() * 1e-2
        frame_id = text(rng, 12)
        msg = Imu()
        msg.header.frame_id = frame_id
        msg.orientation_covariance[0] = -1.0
        for k in (0, 4, 8):
            msg.angular_velocity_covariance[k] = gyro_var
            msg.linear_acceleration_covariance[k] = accel_var
        w = [rng.uniform(-5, 5) for _ in range(3)]
        a = [rng.uniform(-50, 50) for _ in range(3)]
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = w
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = a
        t_ns = rng.randint(0, 10 ** 12)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        layout = cdr_layouts.imu_layout(frame_id,
                                        cdr_layouts.imu_covariances(gyro_var, accel_var))
        assert layout.packer()(t_ns, w + a) == rclpy_bytes(msg, 'sensor_msgs/msg/Imu')


def test_clock_bytes():
    for t_ns in (0, 2_500_000, 12_345_678_901_234):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        assert CLOCK_CDR.pack(messages.HEADER, *divmod(t_ns, 1_000_000_000)) == \
            serialize_message(msg)


def test_parse_joint_state_reads_what_rclpy_reads():
    """The raw gimbal_command path: rclpy's bytes read back to rclpy's fields, or refused."""
    rng = random.Random(15)
    for _ in range(300):
        msg = random_joint_state(rng)
        data = serialize_message(msg)
        got = cdr_layouts.parse_joint_state(data)
        assert got.stamp_ns == stamp_ns(msg.header.stamp)
        assert (got.frame_id, list(got.name)) == (msg.header.frame_id, list(msg.name))
        for field in ('position', 'velocity', 'effort'):
            assert list(getattr(got, field)) == list(getattr(msg, field))
        cut = rng.randrange(len(data))   # cut anywhere: refused with ValueError, or (cut in
        try:                             # the tail past the last field) read the same
            short = cdr_layouts.parse_joint_state(data[:cut])
        except ValueError:
            continue
        assert short == got
    for bad in (b'', b'\x00\x01\x00\x00', b'\x00\x07\x00\x00' + bytes(40),
                b'\x00\x01\x00\x00' + bytes(8) + b'\x02\x00\x00\x00ab' + bytes(30),
                b'\x00\x01\x00\x00' + bytes(8) + b'\x01\x00\x00\x00\x00\x00\x00\x00'
                + b'\xff\xff\xff\x7f' + bytes(16)):
        try:
            cdr_layouts.parse_joint_state(bad)
        except ValueError:
            continue
        raise AssertionError(f'{bad!r} was read as a JointState')


def test_parse_joint_state_big_endian():
    """CDR_BE (header 00 00): the same fields as its little-endian twin."""
    import struct
    body = struct.pack('>iII', 7, 9, 2) + b'a\x00' + bytes(2) + struct.pack('>II', 1, 5) + \
        b'main\x00' + bytes(3) + struct.pack('>I', 1) + bytes(4) + struct.pack('>d', 0.25) + \
        struct.pack('>II', 0, 0)
    got = cdr_layouts.parse_joint_state(b'\x00\x00\x00\x00' + body)
    assert got == (7_000_000_009, 'a', ('main',), (0.25,), (), ())


def test_imu_and_clock_read_from_their_bytes():
    """The example flight software's raw reading: the stamp and rates rclpy would give."""
    rng = random.Random(16)
    for _ in range(200):
        msg = Imu()
        msg.header.frame_id = text(rng, 13)
        msg.header.stamp.sec = rng.randint(0, 2 ** 31 - 1)
        msg.header.stamp.nanosec = rng.randint(0, 999_999_999)
        w = msg.angular_velocity
        w.x, w.y, w.z = (rng.uniform(-9, 9) for _ in range(3))
        msg.linear_acceleration.y = rng.uniform(-9, 9)
        msg.angular_velocity_covariance[4] = rng.random()
        data = serialize_message(msg)
        assert cdr_layouts.imu_angular_velocity(data) == (stamp_ns(msg.header.stamp),
                                                          (w.x, w.y, w.z))
        for cut in (3, 15, len(data) - 8 * 23 - 1):   # inside the header, the text, the rates
            try:
                cdr_layouts.imu_angular_velocity(data[:cut])
            except ValueError:
                continue
            raise AssertionError(f'an Imu cut at {cut} was read')
        t_ns = stamp_ns(msg.header.stamp)
        clock = Clock()
        clock.clock = msg.header.stamp
        assert cdr_layouts.clock_ns(serialize_message(clock)) == t_ns
    for bad in (b'', b'\x00\x01\x00', b'\x00\x06\x00\x00' + bytes(8)):
        try:
            cdr_layouts.clock_ns(bad)
        except ValueError:
            continue
        raise AssertionError(f'{bad!r} was read as a Clock')


class _Commands(Runtime):
    """The Runtime's command recording alone (no node: _joint_payload needs its cache)."""

    def __init__(self):
        self._joint_packers = {}


def test_recorded_commands_packed_by_their_layout():
    rng = random.Random(3)
    runtime = _Commands()
    for _ in range(100):
        msg = random_joint_state(rng)
        data = runtime._joint_payload(msg)
        assert data is None or data == rclpy_bytes(msg, JOINT)
    assert any(pack is not None for pack in runtime._joint_packers.values())
    assert len(runtime._joint_packers) <= 64


def test_recorder_zeroes_rclpy_padding_on_its_thread(tmp_path):
    clean = messages.encode(JOINT, {'header': {'stamp': {'sec': 1, 'nanosec': 2},
                                               'frame_id': 'ab'},
                                    'name': ['abc'], 'position': [0.5], 'velocity': [],
                                    'effort': []})
    # frame_id 'ab' ends at byte 19 (4 header, 8 stamp, 4 length, 'ab' and NUL): one byte
    # of padding before the uint32 count of names, where Fast-CDR may leave anything
    dirty = bytearray(clean)
    dirty[19] = 0xAB
    assert messages.zero_padding(JOINT, bytes(dirty)) == clean != bytes(dirty)
    writer = BagWriter(tmp_path / 'bag')
    recorder = Recorder(writer, flush_interval_s=0.05)
    recorder.add_topic('/gimbal_command', JOINT, {'history': 'keep_last'})
    recorder.write('/gimbal_command', bytes(dirty), 1_000_000_002, padding=JOINT)
    recorder.write('/gimbal_command', clean, 1_000_000_003)
    deadline = time.monotonic() + 5   # the writer's own poll takes them
    while recorder.written < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert recorder.written == 2 and recorder.backlog() == 0
    recorder.close()
    payloads = [data for _, _, _, data in read_bag(tmp_path / 'bag').messages]
    assert payloads == [clean, clean]
