# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Lifecycle transitions, flight software restarts and odd commands thrown at a lockstep run.

One managed aeroelastic_node in lockstep with flight_software_example, and between stretches
of frames a seeded random sequence of: deactivate and activate (the flight software running
or stopped by SIGSTOP meanwhile), cleanup and configure (time starts again at frame 0; the
flight software restarted during it, sometimes), the flight software killed and started
again, stopped and continued, a second one started or killed, an activate while active (a
transition the lifecycle refuses), and commands with stamps of every kind (wall-clock time,
INT32_MAX, negative, before, in, just after and far after the open frame). The only outcome
allowed: after each event the frames go on, the last configuration runs to its end, nothing
raises, and every recording holds each frame's readings and its one answer, in order.
"""

import os
from pathlib import Path
import random
import signal
import sys
import time

from lv_aeroelastic.storage.bags import Decoder, read_bag
from lv_aeroelastic.storage.flights import read_bag_commands
import pytest
from ros_helpers import call, Listener, relative_topic, ROOT, start, stop

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100  (tools/hil.py: the bench's arguments)

pytestmark = pytest.mark.ros
SEED = int(os.environ.get('LV_FUZZ_SEED', '29'))   # another seed explores further
DURATION = 1.0
FRAMES = int(DURATION * hil.FRAME_HZ)
KINDS = ('pause', 'pause_stopped', 'reconfigure', 'reconfigure_restart', 'restart', 'stop',
         'second', 'activate_twice', 'stamps')
EXTRA_EVENTS = 3
MAX_GAP = 30   # most frames between events


def frame_ns(j: int) -> int:
    return round(j * 1e9 / hil.FRAME_HZ)


class Bench:
    """The node, its flight software(s), a lifecycle manager and a /clock listener."""

    def __init__(self, tmp: Path):
        from lifecycle_msgs.srv import ChangeState, GetState
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        self.node = start('lv_aeroelastic.ros.node', '-p', 'managed:=true',
                          *hil.node_args(hil.VEHICLE, hil.FLIGHT, DURATION, tmp / 'rec'),
                          '-p', 'lockstep_timeout_s:=0.3')
        self.fsws = [self.fsw()]
        self.outs: list[str] = []
        self.listener = Listener('lockstep_fuzz')
        self.listener.listen(Clock, '/clock', qos=1000)
        self.change = self.listener.node.create_client(ChangeState,
                                                       'aeroelastic_node/change_state')
        self.get = self.listener.node.create_client(GetState, 'aeroelastic_node/get_state')
        self.pub = self.listener.node.create_publisher(JointState, 'gimbal_command', 100)
        self.history: list[str] = []
        self.epoch = 0   # index of the first /clock heard in the current configuration

    @staticmethod
    def fsw():
        return start('lv_aeroelastic.ros.flight_software_example',
                     *hil.fsw_args(hil.GAIN, None))

    def clocks(self) -> list[int]:
        return [m.clock.sec * 1_000_000_000 + m.clock.nanosec
                for _, m in self.listener.got('/clock')]

    def frames_heard(self) -> int:
        """/clock messages that differ from the one before (a re-offer repeats it)."""
        clocks = self.clocks()
        return sum(1 for a, b in zip([None] + clocks, clocks) if a != b)

    def ended(self) -> bool:
        """Whether the current configuration has reached its last frame."""
        return frame_ns(FRAMES) in self.clocks()[self.epoch:]

    def go_on(self, frames: int, timeout: float = 90.0) -> None:
        """Wait until ``frames`` more frames were heard (or the run's end): lockstep goes on."""
        target = self.frames_heard() + frames
        deadline = time.monotonic() + timeout
        while self.frames_heard() < target and not self.ended():
            assert time.monotonic() < deadline, f'stalled after {self.history}'
            assert self.node.poll() is None, f'the node stopped after {self.history}'
            time.sleep(0.02)

    def transition(self, transition_id: int, label: str, ok: bool = True) -> None:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState, GetState
        request = ChangeState.Request(transition=Transition(id=transition_id))
        assert call(self.change, request, 20.0, 60.0).success == ok, (label, self.history)
        state = call(self.get, GetState.Request(), 20.0, 30.0).current_state.label
        assert state == label, (state, label, self.history)

    def signal_fsw(self, sig) -> None:
        os.killpg(self.fsws[0].pid, sig)

    def restart_fsw(self, rng) -> None:
        self.signal_fsw(signal.SIGKILL)
        self.outs.append(stop(self.fsws.pop(0)))
        time.sleep(rng.uniform(0.0, 1.0))
        self.fsws.insert(0, self.fsw())

    def stamps(self, rng) -> None:
        from sensor_msgs.msg import JointState
        open_ns = max(self.clocks())
        step = frame_ns(1)
        choices = [time.time_ns(), (2 ** 31 - 1) * 1_000_000_000, -5 * 10 ** 9,
                   open_ns - step, open_ns, open_ns + rng.randrange(1, step),
                   open_ns + step * rng.randint(1, 5), open_ns + 2 * 10 ** 9,
                   rng.randrange(0, 2 ** 62)]
        for _ in range(rng.randint(1, 8)):
            msg = JointState(name=['main'], position=[rng.uniform(-0.01, 0.01)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(rng.choice(choices),
                                                                    1_000_000_000)
            self.pub.publish(msg)

    def event(self, kind: str, rng) -> None:
        from lifecycle_msgs.msg import Transition as T
        self.history.append(kind)
        if kind in ('pause', 'pause_stopped'):
            if kind == 'pause_stopped':
                self.signal_fsw(signal.SIGSTOP)
                time.sleep(0.1)
            self.transition(T.TRANSITION_DEACTIVATE, 'inactive')
            if kind == 'pause_stopped':
                self.signal_fsw(signal.SIGCONT)
            time.sleep(rng.uniform(0.0, 0.6))
            self.transition(T.TRANSITION_ACTIVATE, 'active')
        elif kind in ('reconfigure', 'reconfigure_restart'):
            self.transition(T.TRANSITION_DEACTIVATE, 'inactive')
            self.transition(T.TRANSITION_CLEANUP, 'unconfigured')
            self.epoch = len(self.clocks())
            self.transition(T.TRANSITION_CONFIGURE, 'inactive')
            self.transition(T.TRANSITION_ACTIVATE, 'active')
            if kind == 'reconfigure_restart':   # during frame 0 (or as it starts)
                self.restart_fsw(rng)
        elif kind == 'restart':
            self.restart_fsw(rng)
        elif kind == 'stop':
            self.signal_fsw(signal.SIGSTOP)
            time.sleep(rng.uniform(0.2, 1.0))
            self.signal_fsw(signal.SIGCONT)
        elif kind == 'second':
            if len(self.fsws) > 1:
                self.outs.append(stop(self.fsws.pop()))
            else:
                self.fsws.append(self.fsw())
        elif kind == 'activate_twice':
            self.transition(T.TRANSITION_ACTIVATE, 'active', ok=False)
        elif kind == 'stamps':
            self.stamps(rng)

    def to_the_end(self) -> None:
        """Wait for the current configuration's last frame."""
        deadline = time.monotonic() + 120
        while not self.ended():
            assert time.monotonic() < deadline, f'never ended after {self.history}'
            time.sleep(0.02)
        time.sleep(0.3)

    def close(self) -> str:
        self.listener.close()
        out = stop(self.node)
        for proc in self.fsws:
            os.killpg(proc.pid, signal.SIGCONT)
            self.outs.append(stop(proc))
        return out


def check_bag(bag: Path) -> int:
    """Each frame's readings and one answer, in order; return the frames answered."""
    contents = read_bag(bag)
    assert contents.complete, bag
    times, _, _ = read_bag_commands(bag, 0)
    answered = [round(t * 1e9) for t in times]
    assert answered == [frame_ns(j) for j in range(len(answered))], bag
    decode = Decoder(contents)
    stamps = []
    for topic, _, _, data in contents.messages:
        if relative_topic(topic) == '/imu/imu_fwd':
            stamp = decode(topic, data).header.stamp
            stamps.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
    assert stamps[:len(answered) + 1] == [frame_ns(j) for j in range(len(answered) + 1)], bag
    return len(answered)


def test_lockstep_survives_transitions_restarts_and_odd_stamps(tmp_path):
    from lifecycle_msgs.msg import Transition as T
    rng = random.Random(SEED)
    kinds = list(KINDS) + [rng.choice(KINDS) for _ in range(EXTRA_EVENTS)]
    rng.shuffle(kinds)
    bench = Bench(tmp_path)
    try:
        bench.transition(T.TRANSITION_CONFIGURE, 'inactive')
        bench.transition(T.TRANSITION_ACTIVATE, 'active')
        bench.go_on(1)
        for kind in kinds:
            bench.go_on(rng.randint(5, MAX_GAP))
            if bench.ended():   # the frames ran out meanwhile: a configuration of its own
                bench.event('reconfigure', rng)
                bench.go_on(5)
            bench.event(kind, rng)
        bench.go_on(5)
        bench.to_the_end()
    except AssertionError as err:
        out = bench.close()
        raise AssertionError(f'{err}\n--- node:\n{out}\n--- flight software:\n'
                             + '\n'.join(bench.outs)) from None
    out = bench.close()
    assert 'Traceback' not in out, out
    for fsw_out in bench.outs:
        assert 'Traceback' not in fsw_out, fsw_out
    bags = sorted(tmp_path.glob('rec*'))
    history = bench.history
    assert len(bags) == 1 + sum(k.startswith('reconfigure') for k in history), (bags, history)
    answered = [check_bag(bag) for bag in bags]
    assert FRAMES in answered, (answered, history)
