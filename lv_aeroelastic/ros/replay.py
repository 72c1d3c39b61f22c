# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``flight_replay``: publish a flight's Mach and angle of attack at its recorded timing.

The flight is a CSV, an MCAP file or a bag (:mod:`lv_aeroelastic.flight`; default: the
embedded 1 g transonic pass). Samples go out at their recorded times scaled by ``rate``
(2.0 = twice as fast), reliable, on the relative topics ``mach`` and ``angle_of_attack``
(radians). With ``publish_clock`` it also drives ``/clock``, so an ``aeroelastic_node``
running with ``use_sim_time`` runs faster or slower than real time in lock step. It exits
when the flight ends, or starts over with ``loop``. It starts once something subscribes to
``mach`` (or after ``wait_for_subscriber_s``), so no sample is lost to discovery.
"""

from __future__ import annotations

import sys
import time

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64

from .main import run
from ..errors import FlightError
from ..storage.flights import read_flight

NODE_NAME = 'flight_replay'


class FlightReplay(Node):
    """Replays one flight; :attr:`done` turns true when it has ended."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)

        def declare(name, default, doc, low=None, high=None):
            descriptor = ParameterDescriptor(name=name, description=doc)
            if low is not None:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=low, to_value=high, step=0.0)]
            return self.declare_parameter(name, default, descriptor).value

        path = declare('flight', '', 'CSV, MCAP or bag flight (empty: embedded 1 g pass)')
        self.rate = declare('rate', 1.0, 'replay speed factor', 0.01, 1000.0)
        self.publish_clock = declare('publish_clock', False, 'drive /clock with flight time')
        self.loop = declare('loop', False, 'start over when the flight ends')
        clock_hz = declare('clock_rate_hz', 1000.0, '/clock and publish loop rate (wall)',
                           1.0, 10000.0)
        self.tail_s = declare('tail_s', 0.0, 'flight seconds to keep /clock running after the '
                              'last sample', 0.0, 3600.0)
        self.lead_s = declare('lead_s', 0.0, 'flight seconds of /clock before the first sample',
                              0.0, 3600.0)
        self.wait_s = declare('wait_for_subscriber_s', 10.0, 'wall seconds to wait for a mach '
                              'subscriber before starting (samples sent before are lost)',
                              0.0, 3600.0)
        mach_topic = declare('mach_topic', 'mach', 'Mach topic name inside a bag flight')
        aoa_topic = declare('aoa_topic', 'angle_of_attack', 'angle-of-attack topic in a bag')
        self.flight = read_flight(path or None, mach_topic, aoa_topic)
        self.mach_pub = self.create_publisher(Float64, 'mach', 10)
        self.aoa_pub = self.create_publisher(Float64, 'angle_of_attack', 10)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', 10) \
            if self.publish_clock else None
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.done = False
        self.published = 0
        self._created = time.monotonic()
        self._started = False
        # a wall-clock timer: this node is the clock, it must not follow /clock itself
        self.timer = self.create_timer(1.0 / clock_hz, self._step, clock=self._wall)
        self.get_logger().info(
            f'replaying {self.flight.source} ({self.flight.duration:.2f} s, '
            f'{self.flight.time_s.size} samples) at {self.rate:g}x'
            + (' with /clock' if self.publish_clock else ''))

    def _restart(self) -> None:
        self._start_wall = time.monotonic()
        self._next = 0
        if not hasattr(self, '_clock_base_ns'):
            self._clock_base_ns = time.time_ns()  # sim time starts at the wall time now

    def _step(self) -> None:
        if self.done:
            return
        if not self._started:
            waiting = time.monotonic() - self._created < self.wait_s
            if waiting and self.mach_pub.get_subscription_count() == 0:
                return
            self._started = True
            self._restart()
        elapsed = (time.monotonic() - self._start_wall) * self.rate
        flight_t = elapsed - self.lead_s
        times = self.flight.time_s - self.flight.time_s[0]
        while self._next < times.size and times[self._next] <= flight_t:
            i = self._next
            self.mach_pub.publish(Float64(data=float(self.flight.mach[i])))
            self.aoa_pub.publish(Float64(data=float(self.flight.aoa_rad[i])))
            self.published += 1
            self._next += 1
        if self.clock_pub is not None:
            msg = ClockMsg()
            msg.clock = rclpy.time.Time(
                nanoseconds=self._clock_base_ns + int(elapsed * 1e9)).to_msg()
            self.clock_pub.publish(msg)
        if self._next >= times.size and flight_t >= times[-1] + self.tail_s:
            if self.loop:
                self._clock_base_ns += int(elapsed * 1e9)
                self._restart()
            else:
                self.done = True
                self.get_logger().info(f'flight ended after {self.published} samples')


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run lv_aeroelastic flight_replay``."""
    return run(NODE_NAME, FlightReplay, (FlightError,), args)


if __name__ == '__main__':
    sys.exit(main())
