# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
CPU one input message costs ``aeroelastic_node``'s callback, in one process (no DDS).

A node on the HIL example vehicle (one engine) is made and ticked once; then what a poll of
the inputs does with the CDR bytes it takes (Runtime._take_command_batch,
_take_flight_batch) is called N times: a gimbal_command with a NaN angle (refused), valid
gimbal_commands (accepted; the angle changes every message, so each applied one cuts the
actuator's segment), one message per poll and ten (a flood: the history's depth, of which
the newest is applied), a NaN Mach (refused) and valid Mach samples. Printed: microseconds
per message, and the tick that follows. Run: ``/work/bin/wt python tools/input_cost.py``
(stderr: the node's log, one summary line a second at most).
"""

import json
import math
import struct
import sys
import time

from lv_aeroelastic.ros.node import AeroelasticNode
from lv_aeroelastic.storage import messages, topics
from lv_aeroelastic.storage.messages import float64
import rclpy
from std_msgs.msg import Float64

N = 2000


def command_bytes(angle: float) -> bytes:
    """Return a JointState gimbal_command for the engine ``main`` as CDR."""
    return messages.encode(topics.JOINT_STATE, {
        'header': {'stamp': messages.stamp(0), 'frame_id': ''},
        'name': ['main'], 'position': [angle], 'velocity': [], 'effort': []})


def per_call(function, args_list) -> float:
    """Microseconds per call of ``function(*args)`` over ``args_list``."""
    start = time.perf_counter()
    for args in args_list:
        function(*args)
    return (time.perf_counter() - start) / len(args_list) * 1e6


def intake(rt):
    """
    (commands, flight inputs) taking CDR batches as a poll does.

    A checkout from before the polled inputs (one callback per message: ``_on_command`` with
    the bytes, ``_take_input`` with a Float64) is measured through its callbacks.
    """
    if hasattr(rt, '_take_command_batch'):
        return rt._take_command_batch, rt._take_flight_batch

    def commands(batch):
        for data in batch:
            rt._on_command(data)

    def flight(index, batch):
        for data in batch:
            rt._take_input(index, Float64(data=struct.unpack_from('<d', data, 4)[0]))
    return commands, flight


def main() -> int:
    """Print {case: microseconds per callback call, and of the next tick}."""
    rclpy.init(args=['--ros-args', '-p', 'vehicle:=config/vehicles/hil_example.yaml',
                     '-p', 'rate_hz:=1000.0'])
    node = AeroelasticNode()
    rt = node.runtime
    rt._tick()
    time.sleep(0.01)
    intake(rt)[0]([command_bytes(0.001)])
    rt._tick()
    out = {}
    nan = command_bytes(math.nan)
    valid = [command_bytes(0.01 * math.sin(k * 0.1)) for k in range(N)]
    mach_nan, mach = float64(math.nan), [float64(0.8 + 1e-6 * k) for k in range(N)]
    take, flight = intake(rt)
    cases = {
        # one message per poll: each accepted one is applied (the actuator's segment cut)
        'gimbal_command_refused': (take, [([nan],)] * N),
        'gimbal_command_accepted': (take, [([v],) for v in valid]),
        # a flood: ten messages per poll (the history's depth), the newest applied
        'gimbal_command_refused_x10': (take, [([nan] * 10,)] * (N // 10)),
        'gimbal_command_accepted_x10': (take, [(valid[k:k + 10],) for k in range(0, N, 10)]),
        'mach_refused': (flight, [(0, [mach_nan])] * N),
        'mach_accepted': (flight, [(0, [m]) for m in mach]),
    }
    for name, (function, args_list) in cases.items():
        rt._tick()
        per = 10 if name.endswith('_x10') else 1
        callback_us = per_call(function, args_list) / per
        start = time.perf_counter()
        rt._tick()
        tick_ms = (time.perf_counter() - start) * 1e3
        out[name] = {'us_per_message': round(callback_us, 2),
                     'next_tick_ms': round(tick_ms, 3)}
    out['counters'] = {k: v for k, v in rt.counters.items() if 'command' in k or 'input' in k}
    print(json.dumps(out, indent=1))
    node.close()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
