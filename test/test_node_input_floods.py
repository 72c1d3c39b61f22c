# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Floods on every input topic of a real node: the tick keeps its rate, /diagnostics counts.

A publisher process (test/flood_publisher.py) floods one input (refused messages at 2 kHz,
valid ones at 15 kHz) while a listener counts ``displacement``: its rate during the
flood must be at least half of the rate of the same node unflooded (a ratio within the test,
never an absolute speed), ``/diagnostics`` must keep arriving, and its counters must count the
refused (or coalesced) messages. The flood comes in cycles, silent then flooding, and the
rates are counted over the silent and the flooded parts of every cycle: a load that other
tests put on the machine for a second weighs on both alike.

One node (a :class:`Rig`, the module's ``rig`` fixture) serves every test, one flood after
another, instead of a node started, waited for and stopped per test. Its counters are
cumulative, so each check compares a counter with its value before that flood. Its log is
there only once it stops: the module's last test (pytest runs them in file order) stops it
and checks the log of all the floods.
"""

import json
import subprocess
import sys
import time

import pytest
import ros_helpers
from ros_helpers import CONFIG, Listener, start, stop

pytestmark = pytest.mark.ros
VEHICLE = CONFIG / 'vehicles' / 'hil_example.yaml'
FLOODER = str(CONFIG.parent / 'test' / 'flood_publisher.py')
RATE_HZ = 500.0
CYCLES = 3          # silent, then flooding, each PHASE_S
PHASE_S = 0.65
SKIP_S = 0.15       # not counted after each switch: at full rate, any backlog built or drained
WINDOW_S = CYCLES * (PHASE_S - SKIP_S)   # counted, flooded and not: 750 ticks at RATE_HZ
MIN_RATIO = 0.5
DIAGNOSTICS_GAP_S = 2.0   # no /diagnostics (1 Hz) missed through the flood
# valid floods: paced at 15 kHz, more than a flight software or sensor sends by far, and
# less than the 60-100 kHz one Python thread manages, so the flooding process itself leaves
# the (shared, 2-core) machine some CPU to measure the node on
VALID_HZ = 15_000.0
COUNTED_S = 0.2     # a /diagnostics this long after the flood's end has counted all of it
LOG_LINE = 1000     # characters of a refusal summary at most (its reason is cut at 300)
LOG_REST = 10_000   # characters of the node's log besides those summaries


def diagnostic_values(msg) -> dict:
    return {kv.key: kv.value for status in msg.status for kv in status.values}


class Rig:
    """
    One node (HIL example, mach from the topic), a listener on its outputs, floods of it.

    All in the namespace current when it is made, whichever test floods it later.
    """

    def __init__(self, *params):
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import Float64
        args = ['-p', f'vehicle:={VEHICLE}', '-p', f'rate_hz:={RATE_HZ}']
        for p in params:
            args += ['-p', p]
        self.started = time.monotonic()
        self.namespace = ros_helpers.NAMESPACE   # the floods go there too
        self.node = start('lv_aeroelastic.ros.node', *args)
        self.listener = Listener('flood_listener')
        self.listener.listen(Float64, 'displacement')
        self.listener.listen(DiagnosticArray, '/diagnostics')
        self.log = None
        self.seconds = None
        assert self.listener.wait_for('displacement', 200, timeout=90), stop(self.node)

    def count(self, topic: str, start: float, end: float) -> int:
        return sum(1 for at, _ in self.listener.got(topic) if start <= at < end)

    def last_diagnostics(self) -> dict:
        got = self.listener.got('/diagnostics')
        return diagnostic_values(got[-1][1]) if got else {}

    def counter(self, name: str) -> int:
        """Return a counter of the last /diagnostics (0 before the first one)."""
        return int(self.last_diagnostics().get(name, 0))

    def wait_diagnostics(self, after: float, timeout: float = 10.0) -> None:
        """Wait for a /diagnostics received at ``after`` (steady clock) or later."""
        deadline = time.monotonic() + timeout
        while not self.count('/diagnostics', after, float('inf')):
            assert time.monotonic() < deadline, f'no /diagnostics in {timeout} s'
            time.sleep(0.02)

    def flood(self, kind: str, rate_hz: float) -> dict:
        """Flood ``kind``; return the rates without and with it, diagnostics, what was sent."""
        ros_args = ['-r', f'__ns:={self.namespace}'] if self.namespace else []
        proc = subprocess.Popen([sys.executable, FLOODER, kind, str(rate_hz), str(PHASE_S),
                                 str(CYCLES), str(PHASE_S), '--ros-args', *ros_args],
                                stdout=subprocess.PIPE, text=True)
        try:
            assert 'subscribed' in proc.stdout.readline(), 'the flood never started'
            out, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        sent = json.loads(out.strip().splitlines()[-1])
        flooded = [(a + SKIP_S, b) for a, b in sent['on']]
        silent = [(a - PHASE_S + SKIP_S if k == 0 else sent['on'][k - 1][1] + SKIP_S, a)
                  for k, (a, _) in enumerate(sent['on'])]
        start_, end = sent['on'][0][0], sent['on'][-1][1]
        heard = [at for at, _ in self.listener.got('/diagnostics') if start_ <= at <= end]
        edges = [start_] + heard + [end]
        # the node takes what is left of the flood within milliseconds (every 1 ms); the
        # next /diagnostics (1 Hz) after that has counted everything
        self.wait_diagnostics(time.monotonic() + COUNTED_S)
        return {'kind': kind, 'control': self.rates(silent), 'flooded': self.rates(flooded),
                'diagnostics_gap': max(b - a for a, b in zip(edges, edges[1:])),
                'values': self.last_diagnostics(), 'sent': sent['sent'] / sent['seconds']}

    def rates(self, windows: list) -> float:
        """Return the rate of ``displacement`` over the windows (start, end) together."""
        return sum(self.count('displacement', a, b) for a, b in windows) / sum(
            b - a for a, b in windows)

    def close(self) -> str:
        """Stop the node (once; safe to call again); return its log."""
        if self.log is None:
            self.listener.close()
            self.log = stop(self.node)
            self.seconds = time.monotonic() - self.started
        return self.log


@pytest.fixture(scope='module')
def rig():
    """Return the module's one node, in a namespace of its own; stopped after its last test."""
    ros_helpers.fresh_namespace()   # the function-scoped namespace is not made yet
    rig = Rig()
    yield rig
    rig.close()


def check(result: dict, counter: str, before: int) -> int:
    """Assert the tick kept its rate and /diagnostics counted; return the counter now."""
    text = json.dumps({k: v for k, v in result.items() if k != 'values'})
    assert result['flooded'] >= MIN_RATIO * result['control'], text
    assert result['diagnostics_gap'] <= DIAGNOSTICS_GAP_S, text
    now = int(result['values'][counter])
    assert now > before, f'{counter}: {now} after {before}; {text}'
    return now


def test_gimbal_command_floods_refused_and_valid_never_starve_the_tick(rig):
    before = rig.counter('dropped_commands')
    nan = rig.flood('command_nan', 2000.0)
    dropped = check(nan, 'dropped_commands', before)
    # counted, not lost uncounted
    assert dropped - before >= 0.5 * nan['sent'] * WINDOW_S, (before, nan)
    before, commands = rig.counter('coalesced_commands'), rig.counter('commands')
    valid = rig.flood('command', VALID_HZ)
    assert valid['sent'] > 10_000, valid   # the flood this test claims
    check(valid, 'coalesced_commands', before)
    assert int(valid['values']['commands']) > commands, (commands, valid)


@pytest.mark.parametrize('topic, counter', [
    ('mach', 'dropped_inputs'), ('aoa', 'dropped_inputs'),
    ('altitude', 'dropped_atmosphere_inputs'), ('qbar', 'dropped_atmosphere_inputs')])
def test_floods_of_the_flight_inputs_never_starve_the_tick(rig, topic, counter):
    before = rig.counter(counter)
    nan = rig.flood(f'{topic}_nan', 2000.0)
    dropped = check(nan, counter, before)
    assert dropped - before >= 0.5 * nan['sent'] * WINDOW_S, (before, nan)
    before = rig.counter('coalesced_inputs')
    valid = rig.flood(topic, VALID_HZ)
    assert valid['sent'] > 10_000, valid
    check(valid, 'coalesced_inputs', before)


def test_a_flood_of_a_rigid_imu_never_starves_the_tick(rig):
    before, rigid = rig.counter('coalesced_inputs'), rig.counter('rigid_inputs')
    valid = rig.flood('rigid', VALID_HZ)
    assert valid['sent'] > 10_000, valid
    check(valid, 'coalesced_inputs', before)
    assert int(valid['values']['rigid_inputs']) > rigid, (rigid, valid)   # overlaid, at a bound


def test_a_long_name_or_frame_id_is_cut_in_the_log(rig):
    """
    A 100 KB engine name and a 1 MB frame_id: refused, counted, logged in one short line.

    The module's last test: it stops the node and checks its log, that of every flood before
    too (refused messages are summarised, one line a second at most, never one per message).
    """
    from sensor_msgs.msg import JointState
    before = rig.counter('dropped_commands')
    pub = rig.listener.node.create_publisher(JointState, 'gimbal_command', 10)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        msg = JointState(name=['x' * 100_000], position=[0.01])
        msg.header.frame_id = 'f' * 1_000_000
        pub.publish(msg)
        deadline = time.monotonic() + 30
        while rig.counter('dropped_commands') <= before:
            assert time.monotonic() < deadline, (before, rig.last_diagnostics())
            time.sleep(0.1)
        time.sleep(1.5)   # the summary line is written (at most a second after the refusal)
    finally:
        rig.listener.node.destroy_publisher(pub)
        out = rig.close()
    lines = out.splitlines()
    long_name = [line for line in lines if '(100000 characters)' in line]
    assert len(long_name) == 1 and len(long_name[0]) < LOG_LINE, out[-2000:]
    # refused messages: a summary line a second at most (one input is refused at a time) and
    # one at exit for the atmosphere inputs (node.py), each short; the rest of the log as short
    # as a node's without a flood: the whole < LOG_REST + LOG_LINE * (seconds + 1), whatever
    # the floods sent
    summaries = [line for line in lines if 'dropped' in line]
    assert len(summaries) <= rig.seconds + 1, (rig.seconds, out[-3000:])
    assert max(len(line) for line in summaries) < LOG_LINE, out[-3000:]
    rest = '\n'.join(line for line in lines if 'dropped' not in line)
    assert len(rest) < LOG_REST, (len(rest), rest[-3000:])
