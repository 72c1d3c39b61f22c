# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
CDR payloads of the lv_aeroelastic topics without rclpy (offline bags).

A message is a plain dict; :func:`encode` writes it as ROS 2 does on the wire and in bags:
plain CDR (XCDR1), little-endian, after the 4-byte encapsulation header ``00 01 00 00``
(CDR_LE, no options). Each primitive is aligned to its own size (1, 2, 4 or 8 bytes)
relative to the first byte after the header; a string is a uint32 length counting a
terminating NUL, the UTF-8 bytes and the NUL; a sequence is a uint32 count and its elements
(no padding when it is empty); a fixed array is its elements; a nested message is its
fields in order. Padding bytes are zero. The encoders are built from the same ``ros2msg``
text that goes into the bag's schema (:func:`msgdefs.definition`), each section parsed by
rosidl's own ``.msg`` parser (``rosidl_adapter``), so a schema and its payloads cannot drift
apart. A field left out of the dict takes the ``.msg`` default, else zero, empty or false.

Compared with rclpy's ``serialize_message`` (rmw_fastrtps, Fast-CDR 2.2): the same bytes at
the same offsets, but Fast-CDR leaves alignment padding uninitialized (heap leftovers where
this writes zeros), and its payload length is the type support's computed size, which can
exceed what it wrote: an empty sequence of 8-byte elements still counts its alignment (an
empty ``effort`` makes a JointState 4 bytes longer) and a message under 4 bytes is rounded
up to 4 (``std_msgs/UInt8``: 8 bytes, here 5). Those trailing bytes hold no field; rosbags'
strict reader refuses such rclpy payloads ("CDR message size mismatch"), these it reads.
The project's messages, with their one-element arrays, have rclpy's length exactly.
"""

from __future__ import annotations

import functools
import struct

from rosidl_adapter.parser import parse_message_string

from . import msgdefs, topics as interface

HEADER = b'\x00\x01\x00\x00'
_FORMATS = {'bool': '?', 'byte': 'B', 'char': 'B', 'uint8': 'B', 'int8': 'b',
            'int16': 'h', 'uint16': 'H', 'int32': 'i', 'uint32': 'I', 'int64': 'q',
            'uint64': 'Q', 'float32': 'f', 'float64': 'd'}
_PAD = tuple(bytes(n) for n in range(8))
_U32 = struct.Struct('<I')
_FLOAT64 = struct.Struct('<4sd')   # header + the one double, aligned at offset 0


class EncodeError(ValueError):
    """A value that does not fit its field, named by its path in the message."""


# Alignment: offsets count from the byte after the 4-byte header and len(buf) includes it,
# so an n-byte primitive (n a power of two) needs (4 - len(buf)) & (n - 1) zero bytes first.


def _octet(value) -> int:
    # rclpy holds a byte field as bytes of length 1, a dict may hold an int
    return value[0] if isinstance(value, (bytes, bytearray)) else value


def _string_writers(bound):
    """Return (writer of one string, writer of n strings)."""
    def one(buf, value):
        data = value.encode()
        if bound is not None and len(value) > bound:
            raise ValueError(f'{len(value)} characters, at most {bound} allowed')
        buf += _PAD[-len(buf) & 3]
        buf += _U32.pack(len(data) + 1)
        buf += data
        buf += b'\x00'

    def many(buf, values):
        for value in values:
            one(buf, value)
    return one, many


def _primitive_writers(base: str, bound=None):
    """Return (writer of one value, writer of n values) of a primitive type."""
    if base == 'string':
        return _string_writers(bound)
    if base not in _FORMATS:
        raise EncodeError(f'field type {base} is not supported by this CDR writer')
    code = _FORMATS[base]
    single = struct.Struct('<' + code)
    mask = single.size - 1
    pack = struct.pack

    if code == 'B':
        def one(buf, value):
            buf += single.pack(_octet(value))

        def many(buf, values):
            buf += values if isinstance(values, (bytes, bytearray)) else bytes(map(_octet, values))
        return one, many

    def one(buf, value):
        buf += _PAD[(4 - len(buf)) & mask]
        buf += single.pack(value)

    def many(buf, values):
        if len(values):
            buf += _PAD[(4 - len(buf)) & mask]
            buf += pack(f'<{len(values)}{code}', *values)
    return one, many


def _field_writer(field, complex_writer):
    """Return a writer ``(buf, value)`` of one field of the definition."""
    kind = field.type
    if kind.is_primitive_type():
        one, many = _primitive_writers(kind.type, kind.string_upper_bound)
    else:
        one = complex_writer(f'{kind.pkg_name}/msg/{kind.type}')

        def many(buf, values):
            for value in values:
                one(buf, value)
    if not kind.is_array:
        return one
    if kind.is_fixed_size_array():
        length = kind.array_size

        def fixed(buf, values):
            if len(values) != length:
                raise ValueError(f'{len(values)} elements, exactly {length} required')
            many(buf, values)
        return fixed
    bound = kind.array_size  # upper bound of a bounded sequence, else None
    count = _U32.pack

    def sequence(buf, values):
        if bound is not None and len(values) > bound:
            raise ValueError(f'{len(values)} elements, at most {bound} allowed')
        buf += _PAD[-len(buf) & 3]
        buf += count(len(values))
        many(buf, values)
    return sequence


def _default(field):
    kind = field.type
    if field.default_value is not None:
        return field.default_value
    if kind.is_fixed_size_array():
        if kind.is_primitive_type():
            zero = '' if kind.type == 'string' else False if kind.type == 'bool' else 0
            return [zero] * kind.array_size
        return [{}] * kind.array_size
    if kind.is_array:
        return []
    if not kind.is_primitive_type():
        return {}
    return '' if kind.type == 'string' else False if kind.type == 'bool' else 0


class _Compiler:
    """Writers of one ``ros2msg`` definition's types, keyed by ``pkg/msg/Type``."""

    def __init__(self, type_name: str):
        full = msgdefs.definition(type_name)
        self.texts = {}
        for name, text in msgdefs.sections(full).items():
            self.texts[msgdefs.normalize(name or type_name)] = text
        self.writers = {}

    def writer(self, name: str):
        if name in self.writers:
            return self.writers[name]
        if name not in self.texts:
            raise EncodeError(f'{name} is used but not defined in the ros2msg definition')
        ops = []

        def write(buf, message):
            if not isinstance(message, dict):
                raise EncodeError(f'{name}: expected a dict, got {message!r}')
            if not message.keys() <= names:
                unknown = ', '.join(sorted(map(str, message.keys() - names)))
                raise EncodeError(f'{name} has no field {unknown} (fields: '
                                  f'{", ".join(op[0] for op in ops)})')
            try:
                for field, default, op in ops:
                    op(buf, message.get(field, default))
            except EncodeError as err:
                raise EncodeError(f'{field}.{err}') from None
            except (struct.error, TypeError, ValueError, AttributeError, OverflowError) as err:
                value = message.get(field, default)
                raise EncodeError(f'{field} of {name} = {value!r}: {err}') from None
        self.writers[name] = write
        package, _, short = name.partition('/msg/')
        spec = parse_message_string(package, short, self.texts[name])
        if not spec.fields:
            # rosidl gives an empty message one uint8 member (structure_needs_at_least_one_member)
            ops.append(('structure_needs_at_least_one_member', 0,
                        _primitive_writers('uint8')[0]))
        for field in spec.fields:
            ops.append((field.name, _default(field), _field_writer(field, self.writer)))
        names = frozenset(op[0] for op in ops)
        return write


@functools.lru_cache(maxsize=None)
def encoder(type_name: str):
    """CDR encoder for ``pkg/msg/Type`` (or ``pkg/Type``): dict -> bytes."""
    name = msgdefs.normalize(type_name)
    write = _Compiler(name).writer(name)

    def encode_one(message: dict) -> bytes:
        buf = bytearray(HEADER)
        try:
            write(buf, message)
        except EncodeError as err:
            raise EncodeError(f'{name}: {err}') from None
        return bytes(buf)
    return encode_one


def encode(type_name: str, message: dict) -> bytes:
    """Encode ``message`` (a dict of the fields, nested messages as dicts) as ``type_name``."""
    return encoder(type_name)(message)


def stamp(t_ns: int) -> dict:
    """builtin_interfaces/Time from nanoseconds (nanosec in [0, 1e9) also before 0)."""
    return {'sec': t_ns // 1_000_000_000, 'nanosec': t_ns % 1_000_000_000}


def float64(value: float) -> bytes:
    """std_msgs/Float64: 12 bytes, packed directly (the offline writer calls it per sample)."""
    return _FLOAT64.pack(HEADER, value)


def string(text: str) -> bytes:
    """std_msgs/String."""
    return encoder(interface.STRING)({'data': text})


def joint_state(t_ns: int, frame_id: str, z: float, v: float, xi: float) -> bytes:
    """sensor_msgs/JointState of the bending mode: position z, velocity z', effort xi."""
    return encoder(interface.JOINT_STATE)({
        'header': {'stamp': stamp(t_ns), 'frame_id': frame_id},
        'name': (interface.JOINT_NAME,), 'position': (z,), 'velocity': (v,),
        'effort': (xi,)})


def diagnostic_array(t_ns: int, level: int, name: str, message: str, values: dict) -> bytes:
    """diagnostic_msgs/DiagnosticArray with one status."""
    return encoder(interface.DIAGNOSTIC_ARRAY)({
        'header': {'stamp': stamp(t_ns), 'frame_id': ''},
        'status': [{'level': level, 'name': name, 'message': message,
                    'hardware_id': 'lv_aeroelastic',
                    'values': [{'key': k, 'value': v} for k, v in values.items()]}]})


def _vector3(values) -> dict:
    x, y, z = values
    return {'x': x, 'y': y, 'z': z}


def imu(t_ns: int, frame_id: str, angular_velocity, linear_acceleration,
        angular_velocity_covariance, linear_acceleration_covariance,
        orientation_covariance) -> bytes:
    """
    sensor_msgs/Imu without an orientation estimate.

    Rates in rad/s and accelerations in m/s^2 about/along the x, y, z axes of ``frame_id``
    (REP 103); covariances are 9 values, row major. The orientation is left at the ``.msg``
    default (0, 0, 0, 1); REP 145 says a sensor without one sets
    ``orientation_covariance[0] = -1``, which is the caller's to pass.
    """
    return encoder(interface.IMU)({
        'header': {'stamp': stamp(t_ns), 'frame_id': frame_id},
        'orientation_covariance': orientation_covariance,
        'angular_velocity': _vector3(angular_velocity),
        'angular_velocity_covariance': angular_velocity_covariance,
        'linear_acceleration': _vector3(linear_acceleration),
        'linear_acceleration_covariance': linear_acceleration_covariance})


def wrench_stamped(t_ns: int, frame_id: str, force, torque) -> bytes:
    """geometry_msgs/WrenchStamped: force (N) and torque (N m) along/about ``frame_id``'s axes."""
    return encoder(interface.WRENCH_STAMPED)({
        'header': {'stamp': stamp(t_ns), 'frame_id': frame_id},
        'wrench': {'force': _vector3(force), 'torque': _vector3(torque)}})


def flow_state_text(active: bool, sides: str) -> str:
    """Return the ``flow_state`` topic's text, e.g. ``regime:active A:changed B:nominal``."""
    return f'regime:{"active" if active else "inactive"} {sides}'


def zero_padding(type_name: str, payload: bytes) -> bytes:
    """
    Return a JointState or Imu CDR payload with its alignment padding zeroed.

    Fast-CDR (rclpy's ``serialize_message``) leaves the padding before an 8-byte field as it
    found the buffer (and may return bytes past the message's end), so two serializations of
    one message may differ in those bytes only.
    Zeroed (as :func:`encode` writes them) the bytes are a function of the values alone: the
    same run records the same bytes, in lockstep too (docs/node.md, "Recording"). Other types
    are returned as given.
    """
    if type_name not in (interface.JOINT_STATE, interface.IMU):
        return payload
    raw = bytearray(payload)
    pos = 4

    def align(n):
        nonlocal pos
        pad = (-(pos - 4)) % n
        raw[pos:pos + pad] = bytes(pad)
        pos += pad

    def u32():
        nonlocal pos
        align(4)
        value = int.from_bytes(raw[pos:pos + 4], 'little')
        pos += 4
        return value

    pos += 8                  # header.stamp: int32 sec, uint32 nanosec
    length = u32()            # header.frame_id: length (with its NUL), bytes
    pos += length
    if type_name == interface.IMU:
        align(8)              # then 37 doubles: orientation, vectors and covariances
        pos += 37 * 8
    else:
        for _ in range(u32()):    # name: strings
            length = u32()        # (u32 moves pos: not ``pos += u32()``)
            pos += length
        for _ in range(3):        # position, velocity, effort: float64 sequences
            count = u32()
            if count:
                align(8)
                pos += 8 * count
    return bytes(raw[:pos])   # and without the buffer's tail past the message
