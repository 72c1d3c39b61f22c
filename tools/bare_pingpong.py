# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Baseline of the lockstep benchmark: a bare rclpy ping-pong of the lockstep's two messages.

``sim``: publishes a sensor_msgs/Imu stamped t_j on ``imu/imu_fwd``, waits for the
sensor_msgs/JointState on ``gimbal_command`` stamped t_j, then the next frame; after
``frames`` frames it prints ``frames <n> seconds <wall>`` and exits. ``fsw``: answers each Imu
with a JointState stamped like it. No physics: the transport a lockstep frame cannot avoid.

With ``--raw`` after the mode, both sides exchange CDR bytes instead of rclpy message objects
(raw subscriptions, serialized publishes, the stamp written into a serialized template), as
the lockstep node and ``flight_software_example`` do: the floor of the transport alone, with
none of rclpy's conversion between messages and Python objects.
"""

import struct
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState

PERIOD_NS = 2_500_000
STAMP = struct.Struct('<iI')   # after the 4-byte CDR encapsulation: header.stamp sec, nanosec


def stamped(template: bytes, t_ns: int) -> bytes:
    """Return serialized message bytes ``template`` with header.stamp set to t_ns."""
    data = bytearray(template)
    STAMP.pack_into(data, 4, *divmod(t_ns, 1_000_000_000))
    return bytes(data)


def stamp_of(data: bytes) -> int:
    """Return the header.stamp of serialized message bytes (ns)."""
    sec, nanosec = STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def main() -> int:
    """Run ``sim FRAMES`` or ``fsw`` (until SIGINT)."""
    mode = sys.argv[1]
    raw = '--raw' in sys.argv
    rclpy.init(args=sys.argv)
    node = rclpy.create_node(f'bare_pingpong_{mode}')
    qos = QoSProfile(depth=100)
    state = {'frame': 0, 'start': None, 'done': False}
    if mode == 'sim':
        frames = int(sys.argv[2])
        pub = node.create_publisher(Imu, 'imu/imu_fwd', qos)

        reading = Imu()
        reading.angular_velocity.y = 1e-3
        template = serialize_message(reading)

        def send():
            t_ns = state['frame'] * PERIOD_NS
            if raw:
                pub.publish(stamped(template, t_ns))
                return
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            msg.angular_velocity.y = 1e-3
            pub.publish(msg)

        def on_answer(msg):
            t_ns = stamp_of(msg) if raw else \
                msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if t_ns != state['frame'] * PERIOD_NS or state['done']:
                return
            state['frame'] += 1
            if state['frame'] >= frames:
                state['done'] = True
                print(f'frames {frames} seconds {time.monotonic() - state["start"]:.6f}',
                      flush=True)
                return
            send()
        node.create_subscription(JointState, 'gimbal_command', on_answer, qos, raw=raw)

        def begin():
            if state['start'] is None and pub.get_subscription_count() and \
                    node.count_publishers('gimbal_command'):
                time.sleep(0.5)  # as the lockstep node's settle
                state['start'] = time.monotonic()
                send()
        node.create_timer(0.05, begin)
    else:
        pub = node.create_publisher(JointState, 'gimbal_command', qos)

        template = serialize_message(JointState(name=['main'], position=[3e-4]))

        def answer(msg):
            if raw:
                pub.publish(stamped(template, stamp_of(msg)))
                return
            out = JointState()
            out.header.stamp = msg.header.stamp
            out.name, out.position = ['main'], [0.3 * msg.angular_velocity.y]
            pub.publish(out)
        node.create_subscription(Imu, 'imu/imu_fwd', answer, qos, raw=raw)
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()  # as the real nodes spin (ros/main.py)
    executor.add_node(node)
    try:
        while rclpy.ok() and not state['done']:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
