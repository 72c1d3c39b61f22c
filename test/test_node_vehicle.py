# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
aeroelastic_node with a vehicle file, IMUs, faults and the lifecycle, as real processes.

Every test runs the node over real DDS (isolated domain, test/conftest.py) and checks what it
published or recorded against the offline core, :class:`Simulation`, run on the inputs the
node recorded (the live node equals the offline replay of its recording; faults are recorded
so a replay reproduces them).
"""

import json
import threading
import time

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.storage.bags import Decoder, read_bag, read_origin
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import call, CONFIG, fresh_namespace, Listener, start, stop

pytestmark = pytest.mark.ros
VEHICLE_FILE = str(CONFIG / 'vehicles' / 'two_mode_example.yaml')
VEHICLE = load_vehicle(VEHICLE_FILE)
PARAMS = make_parameters({'vehicle': VEHICLE_FILE})
GRID_NS = 2_500_000      # both IMUs of two_mode_example.yaml run at 400 Hz
# Live and offline do the same arithmetic on the same doubles (input times are the same
# integer nanoseconds minus the same origin); what differs is only where the solver's
# segments are evaluated (tick times live, sample times offline), a round-off of ~1e-16
# relative on values of order 1e-3 rad/s and 1 m/s^2. 1e-9 is far above it and far below
# any physical difference (one IMU sample of offset is ~1e-4 in rate).
IMU_TOL = 1e-9
Z_TOL = 1e-6             # as test/test_node.py for the normalized displacement
# The runs compared with the offline replay of their recording keep Mach fresh for 5 s: the
# stale-input exit happens at a tick of the live node and is not in the recording, and on a
# loaded machine a 0.5 s gap between Mach callbacks happens (the feed is a Python thread).
PATIENT = ('-p', 'input_timeout_s:=5.0')


@pytest.fixture
def listener():
    node = Listener('vehicle_listener')
    yield node
    node.close()


def node_args(*extra):
    return ('-p', f'vehicle:={VEHICLE_FILE}', *extra)


def wait_subscribed(publisher, timeout=20.0):
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() == 0:
        assert time.monotonic() < deadline, 'the node never subscribed'
        time.sleep(0.05)


class Parameters:
    """Set parameters of the running node through its set_parameters service."""

    def __init__(self, listener, node='aeroelastic_node'):
        from rcl_interfaces.srv import SetParameters
        self.client = listener.node.create_client(SetParameters, f'{node}/set_parameters')

    def assign(self, name, value):
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        if isinstance(value, str):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        request = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
        return call(self.client, request).results[0]


class MachFeed:
    """Publish Mach (a function of the time since start) and angle of attack at 100 Hz."""

    def __init__(self, listener, mach, aoa=0.01, rate=100.0):
        from std_msgs.msg import Float64
        self.msg = Float64
        self.mach_pub = listener.node.create_publisher(Float64, 'mach', 10)
        self.aoa_pub = listener.node.create_publisher(Float64, 'angle_of_attack', 10)
        wait_subscribed(self.mach_pub)
        wait_subscribed(self.aoa_pub)
        time.sleep(0.3)
        self.mach, self.aoa, self.period = mach, aoa, 1.0 / rate
        self.stopped = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.start = time.monotonic()
        self.thread.start()

    def _run(self):
        while not self.stopped.is_set():
            t = time.monotonic() - self.start
            self.aoa_pub.publish(self.msg(data=self.aoa))
            self.mach_pub.publish(self.msg(data=float(self.mach(t))))
            time.sleep(self.period)

    def stop(self):
        self.stopped.set()
        self.thread.join(timeout=2)


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def vec(v):
    return [v.x, v.y, v.z]


def bag_messages(bag, topic):
    """
    Return the decoded messages of one topic: [(log time ns, message)].

    ``topic`` is matched whole or as the tail after the recording node's namespace
    (``/imu/imu_fwd`` is ``/lv_test_1_2/imu/imu_fwd``, not ``.../imu/imu_fwd/rigid``).
    """
    contents = read_bag(bag)
    names = [t for t in contents.types if t == topic or t.endswith(topic)]
    assert len(names) == 1, (topic, sorted(contents.types))
    decode = Decoder(contents)
    return [(log_ns, decode(name, data)) for name, log_ns, _, data in contents.messages
            if name == names[0]]


def wait_ticks(listener, count, timeout=60.0):
    """
    Wait until ``count`` more displacement outputs are heard.

    That is at least count ticks, so at least (count - 1) ms of node time at 1 kHz, however
    slow the machine (a timer never fires faster than its period); the listener may miss
    some outputs, never invent any.
    """
    n = len(listener.got('displacement'))
    assert listener.wait_for('displacement', n + count, timeout=timeout), 'no ticks'


def regime_span(bag):
    """Return when the recorded Mach samples enter and leave the regime (node-time s)."""
    flight = read_flight(bag)
    t_in = flight.time_s[np.flatnonzero(flight.mach >= 0.85)[0]]
    t_out = flight.time_s[np.flatnonzero(flight.mach > 0.95 + 0.005)[0]]
    return t_in, t_out


def bag_imu(bag, sensor, frame=None):
    """Return a sensor's recorded readings: stamps (ns), (n, 3) rates and accelerations."""
    msgs = [m for _, m in bag_messages(bag, f'/imu/{sensor}')
            if frame is None or m.header.frame_id == frame]
    return (np.array([stamp_ns(m.header) for m in msgs], dtype=np.int64),
            np.array([vec(m.angular_velocity) for m in msgs]).reshape(-1, 3),
            np.array([vec(m.linear_acceleration) for m in msgs]).reshape(-1, 3))


def bag_changes(bag):
    """Return the recorded ``faults`` messages as Simulation.run's changes: (t, dict)."""
    out = []
    for _, msg in bag_messages(bag, '/faults'):
        record = json.loads(msg.data)
        out.append((record['t'], record['changed']))
    return out


def grid_index(stamps, origin):
    """Index k of each reading on the 400 Hz grid t0 + k / 400, asserting it is on it."""
    offset = stamps - origin
    k = np.round(offset / GRID_NS).astype(np.int64)
    # stamps are t0 + round(k / 400 * 1e9) ns: on the grid to the nanosecond
    assert np.max(np.abs(offset - k * GRID_NS)) <= 1
    return k


def compare_imu(bag, offline, sensor, origin):
    """Assert every recorded reading equals the offline reading at the same grid time."""
    stamps, w, a = bag_imu(bag, sensor)
    k = grid_index(stamps, origin)
    ref = offline.imu[sensor]
    k_ref = np.round(ref.time_s * 400.0).astype(np.int64)
    position = {int(x): i for i, x in enumerate(k_ref)}
    # the live node ran on: the offline run covers every live reading but the last ticks
    common = [i for i, x in enumerate(k) if int(x) in position]
    assert len(common) >= len(k) - 4 and len(common) > 400
    rows = [position[int(k[i])] for i in common]
    assert np.max(np.abs(w[common] - ref.angular_velocity[rows])) < IMU_TOL
    assert np.max(np.abs(a[common] - ref.linear_acceleration[rows])) < IMU_TOL
    return k


def test_vehicle_ramp_imus_at_their_rate_and_equal_to_the_offline_replay(tmp_path, listener):
    """
    A Mach ramp through the regime with two_mode_example.yaml, recorded.

    The IMU topics arrive with the sensor's frame_id, REP 145 covariances (orientation -1, the
    white-noise variances N^2 rate on the diagonals) and stamps on the 2.5 ms grid; the
    recording holds every reading of the grid, none lost or repeated, and its displacement
    and every IMU reading (noise included, same seeds) equal the offline Simulation run on
    the recorded inputs at the recorded output times. How many readings a Python listener
    receives per wall second measures the machine's load, not the node, and is not asserted
    (``make bench`` reports the received share).
    """
    from sensor_msgs.msg import Imu
    from sensor_msgs.msg import JointState
    for sensor in ('imu_fwd', 'imu_aft'):
        listener.listen(Imu, f'imu/{sensor}')
    listener.listen(JointState, 'bending_mode')
    bag = tmp_path / 'ramp'
    node = start('lv_aeroelastic.ros.node', *node_args('-p', f'record_path:={bag}', *PATIENT))
    try:
        feed = MachFeed(listener, lambda t: 0.80 + 0.20 * min(t, 4.0) / 4.0)
        time.sleep(4.3)
        feed.stop()
        time.sleep(0.5)
    finally:
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    # the rate by the readings' own stamps: on the 400 Hz grid (the recording, checked
    # below, holds every reading)
    stamps = np.array(sorted(stamp_ns(m.header) for _, m in listener.got('imu/imu_fwd')))
    assert stamps.size > 10 and np.all(np.diff(stamps) % GRID_NS <= 1)
    for sensor in ('imu_fwd', 'imu_aft'):
        msgs = [m for _, m in listener.got(f'imu/{sensor}')]
        model = VEHICLE.sensors[[s.name for s in VEHICLE.sensors].index(sensor)]
        assert {m.header.frame_id for m in msgs} == {model.frame_id}
        gyro_var = model.gyro_noise_density ** 2 * model.rate_hz
        accel_var = model.accel_noise_density ** 2 * model.rate_hz
        m = msgs[-1]
        assert m.orientation_covariance[0] == -1.0
        assert list(m.angular_velocity_covariance) == pytest.approx(
            [gyro_var, 0, 0, 0, gyro_var, 0, 0, 0, gyro_var], rel=1e-12)
        assert list(m.linear_acceleration_covariance) == pytest.approx(
            [accel_var, 0, 0, 0, accel_var, 0, 0, 0, accel_var], rel=1e-12)
        steps = np.diff([stamp_ns(m.header) for m in msgs])
        assert np.all(np.abs(steps % GRID_NS) <= 1) and np.all(steps > 0)
    joints = listener.got('bending_mode')[-1][1]
    assert list(joints.name) == ['bending_1', 'bending_2']
    _, diag = bag_messages(bag, '/diagnostics')[-1]
    keys = {v.key: v.value for v in diag.status[0].values}
    assert keys['analytic_mode'] == 'bending_1' and 'single-mode' in keys['analytic_note']
    for key in ('amplitude_bending_1', 'amplitude_bending_2'):
        assert float(keys[key]) > 0.0
    assert keys['fault_imu_fwd'] == keys['fault_flow_state'] == 'none'

    run = read_run(bag)
    t_in, t_out = regime_span(bag)
    assert t_out - t_in > 1.0                          # the ramp spent time in the band
    assert np.array_equal(run.regime_active.astype(bool),
                          (run.time_s >= t_in) & (run.time_s < t_out))
    origin = read_origin(bag / 'ramp_0.mcap')
    offline = Simulation(PARAMS, vehicle=VEHICLE, always_active=False).run(
        flight=read_flight(bag), times=run.time_s)
    assert np.max(np.abs(offline.displacement - run.displacement)) < Z_TOL
    assert np.max(np.abs(offline.force - run.force)) < Z_TOL
    fairing = np.array([m.data for _, m in bag_messages(bag, '/fairing_deflection')])
    assert np.max(np.abs(fairing - offline.extra['fairing_deflection_m'])) < Z_TOL * 1e-2
    for sensor in ('imu_fwd', 'imu_aft'):
        k = compare_imu(bag, offline, sensor, origin)
        assert np.all(np.diff(k) == 1)      # no reading lost or repeated


def test_rigid_overlay_adds_the_bending_contribution(tmp_path, listener):
    """
    imu/imu_fwd/rigid in -> imu/imu_fwd out: same stamp, frame and covariances, plus bending.

    The added rate (angular_velocity.y) and acceleration (linear_acceleration.z, pitch plane)
    equal the offline bending contribution (the CSV columns imu_fwd_rate_rad_s,
    imu_fwd_accel_m_s2) at the recorded arrival times; the other axes pass unchanged. While
    the input is fresh (input_timeout_s 0.3 s) the node's own imu_fwd readings are withheld;
    after it stops they resume on the grid. imu_aft is untouched throughout. The inputs are
    reliable (sensor_qos false) and sent one at a time, each after the previous one's output
    was heard, so every one of them is received, overlaid and recorded: the counts are exact.
    """
    from sensor_msgs.msg import Imu
    listener.listen(Imu, 'imu/imu_fwd')
    bag = tmp_path / 'overlay'
    node = start('lv_aeroelastic.ros.node',
                 *node_args('-p', f'record_path:={bag}', '-p', 'input_timeout_s:=0.3', '-p',
                            'sensor_qos:=false'))
    sent = {}

    def overlaid():
        return [m for _, m in listener.got('imu/imu_fwd') if m.header.frame_id == 'rigid_body']
    try:
        pub = listener.node.create_publisher(Imu, 'imu/imu_fwd/rigid', 10)
        wait_subscribed(pub)
        assert listener.wait_for('imu/imu_fwd', 100)
        time.sleep(0.3)
        for i in range(150):
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + i, 7 * i
            msg.header.frame_id = 'rigid_body'
            msg.angular_velocity.x, msg.angular_velocity.y = 0.01 * i, 0.2
            msg.angular_velocity.z = -0.3
            msg.linear_acceleration.x, msg.linear_acceleration.y = 1.0, 2.0
            msg.linear_acceleration.z = 9.81 + 0.001 * i
            msg.angular_velocity_covariance[4] = 1e-6
            msg.linear_acceleration_covariance[8] = 4e-4
            sent[stamp_ns(msg.header)] = msg
            pub.publish(msg)
            time.sleep(0.01)
            deadline = time.monotonic() + 20.0
            while len(overlaid()) < len(sent):
                assert time.monotonic() < deadline, f'no overlay for input {i}'
                time.sleep(0.002)
        time.sleep(0.8)
    finally:
        out = stop(node)
    assert 'Traceback' not in out, out
    got = overlaid()
    assert len(got) == len(sent) == 150
    for m in got:
        src = sent[stamp_ns(m.header)]
        assert m.angular_velocity.x == src.angular_velocity.x
        assert m.angular_velocity.z == src.angular_velocity.z
        assert m.linear_acceleration.x == src.linear_acceleration.x
        assert m.linear_acceleration.y == src.linear_acceleration.y
        assert list(m.angular_velocity_covariance) == list(src.angular_velocity_covariance)
        assert list(m.orientation_covariance) == list(src.orientation_covariance)

    # the recording holds input and output at the arrival time; offline bending there
    rigid_in = bag_messages(bag, '/imu/imu_fwd/rigid')
    overlay = {log: m for log, m in bag_messages(bag, '/imu/imu_fwd')
               if m.header.frame_id == 'rigid_body'}
    assert len(rigid_in) == len(overlay) == len(sent)
    origin = read_origin(bag / 'overlay_0.mcap')
    arrivals = np.array([log for log, _ in rigid_in], dtype=np.int64)
    offline = Simulation(PARAMS, vehicle=VEHICLE, always_active=False).run(
        times=(arrivals - origin) * 1e-9)
    rate = np.array([overlay[log].angular_velocity.y - m.angular_velocity.y
                     for log, m in rigid_in])
    accel = np.array([overlay[log].linear_acceleration.z - m.linear_acceleration.z
                      for log, m in rigid_in])
    assert np.max(np.abs(offline.extra['imu_fwd_rate_rad_s'])) > 1e-4   # something to add
    assert np.max(np.abs(rate - offline.extra['imu_fwd_rate_rad_s'])) < IMU_TOL
    assert np.max(np.abs(accel - offline.extra['imu_fwd_accel_m_s2'])) < IMU_TOL * 10

    # the node's own imu_fwd readings: none while the rigid input is fresh, then again
    own, _, _ = bag_imu(bag, 'imu_fwd', frame='imu_fwd_link')
    first, last = arrivals[0], arrivals[-1]
    during = own[(own > first + 2_000_000) & (own < last + 280_000_000)]
    timeout, slack = 300_000_000, 100_000_000   # input_timeout_s; a tick's lateness
    if np.max(np.diff(arrivals)) < timeout - slack:
        assert during.size == 0   # the rigid input never went stale: nothing of the node's own
    for stamp in during:          # else only where it did: no rigid arrival fresh at the tick
        assert not np.any((arrivals > stamp + slack - timeout) & (arrivals <= stamp)), stamp
    resumed = own[own > last + 320_000_000]
    assert resumed.size > 100 and np.all(np.diff(resumed) == GRID_NS)
    aft, _, _ = bag_imu(bag, 'imu_aft')
    assert np.all(np.abs(np.diff(aft) - GRID_NS) <= 1)


@pytest.fixture(scope='module')
def fault_run(tmp_path_factory):
    """
    One node run with faults injected through the parameter service in the regime (Mach 0.9).

    fault_imu_fwd off, stuck, bias:0.5, none, four refused values; then fault_flow_state
    frozen, off, none; then fault_frequency_scale 1.25, until /diagnostics shows it. Each
    phase lasts 600 heard ticks, so at least 0.6 s of node time (:func:`wait_ticks`).
    Returns the bag, the stamps (ns) of the imu_fwd readings heard and the node's output.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64
    fresh_namespace()
    listener = Listener('fault_listener')
    listener.listen(Imu, 'imu/imu_fwd')
    listener.listen(Float64, 'displacement')
    listener.listen(DiagnosticArray, '/diagnostics')
    bag = tmp_path_factory.mktemp('faults') / 'faults'
    node = start('lv_aeroelastic.ros.node', *node_args('-p', f'record_path:={bag}', *PATIENT))
    refused = {}
    try:
        params = Parameters(listener)
        feed = MachFeed(listener, lambda t: 0.9)
        wait_ticks(listener, 800)
        for value in ('off', 'stuck', 'bias:0.5', 'none'):
            result = params.assign('fault_imu_fwd', value)
            assert result.successful, result.reason
            wait_ticks(listener, 600)
        for name, bad in (('fault_imu_fwd', 'banana'), ('fault_imu_fwd', 'bias:x'),
                          ('fault_imu_fwd', 'noise:-1'), ('fault_imu_fwd', 'off:3'),
                          ('fault_flow_state', 'broken')):
            refused[name, bad] = params.assign(name, bad)
        for value in ('frozen', 'off', 'none'):
            result = params.assign('fault_flow_state', value)
            assert result.successful, result.reason
            wait_ticks(listener, 600)
        result = params.assign('fault_frequency_scale', 1.25)
        assert result.successful, result.reason
        deadline = time.monotonic() + 30.0   # until a /diagnostics (1 Hz) shows it
        while not any(v.key == 'fault_frequency_scale' and v.value == '1.25'
                      for _, m in listener.got('/diagnostics') for v in m.status[0].values):
            assert time.monotonic() < deadline, 'no /diagnostics with the new scale'
            time.sleep(0.05)
        feed.stop()
        received = [stamp_ns(m.header) for _, m in listener.got('imu/imu_fwd')]
    finally:
        out = stop(node)
        listener.close()
    assert 'recording closed' in out and 'Traceback' not in out, out
    changes = bag_changes(bag)
    run = read_run(bag)

    def replay(with_changes):
        sim = Simulation(PARAMS, vehicle=VEHICLE, always_active=False)
        return sim.run(flight=read_flight(bag), times=run.time_s, changes=with_changes)

    return {'bag': bag, 'refused': refused, 'received': received, 'out': out,
            'changes': changes, 'run': run, 'replay': replay,
            'origin': read_origin(bag / 'faults_0.mcap')}


def test_faults_live_recorded_and_reproduced_offline(fault_run):
    """
    What each fault does live and in the recording, and the replay with the recorded changes.

    fault_imu_fwd: off stops imu/imu_fwd, stuck repeats the last reading before the fault,
    bias:0.5 adds 0.5 to both signal axes (against a replay without sensor faults: the noise
    draws do not depend on faults); bad values are refused with the reason; each change is
    logged. fault_flow_state: frozen holds the force (after the ramp in progress, dt =
    10 ms), off ramps it to exactly 0; then fault_frequency_scale 1.25. /diagnostics shows
    the faults in force. The bag's ``faults`` messages as Simulation.run(changes=...)
    reproduce displacement and force; without them the replay differs.
    """
    for (name, bad), result in fault_run['refused'].items():
        assert not result.successful and name in result.reason and bad in result.reason
    out = fault_run['out']
    assert 'fault_imu_fwd=off' in out and 'fault_flow_state=frozen' in out   # logged
    changes, run, origin, bag = (fault_run[k] for k in ('changes', 'run', 'origin', 'bag'))
    assert changes[0] == (0.0, {})
    assert [c for _, c in changes[1:]] == [
        {'fault_imu_fwd': v} for v in ('off', 'stuck', 'bias:0.5', 'none')] + [
        {'fault_flow_state': v} for v in ('frozen', 'off', 'none')] + [
        {'fault_frequency_scale': 1.25}]
    t_of = {next(iter(c.items())): t for t, c in changes[1:]}
    imu_at = {v: t_of['fault_imu_fwd', v] for v in ('off', 'stuck', 'bias:0.5', 'none')}
    flow_at = {v: t_of['fault_flow_state', v] for v in ('frozen', 'off', 'none')}
    # live, by the heard readings' stamps against the recorded change times (node time):
    # nothing on imu/imu_fwd while off, then readings again
    heard = (np.array(fault_run['received'], dtype=np.int64) - origin) * 1e-9
    assert not np.any((heard > imu_at['off']) & (heard < imu_at['stuck']))
    assert np.any((heard > imu_at['stuck']) & (heard < imu_at['bias:0.5']))
    replay = fault_run['replay']
    offline = replay(changes)
    assert np.max(np.abs(offline.displacement - run.displacement)) < Z_TOL
    assert np.max(np.abs(offline.force - run.force)) < Z_TOL
    assert np.max(np.abs(replay(None).force - run.force)) > 0.5   # the changes matter

    # the sensor faults' effects, in the recording
    stamps, w, a = bag_imu(bag, 'imu_fwd')
    k = grid_index(stamps, origin)
    t = (stamps - origin) * 1e-9
    assert not np.any((t > imu_at['off']) & (t < imu_at['stuck']))           # off
    stuck = (t > imu_at['stuck']) & (t < imu_at['bias:0.5'])
    before = np.flatnonzero(t < imu_at['off'])[-1]
    assert stuck.sum() > 100
    assert np.all(w[stuck] == w[before]) and np.all(a[stuck] == a[before])   # repeats
    clean = replay([(c_t, c) for c_t, c in changes if 'fault_imu_fwd' not in c]).imu['imu_fwd']
    rows = np.searchsorted(np.round(clean.time_s * 400.0).astype(np.int64), k)
    biased = (t > imu_at['bias:0.5']) & (t < imu_at['none'])
    assert biased.sum() > 100
    dw = w[biased] - clean.angular_velocity[rows[biased]]
    da = a[biased] - clean.linear_acceleration[rows[biased]]
    assert np.allclose(dw, [0.0, 0.5, 0.0], atol=IMU_TOL, rtol=0)            # gyro y
    assert np.allclose(da, [0.0, 0.0, 0.5], atol=IMU_TOL, rtol=0)            # accel z
    fault_free = (t < imu_at['off']) | (t > imu_at['none'])
    assert np.max(np.abs(w[fault_free] - clean.angular_velocity[rows[fault_free]])) < IMU_TOL

    # the flow-state faults, in the recording
    force, t_run = run.force, run.time_s
    before_frozen = (t_run > imu_at['none']) & (t_run < flow_at['frozen'])
    assert np.ptp(force[before_frozen]) > 1.0                   # it alternates before
    frozen = (t_run > flow_at['frozen'] + 0.011) & (t_run < flow_at['off'])
    assert frozen.sum() > 400 and np.ptp(force[frozen]) == 0.0
    off = (t_run > flow_at['off'] + 0.011) & (t_run < flow_at['none'])
    assert off.sum() > 400 and np.all(force[off] == 0.0)
    after = (t_run > flow_at['none'] + 0.05) & (t_run < changes[-1][0])
    assert np.ptp(force[after]) > 1.0                           # alternating again

    # /diagnostics shows the faults in force
    diags = [(log, {v.key: v.value for v in m.status[0].values})
             for log, m in bag_messages(bag, '/diagnostics')]
    last = diags[-1][1]
    assert (last['fault_frequency_scale'], last['fault_flow_state'],
            last['fault_imu_fwd'], last['fault_imu_aft']) == ('1.25', 'none', 'none', 'none')
    seen = {(k, d[k]) for _, d in diags for k in d if k.startswith('fault_')}
    assert ('fault_frequency_scale', '1') in seen


def test_fault_replay_reproduces_the_imu_readings(fault_run):
    """
    The offline replay with the bag's changes gives every recorded IMU reading (1e-9).

    Under off no reading, under stuck and bias the faulted ones, at the same grid times.
    """
    offline = fault_run['replay'](fault_run['changes'])
    for sensor in ('imu_fwd', 'imu_aft'):
        compare_imu(fault_run['bag'], offline, sensor, fault_run['origin'])


def test_managed_lifecycle(tmp_path, listener):
    """
    managed:=true: nothing before activate, outputs while active, none after deactivate.

    Driven through /aeroelastic_node/change_state and get_state from the test's node. The
    parameters exist only from configure on; the bag opens on activate and is closed
    (metadata.yaml written) on cleanup while the process still runs; a second node
    (namespace /bad) with an invalid fault value fails configure, stays unconfigured, and
    logs the reason. That nothing is published while inactive is read from the recording:
    no output logged between the deactivate answer and the activate request (the node's
    clock is this host's system clock, so the two marks bound the stretch whatever the load).
    """
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    from std_msgs.msg import Float64
    listener.listen(Float64, 'displacement')
    bag = tmp_path / 'managed'
    node = start('lv_aeroelastic.ros.node',
                 *node_args('-p', 'managed:=true', '-p', f'record_path:={bag}'))
    bad = start('lv_aeroelastic.ros.node',
                *node_args('-p', 'managed:=true', '-p', 'fault_imu_fwd:=banana',
                           '-r', '__ns:=/bad'))
    try:
        change = listener.node.create_client(ChangeState, 'aeroelastic_node/change_state')
        get = listener.node.create_client(GetState, 'aeroelastic_node/get_state')

        def state():
            return call(get, GetState.Request()).current_state.label

        def transition(transition_id, client=change):
            request = ChangeState.Request(transition=Transition(id=transition_id))
            return call(client, request).success

        parameters = listener.node.create_client(GetParameters,
                                                 'aeroelastic_node/get_parameters')

        def declared(name):
            values = call(parameters, GetParameters.Request(names=[name])).values
            return bool(values) and values[0].type != ParameterType.PARAMETER_NOT_SET

        assert state() == 'unconfigured'
        assert not declared('vehicle') and not declared('fault_imu_fwd')
        time.sleep(0.5)
        assert transition(Transition.TRANSITION_CONFIGURE) and state() == 'inactive'
        assert declared('vehicle') and declared('fault_imu_fwd')      # on configure
        time.sleep(0.5)
        assert not listener.got('displacement') and not bag.exists()
        assert transition(Transition.TRANSITION_ACTIVATE) and state() == 'active'
        assert listener.wait_for('displacement', 300, timeout=30)
        assert transition(Transition.TRANSITION_DEACTIVATE)
        inactive_from = time.time_ns()
        assert state() == 'inactive'
        time.sleep(0.6)
        n = len(listener.got('displacement'))
        inactive_to = time.time_ns()
        assert transition(Transition.TRANSITION_ACTIVATE)
        assert listener.wait_for('displacement', n + 300, timeout=30)   # resumed
        assert not (bag / 'metadata.yaml').exists()
        assert transition(Transition.TRANSITION_DEACTIVATE)
        assert transition(Transition.TRANSITION_CLEANUP) and state() == 'unconfigured'
        assert (bag / 'metadata.yaml').exists() and node.poll() is None   # closed, running
        assert transition(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert state() == 'finalized'

        bad_change = listener.node.create_client(ChangeState, 'bad/aeroelastic_node/change_state')
        bad_get = listener.node.create_client(GetState, 'bad/aeroelastic_node/get_state')
        assert not transition(Transition.TRANSITION_CONFIGURE, bad_change)
        assert call(bad_get, GetState.Request()).current_state.label == 'unconfigured'
    finally:
        out = stop(node)
        bad_out = stop(bad)
    assert 'Traceback' not in out, out
    assert 'configure failed: fault_imu_fwd' in bad_out and 'banana' in bad_out, bad_out
    run = read_run(bag)
    assert run.time_s.size > 600
    logged = np.array([log for log, _ in bag_messages(bag, '/displacement')], dtype=np.int64)
    assert logged.size == run.time_s.size
    # nothing while inactive; outputs on both sides of the stretch
    assert not np.any((logged > inactive_from) & (logged < inactive_to))
    assert np.any(logged <= inactive_from) and np.any(logged >= inactive_to)
