# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A flood of one input topic for the node's flood tests (a process of its own).

``python test/flood_publisher.py KIND RATE_HZ SECONDS [CYCLES OFF_S] --ros-args ...``:
publishes KIND's message on its topic at RATE_HZ (in bursts of a millisecond's worth; 0: as
fast as one Python thread can; pre-serialized bytes) for SECONDS, CYCLES times (1 by
default), each flood after OFF_S seconds of silence (0 by default), then prints ``{"sent": N,
"seconds": S, "on": [[start, end], ...]}``: the messages sent, the seconds flooded, and each
flood's start and end on the machine's monotonic clock (``time.monotonic()``, the test's
too). It waits (up to 60 s) for the node to subscribe first. KIND: ``command_nan``,
``command`` (valid, the angle changing each message), ``mach_nan``, ``mach``, ``aoa_nan``,
``aoa``, ``altitude_nan``, ``altitude``, ``qbar_nan``, ``qbar`` (dynamic_pressure),
``rigid_nan``, ``rigid`` (imu/imu_fwd/rigid).
"""

import json
import math
import sys
import time

import rclpy
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64


def payloads(kind: str) -> tuple[type, str, list[bytes], object]:
    """(type, topic, a cycle of serialized messages, QoS) of a flood KIND."""
    if kind.startswith('command'):
        def command(angle):
            return serialize_message(JointState(name=['main'], position=[angle]))
        if kind == 'command_nan':
            return JointState, 'gimbal_command', [command(math.nan)], 100
        return JointState, 'gimbal_command', [command(0.01 * math.sin(0.01 * k))
                                              for k in range(628)], 100
    if kind.startswith('rigid'):
        value = math.nan if kind == 'rigid_nan' else 0.01
        msg = Imu()
        msg.header.frame_id = 'imu_fwd_link'
        msg.angular_velocity.y = value
        msg.linear_acceleration.x = 9.81
        return Imu, 'imu/imu_fwd/rigid', [serialize_message(msg)], qos_profile_sensor_data
    topic, value = {'mach': ('mach', 0.8), 'aoa': ('angle_of_attack', 0.01),
                    'altitude': ('altitude', 10000.0),
                    'qbar': ('dynamic_pressure', 20000.0)}[kind.split('_')[0]]
    if kind.endswith('_nan'):
        value = math.nan
    return Float64, topic, [serialize_message(Float64(data=value + 1e-9 * k))
                            for k in range(100)], qos_profile_sensor_data


def flood(pub, cycle: list, rate: float, seconds: float, sent: int) -> int:
    """Publish at ``rate`` for ``seconds``; return the count sent so far."""
    n = len(cycle)
    start = time.monotonic()
    end = start + seconds
    # paced in bursts of a millisecond's messages (a sleep per message would be slower)
    burst = max(1, int(rate / 1000)) if rate > 0 else 1
    period = burst / rate if rate > 0 else 0.0
    next_at = start
    while True:
        now = time.monotonic()
        if now >= end:
            return sent
        if period:
            if now < next_at:
                time.sleep(min(next_at - now, 0.001))
                continue
            next_at += period
        for _ in range(burst):
            pub.publish(cycle[sent % n])
            sent += 1


def main() -> int:
    """Flood, then print what was sent."""
    args = sys.argv[1:sys.argv.index('--ros-args')] if '--ros-args' in sys.argv else \
        sys.argv[1:]
    kind, rate, seconds = args[0], float(args[1]), float(args[2])
    cycles = int(args[3]) if len(args) > 3 else 1
    off = float(args[4]) if len(args) > 4 else 0.0
    rclpy.init(args=sys.argv)
    node = rclpy.create_node('flood_publisher')
    msg_type, topic, cycle, qos = payloads(kind)
    pub = node.create_publisher(msg_type, topic, qos)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    print(json.dumps({'subscribed': True}), flush=True)
    sent, on = 0, []
    for _ in range(cycles):
        time.sleep(off)
        start = time.monotonic()
        sent = flood(pub, cycle, rate, seconds, sent)
        on.append([start, time.monotonic()])
    print(json.dumps({'sent': sent, 'seconds': sum(b - a for a, b in on), 'on': on}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
