# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
CPU one input message costs ``aeroelastic_node``'s callback, in one process (no DDS).

A node on the HIL example vehicle (one engine) is made and ticked once; then each input
callback is called N times with the bytes or message a subscription would hand it: a
gimbal_command with a NaN angle (refused), valid gimbal_commands (accepted; the angle changes
every message, so each one cuts the actuator's segment), a NaN Mach (refused) and valid Mach
samples. Printed: microseconds per call of the callback itself, and of the tick that follows
the calls (what the tick then does with them). Run: ``/work/bin/wt python tools/input_cost.py``.
"""

import json
import math
import sys
import time

import rclpy
from std_msgs.msg import Float64

from lv_aeroelastic.ros.node import AeroelasticNode
from lv_aeroelastic.storage import messages, topics

N = 2000


def command_bytes(angle: float) -> bytes:
    """A JointState gimbal_command for the engine ``main`` as CDR."""
    return messages.encode(topics.JOINT_STATE, {
        'header': {'stamp': messages.stamp(0), 'frame_id': ''},
        'name': ['main'], 'position': [angle], 'velocity': [], 'effort': []})


def per_call(function, args_list) -> float:
    """Microseconds per call of ``function(*args)`` over ``args_list``."""
    start = time.perf_counter()
    for args in args_list:
        function(*args)
    return (time.perf_counter() - start) / len(args_list) * 1e6


def main() -> int:
    """Print {case: microseconds per callback call, and of the next tick}."""
    rclpy.init(args=['--ros-args', '-p', 'vehicle:=config/vehicles/hil_example.yaml',
                     '-p', 'rate_hz:=1000.0'])
    node = AeroelasticNode()
    rt = node.runtime
    rt._tick()
    time.sleep(0.01)
    rt._on_command(command_bytes(0.001))
    rt._tick()
    out = {}
    nan = command_bytes(math.nan)
    valid = [command_bytes(0.01 * math.sin(k * 0.1)) for k in range(N)]
    cases = {
        'gimbal_command_refused': (rt._on_command, [(nan,)] * N),
        'gimbal_command_accepted': (rt._on_command, [(v,) for v in valid]),
        'mach_refused': (rt._take_input, [(0, Float64(data=math.nan))] * N),
        'mach_accepted': (rt._take_input, [(0, Float64(data=0.8 + 1e-6 * k))
                                           for k in range(N)]),
    }
    for name, (function, args_list) in cases.items():
        rt._tick()
        callback_us = per_call(function, args_list)
        start = time.perf_counter()
        rt._tick()
        tick_ms = (time.perf_counter() - start) * 1e3
        out[name] = {'callback_us': round(callback_us, 2),
                     f'tick_after_{N}_ms': round(tick_ms, 3)}
    out['counters'] = {k: v for k, v in rt.counters.items() if 'command' in k or 'input' in k}
    print(json.dumps(out, indent=1))
    node.close()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
