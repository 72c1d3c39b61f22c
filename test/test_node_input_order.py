# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A node playing its own flight takes inputs that arrive between ticks in time order.

A real node on ``use_sim_time`` at 10 Hz plays the default flight (a sample every 20 ms), so
between two ticks several flight samples fall due. The test steps ``/clock`` to halfway
between ticks and then sends a gimbal command and a live fault change: they apply from their
arrival, which is after the samples at 20 and 40 ms past the last tick. Those samples must
reach the simulation before them, as the offline replay of the recording applies them
(applied at the next tick instead, they would be behind the state and the node would stop
with "cannot go back in time"). The recording then replays offline to round-off.
"""

import time

from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import call, CONFIG, Listener, run_cli, start, step_clock, stop, \
    wait_subscribed

pytestmark = pytest.mark.ros
VEHICLE = CONFIG / 'vehicles' / 'hil_example.yaml'
START_NS = 1_000_000_000   # the first tick: t = 0
TICK_NS = 100_000_000      # rate_hz 10
TICKS = 12


def test_inputs_between_ticks_follow_the_flight_samples_due_before_them(tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    bag = tmp_path / 'ordered'
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={VEHICLE}', '-p', 'flight:=default',
                 '-p', 'rate_hz:=10.0', '-p', 'use_sim_time:=true', '-p', f'record_path:={bag}')
    listener = Listener('input_order')
    try:
        clock = listener.node.create_publisher(Clock, '/clock', 10)
        command = listener.node.create_publisher(JointState, 'gimbal_command', 10)
        params = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')
        wait_subscribed(node, clock, command)

        def step(t_ns):
            step_clock(clock, t_ns, node)   # the node has the time (and ticked, on a tick)

        step(START_NS)
        for k in range(TICKS):
            step(START_NS + k * TICK_NS + TICK_NS // 2)  # between ticks: no tick
            command.publish(JointState(name=['main'], position=[0.01 * (k % 3 - 1)]))
            time.sleep(0.1)
            if k == TICKS // 2:
                value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.05)
                answer = call(params, SetParameters.Request(parameters=[
                    Parameter(name='fault_frequency_scale', value=value)]))
                assert answer.results[0].successful, answer.results[0].reason
            step(START_NS + (k + 1) * TICK_NS)
        time.sleep(0.3)
        assert node.poll() is None, 'the node stopped'
    finally:
        listener.close()
        out = stop(node)
    assert 'Traceback' not in out and 'recording closed' in out, out
    live = read_run(bag)
    flight = read_flight(bag)
    assert live.time_s.size >= TICKS - 2  # under load a tick may be skipped, never added
    np.testing.assert_allclose(live.time_s * 10, np.round(live.time_s * 10), rtol=0, atol=1e-9)
    assert flight.commands['main'].size == TICKS
    # every command came 50 ms past a tick, after the flight samples at 20 and 40 ms
    np.testing.assert_allclose(flight.command_times * 10 % 1, 0.5, rtol=0, atol=1e-6)
    # the replay: the same flight samples, commands and fault change in time order
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(VEHICLE), '--flight', str(bag), '--duration',
            f'{live.time_s[-1]:.1f}', '--rate', '10', '--csv', str(csv))
    replay = read_run(csv)
    k = np.round(live.time_s * 10).astype(int)
    for column in ('fairing_deflection_m', 'gimbal_main_rad'):
        scale = float(np.abs(live.extra[column]).max())
        assert scale > 0.0
        np.testing.assert_allclose(replay.extra[column][k], live.extra[column], rtol=0,
                                   atol=1e-9 * scale, err_msg=column)
