# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Inputs a lockstep node does not take, or takes at its own time (storage/inputs.py's table).

The test is the flight software: it answers each frame itself (stamped at the frame), so what
the node records is a function of the answers and of what the test sends between them.
"""

import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from lv_aeroelastic.storage.bags import Decoder, read_bag
import numpy as np
import pytest
from ros_helpers import call, Listener, ROOT, start, stop

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100  (tools/hil.py: the node's lockstep arguments)

pytestmark = pytest.mark.ros
DURATION = 0.2
FRAMES = int(DURATION * hil.FRAME_HZ)


def imu_stamps(bag: Path, sensor: str) -> np.ndarray:
    """Return the header stamps (ns) of every recorded ``imu/<sensor>`` message."""
    contents = read_bag(bag)
    assert contents.complete
    names = [t for t in contents.types if t.endswith(f'/imu/{sensor}')]
    assert len(names) == 1, sorted(contents.types)
    decode = Decoder(contents)
    stamps = [decode(name, data).header.stamp for name, _, _, data in contents.messages
              if name == names[0]]
    return np.array([s.sec * 1_000_000_000 + s.nanosec for s in stamps], dtype=np.int64)


def answer_frames(listener, pub, frames: int, between=None) -> None:
    """Answer frames 0..frames-1 as the flight software does; ``between(j)`` before each."""
    from sensor_msgs.msg import JointState
    for j in range(frames):
        assert listener.wait_for('/clock', j + 1, timeout=60), f'no frame {j}'
        if between is not None:
            between(j)
        msg = JointState(name=['main'], position=[0.002 * math.sin(j / 7.0)])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
            round(j * 1e9 / hil.FRAME_HZ), 1_000_000_000)
        pub.publish(msg)


def test_a_rigid_imu_in_lockstep_does_not_withhold_the_readings(tmp_path):
    """
    imu/<sensor>/rigid is not a lockstep input (no stamp to place it in a frame).

    Taken, it withheld the node's own readings of that sensor for input_timeout_s: a flight
    software waiting for the reading due at a frame (flight_software_example) never answered
    it, and the node hung. Every reading on the sensor's grid must be recorded.
    """
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    bag = tmp_path / 'rigid'
    node = start('lv_aeroelastic.ros.node',
                 *hil.node_args(hil.VEHICLE, hil.FLIGHT, DURATION, bag))
    listener = Listener('rigid_lockstep')
    try:
        listener.listen(Clock, '/clock', qos=FRAMES + 10)
        pub = listener.node.create_publisher(JointState, 'gimbal_command', FRAMES + 10)
        rigid = listener.node.create_publisher(Imu, 'imu/imu_fwd/rigid', 10)

        def send_rigid(j):
            if j == 10:
                msg = Imu()
                msg.header.frame_id = 'rigid_body'
                msg.angular_velocity.y = math.nan   # odd content too: nothing may change
                for _ in range(20):
                    if rigid.get_subscription_count():
                        break
                    listener.wait_for('never', timeout=0.05)
                rigid.publish(msg)
                listener.wait_for('never', timeout=0.3)   # the node has it
        answer_frames(listener, pub, FRAMES, send_rigid)
        node.wait(timeout=60)
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    grid = np.round(np.arange(FRAMES + 1) * 1e9 / hil.FRAME_HZ).astype(np.int64)
    for sensor in ('imu_fwd', 'imu_aft'):
        np.testing.assert_array_equal(imu_stamps(bag, sensor), grid, err_msg=sensor)


def test_a_live_lockstep_timeout_takes_effect():
    """lockstep_timeout_s is live: lowered while a frame waits, the late answer is reported."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={hil.VEHICLE}',
                 '-p', f'flight:={hil.FLIGHT}', '-p', 'lockstep:=true',
                 '-p', 'lockstep_timeout_s:=3600.0')
    listener = Listener('timeout_listener')
    try:
        listener.listen(Clock, '/clock')
        listener.listen(DiagnosticArray, '/diagnostics')
        listener.node.create_publisher(JointState, 'gimbal_command', 10)
        client = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')
        assert listener.wait_for('/clock', 1, timeout=60), 'frame 0 never came'
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.2)
        answer = call(client, SetParameters.Request(parameters=[
            Parameter(name='lockstep_timeout_s', value=value)]))
        assert answer.results[0].successful, answer.results[0].reason
        # frame 0 waits on (nobody answers): the new timeout passes, the warning goes out
        assert listener.wait_for('/diagnostics', 1, timeout=20), 'no late-answer warning'
        text = listener.got('/diagnostics')[0][1].status[0].message
        assert 'waiting' in text and 'frame 0' in text, text
    finally:
        listener.close()
        out = stop(node)
    assert 'still waiting' in out and 'Traceback' not in out, out


def test_the_example_says_why_a_frame_waits_for_a_reading_that_never_comes(tmp_path):
    """flight_software_example at imu_rate_hz 400 on a 200 Hz sensor: a hint, not silence."""
    vehicle = tmp_path / 'slow_imus.yaml'
    vehicle.write_text(hil.VEHICLE.read_text().replace('rate_hz: 400', 'rate_hz: 200'))
    fsw = start('lv_aeroelastic.ros.flight_software_example', '-p', 'gain:=0.1')
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={vehicle}', '-p', 'flight:=default',
                 '-p', 'lockstep:=true', '-p', 'duration_s:=0.1')
    node_lines, fsw_lines = Lines(node), Lines(fsw)
    try:
        # frame 1 (2.5 ms) waits for a reading at 2.5 ms the sensor never takes: no end.
        # Both say so (after lockstep_timeout_s and the example's own wait); the timeouts
        # are guards only
        said = node_lines.wait(lambda line: 'frame 1' in line and 'still waiting' in line,
                               timeout=120.0)
        hint = fsw_lines.wait(lambda line: 'set imu_rate_hz' in line, timeout=120.0)
        running = node.poll() is None   # a 0.1 s run that would have ended long ago
    finally:
        out, fsw_out = node_lines.stop(), fsw_lines.stop()
    assert said and running, out
    assert hint and 'Traceback' not in fsw_out, fsw_out
    assert 'Traceback' not in out, out


class Lines:
    """A started process's output lines, read on a thread as they come."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc.stdout,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.lines.append(line)

    def wait(self, found, timeout: float) -> bool:
        """Wait until a line for which ``found`` holds has come; return whether one did."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(found(line) for line in list(self.lines)):
                return True
            if not self._thread.is_alive():
                return any(found(line) for line in self.lines)
            time.sleep(0.05)
        return False

    def stop(self) -> str:
        """Stop the process as ros_helpers.stop does; return all its output."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        try:
            self.proc.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
        self._thread.join(timeout=5.0)
        return ''.join(self.lines)
