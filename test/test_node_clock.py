# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A node on ``use_sim_time`` whose ``/clock`` jumps an hour ahead keeps serving.

The node would integrate the hour in one tick (1.4 million IMU readings of the example vehicle
published and recorded: minutes without answering a service or a signal, and a SIGINT that
comes too late leaves the bag unfinished). It catches up in steps instead, a bounded amount
of work per tick: a service answers at once, a command sent meanwhile applies at the time the
simulation has reached, SIGINT closes the bag, and the recording replays offline to round-off.
"""

from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import call, CONFIG, Listener, run_cli, start, step_clock, stop, \
    wait_subscribed

pytestmark = pytest.mark.ros
VEHICLE = CONFIG / 'vehicles' / 'hil_example.yaml'
START_NS = 1_000_000_000   # the first tick: t = 0
TICK_NS = 100_000_000      # rate_hz 10
JUMP_NS = 3600 * 1_000_000_000


def test_an_hour_jump_of_the_clock_is_caught_up_without_freezing(tmp_path):
    from rcl_interfaces.srv import GetParameters
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    bag = tmp_path / 'jump'
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={VEHICLE}', '-p', 'flight:=default',
                 '-p', 'rate_hz:=10.0', '-p', 'use_sim_time:=true', '-p', f'record_path:={bag}')
    listener = Listener('clock_jump')
    try:
        clock = listener.node.create_publisher(Clock, '/clock', 10)
        command = listener.node.create_publisher(JointState, 'gimbal_command', 10)
        params = listener.node.create_client(GetParameters, 'aeroelastic_node/get_parameters')
        wait_subscribed(node, clock, command)

        def step(t_ns):
            step_clock(clock, t_ns, node)

        for k in range(3):
            step(START_NS + k * TICK_NS)
        jumped = START_NS + 2 * TICK_NS + JUMP_NS
        step(jumped)
        command.publish(JointState(name=['main'], position=[0.01]))
        # ten seconds for an answer a free node gives in milliseconds: not a speed test
        answer = call(params, GetParameters.Request(names=['rate_hz']), timeout=10.0)
        assert answer.values[0].double_value == 10.0
        for k in range(1, 4):
            step(jumped + k * TICK_NS)   # the ticks go on catching up
    finally:
        listener.close()
        out = stop(node)
    assert 'Traceback' not in out and 'recording closed' in out, out
    assert 'behind the clock' in out, out
    live = read_run(bag)
    assert 2.0 < live.time_s[-1] < JUMP_NS * 1e-9   # caught up part of the way, in steps
    np.testing.assert_allclose(live.time_s * 10, np.round(live.time_s * 10), rtol=0, atol=1e-9)
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(VEHICLE), '--flight', str(bag), '--duration',
            f'{live.time_s[-1]:.1f}', '--rate', '10', '--csv', str(csv))
    replay = read_run(csv)
    k = np.round(live.time_s * 10).astype(int)
    for column in ('fairing_deflection_m', 'gimbal_main_rad'):
        scale = float(np.abs(live.extra[column]).max())
        assert scale > 0.0   # the command applied (at the time the simulation had reached)
        np.testing.assert_allclose(replay.extra[column][k], live.extra[column], rtol=0,
                                   atol=1e-9 * scale, err_msg=column)
