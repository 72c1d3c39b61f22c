# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Fixed-layout CDR payloads: Float64, JointState and Imu messages built and parsed by numpy.

A message whose strings are fixed has a fixed size: a template from :mod:`.messages` with the
stamp and the float64 fields patched in, for whole arrays at once (the bag writer's payloads,
the bag reader's fast path). :func:`parse_joint_state` reads one JointState of any layout
(the node's ``gimbal_command``, taken as CDR bytes), :func:`imu_angular_velocity` an Imu's
stamp and rates (the example flight software's reading).
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from . import topics as interface


class FixedLayout:
    """
    CDR payloads of a fixed-size message, built for whole arrays at once by numpy.

    A message's size is fixed once its strings are: a template, with the header stamp and
    ``count`` float64 fields patched in.

    The template and the field offsets come from :mod:`messages` itself (a message encoded
    with sentinel values; each sentinel must occur exactly once), and the construction checks
    that a patched payload equals the encoder's bytes, so the two cannot drift apart.
    """

    SEC, NSEC = 0x5EC0A5B1, 0x0A5B5EC1   # sentinel stamp: int32 seconds, nanoseconds < 1e9

    def __init__(self, encode, count: int):
        self.encode, self.count = encode, count
        sentinels = [1e-300 * (1.0 + 0.1234567891 * (k + 1)) for k in range(count)]
        template = encode(self.SEC * 10 ** 9 + self.NSEC, sentinels)
        names, formats, offsets = ['sec', 'nsec'], ['<i4', '<u4'], []
        patterns = [struct.pack('<i', self.SEC), struct.pack('<I', self.NSEC)] + \
            [struct.pack('<d', s) for s in sentinels]
        for pattern in patterns:
            if template.count(pattern) != 1:
                raise RuntimeError('FixedLayout: a sentinel is not unique in the template')
            offsets.append(template.index(pattern))
        names += [f'v{k}' for k in range(count)]
        formats += ['<f8'] * count
        self.size = len(template)
        self.dtype = np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                               'itemsize': self.size})
        self.template = np.frombuffer(template, dtype=np.uint8)
        varying = np.zeros(self.size, dtype=bool)
        for offset, pattern in zip(offsets, patterns):
            varying[offset:offset + len(pattern)] = True
        self.constant = ~varying
        check_t, check_v = 1_234_567_890_123, [0.5 + k for k in range(count)]
        if self.payloads(np.array([check_t]), np.array([check_v]))[0] != \
                encode(check_t, check_v):
            raise RuntimeError('FixedLayout: patched payload differs from the encoder')

    def payload_array(self, t_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
        """One payload per row as an (n, size) uint8 array: stamps ``t_ns``, ``values``."""
        n = len(t_ns)
        raw = np.tile(self.template, n)
        rec = raw.view(self.dtype)
        t_ns = np.asarray(t_ns, dtype=np.int64)
        rec['sec'] = t_ns // 1_000_000_000
        rec['nsec'] = t_ns % 1_000_000_000
        values = np.asarray(values, dtype=np.float64).reshape(n, self.count)
        for k in range(self.count):
            rec[f'v{k}'] = values[:, k]
        return raw.reshape(n, self.size)

    def packer(self):
        """
        Return ``pack(t_ns, values) -> bytes``: one payload from Python numbers (the node).

        One ``struct`` call over the whole payload, the template's constant bytes as ``s``
        fields between the stamp and the float64 ones: the same bytes as :meth:`payloads`
        (and the encoder) at about a microsecond a message, for the live node's one sample
        per topic per tick.
        """
        fields = self.dtype.fields
        varying = sorted([(fields['sec'][1], 'i', 'sec'), (fields['nsec'][1], 'I', 'nsec')] +
                         [(fields[f'v{k}'][1], 'd', k) for k in range(self.count)])
        template = self.template.tobytes()
        fmt, args, at, slot = '<', [], 0, {}
        for offset, code, name in varying:
            if offset > at:
                fmt += f'{offset - at}s'
                args.append(template[at:offset])
            fmt += code
            slot[name] = len(args)
            args.append(0)
            at = offset + struct.calcsize(code)
        if at < len(template):
            fmt += f'{len(template) - at}s'
            args.append(template[at:])
        runs = []   # [first arg, end arg, first value, end value]: adjacent doubles
        for k in range(self.count):
            if runs and slot[k] == runs[-1][1]:
                runs[-1][1] += 1
                runs[-1][3] += 1
            else:
                runs.append([slot[k], slot[k] + 1, k, k + 1])
        whole = struct.Struct(fmt).pack
        sec, nsec = slot['sec'], slot['nsec']

        def pack(t_ns: int, values) -> bytes:
            row = args.copy()
            row[sec], row[nsec] = divmod(t_ns, 1_000_000_000)
            for lo, hi, a, b in runs:
                row[lo:hi] = values[a:b]
            return whole(*row)
        check_t, check_v = 1_234_567_890_123, [0.25 + k for k in range(self.count)]
        if pack(check_t, check_v) != self.encode(check_t, check_v):
            raise RuntimeError('FixedLayout: packed payload differs from the encoder')
        return pack

    def payloads(self, t_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
        """One payload per row: stamps ``t_ns`` (int64), ``values`` (n, count)."""
        return self.payload_array(t_ns, values).view(f'V{self.size}').ravel().tolist()

    def parse(self, payloads: list[bytes]):
        """(t_ns, values (n, count)) of payloads of this exact layout, else None."""
        n = len(payloads)
        raw = np.frombuffer(b''.join(payloads), dtype=np.uint8)
        if raw.size != n * self.size:
            return None
        table = raw.reshape(n, self.size)
        if n and not np.array_equal(table[:, self.constant],
                                    np.broadcast_to(self.template[self.constant],
                                                    (n, int(self.constant.sum())))):
            return None
        rec = raw.view(self.dtype)
        t_ns = rec['sec'].astype(np.int64) * 1_000_000_000 + rec['nsec'].astype(np.int64)
        values = np.column_stack([rec[f'v{k}'] for k in range(self.count)]) if n else \
            np.empty((0, self.count))
        return t_ns, values


_FLOAT64 = np.dtype([('h', 'V4'), ('v', '<f8')])


def float64_array(values: np.ndarray) -> np.ndarray:
    """std_msgs/Float64 payloads as an (n, 12) uint8 array: ``00 01 00 00``, the double."""
    from . import messages
    rec = np.empty(len(values), dtype=_FLOAT64)
    rec['h'] = np.void(messages.HEADER)
    rec['v'] = values
    return rec.view(np.uint8).reshape(len(values), 12)


def float64_payloads(values: np.ndarray) -> list[bytes]:
    """std_msgs/Float64 payloads: the CDR header ``00 01 00 00`` then the 8-byte double."""
    return float64_array(values).view('V12').ravel().tolist()


def parse_float64(payloads: list[bytes]) -> np.ndarray | None:
    """Values of std_msgs/Float64 payloads, or None if any is not the 12-byte CDR_LE form."""
    from . import messages
    raw = b''.join(payloads)
    if len(raw) != 12 * len(payloads):
        return None
    rec = np.frombuffer(raw, dtype=_FLOAT64)
    if rec.size and not (rec['h'] == np.void(messages.HEADER)).all():
        return None
    return rec['v'].copy()


def joint_layout(frame_id: str, names, counts: tuple[int, int, int] | None = None
                 ) -> FixedLayout:
    """
    ``bending_mode`` JointState: position, velocity, effort of each joint (in that order).

    ``counts``: the lengths of position, velocity and effort if not one each per name (a
    gimbal_command has positions only).
    """
    from . import messages
    names = tuple(names)
    n = len(names)
    a, b, c = counts if counts is not None else (n, n, n)

    def encode(t_ns, v):
        return messages.encode(interface.JOINT_STATE, {
            'header': {'stamp': messages.stamp(t_ns), 'frame_id': frame_id}, 'name': names,
            'position': list(v[:a]), 'velocity': list(v[a:a + b]),
            'effort': list(v[a + b:a + b + c])})
    return FixedLayout(encode, a + b + c)


def command_layout(names) -> FixedLayout:
    """
    ``gimbal_command`` JointState: one commanded position per engine, no velocity or effort.

    As flight_software_example publishes it (empty frame_id), so a re-recorded command has
    the recorded bytes.
    """
    from . import messages
    names = tuple(names)

    def encode(t_ns, v):
        return messages.encode(interface.JOINT_STATE, {
            'header': {'stamp': messages.stamp(t_ns), 'frame_id': ''}, 'name': names,
            'position': list(v)})
    return FixedLayout(encode, len(names))


def imu_covariances(gyro_variance: float, accel_variance: float) -> tuple[list, list, list]:
    """
    (angular velocity, linear acceleration, orientation) covariances of sensor_msgs/Imu.

    The per-sample white-noise variances on the diagonals, as the message's comment asks
    ("if all you know is the variance of each measurement ... along the diagonal"), and
    ``orientation_covariance[0] = -1``: no orientation estimate.
    """
    gyro = [0.0] * 9
    accel = [0.0] * 9
    for k in (0, 4, 8):
        gyro[k], accel[k] = float(gyro_variance), float(accel_variance)
    return gyro, accel, [-1.0] + [0.0] * 8


def imu_layout(frame_id: str, covariances) -> FixedLayout:
    """sensor_msgs/Imu of one sensor: angular velocity x, y, z then linear acceleration."""
    from . import messages

    def encode(t_ns, v):
        return messages.imu(t_ns, frame_id, v[0:3], v[3:6], *covariances)
    return FixedLayout(encode, 6)


def wrench_layout(frame_id: str, plane: str) -> FixedLayout:
    """
    geometry_msgs/WrenchStamped of one load station: values (bending moment, shear).

    The pair goes where :func:`~.topics.wrench_axes` puts it for the bending ``plane``; the
    other four components are 0.
    """
    from . import messages
    at_m, at_v = interface.wrench_axes(plane)

    def encode(t_ns, v):
        six = [0.0] * 6
        six[at_m], six[at_v] = v[0], v[1]
        return messages.wrench_stamped(t_ns, frame_id, six[0:3], six[3:6])
    return FixedLayout(encode, 2)


class JointStateFields(NamedTuple):
    """The fields of one sensor_msgs/JointState, as :func:`parse_joint_state` reads them."""

    stamp_ns: int
    frame_id: str
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple


_STAMP = {b'\x01': struct.Struct('<iII'), b'\x00': struct.Struct('>iII')}
_COUNT = {b'\x01': struct.Struct('<I'), b'\x00': struct.Struct('>I')}
_TIME = {b'\x01': struct.Struct('<iI'), b'\x00': struct.Struct('>iI')}


def parse_joint_state(data: bytes) -> JointStateFields:
    """
    Read a sensor_msgs/JointState from its CDR bytes (as rclpy delivers with ``raw=True``).

    Plain CDR (XCDR1) either endianness, as :mod:`.messages` describes it: alignment counted
    from the byte after the 4-byte header, strings with their NUL, sequences as a count and
    the elements (float64 ones 8-aligned once not empty). Bytes past the message are allowed
    (Fast-CDR's computed size can exceed what it wrote). ValueError for anything else: a
    header that is not plain CDR, a truncated message, a string without its NUL or not UTF-8.
    About 3 us where rclpy's deserialization to a message object takes 17.
    """
    try:
        return _joint_state(data)
    except struct.error:   # a count or a length past the end
        raise ValueError('a JointState cut short') from None


def _joint_state(data: bytes) -> JointStateFields:
    end = len(data)
    kind = data[1:2]
    if end < 16 or data[0] != 0 or kind not in _STAMP or data[2:4] != b'\x00\x00':
        raise ValueError('not a plain-CDR JointState (header or length)')
    sec, nanosec, length = _STAMP[kind].unpack_from(data, 4)
    count_of = _COUNT[kind].unpack_from
    pos = 16

    def text(pos: int, length: int) -> str:
        if length < 1 or pos + length > end or data[pos + length - 1] != 0:
            raise ValueError('a JointState string is cut or lacks its NUL')
        return data[pos:pos + length - 1].decode()

    frame_id = text(pos, length)
    pos += length
    pos += -(pos - 4) & 3
    (count,) = count_of(data, pos)
    pos += 4
    if count > (end - pos) // 4:   # each string takes 4 bytes at least
        raise ValueError('a JointState name count past its bytes')
    names = []
    for _ in range(count):
        pos += -(pos - 4) & 3
        (length,) = count_of(data, pos)
        names.append(text(pos + 4, length))
        pos += 4 + length
    arrays = []
    double = '<d' if kind == b'\x01' else '>d'
    for _ in range(3):   # position, velocity, effort
        pos += -(pos - 4) & 3
        (count,) = count_of(data, pos)
        pos += 4
        if count:
            pos += -(pos - 4) & 7
            if pos + 8 * count > end:
                raise ValueError('a JointState array past its bytes')
            arrays.append(struct.unpack_from(f'{double[0]}{count}d', data, pos))
            pos += 8 * count
        else:
            arrays.append(())
    return JointStateFields(sec * 1_000_000_000 + nanosec, frame_id, tuple(names), *arrays)


_VECTOR = {b'\x01': struct.Struct('<3d'), b'\x00': struct.Struct('>3d')}
#: sensor_msgs/Imu after its header: orientation (4 doubles) and its covariance (9), then
#: angular_velocity (3), its covariance (9), linear_acceleration (3), its covariance (9)
IMU_RATES_AT = 13 * 8
IMU_BODY = 37 * 8


def imu_angular_velocity(data: bytes) -> tuple[int, tuple[float, float, float]]:
    """
    Return (stamp ns, angular_velocity x, y, z) of a sensor_msgs/Imu from its CDR bytes.

    The layout of :func:`parse_joint_state`'s docstring: the stamp, the frame_id string,
    then 37 float64 8-aligned. ValueError if the bytes are not a plain-CDR Imu.
    """
    kind = data[1:2]
    if len(data) < 16 or data[0] != 0 or kind not in _STAMP or data[2:4] != b'\x00\x00':
        raise ValueError('not a plain-CDR Imu (header or length)')
    sec, nanosec, length = _STAMP[kind].unpack_from(data, 4)
    body = 16 + length
    body += -(body - 4) & 7
    if length < 1 or body + IMU_BODY > len(data):
        raise ValueError('an Imu cut short')
    return sec * 1_000_000_000 + nanosec, _VECTOR[kind].unpack_from(data, body + IMU_RATES_AT)


def clock_ns(data: bytes) -> int:
    """Return the stamp (ns) of a rosgraph_msgs/Clock from its CDR bytes (as ``/clock`` has it)."""
    time = _TIME.get(data[1:2])
    if len(data) < 12 or data[0] != 0 or time is None:
        raise ValueError('not a plain-CDR Clock')
    sec, nanosec = time.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec
