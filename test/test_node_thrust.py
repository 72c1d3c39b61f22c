# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``thrust_scale``, the engines' thrust as a live parameter (docs/model.md sec. 10), in a real node.

Out of range it is refused at start-up (exit 2, one line) and as a live change (the reason
names it, nothing changes); in range it is applied from the next segment: ``gimbal_state``'s
effort T delta then carries the scaled thrust, and the change is published on ``faults`` (so
a replay of the recording applies it at its time, as every live change).
"""

import json
import math
import subprocess
import sys
import time

import pytest
from ros_helpers import CONFIG, Listener, start, stop

pytestmark = pytest.mark.ros
VEHICLE = CONFIG / 'vehicles' / 'hil_example.yaml'
THRUST_N = 6.0e5  # hil_example.yaml's main engine


def test_thrust_scale_out_of_range_is_refused_at_start_up():
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args',
                           '-p', f'vehicle:={VEHICLE}', '-p', 'thrust_scale:=2.5'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if 'thrust_scale' in line]
    assert len(lines) == 1 and 'out of range' in lines[0], proc.stderr


def effort_ratio(listener, since: float, timeout: float = 20.0):
    """Return effort / (thrust_n position) of a gimbal_state received after ``since``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for at, msg in reversed(listener.got('gimbal_state')):
            if at > since and abs(msg.position[0]) > 1e-4:
                return msg.effort[0] / (THRUST_N * msg.position[0])
        time.sleep(0.05)
    return None


def ratios(listener) -> list:
    """Return effort / (thrust_n position) of every gimbal_state received, in order."""
    return [msg.effort[0] / (THRUST_N * msg.position[0])
            for _, msg in listener.got('gimbal_state') if abs(msg.position[0]) > 1e-4]


def test_thrust_scale_live_change_refused_or_applied():
    from diagnostic_msgs.msg import DiagnosticArray  # noqa: F401 (the node's types load)
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={VEHICLE}', '-p', 'flight:=none',
                 '-p', 'rate_hz:=100.0', '-p', 'thrust_scale:=0.5')
    listener = Listener('thrust_listener')
    try:
        listener.listen(JointState, 'gimbal_state')
        listener.listen(String, 'faults')
        pub = listener.node.create_publisher(JointState, 'gimbal_command', 10)
        client = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')
        deadline = time.monotonic() + 60  # a loaded machine starts a node slowly
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, 'the node never subscribed'
            time.sleep(0.05)
        pub.publish(JointState(name=['main'], position=[math.radians(2.0)]))
        ratio = effort_ratio(listener, 0.0)
        assert ratio == pytest.approx(0.5, rel=1e-12)

        def assign(value):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            request = SetParameters.Request(parameters=[Parameter(name='thrust_scale',
                                                                  value=pv)])
            assert client.wait_for_service(timeout_sec=20.0)
            future = client.call_async(request)
            end = time.monotonic() + 10.0
            while not future.done() and time.monotonic() < end:
                time.sleep(0.01)
            assert future.done(), 'set_parameters did not answer'
            return future.result().results[0]

        refused = assign(-0.1)
        assert not refused.successful and 'thrust_scale' in refused.reason
        assert effort_ratio(listener, time.monotonic()) == pytest.approx(0.5, rel=1e-12)
        accepted = assign(1.5)
        assert accepted.successful, accepted.reason
        # applied at its arrival: from one sample on every gimbal_state has the new thrust
        deadline = time.monotonic() + 30.0   # a guard: the change is applied before the answer
        while not ratios(listener) or ratios(listener)[-1] == pytest.approx(0.5, rel=1e-12):
            assert time.monotonic() < deadline, 'no gimbal_state with thrust_scale 1.5'
            time.sleep(0.02)
        seen = ratios(listener)
        switch = next(i for i, r in enumerate(seen) if r != pytest.approx(0.5, rel=1e-12))
        assert switch > 0 and seen[switch:] == pytest.approx([1.5] * (len(seen) - switch),
                                                             rel=1e-12)
        assert listener.wait_for('faults')  # published at the change (the first at t = 0)
        changes = [json.loads(msg.data)['changed'] for _, msg in listener.got('faults')]
        assert {'thrust_scale': 1.5} in changes, changes
    finally:
        listener.close()
        stop(node)
