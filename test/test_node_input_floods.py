# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Floods on every input topic of a real node: the tick keeps its rate, /diagnostics counts.

A publisher process (test/flood_publisher.py) floods one input (refused messages at 2 kHz,
valid ones at 15 kHz) while a listener counts ``displacement``: its rate during the
flood must be at least half of the rate an unflooded window of the same node gave just
before (a ratio within the test, never an absolute speed), ``/diagnostics`` must keep
arriving, and its counters must count the refused (or coalesced) messages.
"""

import json
import subprocess
import sys
import time

import pytest
from ros_helpers import _namespaced, CONFIG, Listener, start, stop

pytestmark = pytest.mark.ros
VEHICLE = CONFIG / 'vehicles' / 'hil_example.yaml'
FLOODER = str(CONFIG.parent / 'test' / 'flood_publisher.py')
RATE_HZ = 500.0
WINDOW_S = 2.5      # the window counted, flooded and not
MIN_RATIO = 0.5
# valid floods: paced at 15 kHz, more than a flight software or sensor sends by far, and
# less than the 60-100 kHz one Python thread manages, so the flooding process itself leaves
# the (shared, 2-core) machine some CPU to measure the node on
VALID_HZ = 15_000.0


def diagnostic_values(msg) -> dict:
    return {kv.key: kv.value for status in msg.status for kv in status.values}


class Rig:
    """One node (HIL example, mach from the topic), a listener on its outputs."""

    def __init__(self, *params):
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import Float64
        args = ['-p', f'vehicle:={VEHICLE}', '-p', f'rate_hz:={RATE_HZ}']
        for p in params:
            args += ['-p', p]
        self.node = start('lv_aeroelastic.ros.node', *args)
        self.listener = Listener('flood_listener')
        self.listener.listen(Float64, 'displacement')
        self.listener.listen(DiagnosticArray, '/diagnostics')
        assert self.listener.wait_for('displacement', 200, timeout=90), stop(self.node)

    def count(self, topic: str, start: float, end: float) -> int:
        return sum(1 for at, _ in self.listener.got(topic) if start <= at < end)

    def rate(self, start: float, end: float) -> float:
        return self.count('displacement', start, end) / (end - start)

    def last_diagnostics(self) -> dict:
        got = self.listener.got('/diagnostics')
        return diagnostic_values(got[-1][1]) if got else {}

    def flood(self, kind: str, rate_hz: float) -> dict:
        """Flood ``kind``; return the rates without and with it, diagnostics, what was sent."""
        start_ = time.monotonic()
        time.sleep(WINDOW_S)
        control = self.rate(start_, time.monotonic())
        proc = subprocess.Popen([sys.executable, FLOODER, kind, str(rate_hz),
                                 str(WINDOW_S + 1.5), '--ros-args', *_namespaced(())],
                                stdout=subprocess.PIPE, text=True)
        try:
            assert 'subscribed' in proc.stdout.readline(), 'the flood never started'
            time.sleep(0.75)   # the flood is at full rate, the node's backlog (if any) built
            start_ = time.monotonic()
            time.sleep(WINDOW_S)
            end = time.monotonic()
            out, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        sent = json.loads(out.strip().splitlines()[-1])
        time.sleep(1.5)   # the next /diagnostics has counted everything
        return {'kind': kind, 'control': control, 'flooded': self.rate(start_, end),
                'diagnostics': self.count('/diagnostics', start_, end),
                'values': self.last_diagnostics(), 'sent': sent['sent'] / sent['seconds']}

    def close(self) -> str:
        self.listener.close()
        return stop(self.node)


def check(result: dict, counter: str, before: int) -> int:
    """Assert the tick kept its rate and /diagnostics counted; return the counter now."""
    text = json.dumps({k: v for k, v in result.items() if k != 'values'})
    assert result['flooded'] >= MIN_RATIO * result['control'], text
    assert result['diagnostics'] >= 1, text
    now = int(result['values'][counter])
    assert now > before, f'{counter}: {now} after {before}; {text}'
    return now


def log_lines(out: str, word: str) -> int:
    return sum(1 for line in out.splitlines() if word in line)


def test_gimbal_command_floods_refused_and_valid_never_starve_the_tick():
    begin = time.monotonic()
    rig = Rig()
    try:
        nan = rig.flood('command_nan', 2000.0)
        dropped = check(nan, 'dropped_commands', 0)
        assert dropped >= 0.5 * nan['sent'] * WINDOW_S, nan   # counted, not lost uncounted
        valid = rig.flood('command', VALID_HZ)
        assert valid['sent'] > 10_000, valid   # the flood this test claims
        check(valid, 'coalesced_commands', 0)
        assert int(valid['values']['commands']) > 0, valid
    finally:
        out = rig.close()
    # refused messages are counted, not logged one by one: one summary a second at most
    assert log_lines(out, 'dropped') <= time.monotonic() - begin, out[-3000:]


@pytest.mark.parametrize('topic, counter', [
    ('mach', 'dropped_inputs'), ('aoa', 'dropped_inputs'),
    ('altitude', 'dropped_atmosphere_inputs'), ('qbar', 'dropped_atmosphere_inputs')])
def test_floods_of_the_flight_inputs_never_starve_the_tick(topic, counter):
    rig = Rig()
    try:
        nan = rig.flood(f'{topic}_nan', 2000.0)
        dropped = check(nan, counter, 0)
        assert dropped >= 0.5 * nan['sent'] * WINDOW_S, nan
        valid = rig.flood(topic, VALID_HZ)
        assert valid['sent'] > 10_000, valid
        check(valid, 'coalesced_inputs', 0)
    finally:
        rig.close()


def test_a_flood_of_a_rigid_imu_never_starves_the_tick():
    rig = Rig()
    try:
        valid = rig.flood('rigid', VALID_HZ)
        assert valid['sent'] > 10_000, valid
        check(valid, 'coalesced_inputs', 0)
        assert int(valid['values']['rigid_inputs']) > 0, valid   # overlaid, at a bound
    finally:
        rig.close()


def test_a_long_name_or_frame_id_is_cut_in_the_log():
    """A 100 KB engine name and a 1 MB frame_id: refused, counted, logged in one short line."""
    from sensor_msgs.msg import JointState
    rig = Rig()
    try:
        pub = rig.listener.node.create_publisher(JointState, 'gimbal_command', 10)
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        msg = JointState(name=['x' * 100_000], position=[0.01])
        msg.header.frame_id = 'f' * 1_000_000
        pub.publish(msg)
        deadline = time.monotonic() + 30
        while int(rig.last_diagnostics().get('dropped_commands', 0)) < 1:
            assert time.monotonic() < deadline, rig.last_diagnostics()
            time.sleep(0.1)
        time.sleep(1.5)   # the summary line is written
    finally:
        out = rig.close()
    lines = [line for line in out.splitlines() if 'dropped' in line]
    assert len(lines) == 1 and '(100000 characters)' in lines[0], out[-2000:]
    assert len(out) < 10_000, len(out)
