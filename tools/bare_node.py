# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Baselines for ``make bench``: bare rclpy nodes that do nothing but transport.

``publisher``: the same five output messages as aeroelastic_node on a 1 kHz timer (constant
values, no physics). ``stamper``: Float64 carrying CLOCK_MONOTONIC at send, 200 Hz, for the
one-way DDS latency between two processes.
"""

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


def main() -> int:
    """Run the baseline named by argv[1] until SIGINT."""
    mode = sys.argv[1]
    executor_name = sys.argv[2] if len(sys.argv) > 2 else 'single'
    rclpy.init(args=sys.argv)
    node = rclpy.create_node(f'bare_{mode}')
    if mode == 'publisher':
        pubs = [node.create_publisher(Float64, name, 10)
                for name in ('displacement', 'force', 'envelope', 'amplitude')]
        joint_pub = node.create_publisher(JointState, 'bending_mode', 10)

        def tick():
            for pub in pubs:
                pub.publish(Float64(data=1.0))
            joint = JointState()
            joint.header.stamp = node.get_clock().now().to_msg()
            joint.name = ['bending_mode']
            joint.position, joint.velocity, joint.effort = [1.0], [0.0], [0.0]
            joint_pub.publish(joint)
        node.create_timer(0.001, tick)
    else:
        pub = node.create_publisher(Float64, 'stamp', 10)
        node.create_timer(0.005, lambda: pub.publish(Float64(data=time.monotonic())))
    if executor_name == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)  # as ros_main.run spins the real nodes
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
