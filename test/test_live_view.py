# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The Foxglove live view (``foxglove_port``) seen by a real Foxglove client.

The client is test/foxglove_client/client.mjs: @foxglove/ws-protocol's FoxgloveClient over
``ws`` (subprotocol ``foxglove.sdk.v1``), decoding with @foxglove/rosmsg and
@foxglove/rosmsg2-serialization, the libraries the Foxglove app decodes ROS 2 data with;
nothing of the server's. The nodes run as real processes over DDS. Skipped where Node.js or
npm is missing; ``npm ci`` installs the pinned client into test/foxglove_client/node_modules.
"""

import json
import math
import os
from pathlib import Path
import shutil
import socket
import subprocess
import sys
import threading
import time

from lv_aeroelastic.core import diagnostics
from lv_aeroelastic.storage import inputs as table, msgdefs
from lv_aeroelastic.storage import topics as interface
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.storage.flights import read_flight
import pytest
from ros_helpers import CONFIG, Listener, start, stop

pytestmark = pytest.mark.ros
CLIENT = Path(__file__).resolve().parent / 'foxglove_client'
VEHICLE_FILE = str(CONFIG / 'vehicles' / 'two_mode_example.yaml')
VEHICLE = load_vehicle(VEHICLE_FILE)
SENSORS = [s.name for s in VEHICLE.sensors]
MACH, AOA = 0.9, 0.01   # in the regime of the default parameters (0.85-0.95, 4 deg)


@pytest.fixture(scope='module', autouse=True)
def ament_prefix():
    """
    Set the ament prefix the nodes find ROS 2 in (``make test`` sets it; pytest may not).

    Unset, it is this interpreter's prefix where that is one (the PyPI wheels' venv); a
    missing one is a skip that says so.
    """
    if os.environ.get('AMENT_PREFIX_PATH'):
        yield
        return
    prefix = Path(sys.prefix)
    if not (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').is_dir():
        pytest.skip('AMENT_PREFIX_PATH is unset and this interpreter is not an ament prefix: '
                    'the nodes need ROS 2 (run `make test`, or source a ROS 2 setup)')
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv('AMENT_PREFIX_PATH', str(prefix))
        yield


@pytest.fixture(scope='module')
def client_ready():
    """Install the pinned client (npm ci) once; skip where Node.js or npm is missing."""
    missing = [tool for tool in ('node', 'npm') if shutil.which(tool) is None]
    if missing:
        pytest.skip(f'{" and ".join(missing)} not found: the Foxglove client is a Node.js '
                    'program (test/foxglove_client)')
    lock = CLIENT / 'package-lock.json'
    installed = CLIENT / 'node_modules' / '.package-lock.json'
    if not installed.exists() or installed.stat().st_mtime < lock.stat().st_mtime:
        proc = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund'], cwd=CLIENT,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f'npm ci failed: {proc.stderr[-2000:]}'


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def wait_listening(port: int, proc, timeout=30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, stop(proc)
        try:
            socket.create_connection(('127.0.0.1', port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.1)
    raise AssertionError(f'nothing listens on port {port}: {stop(proc)}')


def run_client(port: int, steps: list, wait_topics=(), timeout_s=40.0) -> dict:
    plan = {'url': f'ws://127.0.0.1:{port}', 'waitTopics': list(wait_topics),
            'steps': steps, 'timeoutMs': int(timeout_s * 1000)}
    proc = subprocess.run(['node', str(CLIENT / 'client.mjs'), json.dumps(plan)],
                          capture_output=True, text=True, timeout=timeout_s + 20)
    assert proc.stdout.strip(), proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert proc.returncode == 0 and not report['errors'], (report['errors'], proc.stderr)
    return report


class Inputs:
    """Mach and angle of attack at 100 Hz from a real publisher, in a thread."""

    def __init__(self, listener: Listener):
        from std_msgs.msg import Float64
        self.msg = Float64
        node = listener.node
        self.pubs = [node.create_publisher(Float64, 'mach', 10),
                     node.create_publisher(Float64, 'angle_of_attack', 10)]
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while self.running:
            for pub, value in zip(self.pubs, (MACH, AOA)):
                pub.publish(self.msg(data=value))
            time.sleep(0.01)

    def close(self):
        self.running = False
        self.thread.join(timeout=2)


@pytest.fixture
def listener():
    node = Listener('live_view_listener')
    yield node
    node.close()


def expected_channels() -> dict:
    """Every topic the vehicle node records, resolved as it names them: its bag's channels."""
    specs = (*table.FLIGHT_INPUTS, table.GIMBAL_COMMAND, *table.ATMOSPHERE_INPUTS)
    names = {spec.topic: spec.type_name for spec in specs}
    names.update({table.RIGID_IMU.topic_of(s): interface.IMU for s in SENSORS})
    names.update(interface.run_outputs(True, SENSORS, False, bool(VEHICLE.engines)))
    names[interface.FAULTS] = interface.STRING
    out = {'/' + name: type_name for name, type_name in names.items()}
    out[interface.DIAGNOSTICS] = interface.DIAGNOSTIC_ARRAY
    return out


def test_client_decodes_every_channel_sets_parameters_and_resets(client_ready, listener):
    port = free_port()
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={VEHICLE_FILE}',
                 '-p', f'foxglove_port:={port}', '-p', 'sensor_qos:=false')
    inputs = Inputs(listener)
    try:
        wait_listening(port, node)
        # what flows without a rigid source, a flight computer (no gimbal_command) or an
        # altitude or qbar publisher
        silent = {'/' + s.topic for s in (table.GIMBAL_COMMAND, *table.ATMOSPHERE_INPUTS)}
        outputs = [t for t in expected_channels() if '/rigid' not in t and t not in silent]
        report = run_client(port, wait_topics=outputs, steps=[
            {'op': 'get'},
            {'op': 'set', 'name': 'fault_flow_state', 'value': 'off'},
            # refused by the node's own validation (its on-set-parameters callback) ...
            {'op': 'set', 'name': 'model', 'value': 'bogus'},
            {'op': 'set', 'name': 'fault_imu_fwd', 'value': 'bias:x'},
            # ... and by rclpy's descriptor checks, as over ROS
            {'op': 'set', 'name': 'fault_frequency_scale', 'value': 10},
            {'op': 'set', 'name': 'record_path', 'value': '/tmp/elsewhere'},
            {'op': 'call', 'service': '/reset', 'request': {}},
            {'op': 'sleep', 'ms': 500},
        ])
    finally:
        inputs.close()
        out = stop(node)
    assert report['subprotocol'] == 'foxglove.sdk.v1'
    info = report['serverInfo']
    assert info['name'] == '/aeroelastic_node'
    assert {'parameters', 'services'} <= set(info['capabilities'])
    assert 'time' not in info['capabilities']  # wall time: the client's clock is right
    # the channels are the bag's: resolved names, cdr, the ros2msg schema names a bag has
    expected = expected_channels()
    assert set(report['channels']) == set(expected)
    for topic, channel in report['channels'].items():
        assert channel == {'encoding': 'cdr', 'schemaEncoding': 'ros2msg',
                           'schemaName': msgdefs.normalize(expected[topic])}, topic
    messages = report['messages']
    for topic in outputs:
        assert messages[topic]['count'] > 0, topic
    # decoded values are what went in (the inputs) and what the node means (the outputs)
    assert messages['/mach']['last'] == {'data': MACH}
    assert messages['/angle_of_attack']['last'] == {'data': AOA}
    joint = messages['/bending_mode']['last']
    assert joint['name'] == list(VEHICLE.joint_names)
    assert len(joint['position']) == len(VEHICLE.modes)
    assert all(math.isfinite(v) for v in joint['position'] + joint['velocity'])
    assert joint['header']['frame_id'] == 'bending_mode'
    for sensor in VEHICLE.sensors:
        imu = messages[f'/imu/{sensor.name}']['last']
        assert imu['header']['frame_id'] == sensor.frame_id
        assert imu['orientation_covariance'][0] == -1.0
    status = messages['/diagnostics']['last']['status'][0]
    assert status['name'] == diagnostics.NAME
    assert messages['/flow_state']['last']['data'].startswith('regime:')
    # parameters: every one read; a valid fault set applied by the node, as its faults say
    values = report['parameters']
    assert values['vehicle'] == VEHICLE_FILE
    assert values['foxglove_port'] == port
    assert {'fault_imu_fwd', 'fault_imu_aft', 'use_sim_time'} <= set(values)
    answers = {a.get('name', a.get('service')): a for a in report['answers']}
    assert answers['fault_flow_state']['value'] == 'off'
    faults = json.loads(messages['/faults']['last']['data'])
    assert faults['faults']['fault_flow_state'] == 'off'
    assert faults['changed'] == {'reset': True}   # the last change: the reset (recorded too)
    # refused values stay, and the client is told why
    assert answers['model']['value'] == 'nonlinear'
    assert answers['fault_imu_fwd']['value'] == 'none'
    assert answers['fault_frequency_scale']['value'] == 1.0
    assert answers['record_path']['value'] == ''
    reasons = {s['id']: s['message'] for s in report['statuses'] if s['level'] == 2}
    assert "model = 'bogus' is not one of nonlinear, linearized" in reasons['parameter:model']
    assert 'fault_imu_fwd' in reasons['parameter:fault_imu_fwd']
    assert 'out of range' in reasons['parameter:fault_frequency_scale']
    assert 'read-only' in reasons['parameter:record_path']
    assert answers['/reset']['response'] == {
        'success': True, 'message': 'bending mode reset to its initial condition'}
    assert 'parameters changed: fault_flow_state=off' in out


def test_replay_pause_resume_and_sim_time(client_ready):
    node_port, replay_port = free_port(), free_port()
    node = start('lv_aeroelastic.ros.node', '-p', f'foxglove_port:={node_port}',
                 '-p', 'use_sim_time:=true')
    replay = start('lv_aeroelastic.ros.replay', '-p', f'foxglove_port:={replay_port}',
                   '-p', 'publish_clock:=true', '-p', 'loop:=true')
    try:
        wait_listening(replay_port, replay)
        wait_listening(node_port, node)
        control = run_client(replay_port, wait_topics=['/mach', '/angle_of_attack'], steps=[
            {'op': 'waitTime', 'count': 3},
            # a payload Trigger has no field for: refused, not paused (as ros2 service call)
            {'op': 'call', 'service': '/pause', 'extra': 'until t=5'},
            # answered once the held clock's time has gone out (LiveView._poll)
            {'op': 'call', 'service': '/pause'},
            {'op': 'mark'},
            {'op': 'sleep', 'ms': 500},
            {'op': 'mark'},
            {'op': 'call', 'service': '/pause'},
            {'op': 'call', 'service': '/resume'},
            {'op': 'set', 'name': 'rate', 'value': 2},
            {'op': 'set', 'name': 'flight', 'value': 'other.csv'},
        ])
        view = run_client(node_port, wait_topics=['/displacement', '/mach'],
                          steps=[{'op': 'waitTime', 'count': 3}, {'op': 'mark'}])
    finally:
        out = stop(replay) + stop(node)
    assert 'time' in control['serverInfo']['capabilities']
    assert set(control['services']) == {'/pause', '/resume'}
    calls = [a for a in control['answers'] if a['op'] == 'call']
    refused = calls.pop(0)
    assert 'response' not in refused and 'takes no request data' in refused['failure'], refused
    assert calls[0]['response']['success'] is True   # not paused by the refused call
    assert calls[0]['response']['message'].startswith('paused at flight time')
    assert calls[1]['response']['success'] is False  # already paused
    assert calls[2]['response']['success'] is True
    # while paused /clock holds, so does the broadcast time
    marks = [a for a in control['answers'] if a['op'] == 'mark']
    assert marks[0]['lastTime'] == marks[1]['lastTime']
    sets = {a['name']: a['value'] for a in control['answers'] if a['op'] == 'set'}
    assert sets == {'rate': 2.0, 'flight': ''}
    assert any(s['id'] == 'parameter:flight' and 'read-only' in s['message']
               for s in control['statuses'])
    # the replayed flight's own samples (the embedded 1 g pass), decoded to the bit
    flight = read_flight(None)
    mach = control['messages']['/mach']
    assert {mach['first']['data'], mach['last']['data']} <= set(flight.mach.tolist())
    aoa = control['messages']['/angle_of_attack']['last']['data']
    assert aoa in flight.aoa_rad.tolist()
    # the node on sim time broadcasts its clock: the replay's /clock
    assert 'time' in view['serverInfo']['capabilities']
    assert view['times'] >= 3 and view['lastTime'] > 0
    assert 'rate = 2.0' in out


def test_a_client_that_stops_reading_never_stops_the_node(client_ready, listener, tmp_path):
    from std_msgs.msg import Float64
    port = free_port()
    node = start('lv_aeroelastic.ros.node', '-p', f'foxglove_port:={port}')
    listener.listen(Float64, 'displacement', 10)
    stalled, release = tmp_path / 'stalled', tmp_path / 'release'
    # while the client reads nothing, the node publishes 3000 outputs over DDS (3 s of its
    # 1 kHz; more than the socket's buffers hold of the live view's messages)
    outputs_while_stalled = 3000
    try:
        wait_listening(port, node)
        assert listener.wait_for('displacement')
        result = {}

        def client():
            result['report'] = run_client(port, wait_topics=['/displacement'], timeout_s=150.0,
                                          steps=[{'op': 'stall', 'signal': str(stalled),
                                                  'until': str(release),
                                                  'topic': '/displacement'},
                                                 {'op': 'waitMore', 'topic': '/displacement',
                                                  'count': 100}])
        thread = threading.Thread(target=client)
        thread.start()
        deadline = time.monotonic() + 60.0   # a guard only: the stall comes in milliseconds
        while not stalled.exists() and thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert stalled.exists(), result
        before = len(listener.got('displacement'))
        heard = listener.wait_for('displacement', before + outputs_while_stalled, timeout=120.0)
        after = len(listener.got('displacement'))
        release.write_text('go\n')
        thread.join(timeout=60)
    finally:
        release.write_text('go\n')
        out = stop(node)
    assert 'report' in result, out
    assert heard, (before, after)   # the hung client held the node up
    # and the client, reading again, is served: it was neither waited for nor dropped
    answers = result['report']['answers']
    assert answers[1] == {'op': 'waitMore', 'topic': '/displacement', 'count': 100}
    assert result['report']['messages']['/displacement']['count'] >= answers[0]['count'] + 100


def test_a_taken_port_is_reported_and_the_node_simulates_on(listener):
    from std_msgs.msg import Float64
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        listener.listen(Float64, 'displacement', 10)
        node = start('lv_aeroelastic.ros.node', '-p', f'foxglove_port:={port}')
        try:
            assert listener.wait_for('displacement', 10)
        finally:
            out = stop(node)
    assert f'foxglove live view on 127.0.0.1:{port}' in out
    assert 'simulating without it' in out


def test_a_change_over_ros_reaches_a_subscribed_client(client_ready, listener):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    port = free_port()
    node = start('lv_aeroelastic.ros.node', '-p', f'foxglove_port:={port}')
    params = AsyncParameterClient(listener.node, 'aeroelastic_node')
    result = {}

    def client():
        result['report'] = run_client(port, wait_topics=['/displacement'], steps=[
            {'op': 'subscribeParams', 'names': ['fault_frequency_scale']},
            {'op': 'waitParam', 'name': 'fault_frequency_scale', 'value': 1.5}])
    try:
        wait_listening(port, node)
        assert params.wait_for_services(timeout_sec=20.0)
        thread = threading.Thread(target=client)
        thread.start()
        # set over ROS (again and again: the client subscribes at some point meanwhile)
        while thread.is_alive():
            params.set_parameters([Parameter('fault_frequency_scale', value=1.5)])
            thread.join(timeout=0.5)
    finally:
        out = stop(node)
    assert 'report' in result, out
    assert result['report']['answers'] == [
        {'op': 'waitParam', 'name': 'fault_frequency_scale', 'value': 1.5}]


def test_parameter_values_keep_their_ros_types():
    from foxglove.websocket import ParameterType
    from lv_aeroelastic.ros.live_view import from_foxglove, to_foxglove
    from rclpy.parameter import Parameter
    whole = to_foxglove(Parameter('frequency_hz', value=2.0))
    assert whole.type == ParameterType.Float64 and whole.get_value() == 2.0  # not 2
    empty = to_foxglove(Parameter('buffet_psd', Parameter.Type.DOUBLE_ARRAY, []))
    assert empty.type == ParameterType.Float64Array and empty.get_value() == []
    assert to_foxglove(Parameter('buffet_seed', value=7)).get_value() == 7
    # JSON has no 2.0: a whole number for a double is widened, nothing else is changed
    assert from_foxglove(2, Parameter.Type.DOUBLE) == 2.0
    assert isinstance(from_foxglove(2, Parameter.Type.DOUBLE), float)
    assert from_foxglove([1, 2.5], Parameter.Type.DOUBLE_ARRAY) == [1.0, 2.5]
    assert from_foxglove(True, Parameter.Type.DOUBLE) is True   # rclpy refuses it
    assert from_foxglove(2, Parameter.Type.INTEGER) == 2
    with pytest.raises(ValueError):
        from_foxglove(None, Parameter.Type.STRING)


MAX_SET_PARAMETERS = 64   # live_view.MAX_SET_PARAMETERS: entries of one request set


def test_a_request_of_5000_parameters_never_stops_the_node(client_ready, listener):
    """One setParameters of 5000 entries: 64 are set, a few per poll; the ticks go on."""
    from std_msgs.msg import Float64
    port = free_port()
    node = start('lv_aeroelastic.ros.node', '-p', f'foxglove_port:={port}')
    listener.listen(Float64, 'displacement', 10)
    # each entry a real change (alternating values), applied, logged and published on faults
    values = [1.0, 1.01]
    try:
        wait_listening(port, node)
        assert listener.wait_for('displacement', 100, timeout=60)
        begin = time.monotonic()
        time.sleep(2.0)
        control = len([t for t, _ in listener.got('displacement') if t >= begin]) / 2.0
        wall_minus_monotonic = time.time() - time.monotonic()
        report = run_client(port, wait_topics=['/displacement'], steps=[
            {'op': 'setMany', 'name': 'fault_frequency_scale', 'values': values, 'count': 5000},
            {'op': 'sleep', 'ms': 1000}])
    finally:
        out = stop(node)
    answer = next(a for a in report['answers'] if a['op'] == 'setMany')
    # the answer: the values, after the request, of the parameters it set
    last = values[(MAX_SET_PARAMETERS - 1) % 2]
    assert answer['values'] == [{'name': 'fault_frequency_scale', 'value': last}], answer
    assert any(s['id'] == 'parameters:too_many' and f'{5000 - MAX_SET_PARAMETERS} refused'
               in s['message'] for s in report['statuses']), report['statuses']
    assert out.count('parameters changed: fault_frequency_scale') == MAX_SET_PARAMETERS
    # while it was served (and a second after), the node went on publishing over DDS
    start_ = answer['sent'] / 1000 - wall_minus_monotonic
    end = answer['answered'] / 1000 - wall_minus_monotonic + 1.0
    stamps = [start_] + [t for t, _ in listener.got('displacement') if start_ < t < end] + [end]
    assert max(b - a for a, b in zip(stamps, stamps[1:])) < 1.0, (answer, control)
    rate = (len(stamps) - 2) / (end - start_)
    assert rate >= 0.5 * control, (rate, control)


def test_an_ipv6_host_is_printed_in_brackets(listener):
    from std_msgs.msg import Float64
    port = free_port()
    listener.listen(Float64, 'displacement', 10)
    node = start('lv_aeroelastic.ros.node', '-p', 'foxglove_host:=::1',
                 '-p', f'foxglove_port:={port}')
    try:
        assert listener.wait_for('displacement', 10, timeout=60)
    finally:
        out = stop(node)
    # served (ws://[::1]:PORT) or, without IPv6, refused naming [::1]:PORT: bracketed both
    assert f'[::1]:{port}' in out and '::1:' not in out.replace('[::1]:', ''), out
