# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A node whose flight carries gimbal commands plays them, as ``simulate --params`` does.

One params file (the HIL example vehicle, ``config/flights/transonic_1g_gimbal.csv`` as its
flight) runs in a real node on ``use_sim_time``, its ``/clock`` stepped on the 200 Hz output
grid, and in ``simulate --params``: the recording must equal the offline run sample for
sample (gimbal angle, displacement, force). Meanwhile ``gimbal_command`` messages are refused
(the flight is the one source of commands), counted in ``/diagnostics`` and warned of once.
"""

import time

from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import CONFIG, Listener, run_cli, start, stop, wait_subscribed
import yaml

pytestmark = pytest.mark.ros
RATE = 200.0
STEP_NS = 5_000_000          # 1 / RATE
START_NS = 1_000_000_000
STEPS = 401                  # 2 s of simulated time
SENT = 5


def test_a_flight_with_commands_plays_them_and_refuses_gimbal_command(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    params = tmp_path / 'gimbal.yaml'
    # /**: the test's namespace (a plain node name matches only the root namespace)
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'vehicle': str(CONFIG / 'vehicles' / 'hil_example.yaml'),
        'flight': str(CONFIG / 'flights' / 'transonic_1g_gimbal.csv'),
        'rate_hz': RATE}}}))
    bag = tmp_path / 'live'
    node = start('lv_aeroelastic.ros.node', '--params-file', str(params),
                 '-p', 'use_sim_time:=true', '-p', f'record_path:={bag}')
    listener = Listener('clock_source')
    try:
        listener.listen(DiagnosticArray, '/diagnostics')
        clock = listener.node.create_publisher(Clock, '/clock', 10)
        command = listener.node.create_publisher(JointState, 'gimbal_command', 10)
        wait_subscribed(node, clock, command)
        for k in range(STEPS):
            t_ns = START_NS + k * STEP_NS
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
            clock.publish(msg)
            if 100 <= k < 100 + SENT:   # a flight software that should not be there
                command.publish(JointState(name=['main'], position=[0.05]))
            time.sleep(0.004)
        time.sleep(0.5)
        values = {kv.key: kv.value for _, array in listener.got('/diagnostics')
                  for status in array.status for kv in status.values}
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    assert values.get('refused_commands') == str(SENT), sorted(values.items())
    assert out.count('gimbal_command refused') == 1, out   # warned once, not per message
    live = read_run(bag)
    k = np.round(live.time_s * RATE).astype(int)
    assert k[0] == 0 and live.time_s.size > 100 and k[-1] >= 300, live.time_s
    csv = tmp_path / 'offline.csv'
    run_cli('simulate', '--params', str(params), '--duration', '2.5', '--rate', str(RATE),
            '--csv', str(csv))
    ref = read_run(csv)
    gimbal = 'gimbal_main_rad'
    assert np.abs(ref.extra[gimbal]).max() > 0.01   # the flight does command the engine
    for name in ('displacement', 'force'):
        np.testing.assert_allclose(getattr(live, name), getattr(ref, name)[k], rtol=0,
                                   atol=1e-9, err_msg=name)
    np.testing.assert_allclose(live.extra[gimbal], ref.extra[gimbal][k], rtol=0, atol=1e-9)
    assert np.abs(live.displacement).max() == pytest.approx(np.abs(ref.displacement[k]).max(),
                                                            abs=1e-9)
