# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
flight_replay control as real processes over real DDS: pause, resume, start offset, live rate.

The node runs with the default parameters: the paper's example mode (2 Hz, 1 %, 10 ms,
z_cr = 0.5, z_ic = 1), no buffet, so its trajectory is a function of its inputs alone.

The flight used throughout holds Mach inside the flow-alternation regime (0.85-0.95) for 8 s
at 10 Hz and 0.5 deg; Mach rises by 1e-3 per sample, so every received value names its
sample, while inside the regime Mach shapes nothing (the flow state only reads the regime
flag and, with aoa_per_unit_z_deg = 0, not the angle of attack, Fig. 2).
"""

import re
import subprocess
import sys
import time

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.storage.bags import Decoder, read_bag, read_origin
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import Listener, start, stop

pytestmark = pytest.mark.ros
# 0 .. 8 s at 10 Hz: at 4x, 40 samples per wall second, so the node's reliable inputs (10
# deep) hold a 250 ms stall; its first tick on sim time stalls it by up to about 90 ms, which
# at 50 Hz (200 samples/s) lost up to 7 samples
N_SAMPLES = 81
FLIGHT_TIMES = np.arange(N_SAMPLES) / 10.0
MACH_STEP = 1e-3
FLIGHT_MACH = np.round(0.86 + MACH_STEP * np.arange(N_SAMPLES), 3)
RATE = 4.0
# /clock steps per wall second: the node on sim time ticks once per step, and 250 Hz keeps it
# far from saturating 2 shared cores (its reliable inputs are only 10 deep)
CLOCK_HZ = 250.0
STEP_S = RATE / CLOCK_HZ              # flight seconds per /clock step: 16 ms
# Sim-time arrival jitter: a sample is stamped with the last /clock its receiver processed,
# that of the step before its own or its own, so residuals spread over about one step;
# measured on 2 shared cores: 95th percentile 12-18 ms, 99th 16-28 ms. TYPICAL_S allows two
# steps for 95 % of the samples; STALL_S, for any sample, a 125 ms wall stall of a process.
# Both are far below the 8 s that a clock which ran on (or jumped) over the 2 s pause
# at 4x would shift every later sample by.
TYPICAL_S = 2 * STEP_S + 0.003
STALL_S = 0.5


@pytest.fixture
def flight_csv(tmp_path):
    path = tmp_path / 'regime.csv'
    rows = [f'{t:.2f},{m:.3f},0.5' for t, m in zip(FLIGHT_TIMES, FLIGHT_MACH)]
    path.write_text('time_s,mach,aoa_deg\n' + '\n'.join(rows) + '\n')
    return path


def call(client, request, timeout=10.0):
    """Call a service from the test (the Listener's thread spins the client)."""
    future = client.call_async(request)
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert future.done(), 'no service response'
    return future.result()


def set_double(client, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    request = SetParameters.Request(parameters=[Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                        double_value=value))])
    return call(client, request).results[0]


def clock_s(msg):
    return msg.clock.sec + msg.clock.nanosec * 1e-9


def wait_clock_advance(listener, seconds, timeout=30.0):
    """Wait until /clock has advanced ``seconds`` (sim) past the first one heard."""
    assert listener.wait_for('/clock', 1, timeout), 'no /clock'
    first = clock_s(listener.got('/clock')[0][1])
    deadline = time.monotonic() + timeout
    while clock_s(listener.got('/clock')[-1][1]) - first < seconds:
        assert time.monotonic() < deadline, 'the replay stalled'
        time.sleep(0.005)


def wait_matched(subscription, timeout=20.0):
    deadline = time.monotonic() + timeout
    while subscription.get_publisher_count() == 0:
        assert time.monotonic() < deadline, f'nothing publishes {subscription.topic_name}'
        time.sleep(0.02)


def recorded_mach(bag):
    """(arrival time from the node's start, value) of every Mach sample the node recorded."""
    contents = read_bag(bag)
    decode = Decoder(contents)
    origin = read_origin(contents.file)
    rows = [((log_ns - origin) * 1e-9, decode(topic, data).data)
            for topic, log_ns, _, data in contents.messages if topic.endswith('/mach')]
    return np.array(rows).T


def arrivals(mach):
    """
    Check the recorded Mach samples; return their arrival minus flight times.

    Every sample once and in order, the first one at the node's t0.
    """
    times, values = mach
    index = np.rint((values - FLIGHT_MACH[0]) / MACH_STEP).astype(int)
    np.testing.assert_array_equal(values, FLIGHT_MACH[index])   # values of the flight only
    np.testing.assert_array_equal(index, np.arange(N_SAMPLES))
    assert times[0] == 0.0
    residual = times - FLIGHT_TIMES
    residual -= np.median(residual)    # the node's t0 is the flight time of its first /clock
    return residual


def assert_jitter(residual):
    assert np.percentile(np.abs(residual), 95) < TYPICAL_S
    assert np.max(np.abs(residual)) < STALL_S


def fly(tmp_path, flight_csv, name, pause_after_s=None, pause_wall_s=2.0):
    """
    Fly the regime flight at RATE driving /clock into aeroelastic_node on sim time, recorded.

    Discovery on loaded cores takes seconds and is not symmetric (a subscriber may match a
    publisher well after the publisher matched it), so the replay is paused before its start
    until the node answers a service call (its endpoints and the test's have matched both
    ways), then resumed. With ``pause_after_s``: pause once /clock has advanced that far, hold
    ``pause_wall_s`` wall seconds, resume. Returns the run, its recorded Mach samples, what
    the test heard and the service answers.
    """
    from rcl_interfaces.srv import GetParameters
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    bag = tmp_path / name
    listener = Listener(f'replay_test_{name}')
    clock = listener.listen(Clock, '/clock')
    displacement = listener.listen(Float64, 'displacement')
    pause = listener.node.create_client(Trigger, 'pause')
    resume = listener.node.create_client(Trigger, 'resume')
    node_parameters = listener.node.create_client(GetParameters,
                                                  '/aeroelastic_node/get_parameters')
    replay = start('lv_aeroelastic.ros.replay', '-p', f'flight:={flight_csv}', '-p',
                   f'rate:={RATE}', '-p', 'publish_clock:=true', '-p',
                   f'clock_rate_hz:={CLOCK_HZ}', '-p', 'wait_for_subscriber_s:=60.0')
    node = None
    answers, window = {}, None
    try:
        assert pause.wait_for_service(timeout_sec=20.0)
        assert resume.wait_for_service(timeout_sec=20.0)
        answers['pause_first'] = call(pause, Trigger.Request())  # no node yet: not started
        # reliable inputs: the test counts every sample
        node = start('lv_aeroelastic.ros.node', '-p', f'record_path:={bag}', '-p',
                     'use_sim_time:=true', '-p', 'sensor_qos:=false')
        assert node_parameters.wait_for_service(timeout_sec=20.0)
        call(node_parameters, GetParameters.Request(names=['rate_hz']))
        for subscription in (clock, displacement):
            wait_matched(subscription)
        answers['resume_first'] = call(resume, Trigger.Request())
        if pause_after_s is not None:
            wait_clock_advance(listener, pause_after_s)
            answers['pause'] = call(pause, Trigger.Request())
            paused = time.monotonic()
            answers['pause_again'] = call(pause, Trigger.Request())
            time.sleep(pause_wall_s)
            window = (paused, time.monotonic())  # from the pause's answer to the resume call
            answers['resume'] = call(resume, Trigger.Request())
            answers['resume_again'] = call(resume, Trigger.Request())
        assert replay.wait(timeout=40) == 0
    finally:
        replay_out = stop(replay)
        time.sleep(0.5)
        node_out = stop(node) if node is not None else ''
        heard = {topic: listener.got(topic) for topic in ('/clock', 'displacement')}
        listener.close()
    assert 'recording closed' in node_out and 'Traceback' not in node_out, node_out
    assert f'flight ended after {N_SAMPLES} samples' in replay_out, replay_out
    return read_run(bag), read_flight(bag), recorded_mach(bag), heard, answers, window


def test_pause_holds_the_node_and_the_run_equals_the_unpaused_one(tmp_path, flight_csv):
    """
    Pause 2 s mid-regime: /clock stops, the node on sim time holds; resume goes on exactly.

    Compared with an unpaused run of the same flight: the node received the same samples
    (values, in order) at the same sim times within the jitter (see TYPICAL_S), and the
    trajectories agree to 1e-6. They can be compared exactly because Mach is in the regime
    from the first sample, which goes out in the first replay step, with the first /clock,
    and so is applied at the node's t0 in both runs; after that, input arrival times shape
    nothing (inside the regime Mach only sets the regime flag). A clock that ran on during the
    pause would have made the node leave the regime (input_timeout_s = 0.5 s of silence) and
    shifted every later arrival by 8 s; one that jumped on resume, the same shift.
    """
    params = make_parameters()
    runs = {}
    for name, pause_after_s in (('unpaused', None), ('paused', 3.0)):
        run, inputs, mach, heard, answers, window = fly(tmp_path, flight_csv, name,
                                                        pause_after_s)
        # each run is the offline simulation of what it received, when it received it
        offline = Simulation(params, always_active=False).run(flight=inputs, times=run.time_s)
        assert np.max(np.abs(offline.displacement - run.displacement)) < 1e-6
        assert run.regime_active.all()              # never left the regime, not even paused
        residual = arrivals(mach)
        assert_jitter(residual)
        clock = np.array([clock_s(m) for _, m in heard['/clock']])
        assert np.all(np.diff(clock) >= 0.0)
        # the whole /clock span is the flight's 8 s, however long the wall time was
        assert clock[-1] - clock[0] == pytest.approx(FLIGHT_TIMES[-1], abs=STALL_S)
        runs[name] = run, inputs, residual
        assert answers['pause_first'].success
        assert 'paused before the start' in answers['pause_first'].message
        assert answers['resume_first'].success
        if window is None:
            continue
        assert answers['pause'].success, answers['pause'].message
        paused_at = float(re.search(r'paused at flight time ([\d.]+) s',
                                    answers['pause'].message).group(1))
        assert pause_after_s - STEP_S < paused_at < FLIGHT_TIMES[-1] - 0.5  # mid-flight
        assert not answers['pause_again'].success
        assert 'already paused' in answers['pause_again'].message
        assert answers['resume'].success and 'resumed at flight time' in \
            answers['resume'].message
        assert not answers['resume_again'].success
        assert 'not paused' in answers['resume_again'].message
        # during the pause (after the messages in flight, 0.1 s): no /clock, so no tick
        # and no displacement from the node at all: its state is exactly held
        hold = (window[0] + 0.1, window[1])
        for topic in ('/clock', 'displacement'):
            during = [t for t, _ in heard[topic] if hold[0] < t < hold[1]]
            assert during == [], f'{len(during)} {topic} messages while paused'
        before = [clock_s(m) for t, m in heard['/clock'] if t <= window[0]]
        after = [clock_s(m) for t, m in heard['/clock'] if t >= window[1]]
        assert 0.0 <= after[0] - before[-1] < STALL_S  # no jump over the pause
        ticks = [t for t, _ in heard['displacement'] if t <= window[0]]
        assert ticks and window[0] - ticks[-1] < 0.5  # it was ticking just before
        assert any(t >= window[1] for t, _ in heard['displacement'])  # and after

    paused, _, paused_residual = runs['paused']
    unpaused, unpaused_inputs, unpaused_residual = runs['unpaused']
    # the same samples at the same sim times (from each run's own t0) ...
    assert_jitter(paused_residual - unpaused_residual)
    # ... so the same trajectory, compared over the common span
    common = paused.time_s <= unpaused.time_s[-1]
    assert paused.time_s[common][-1] > FLIGHT_TIMES[-1] - STALL_S
    other = Simulation(params, always_active=False).run(flight=unpaused_inputs,
                                                        times=paused.time_s[common])
    assert np.max(np.abs(other.displacement - paused.displacement[common])) < 1e-6
    assert np.max(np.abs(other.force - paused.force[common])) < 1e-6


def start_replay(listener, flight_csv, *params):
    """
    Start flight_replay paused before its start, let the test subscribe, then resume it.

    A replay starts once its mach subscribers matched (it then waits 0.5 s more), but on
    loaded cores the test's own subscriber sometimes matched later, so it first pauses the
    replay (nothing subscribes yet), subscribes, waits until matched and resumes.
    """
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    pause = listener.node.create_client(Trigger, 'pause')
    resume = listener.node.create_client(Trigger, 'resume')
    clock = listener.listen(Clock, '/clock')
    replay = start('lv_aeroelastic.ros.replay', '-p', f'flight:={flight_csv}', '-p',
                   'publish_clock:=true', '-p', f'clock_rate_hz:={CLOCK_HZ}', '-p',
                   'wait_for_subscriber_s:=60.0', *params)
    assert pause.wait_for_service(timeout_sec=20.0), stop(replay)
    answer = call(pause, Trigger.Request())
    assert answer.success and 'before the start' in answer.message, answer.message
    for subscription in (clock, listener.listen(Float64, 'mach')):
        wait_matched(subscription)
    assert call(resume, Trigger.Request()).success
    return replay


def arrival_clock(heard_clock, heard_mach):
    """Return the last /clock value heard when each Mach sample arrived (as a node stamps)."""
    clock_wall = np.array([t for t, _ in heard_clock])
    clock = np.array([clock_s(m) for _, m in heard_clock])
    mach_wall = np.array([t for t, _ in heard_mach])
    last = np.searchsorted(clock_wall, mach_wall, side='right') - 1
    return clock[np.maximum(last, 0)], clock[0]


@pytest.fixture
def listener():
    node = Listener('replay_test_listener')
    yield node
    node.close()


def test_start_offset(listener, flight_csv):
    """
    start_offset_s = 5.05 s: sample 50 (5.0 s) first, at the start, then 51 on; /clock too.

    Arrival sim times are those a node on sim time would stamp (the last /clock heard), so
    they must be flight time - 5.05 s within the jitter of TYPICAL_S: a clock started at
    flight time 0 would be 5 s off. /clock itself starts at B + 5.05 s (B logged).
    """
    offset = 5.05
    replay = start_replay(listener, flight_csv, '-p', f'rate:={RATE}', '-p',
                          f'start_offset_s:={offset}')
    try:
        assert replay.wait(timeout=30) == 0
    finally:
        out = stop(replay)
    first = int(np.searchsorted(FLIGHT_TIMES, offset, side='right')) - 1
    assert first == 50
    assert f'flight ended after {N_SAMPLES - first} samples' in out, out
    assert 'started at flight time 5.050 s' in out, out
    heard_mach = listener.got('mach')
    values = np.array([m.data for _, m in heard_mach])
    np.testing.assert_array_equal(values, FLIGHT_MACH[first:])
    stamps, clock0 = arrival_clock(listener.got('/clock'), heard_mach)
    due = np.maximum(FLIGHT_TIMES[first:], offset) - offset
    assert np.percentile(np.abs(stamps - clock0 - due), 95) < TYPICAL_S
    assert np.max(np.abs(stamps - clock0 - due)) < STALL_S
    sec, nanosec = re.search(r'/clock = (\d+)\.(\d{9}) s \+ lead_s', out).groups()
    first_clock = listener.got('/clock')[0][1].clock
    start_ns = first_clock.sec * 10 ** 9 + first_clock.nanosec
    # at B + start_offset_s, or a little later if the test missed the very first /clock
    assert 0 <= start_ns - (int(sec) * 10 ** 9 + int(nanosec) + round(offset * 1e9)) \
        < STALL_S * 1e9


def test_live_rate_change_goes_on_from_the_current_flight_time(listener, flight_csv):
    """
    4x, then rate := 8 mid-flight: /clock's slope against wall time doubles, with no jump.

    Refused on the way: rate = 0 (below its range) and start_offset_s (read-only); neither
    changes the replay. The slopes are fitted to /clock against its wall arrival times (ms
    jitter over 0.5 s windows: well under 5 %); at the change the two fitted lines meet
    within the change's response time times the slope difference plus STALL_S / 10, where
    restarting at the new speed from the flight's start would jump 2 s of flight.
    """
    from rcl_interfaces.srv import SetParameters
    replay = start_replay(listener, flight_csv, '-p', f'rate:={RATE}')
    try:
        client = listener.node.create_client(SetParameters, '/flight_replay/set_parameters')
        assert client.wait_for_service(timeout_sec=20.0)
        wait_clock_advance(listener, 1.0)
        refused = set_double(client, 'rate', 0.0)
        assert not refused.successful and 'rate' in refused.reason
        refused = set_double(client, 'start_offset_s', 1.0)
        assert not refused.successful and 'start_offset_s' in refused.reason
        wait_clock_advance(listener, 2.5)
        sent = time.monotonic()
        accepted = set_double(client, 'rate', 2 * RATE)
        answered = time.monotonic()
        assert accepted.successful, accepted.reason
        assert replay.wait(timeout=30) == 0
    finally:
        out = stop(replay)
    assert f'flight ended after {N_SAMPLES} samples' in out, out
    assert f'rate = {2 * RATE}' in out, out
    heard = listener.got('/clock')
    wall = np.array([t for t, _ in heard])
    clock = np.array([clock_s(m) for _, m in heard]) - clock_s(heard[0][1])
    assert np.all(np.diff(clock) >= 0.0)
    before = (wall > wall[0] + 0.05) & (wall < sent)
    after = wall > answered + 0.02
    slope_before, at_before = np.polyfit(wall[before] - sent, clock[before], 1)
    slope_after, at_after = np.polyfit(wall[after] - sent, clock[after], 1)
    assert slope_before == pytest.approx(RATE, rel=0.05)
    assert slope_after == pytest.approx(2 * RATE, rel=0.05)
    # the change took effect somewhere in [sent, answered]: the lines meet there
    assert abs(at_after - at_before) < RATE * (answered - sent) + STALL_S / 10
    assert len(listener.got('mach')) == N_SAMPLES


@pytest.mark.parametrize('setting, name', [('rate:=0.0', 'rate'),
                                           ('start_offset_s:=-1.0', 'start_offset_s'),
                                           ('start_offset_s:=9.0', 'start_offset_s')])
def test_invalid_values_are_refused_at_start_up(flight_csv, setting, name):
    """Out of range, or beyond the flight's 8 s: exit status 2 and one line naming it."""
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.replay', '--ros-args',
                           '-p', f'flight:={flight_csv}', '-p', setting],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and proc.stdout == '', proc.stderr
    assert lines[0].startswith('flight_replay: ')
