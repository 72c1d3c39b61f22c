# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A real node on ``use_sim_time`` whose ``/clock`` the test steps, at 10 Hz on the HIL vehicle.

The node plays the default flight (a sample every 20 ms), so between two ticks several flight
samples fall due, and a gimbal command goes to it between steps. Each run is recorded and
replays offline (``simulate --flight BAG``) to round-off on the ticks' grid.

* Inputs between ticks: the test steps ``/clock`` to halfway between ticks and then sends a
  command and a live fault change. They apply from their arrival, after the samples at 20 and
  40 ms past the last tick, which must reach the simulation before them, as the replay
  applies them (left for the next tick, they would be behind the state and the node would
  stop with "cannot go back in time").
* A clock jumping an hour ahead: the node would integrate the hour in one tick (1.4 million
  IMU readings: minutes without answering a service or a signal, and a SIGINT that comes too
  late leaves the bag unfinished). It catches up in steps instead, a bounded amount of work
  per tick: a service answers at once, a command sent meanwhile applies at the time the
  simulation has reached, and SIGINT closes the bag.
"""

import contextlib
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
JUMP_NS = 3600 * 1_000_000_000


class SteppedNode:
    """The node, the test's /clock and gimbal_command publishers, and its output at the end."""

    def __init__(self, bag, name: str):
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        self.proc = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={VEHICLE}',
                          '-p', 'flight:=default', '-p', 'rate_hz:=10.0',
                          '-p', 'use_sim_time:=true', '-p', f'record_path:={bag}')
        self.listener = Listener(name)
        self.clock = self.listener.node.create_publisher(Clock, '/clock', 10)
        self.command = self.listener.node.create_publisher(JointState, 'gimbal_command', 10)
        self.out = ''

    def client(self, srv_type, name: str):
        return self.listener.node.create_client(srv_type, name)

    def step(self, t_ns: int) -> None:
        step_clock(self.clock, t_ns, self.proc)   # the node has the time (and ticked)

    def send(self, angle: float) -> None:
        from sensor_msgs.msg import JointState
        self.command.publish(JointState(name=['main'], position=[angle]))


@contextlib.contextmanager
def stepped_node(bag, name: str):
    """Yield a :class:`SteppedNode` once it has subscribed; stop it (SIGINT) at the end."""
    node = SteppedNode(bag, name)
    try:
        wait_subscribed(node.proc, node.clock, node.command)
        yield node
    finally:
        node.listener.close()
        node.out = stop(node.proc)


def assert_replays(tmp_path, bag, live) -> None:
    """``simulate --flight BAG`` on the ticks' grid gives the live recording to round-off."""
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(VEHICLE), '--flight', str(bag), '--duration',
            f'{live.time_s[-1]:.1f}', '--rate', '10', '--csv', str(csv))
    replay = read_run(csv)
    k = np.round(live.time_s * 10).astype(int)
    for column in ('fairing_deflection_m', 'gimbal_main_rad'):
        scale = float(np.abs(live.extra[column]).max())
        assert scale > 0.0   # the commands applied
        np.testing.assert_allclose(replay.extra[column][k], live.extra[column], rtol=0,
                                   atol=1e-9 * scale, err_msg=column)


def test_inputs_between_ticks_follow_the_flight_samples_due_before_them(tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    bag = tmp_path / 'ordered'
    with stepped_node(bag, 'input_order') as node:
        params = node.client(SetParameters, 'aeroelastic_node/set_parameters')
        node.step(START_NS)
        for k in range(TICKS):
            node.step(START_NS + k * TICK_NS + TICK_NS // 2)  # between ticks: no tick
            node.send(0.01 * (k % 3 - 1))
            time.sleep(0.1)
            if k == TICKS // 2:
                value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.05)
                answer = call(params, SetParameters.Request(parameters=[
                    Parameter(name='fault_frequency_scale', value=value)]))
                assert answer.results[0].successful, answer.results[0].reason
            node.step(START_NS + (k + 1) * TICK_NS)
        time.sleep(0.3)
        assert node.proc.poll() is None, 'the node stopped'
    assert 'Traceback' not in node.out and 'recording closed' in node.out, node.out
    live = read_run(bag)
    flight = read_flight(bag)
    assert live.time_s.size >= TICKS - 2  # under load a tick may be skipped, never added
    np.testing.assert_allclose(live.time_s * 10, np.round(live.time_s * 10), rtol=0, atol=1e-9)
    assert flight.commands['main'].size == TICKS
    # every command came 50 ms past a tick, after the flight samples at 20 and 40 ms
    np.testing.assert_allclose(flight.command_times * 10 % 1, 0.5, rtol=0, atol=1e-6)
    # the replay: the same flight samples, commands and fault change in time order
    assert_replays(tmp_path, bag, live)


def test_an_hour_jump_of_the_clock_is_caught_up_without_freezing(tmp_path):
    from rcl_interfaces.srv import GetParameters
    bag = tmp_path / 'jump'
    with stepped_node(bag, 'clock_jump') as node:
        params = node.client(GetParameters, 'aeroelastic_node/get_parameters')
        for k in range(3):
            node.step(START_NS + k * TICK_NS)
        jumped = START_NS + 2 * TICK_NS + JUMP_NS
        node.step(jumped)
        node.send(0.01)
        # ten seconds for an answer a free node gives in milliseconds: not a speed test
        answer = call(params, GetParameters.Request(names=['rate_hz']), timeout=10.0)
        assert answer.values[0].double_value == 10.0
        for k in range(1, 4):
            node.step(jumped + k * TICK_NS)   # the ticks go on catching up
    assert 'Traceback' not in node.out and 'recording closed' in node.out, node.out
    assert 'behind the clock' in node.out, node.out
    live = read_run(bag)
    assert 2.0 < live.time_s[-1] < JUMP_NS * 1e-9   # caught up part of the way, in steps
    np.testing.assert_allclose(live.time_s * 10, np.round(live.time_s * 10), rtol=0, atol=1e-9)
    # the command applied at the time the simulation had reached
    assert_replays(tmp_path, bag, live)
