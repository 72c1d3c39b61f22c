# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Bag schemas as Foxglove resolves them, and CDR payloads as rclpy and rosbags read them.

The schema checks use a resolver written here, independent of ``msgdefs``: it splits a
``ros2msg`` schema at its 80-``=`` lines and looks every complex field type of every
definition up by exact name among the ``MSG:`` lines, by ROS 2 rules (``pkg/Type`` must
match ``MSG: pkg/Type``; an unqualified ``Type`` inside package ``pkg`` means ``pkg/Type``;
no ``Header`` special case, which is ROS 1's). It also applies Foxglove's own rule
(``@foxglove/rosmsg`` ``findTypeByName`` with ``ros2: true``: the first ``MSG:`` name that
ends with the field type, ``/Type`` for an unqualified one; it has no ``Header`` special
case either and treats ``builtin_interfaces/Time``/``Duration`` as built-in types, which the
strict rule still requires to be present, as rosbag2 writes them). ``mcap_ros2`` is lenient
(it matches by package and last name), so it is a decoder here, not a judge.

The CDR checks compare :mod:`lv_aeroelastic.storage.messages` with rclpy (Fast-CDR) and
rosbags on random messages generated from rclpy's own type descriptions. Values must come
back exactly (bit for bit): encoding a float64 or float32 is lossless.
"""

import dataclasses
import importlib
import random
import re
import time

from ament_index_python.packages import get_package_share_directory
from lv_aeroelastic.storage import messages
from lv_aeroelastic.storage.bags import BagWriter
from lv_aeroelastic.storage.topics import OUTPUT_QOS
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from ros_helpers import CONFIG, relative_topic, run_cli, start, stop
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosidl_parser.definition import (AbstractGenericString, AbstractNestedType, Array,
                                      BoundedSequence, BoundedString, NamespacedType)

SEPARATOR = '=' * 80
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
# types @foxglove/rosmsg (buildRos2Type.ts) does not look up among the MSG: lines
FOXGLOVE_BUILTIN = {'time', 'duration', 'builtin_interfaces/Time',
                    'builtin_interfaces/Duration', 'builtin_interfaces/msg/Time',
                    'builtin_interfaces/msg/Duration'}
# a .msg line: type, optional string bound, optional array suffix, name, then a constant
# (= value), a default value or nothing
LINE = re.compile(r'^(?P<type>[A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z][A-Za-z0-9_]*)*)'
                  r'(?:<=\d+)?(?:\[(?:<=)?\d*\])?\s+(?P<name>[A-Za-z0-9_]+)(?P<rest>.*)$')
FIELD_NAME = re.compile(r'^[a-z](?:_?[a-z0-9]+)*$')        # foxglove's rules
CONSTANT_NAME = re.compile(r'^[A-Z](?:_?[A-Z0-9]+)*$')

# What rosbag2_cpp's LocalMessageDefinitionSource writes after the top-level definition:
# the dependencies as the fields name them, depth first, each definition's in sorted order.
EXPECTED_MSG_LINES = {
    'std_msgs/msg/Float64': [],
    'std_msgs/msg/String': [],
    'sensor_msgs/msg/JointState': ['std_msgs/Header', 'builtin_interfaces/Time'],
    'diagnostic_msgs/msg/DiagnosticArray': ['diagnostic_msgs/DiagnosticStatus',
                                            'diagnostic_msgs/KeyValue', 'std_msgs/Header',
                                            'builtin_interfaces/Time'],
    'sensor_msgs/msg/Imu': ['geometry_msgs/Quaternion', 'geometry_msgs/Vector3',
                            'std_msgs/Header', 'builtin_interfaces/Time'],
    'rosgraph_msgs/msg/Clock': ['builtin_interfaces/Time'],
}
PROJECT_TYPES = list(EXPECTED_MSG_LINES)
# more types, for the primitives, arrays and nestings the project's types do not have
# (byte[], bool[], int64[], float32, int8, uint16, uint64, Duration, fixed arrays of messages)
COVERAGE_TYPES = ['rcl_interfaces/msg/ParameterValue', 'visualization_msgs/msg/Marker',
                  'sensor_msgs/msg/NavSatFix', 'sensor_msgs/msg/BatteryState',
                  'std_msgs/msg/Int8MultiArray', 'std_msgs/msg/UInt64', 'std_msgs/msg/Int16',
                  'std_msgs/msg/Empty', 'geometry_msgs/msg/PoseWithCovarianceStamped']
VEHICLE = str(CONFIG / 'default_vehicle.yaml')
STORE = get_typestore(Stores.ROS2_JAZZY)


# strict resolver ---------------------------------------------------------------------------
def split_schema(schema_name: str, text: str) -> list[tuple[str, str, list[str]]]:
    """[(MSG name or '' for the top level, package, lines)] of a ros2msg schema."""
    sections = [('', schema_name.split('/')[0], [])]
    lines = text.split('\n')
    i = 0
    while i < len(lines):
        line = lines[i]
        if line == SEPARATOR:
            header = lines[i + 1] if i + 1 < len(lines) else ''
            assert header.startswith('MSG: '), f'delimiter not followed by "MSG: ": {header!r}'
            name = header[len('MSG: '):]
            sections.append((name, name.split('/')[0], []))
            i += 2
            continue
        assert not line.strip().startswith('=='), f'a delimiter that is not 80 "=": {line!r}'
        sections[-1][2].append(line)
        i += 1
    return sections


def parse_fields(lines: list[str]):
    """Yield (type, name, is_constant) of the field and constant lines of one definition."""
    for line in lines:
        # no type recorded here has a string constant holding '#'
        stripped = line.split('#', 1)[0].strip()
        if not stripped:
            continue
        match = LINE.match(stripped)
        assert match, f'cannot parse line {line!r}'
        constant = match['rest'].lstrip().startswith('=')
        name_rule = CONSTANT_NAME if constant else FIELD_NAME
        assert name_rule.match(match['name']), f'Foxglove refuses the name in {line!r}'
        yield match['type'], match['name'], constant


def resolve(schema_name: str, text: str) -> dict[str, dict[str, str]]:
    """
    Resolve every complex field type of every definition by exact name; fail if any is not.

    Returns ``{definition: {field: MSG name}}`` ('' is the top-level definition).
    """
    sections = split_schema(schema_name, text)
    names = [name for name, _, _ in sections[1:]]
    assert len(set(names)) == len(names), f'{schema_name}: repeated MSG lines {names}'
    graph, used = {}, set()
    for section, package, lines in sections:
        resolved = graph.setdefault(section, {})
        for type_name, field, constant in parse_fields(lines):
            if type_name in PRIMITIVES:
                continue
            where = f'{schema_name}: field {field} of {section or "the top level"}'
            assert not constant, f'{where}: a constant of message type {type_name}'
            assert type_name.count('/') <= 1, f'{where}: {type_name} is not pkg/Type'
            target = type_name if '/' in type_name else f'{package}/{type_name}'
            assert target in names, (f'{where} has type {type_name}: no "MSG: {target}" '
                                     f'line (MSG lines: {names})')
            if type_name not in FOXGLOVE_BUILTIN:
                suffix = type_name if '/' in type_name else f'/{type_name}'
                found = [name for name in names if name.endswith(suffix)]
                assert found and found[0] == target, \
                    f'{where}: Foxglove finds {found[:1]} for {type_name}, not {target}'
            resolved[field] = target
            used.add(target)
    assert used == set(names), f'{schema_name}: MSG sections no field uses: {set(names) - used}'
    return graph


def installed_msg(name: str) -> str:
    package, _, short = name.replace('/msg/', '/').partition('/')
    with open(f'{get_package_share_directory(package)}/msg/{short}.msg') as stream:
        return stream.read()


# decoded values as plain Python ------------------------------------------------------------
def plain(value):
    """Plain dicts, lists and numbers of an rclpy, rosbags or mcap_ros2 message."""
    if hasattr(value, 'get_fields_and_field_types'):                  # rclpy
        return {k: plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value):                                # rosbags
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith('__') and not CONSTANT_NAME.match(f.name)
                and f.name != 'structure_needs_at_least_one_member'}  # rclpy hides it
    if hasattr(value, '_full_text'):                                   # mcap_ros2
        return {k: plain(getattr(value, k)) for k in type(value).__slots__}
    if isinstance(value, (bytes, bytearray)):
        # rclpy holds a byte field as bytes of length 1 (no bag type has a byte[] field)
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return [plain(v) for v in value]
    return value


def message_class(name: str):
    package, _, short = name.partition('/msg/')
    return getattr(importlib.import_module(f'{package}.msg'), short)


INT_RANGES = {'int8': 8, 'int16': 16, 'int32': 32, 'int64': 64}
TEXT = 'abcxyz_ /éµ'


def random_value(slot, rnd: random.Random):
    """Return a random value for an rclpy field of type ``slot`` (rosidl_parser.definition)."""
    if isinstance(slot, AbstractNestedType):
        if isinstance(slot, Array):
            n = slot.size
        else:
            top = slot.maximum_size if isinstance(slot, BoundedSequence) else 3
            n = rnd.randint(0, top)       # 0 included: an empty sequence has no padding
        return [random_value(slot.value_type, rnd) for _ in range(n)]
    if isinstance(slot, AbstractGenericString):
        top = slot.maximum_size if isinstance(slot, BoundedString) else 12
        return ''.join(rnd.choice(TEXT) for _ in range(rnd.randint(0, top)))
    if isinstance(slot, NamespacedType):
        return random_message(message_class('/'.join(slot.namespaces + [slot.name])), rnd)
    kind = slot.typename
    if kind == 'boolean':
        return rnd.random() < 0.5
    if kind == 'octet':
        # rosbags reads a ROS 2 byte (an unsigned octet) as int8, as ROS 1 defined it, so
        # values over 127 are left to test_octets_are_unsigned
        return bytes([rnd.randint(0, 127)])
    if kind == 'double':
        return rnd.choice([rnd.uniform(-1e6, 1e6), rnd.uniform(-1, 1) * 1e-300, -0.0, 1.5])
    if kind == 'float':
        return float(np.float32(rnd.uniform(-1e6, 1e6)))
    if kind.startswith('uint'):
        return rnd.randint(0, 2 ** int(kind[4:]) - 1)
    bits = INT_RANGES[kind]
    return rnd.randint(-2 ** (bits - 1), 2 ** (bits - 1) - 1)


def random_message(cls, rnd: random.Random):
    msg = cls()
    for name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, name, random_value(slot, rnd))
    return msg


# bags ---------------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def offline_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp('schemas') / 'offline'
    run_cli('simulate', '--params', 'config/default_vehicle.yaml', '--flight', 'default',
            '--duration', '3', '--rate', '200', '--out', str(folder))
    return folder


@pytest.fixture(scope='module')
def live_bag(tmp_path_factory):
    """Two seconds of the node's own recording (rclpy-serialized payloads), ended by SIGINT."""
    folder = tmp_path_factory.mktemp('schemas') / 'live'
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p',
                 f'record_path:={folder}')
    mcap_file = folder / f'{folder.name}_0.mcap'
    deadline = time.monotonic() + 30
    while not (mcap_file.exists() and mcap_file.stat().st_size > 0):
        assert time.monotonic() < deadline and node.poll() is None, stop(node)
        time.sleep(0.05)
    time.sleep(2.0)
    out = stop(node)
    assert 'recording closed' in out, out
    return folder


@pytest.fixture(scope='module')
def every_type_bag(tmp_path_factory):
    """Every type the project records or will record (Imu, Clock), written offline."""
    folder = tmp_path_factory.mktemp('schemas') / 'every_type'
    writer = BagWriter(folder)
    topics = {'/imu': 'sensor_msgs/msg/Imu', '/clock': 'rosgraph_msgs/msg/Clock',
              '/bending_mode': 'sensor_msgs/msg/JointState', '/displacement':
              'std_msgs/msg/Float64', '/flow_state': 'std_msgs/msg/String',
              '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
    for topic, type_name in topics.items():
        writer.add_topic(topic, type_name, OUTPUT_QOS)
    rnd = random.Random(3)
    for i in range(50):
        t = 1_700_000_000_000_000_000 + i * 1_000_003
        w = [rnd.uniform(-1, 1) for _ in range(3)]
        a = [rnd.uniform(-20, 20) for _ in range(3)]
        writer.write('/imu', messages.imu(t, 'imu_link', w, a, [1e-4] * 9, [0.01] * 9,
                                          [-1.0] + [0.0] * 8), t)
        writer.write('/clock', messages.encode('rosgraph_msgs/msg/Clock',
                                               {'clock': messages.stamp(t)}), t)
        writer.write('/bending_mode', messages.joint_state(t, 'b' * (i % 9), w[0], w[1],
                                                           w[2]), t)
        writer.write('/displacement', messages.float64(a[0]), t)
        writer.write('/flow_state', messages.string(TEXT[:i % 12]), t)
        writer.write('/diagnostics', messages.diagnostic_array(
            t, i % 4, 'lv', 'ok', {f'k{j}': 'v' * j for j in range(i % 3)}), t)
    writer.close()
    return folder


def bag_schemas(folder):
    with open(next(folder.glob('*.mcap')), 'rb') as stream:
        summary = make_reader(stream).get_summary()
    # the live node records in its test's namespace (test/ros_helpers.py)
    return {relative_topic(c.topic): summary.schemas[c.schema_id]
            for c in summary.channels.values()}


BAGS = ['offline_bag', 'live_bag', 'every_type_bag']


@pytest.mark.parametrize('bag', BAGS)
def test_every_schema_resolves_strictly(bag, request):
    """Foxglove's failure was 'Expected 1 top level type definition for std_msgs/Header'."""
    folder = request.getfixturevalue(bag)
    schemas = bag_schemas(folder)
    assert {'/bending_mode', '/diagnostics'} <= set(schemas)
    for topic, schema in schemas.items():
        assert schema.encoding == 'ros2msg'
        text = schema.data.decode()
        graph = resolve(schema.name, text)
        # rosbag2's layout byte for byte: the installed .msg files, verbatim, framed as
        # LocalMessageDefinitionSource frames them
        deps = EXPECTED_MSG_LINES[schema.name]
        assert text == installed_msg(schema.name) + ''.join(
            f'\n{SEPARATOR}\nMSG: {dep}\n{installed_msg(dep)}' for dep in deps), topic
        if schema.name == 'diagnostic_msgs/msg/DiagnosticArray':
            assert graph[''] == {'header': 'std_msgs/Header',
                                 'status': 'diagnostic_msgs/DiagnosticStatus'}
            assert graph['diagnostic_msgs/DiagnosticStatus'] == {
                'values': 'diagnostic_msgs/KeyValue'}
        # rosbags parses the schema into the same types as its own Jazzy store
        for name, definition in get_types_from_msg(text, schema.name).items():
            assert definition == STORE.fielddefs[name], name


def decode_all(folder):
    """{topic: [(log time, plain message)]} by mcap_ros2, rosbags (two ways) and rclpy."""
    decoded = {'mcap_ros2': {}, 'rosbags': {}, 'rosbags_schema': {}, 'rclpy': {}}
    with open(next(folder.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            decoded['mcap_ros2'].setdefault(channel.topic, []).append(
                (message.log_time, plain(msg)))
    own = get_typestore(Stores.EMPTY)      # types from the bag's schemas only
    with RosbagsReader(folder) as reader:
        for connection in reader.connections:
            own.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        for connection, stamp, raw in reader.messages():
            topic, kind = connection.topic, connection.msgtype
            decoded['rosbags'].setdefault(topic, []).append(
                (stamp, plain(STORE.deserialize_cdr(raw, kind))))
            decoded['rosbags_schema'].setdefault(topic, []).append(
                (stamp, plain(own.deserialize_cdr(raw, kind))))
            decoded['rclpy'].setdefault(topic, []).append(
                (stamp, plain(deserialize_message(raw, message_class(kind)))))
    for by_topic in decoded.values():
        for items in by_topic.values():
            items.sort(key=lambda item: item[0])   # stable: a topic's own order on ties
    return decoded


@pytest.mark.parametrize('bag', BAGS)
def test_every_message_decodes_alike(bag, request):
    decoded = decode_all(request.getfixturevalue(bag))
    reference = decoded.pop('mcap_ros2')
    short = {relative_topic(topic): items for topic, items in reference.items()}
    assert len(short['/bending_mode']) >= 50 and short['/diagnostics']
    for name, by_topic in decoded.items():
        assert by_topic.keys() == reference.keys(), name
        for topic, items in reference.items():
            assert by_topic[topic] == items, (name, topic)


# CDR -----------------------------------------------------------------------------------------
def assert_as_rclpy_writes(mine: bytes, msg, same_length: bool = False) -> int:
    """
    Our payload is rclpy's but for padding: return how many bytes rclpy writes beyond ours.

    Where the two differ, ours must hold 0 and rclpy's decoder must ignore the byte (set to
    0xA5, the message decodes the same); the bytes rclpy writes past our end must carry
    nothing (its payload cut to our length decodes to the same message).
    """
    cls = type(msg)
    theirs = serialize_message(msg)
    assert len(theirs) == len(mine) if same_length else len(theirs) >= len(mine)
    expected = plain(msg)
    assert plain(deserialize_message(mine, cls)) == expected
    for k in (k for k in range(len(mine)) if mine[k] != theirs[k]):
        assert mine[k] == 0, f'byte {k}: ours {mine[k]}, rclpy {theirs[k]}'
        flipped = bytearray(mine)
        flipped[k] = 0xA5
        assert plain(deserialize_message(bytes(flipped), cls)) == expected, \
            f'byte {k} differs from rclpy and is not padding'
    assert plain(deserialize_message(theirs[:len(mine)], cls)) == expected
    return len(theirs) - len(mine)


@pytest.mark.parametrize('type_name', PROJECT_TYPES + COVERAGE_TYPES)
def test_cdr_matches_rclpy_and_rosbags(type_name):
    """
    Random messages, 12 per type: the same values back from rclpy and rosbags, exactly.

    rclpy's serialize_message gives the same field bytes at the same offsets; it leaves
    alignment padding uninitialized (we write zeros) and its length is Fast-CDR's computed
    size, which can exceed the bytes written (an empty sequence of 8-byte elements still
    counts its alignment; a message under 4 bytes is rounded up to 4). So the tail past our
    length must carry nothing, and rosbags (which zero-pads) re-serializes our bytes exactly.
    """
    cls = message_class(type_name)
    rnd = random.Random(type_name)
    for _ in range(12):
        msg = random_message(cls, rnd)
        expected = plain(msg)
        mine = messages.encode(type_name, expected)
        assert mine[:4] == b'\x00\x01\x00\x00'
        from_rosbags = STORE.deserialize_cdr(mine, type_name)
        assert plain(from_rosbags) == expected
        assert STORE.serialize_cdr(from_rosbags, type_name) == mine
        assert_as_rclpy_writes(mine, msg)


def test_project_messages_as_rclpy_writes_them():
    """The payloads the node and the offline writer publish: rclpy's length, same values."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64, String
    rnd = random.Random(7)
    for i in range(40):
        t = rnd.randint(-10**12, 2**31 * 10**9 - 1)   # sec is an int32
        frame = 'f' * (i % 10)      # every string length modulo 8
        sec, nanosec = messages.stamp(t).values()
        assert sec * 10**9 + nanosec == t and 0 <= nanosec < 10**9
        z, v, xi = (rnd.uniform(-5, 5) for _ in range(3))
        joint = JointState(name=['bending_mode'], position=[z], velocity=[v], effort=[xi])
        joint.header.stamp.sec, joint.header.stamp.nanosec = sec, nanosec
        joint.header.frame_id = frame
        values = {f'key{j}': 'é' * j for j in range(i % 4)}
        array = DiagnosticArray(status=[DiagnosticStatus(
            level=bytes([i % 4]), name='lv', message=frame, hardware_id='lv_aeroelastic',
            values=[KeyValue(key=k, value=val) for k, val in values.items()])])
        array.header.stamp = joint.header.stamp
        cov = [[rnd.uniform(0, 1) for _ in range(9)] for _ in range(3)]
        imu = Imu(orientation_covariance=cov[2], angular_velocity_covariance=cov[0],
                  linear_acceleration_covariance=cov[1])
        imu.header = joint.header
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = z, v, xi
        imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = \
            xi, z, v
        cases = [
            (messages.float64(z), Float64(data=z)),
            (messages.string(frame), String(data=frame)),
            (messages.joint_state(t, frame, z, v, xi), joint),
            (messages.diagnostic_array(t, i % 4, 'lv', frame, values), array),
            (messages.imu(t, frame, (z, v, xi), (xi, z, v), cov[0], cov[1], cov[2]), imu),
            (messages.encode('rosgraph_msgs/Clock', {'clock': {'sec': sec, 'nanosec': nanosec}}),
             Clock(clock=joint.header.stamp)),
        ]
        for mine, msg in cases:
            assert_as_rclpy_writes(mine, msg, same_length=True)
    assert len(messages.float64(1.0)) == 12
    assert messages.float64(-2.5) == messages.encode('std_msgs/msg/Float64', {'data': -2.5})
    # the orientation the Imu leaves out is the .msg default, the identity quaternion
    orientation = deserialize_message(messages.imu(0, '', (0,) * 3, (0,) * 3, [0] * 9,
                                                   [0] * 9, [0] * 9), Imu).orientation
    assert (orientation.x, orientation.y, orientation.z, orientation.w) == (0, 0, 0, 1)


def test_octets_are_unsigned():
    """A ROS 2 byte is an octet, 0..255, as rclpy holds it (bytes) or as an int."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from rcl_interfaces.msg import ParameterValue
    octets = bytes(range(256))
    for value in (octets, list(octets), [bytes([b]) for b in octets]):
        mine = messages.encode('rcl_interfaces/msg/ParameterValue', {'byte_array_value': value})
        rclpy_octets = [bytes([b]) for b in octets]
        assert_as_rclpy_writes(mine, ParameterValue(byte_array_value=rclpy_octets))
    for level in (0, 3, 255, b'\xff'):
        mine = messages.encode('diagnostic_msgs/msg/DiagnosticStatus', {'level': level})
        assert plain(deserialize_message(mine, DiagnosticStatus).level) == plain(level)


def test_bad_messages_are_refused_by_name():
    cases = [
        ('std_msgs/msg/Float64', {'date': 1.0}, r'has no field date \(fields: data\)'),
        ('std_msgs/msg/Float64', {'data': 'x'}, r'data of std_msgs/msg/Float64 = .x.'),
        ('sensor_msgs/msg/JointState', {'header': {'stamp': {'sec': 2**31}}},
         r'header\.stamp\.sec .* = 2147483648'),
        ('sensor_msgs/msg/Imu', {'orientation_covariance': [0.0] * 8},
         r'orientation_covariance .*8 elements, exactly 9 required'),
        ('diagnostic_msgs/msg/DiagnosticArray', {'status': [{'level': 256}]},
         r'status\.level .* = 256'),
        ('std_msgs/msg/String', {'data': b'bytes'}, r'data of std_msgs/msg/String'),
    ]
    for type_name, message, pattern in cases:
        with pytest.raises(messages.EncodeError, match=pattern):
            messages.encode(type_name, message)
    with pytest.raises(ValueError, match='not a message type name'):
        messages.encode('Float64', {})
