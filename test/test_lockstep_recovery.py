# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Lockstep that recovers, and takes only the answer a frame's stamp gives it (docs/model.md 10).

Real nodes over DDS: aeroelastic_node in lockstep with flight_software_example (the bare rate
loop: its command is a function of the frame's reading alone, so a restarted one answers as
the first did). A flight software killed and restarted, a lifecycle deactivate and activate,
a cleanup and configure, and a second flight software must each leave the recording byte for
byte what an uninterrupted run records. A frame 0 without a flight software says so, and
commands stamped outside the open frame (wall-clock time, INT32_MAX, stale, early) are placed
by the frame their stamp falls in or refused and counted.
"""

import math
import os
from pathlib import Path
import signal
import sys
import time

from lv_aeroelastic.storage.bags import read_bag
from lv_aeroelastic.storage.flights import read_bag_commands
import pytest
from ros_helpers import call, Listener, relative_topic, ROOT, start, stop

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100  (tools/hil.py: the bench's arguments)

pytestmark = pytest.mark.ros
DURATION = 4.0   # long enough that frame 40 of the lifecycle test comes well before the end
FRAMES = int(DURATION * hil.FRAME_HZ)
TIMEOUT = '0.3'   # lockstep_timeout_s: a late frame is offered again every 0.3 s
# what must be the same bits (/diagnostics holds wall-clock numbers)
OUTPUTS = ('/displacement', '/force', '/envelope', '/amplitude', '/bending_mode',
           '/fairing_deflection', '/flow_state', '/imu/imu_fwd', '/imu/imu_aft',
           '/gimbal_state', '/gimbal_command', '/mach', '/angle_of_attack', '/faults')
FSW = 'lv_aeroelastic.ros.flight_software_example'
NODE = 'lv_aeroelastic.ros.node'


def node_args(bag: Path, duration: float = DURATION) -> list[str]:
    return [*hil.node_args(hil.VEHICLE, hil.FLIGHT, duration, bag),
            '-p', f'lockstep_timeout_s:={TIMEOUT}']


def fsw() -> 'subprocess.Popen':  # noqa: F821
    return start(FSW, *hil.fsw_args(hil.GAIN, None))


def messages(bag: Path) -> list:
    contents = read_bag(bag)
    assert contents.complete
    out = [(relative_topic(topic), log_ns, data) for topic, log_ns, _, data
           in contents.messages]
    return [m for m in out if m[0] in OUTPUTS]


def clock_ns(listener) -> list[int]:
    return [m.clock.sec * 1_000_000_000 + m.clock.nanosec for _, m in listener.got('/clock')]


def frame_ns(j: int) -> int:
    return round(j * 1e9 / hil.FRAME_HZ)


def wait_frame(listener, j: int, timeout: float = 60.0, proc=None) -> None:
    """Wait until /clock has reached frame j."""
    deadline = time.monotonic() + timeout
    while not clock_ns(listener) or max(clock_ns(listener)) < frame_ns(j):
        assert time.monotonic() < deadline, f'frame {j} never came'
        assert proc is None or proc.poll() is None, 'the node stopped'
        time.sleep(0.01)


def run_to_end(node, timeout: float = 180.0) -> str:
    try:
        node.wait(timeout=timeout)
    finally:
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    return out


@pytest.fixture(scope='module')
def reference(tmp_path_factory) -> list:
    """Return an uninterrupted run's recording (the outputs)."""
    bag = tmp_path_factory.mktemp('reference') / 'bag'
    fs = fsw()
    try:
        run_to_end(start(NODE, *node_args(bag)))
    finally:
        stop(fs)
    out = messages(bag)
    assert sum(topic == '/gimbal_command' for topic, _, _ in out) == FRAMES
    return out


def test_a_restarted_flight_software_is_answered_with_the_same_bits(reference, tmp_path):
    """
    Hung at frame 80 and killed, the flight software's successor gets that frame again.

    The first flight software answers frames 0-79 and then none (test/fsw_falls_silent.py), so
    the run stops at frame 80 whatever the load. The waiting frame's /clock and readings are
    offered again at each timeout (the new flight software never heard them), not recorded
    twice: the recording is the reference's.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    bag = tmp_path / 'bag'
    listener = Listener('restart_watch')
    listener.listen(Clock, '/clock', qos=100)
    listener.listen(DiagnosticArray, '/diagnostics')
    node = start(NODE, *node_args(bag))
    stuck = frame_ns(80)
    env = dict(os.environ, LV_SILENT_FROM_NS=str(stuck),
               PYTHONPATH=os.pathsep.join([str(ROOT / 'test'), os.environ['PYTHONPATH']]))
    first = start('fsw_falls_silent', *hil.fsw_args(hil.GAIN, None), env=env)
    try:
        wait_frame(listener, 80, proc=node)

        def offers() -> list[int]:
            return [int(v.value) for _, a in listener.got('/diagnostics') for s in a.status
                    for v in s.values if v.key == 'lockstep_offers']
        deadline = time.monotonic() + 60.0
        # several timeouts: each offers the frame again, /clock and then /diagnostics saying so
        while clock_ns(listener).count(stuck) < 3 or max(offers(), default=0) < 2:
            assert time.monotonic() < deadline, ('the frame was not offered again',
                                                 clock_ns(listener).count(stuck), offers())
            time.sleep(0.05)
        assert max(clock_ns(listener)) == stuck, 'a frame went by without its answer'
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
        second = fsw()
        try:
            out = run_to_end(node)
        finally:
            fsw_out = stop(second)
    finally:
        listener.close()
        stop(node)
        stop(first)
    assert 'offered again' in out, out
    assert 'Traceback' not in fsw_out, fsw_out
    assert messages(bag) == reference


def test_a_managed_lockstep_node_goes_on_after_every_transition(reference, tmp_path):
    """
    deactivate, activate; cleanup, configure, activate: lockstep goes on each time.

    An activate while active is refused (rclpy's own service raised, ending the process).

    The flight software is stopped (SIGSTOP) before the deactivate, so the frame is open when
    the node deactivates, and its answer comes (SIGCONT) while the node is inactive: the node
    holds it and, activated, goes on. The first configuration's recording is the reference
    run's (the pause changes nothing); the second starts again from frame 0 (the flight
    software starts over on /clock going back) and records the reference run too.
    """
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rosgraph_msgs.msg import Clock
    node = start(NODE, '-p', 'managed:=true', *node_args(tmp_path / 'rec'))
    fs = fsw()
    listener = Listener('lifecycle_manager')
    try:
        listener.listen(Clock, '/clock', qos=100)
        change = listener.node.create_client(ChangeState, 'aeroelastic_node/change_state')
        get = listener.node.create_client(GetState, 'aeroelastic_node/get_state')

        def go(transition_id, label, ok=True):
            request = ChangeState.Request(transition=Transition(id=transition_id))
            assert call(change, request, 20.0, 60.0).success == ok, label
            assert call(get, GetState.Request(), 20.0, 30.0).current_state.label == label

        go(Transition.TRANSITION_CONFIGURE, 'inactive')
        go(Transition.TRANSITION_ACTIVATE, 'active')
        go(Transition.TRANSITION_ACTIVATE, 'active', ok=False)   # refused; the node goes on
        wait_frame(listener, 40, proc=node)
        os.killpg(fs.pid, signal.SIGSTOP)
        go(Transition.TRANSITION_DEACTIVATE, 'inactive')
        time.sleep(0.2)   # a frame answered before the deactivate may still be on its way
        stuck = max(clock_ns(listener))
        os.killpg(fs.pid, signal.SIGCONT)   # its answer comes while the node is inactive
        time.sleep(1.0)
        assert max(clock_ns(listener)) == stuck, 'an inactive node went on'
        go(Transition.TRANSITION_ACTIVATE, 'active')
        wait_frame(listener, FRAMES, proc=node)   # the held answer taken: to the end
        go(Transition.TRANSITION_DEACTIVATE, 'inactive')
        go(Transition.TRANSITION_CLEANUP, 'unconfigured')
        heard = len(clock_ns(listener))
        go(Transition.TRANSITION_CONFIGURE, 'inactive')
        go(Transition.TRANSITION_ACTIVATE, 'active')
        deadline = time.monotonic() + 60
        while frame_ns(FRAMES) not in clock_ns(listener)[heard:]:
            assert time.monotonic() < deadline, 'the second configuration never ended'
            time.sleep(0.02)
        time.sleep(0.3)   # the last frame's outputs recorded
    finally:
        listener.close()
        out = stop(node)
        fsw_out = stop(fs)
    assert 'Traceback' not in out and 'failed' not in out, out
    assert 'change_state: no transition 3 from active' in out, out
    assert 'started again' in fsw_out, fsw_out
    bags = sorted(tmp_path.glob('rec*'))
    assert len(bags) == 2, bags
    for bag in bags:
        assert messages(bag) == reference, bag


def test_two_flight_softwares_give_the_bits_of_one_and_a_warning(reference, tmp_path):
    """
    Each frame takes the first answer stamped in it; the second's are stale, counted.

    The first flight software falls silent at frame 40 (test/fsw_falls_silent.py), so the
    run waits there for the second whatever the load and discovery take (started together,
    the second was once matched only after a 4 s run at 3.5x real time was over); once the
    second answers, the first answers again: two answer every frame.
    """
    from rosgraph_msgs.msg import Clock
    bag = tmp_path / 'bag'
    again = tmp_path / 'speak_again'
    listener = Listener('second_watch')
    listener.listen(Clock, '/clock', qos=100)
    node = start(NODE, *node_args(bag))
    env = dict(os.environ, LV_SILENT_FROM_NS=str(frame_ns(40)), LV_SPEAK_AGAIN_FILE=str(again),
               PYTHONPATH=os.pathsep.join([str(ROOT / 'test'), os.environ['PYTHONPATH']]))
    first = start('fsw_falls_silent', *hil.fsw_args(hil.GAIN, None), env=env)
    second = None
    try:
        wait_frame(listener, 40, proc=node)
        second = fsw()
        wait_frame(listener, 80, proc=node)    # the second answers
        again.touch()
        out = run_to_end(node)
    finally:
        listener.close()
        if node.poll() is None:
            stop(node)
        for proc in (first, second):
            if proc is not None:
                stop(proc)
    assert '2 publishers on gimbal_command' in out, out
    done = [line for line in out.splitlines() if 'done: lockstep' in line]
    assert len(done) == 1 and 'commands_stale' in done[0], out
    assert messages(bag) == reference


def test_frame_0_without_a_flight_software_says_so_at_once():
    """No gimbal_command publisher: a log line and /diagnostics say what frame 0 waits for."""
    from diagnostic_msgs.msg import DiagnosticArray
    node = start(NODE, '-p', f'vehicle:={hil.VEHICLE}', '-p', f'flight:={hil.FLIGHT}',
                 '-p', 'lockstep:=true')
    listener = Listener('frame0_watch')
    try:
        listener.listen(DiagnosticArray, '/diagnostics')
        assert listener.wait_for('/diagnostics', 1, timeout=60), 'no /diagnostics'
        status = listener.got('/diagnostics')[0][1].status[0]
        values = {kv.key: kv.value for kv in status.values}
        assert values['lockstep_frame'] == '-1', values
        assert 'gimbal_command publisher' in values['lockstep_waiting_for'], values
        assert 'before frame 0' in status.message and status.level == bytes([1]), status
    finally:
        listener.close()
        out = stop(node)
    assert out.count('frame 0 waits for a gimbal_command publisher') == 1, out


def stamped(j_ns: int, position: float):
    from sensor_msgs.msg import JointState
    msg = JointState(name=['main'], position=[position])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(j_ns, 1_000_000_000)
    return msg


def test_a_command_answers_only_the_frame_its_stamp_falls_in(tmp_path):
    """
    Wall-clock, INT32_MAX, beyond-the-end, stale and repeated stamps answer nothing.

    The test is the flight software: it answers frame j stamped t_j, except frame 5, answered
    at frame 0 already by a command stamped inside frame 5 (sent early, as a flight software
    with sensor latency does); it must wait for frame 5 and answer it. A second publisher on
    gimbal_command is warned of.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    duration, early = 0.1, 5
    frames = int(duration * hil.FRAME_HZ)
    bag = tmp_path / 'bag'
    node = start(NODE, *hil.node_args(hil.VEHICLE, hil.FLIGHT, duration, bag),
                 '-p', 'lockstep_timeout_s:=30.0')
    listener = Listener('stamp_fsw')
    try:
        listener.listen(Clock, '/clock', qos=frames + 10)
        listener.listen(DiagnosticArray, '/diagnostics')
        pub = listener.node.create_publisher(JointState, 'gimbal_command', frames + 10)
        wait_frame(listener, 0, proc=node)
        hostile = [time.time_ns(), (2 ** 31 - 1) * 1_000_000_000, round(0.5e9),   # refused
                   -1_000_000_000]                                                 # stale
        for stamp_ns in hostile:
            pub.publish(stamped(stamp_ns, 0.05))
        pub.publish(stamped(frame_ns(early) + 1, 0.01))        # early: held for frame 5
        pub.publish(stamped(frame_ns(early) + 2, 0.03))        # a second for frame 5
        for j in range(frames):
            wait_frame(listener, j, proc=node)
            if j == early:   # answered already: frame 5 went by as it opened
                continue
            assert max(clock_ns(listener)) == frame_ns(j), (j, max(clock_ns(listener)))
            pub.publish(stamped(frame_ns(j), 0.002 * math.sin(j / 7.0)))
            if j == 10:
                pub.publish(stamped(frame_ns(j), 0.04))        # the frame's second answer
                pub.publish(stamped(frame_ns(j - 1), 0.04))    # an older frame's
            if j == 20:
                listener.node.create_publisher(JointState, 'gimbal_command', 10)
                deadline = time.monotonic() + 30
                while not any(v.key == 'command_publishers' and v.value == '2'
                              for _, a in listener.got('/diagnostics') for s in a.status
                              for v in s.values):
                    assert time.monotonic() < deadline, 'no second publisher in diagnostics'
                    time.sleep(0.02)
        out = run_to_end(node)
    finally:
        listener.close()
        stop(node)
    assert '2 publishers on gimbal_command' in out, out
    done = [line for line in out.splitlines() if 'done: lockstep' in line]
    assert len(done) == 1, out
    for key, count in (('commands_refused', 3), ('commands_stale', 3),
                       ('commands_early', 1), ('commands_duplicate', 1)):
        assert f'{key} {count}' in done[0], (key, done[0])
    times, commands, stamps = read_bag_commands(bag, 0)
    assert [round(t * 1e9) for t in times] == [frame_ns(j) for j in range(frames)]
    assert stamps[early] == frame_ns(early) + 1 and commands['main'][early] == 0.01
    assert imu_stamps(bag) == [frame_ns(j) for j in range(frames + 1)]


def imu_stamps(bag: Path) -> list[int]:
    """Return the recorded header stamps of imu/imu_fwd (ns)."""
    from lv_aeroelastic.storage.bags import Decoder
    contents = read_bag(bag)
    decode = Decoder(contents)
    out = []
    for topic, _, _, data in contents.messages:
        if relative_topic(topic) == '/imu/imu_fwd':
            stamp = decode(topic, data).header.stamp
            out.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
    return out
