# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
flight_replay control as real processes over real DDS: pause, resume, start offset, live rate.

The node runs the paper's example mode (2 Hz, 1 %, 10 ms, z_cr = 0.5), no buffet, started at
z = 0 with z' = 4 pi /s (amplitude 1, no side changed: the same start whether the coupling is
on from t = 0 or switched on at t = 0), so its trajectory is a function of its inputs alone and,
in the regime from its first tick, that of test/reference_modal.py (coupling on throughout).

Nothing here is timed against the wall clock: what a pause, an offset or a live rate
change must do is checked on the values of /clock, the replay's own log of B (/clock = B +
flight time) and the flight times it reports, and on the node's recording. The /clock slope
against wall time before and after a live rate change is ``tools/bench.py --sections replay``.

The flight used throughout holds Mach inside the flow-alternation regime (0.85-0.95) for 8 s
at 10 Hz and 0.5 deg; Mach rises by 1e-3 per sample, so every received value names its
sample, while inside the regime Mach shapes nothing (the flow state only reads the regime
flag and, with aoa_per_unit_z_deg = 0, not the angle of attack, Fig. 2).
"""

import copy
import functools
import math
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
from reference_modal import PAPER_MODE, reference_modal
from ros_helpers import call as call_service, Listener, start, stop

pytestmark = pytest.mark.ros
# 0 .. 8 s at 10 Hz: at 2x, 20 samples per wall second, so the node's reliable inputs (10
# deep) hold a 500 ms stall of the node (its first tick on sim time stalls it by up to about
# 90 ms; at 50 Hz, 200 samples/s, that lost up to 7 samples)
N_SAMPLES = 81
FLIGHT_TIMES = np.arange(N_SAMPLES) / 10.0
MACH_STEP = 1e-3
FLIGHT_MACH = np.round(0.86 + MACH_STEP * np.arange(N_SAMPLES), 3)
RATE = 2.0
# /clock steps per wall second: the node on sim time ticks once per step, and 250 Hz keeps it
# far from saturating 2 shared cores (its reliable inputs are only 10 deep)
CLOCK_HZ = 250.0
STEP_S = RATE / CLOCK_HZ              # flight seconds per /clock step: 8 ms
# Sim-time arrival jitter: a sample is stamped with the last /clock its receiver processed,
# so its residual is about a step on an idle machine (measured 95th percentile 12-18 ms at 4x)
# and grows with any stall of a process on a loaded one (a 0.5 s stall is 1 s of flight at
# 2x). The bound only has to tell such jitter from what a wrong pause does: a clock that ran
# on (or jumped) over the 2 s pause at 2x shifts every later sample by 4 s.
STALL_S = 2.0
#: the node's mode and start (see the module docstring), and the same for the reference
NODE_ARGS = ('-p', 'initial_displacement:=0.0', '-p', f'initial_velocity:={4 * math.pi!r}')
REFERENCE = copy.deepcopy(PAPER_MODE)
REFERENCE['modes'][0].update(initial_displacement=0.0, initial_velocity=4 * math.pi)
# Mach is stale after 2 s of sim time: 1 s of a stalled process at 2x (the stale exit happens at
# a live tick and is not in the recording), while the 4 s of silence that a clock running on
# over the 2 s pause would give still exits the regime
INPUT_TIMEOUT_S = 2.0
# DEEP: a reader queue no Python listener falls behind (the test counts every message)
DEEP = 1000

# the replay's services are called at once (the tests ask before and after the node runs)
call = functools.partial(call_service, wait=None)


@pytest.fixture
def flight_csv(tmp_path):
    path = tmp_path / 'regime.csv'
    rows = [f'{t:.2f},{m:.3f},0.5' for t, m in zip(FLIGHT_TIMES, FLIGHT_MACH)]
    path.write_text('time_s,mach,aoa_deg\n' + '\n'.join(rows) + '\n')
    return path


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
    assert np.max(np.abs(residual)) < STALL_S


def clock_base(replay_out):
    """Return B (s) from the replay's log: /clock = B + lead_s + flight time."""
    sec, nanosec = re.search(r'/clock = (\d+)\.(\d{9}) s \+ lead_s', replay_out).groups()
    return int(sec) + int(nanosec) * 1e-9


def fly(tmp_path, flight_csv, name, pause_after_s=None, pause_wall_s=2.0):
    """
    Fly the regime flight at RATE driving /clock into aeroelastic_node on sim time, recorded.

    Discovery on loaded cores takes seconds and is not symmetric (a subscriber may match a
    publisher well after the publisher matched it), so the replay is paused before its start
    until the node answers a service call (its endpoints and the test's have matched both
    ways), then resumed. With ``pause_after_s``: pause once /clock has advanced that far, hold
    ``pause_wall_s`` wall seconds, resume. Returns the run, its recorded Mach samples, what
    the test heard, the service answers, the (monotonic) marks of the pause's answer and of
    the resume call, and B of the replay's /clock.
    """
    from rcl_interfaces.srv import GetParameters
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    bag = tmp_path / name
    listener = Listener(f'replay_test_{name}')
    clock = listener.listen(Clock, '/clock', DEEP)
    displacement = listener.listen(Float64, 'displacement')
    pause = listener.node.create_client(Trigger, 'pause')
    resume = listener.node.create_client(Trigger, 'resume')
    node_parameters = listener.node.create_client(GetParameters,
                                                  'aeroelastic_node/get_parameters')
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
                     'use_sim_time:=true', '-p', 'sensor_qos:=false', *NODE_ARGS, '-p',
                     f'input_timeout_s:={INPUT_TIMEOUT_S}')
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
    return (read_run(bag), read_flight(bag), recorded_mach(bag), heard, answers, window,
            clock_base(replay_out))


def test_pause_holds_the_node_and_the_run_equals_the_unpaused_one(tmp_path, flight_csv):
    """
    Pause 2 s mid-regime: /clock stops, the node on sim time holds; resume goes on exactly.

    Compared with an unpaused run of the same flight: the node received the same samples
    (values, in order) at the same sim times within the jitter (see STALL_S), and the
    trajectories agree to 1e-6. They can be compared exactly because Mach is in the regime
    from the first sample, which goes out in the first replay step, with the first /clock,
    and so is applied at the node's t0 in both runs; after that, input arrival times shape
    nothing (inside the regime Mach only sets the regime flag). A clock that ran on during the
    pause would have made the node leave the regime (4 s of silence, input_timeout_s = 2 s) and
    shifted every later arrival by 4 s; one that jumped on resume, the same shift. While
    paused, every /clock the test hears is one sent before the pause (at most B + the flight
    time the pause reports), and the replay resumes at the flight time it paused at.

    Each run is also the independent reference (test/reference_modal.py, DOP853 with events,
    no code shared): measured against itself at rtol 1e-13 its error is 2.4e-9
    (test_reference_modal.py), the live run equals the offline core to round-off, so 1e-7,
    where a modelling difference (a lag, a threshold, a sign) shows at 1e-2.
    """
    params = make_parameters({'initial_displacement': 0.0, 'initial_velocity': 4 * math.pi})
    runs = {}
    for name, pause_after_s in (('unpaused', None), ('paused', 3.0)):
        run, inputs, mach, heard, answers, window, base = fly(tmp_path, flight_csv, name,
                                                              pause_after_s)
        # each run is the offline simulation of what it received, when it received it
        offline = Simulation(params, always_active=False).run(flight=inputs, times=run.time_s)
        assert np.max(np.abs(offline.displacement - run.displacement)) < 1e-6
        assert run.regime_active.all()              # never left the regime, not even paused
        reference = reference_modal(REFERENCE, run.time_s[-1], run.time_s)
        assert np.max(np.abs(reference['fairing_deflection_m'] - run.displacement)) < 1e-7
        assert np.max(np.abs(reference['force'] - run.force)) < 1e-7
        assert np.abs(run.displacement).max() > 1.5              # it grew: events happened
        residual = arrivals(mach)
        assert_jitter(residual)
        clock = np.array([clock_s(m) for _, m in heard['/clock']])
        assert np.all(np.diff(clock) >= 0.0)
        # the whole /clock span is the flight's 8 s, however long the wall time was
        assert 0.0 <= clock[0] - base < STALL_S
        assert FLIGHT_TIMES[-1] <= clock[-1] - base < FLIGHT_TIMES[-1] + STALL_S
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
        assert f'already paused at flight time {paused_at:.3f} s' == \
            answers['pause_again'].message                        # the flight time held
        assert answers['resume'].success
        assert answers['resume'].message.startswith(f'resumed at flight time {paused_at:.3f} s')
        assert not answers['resume_again'].success
        assert 'not paused' in answers['resume_again'].message
        # while paused no /clock was sent: all heard then were sent before the pause, so at
        # most B + paused_at (its message rounds to 0.5 ms); heard after, a message may be
        # one sent before the pause (a loaded listener lags), so the rest is read from the
        # values in their order: /clock goes on from the pause point, with no jump over it
        during = [clock_s(m) for t, m in heard['/clock'] if window[0] < t < window[1]]
        assert all(c - base <= paused_at + 5e-4 for c in during), during[-3:]
        values = clock - base
        i = int(np.searchsorted(values, paused_at + 5e-4, side='right'))
        assert 0 < i < values.size and values[i] - values[i - 1] < STALL_S
        assert run.time_s[-1] > paused_at + 1.0                  # the node went on after it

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
    clock = listener.listen(Clock, '/clock', DEEP)
    replay = start('lv_aeroelastic.ros.replay', '-p', f'flight:={flight_csv}', '-p',
                   'publish_clock:=true', '-p', f'clock_rate_hz:={CLOCK_HZ}', '-p',
                   'wait_for_subscriber_s:=60.0', *params)
    assert pause.wait_for_service(timeout_sec=20.0), stop(replay)
    answer = call(pause, Trigger.Request())
    assert answer.success and 'before the start' in answer.message, answer.message
    for subscription in (clock, listener.listen(Float64, 'mach', DEEP)):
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
    they must be flight time - 5.05 s within the jitter of STALL_S: a clock started at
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
    assert np.max(np.abs(stamps - clock0 - due)) < STALL_S
    sec, nanosec = re.search(r'/clock = (\d+)\.(\d{9}) s \+ lead_s', out).groups()
    first_clock = listener.got('/clock')[0][1].clock
    start_ns = first_clock.sec * 10 ** 9 + first_clock.nanosec
    # at B + start_offset_s, or a little later if the test missed the very first /clock
    assert 0 <= start_ns - (int(sec) * 10 ** 9 + int(nanosec) + round(offset * 1e9)) \
        < STALL_S * 1e9


def test_live_rate_change_goes_on_from_the_current_flight_time(listener, flight_csv):
    """
    2x, then rate := 4 mid-flight: the flight goes on from where it was, at the new rate.

    Refused on the way: rate = 0 (below its range) and start_offset_s (read-only); neither
    changes the replay. The replay logs the flight time X at which the new rate took effect:
    every /clock heard before the request is at most B + X (to the 0.5 ms of the log's
    rounding; one heard after the answer may still be an old one, a loaded listener lags),
    /clock never goes back nor jumps at X, and every sample arrives once, in order, so the
    flight neither restarted nor skipped. How /clock's slope against wall time doubles is a
    timing figure: ``tools/bench.py --sections replay``.
    """
    from rcl_interfaces.srv import SetParameters
    replay = start_replay(listener, flight_csv, '-p', f'rate:={RATE}')
    try:
        client = listener.node.create_client(SetParameters, 'flight_replay/set_parameters')
        assert client.wait_for_service(timeout_sec=20.0)
        wait_clock_advance(listener, 1.0)
        refused = set_double(client, 'rate', 0.0)
        assert not refused.successful and 'rate' in refused.reason
        refused = set_double(client, 'start_offset_s', 1.0)
        assert not refused.successful and 'start_offset_s' in refused.reason
        wait_clock_advance(listener, 2.5)
        sent = time.monotonic()
        accepted = set_double(client, 'rate', 2 * RATE)
        assert accepted.successful, accepted.reason
        assert replay.wait(timeout=30) == 0
    finally:
        out = stop(replay)
    assert f'flight ended after {N_SAMPLES} samples' in out, out
    changed_at = float(re.search(rf'rate = {2 * RATE} at flight time ([\d.]+) s',
                                 out).group(1))
    assert 2.5 <= changed_at < FLIGHT_TIMES[-1]
    base = clock_base(out)
    heard = listener.got('/clock')
    clock = np.array([clock_s(m) for _, m in heard]) - base
    wall = np.array([t for t, _ in heard])
    assert np.all(np.diff(clock) >= 0.0)
    assert np.all(clock[wall < sent] <= changed_at + 5e-4)
    i = int(np.searchsorted(clock, changed_at + 5e-4, side='right'))
    assert 0 < i < clock.size and clock[i] - clock[i - 1] < STALL_S    # no jump at X
    assert clock[-1] >= FLIGHT_TIMES[-1]
    values = np.array([m.data for _, m in listener.got('mach')])
    np.testing.assert_array_equal(values, FLIGHT_MACH)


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
