# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``flight_replay``: publish a flight's Mach and angle of attack at its recorded timing.

A flight with altitude or dynamic pressure (a CSV's ``altitude_m``, ``dynamic_pressure_pa``, a
bag's ``altitude``, ``dynamic_pressure``) has them published with each sample, on the inputs
table's topics (docs/model.md 11).

The flight is a CSV, an MCAP file or a bag (:mod:`lv_aeroelastic.storage.flights`; default:
the embedded 1 g transonic pass). Samples go out at their recorded times scaled by ``rate``
(2.0 = twice as fast), reliable, on the relative topics ``mach`` and ``angle_of_attack``
(radians). With ``publish_clock`` it also drives ``/clock``, so an ``aeroelastic_node``
running with ``use_sim_time`` runs faster or slower than real time in lock step. It exits
when the flight ends, or starts over with ``loop``. It starts once something subscribes to
``mach`` and every subscriber of ``mach``, ``angle_of_attack`` and ``/clock`` that the graph
knows of is matched (or after ``wait_for_subscriber_s``), so no sample is lost to discovery.

Replay control, for stopping a vehicle mid-pass:

* the services ``pause`` and ``resume`` (std_srvs/Trigger). While paused nothing is published,
  not even ``/clock``: a node on sim time sees its clock stop, so its timer does not fire and
  its state holds exactly (it cannot time out its inputs either). After ``resume`` flight time
  and ``/clock`` go on from where they stopped, with no jump. A node that starts during a
  pause gets its first ``/clock`` on resume.
* ``rate`` is live: a change continues from the current flight time at the new speed.
* ``start_offset_s`` starts the flight at that flight time; the last sample at or before it
  goes out first, so the receiver has the current Mach, earlier ones are skipped.

``/clock`` reads B + ``lead_s`` + flight time, B being the wall time when the replay starts
(logged), so with ``start_offset_s`` it starts at B + ``start_offset_s``.
"""

from __future__ import annotations

import math
import sys
import time

from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from .main import run
from .parameters import declare, ros_value
from ..core.params import ParamSpec, SPEC_BY_NAME as NODE_SPECS
from ..errors import FlightError, ParameterError, RecordingError
from ..storage.flights import read_flight
from ..storage.inputs import ANGLE_OF_ATTACK, ATMOSPHERE_INPUTS, MACH
from ..storage.topics import FLOAT64, qos_profile

NODE_NAME = 'flight_replay'
# A publisher sees a subscription matched when it has discovered the subscriber; the subscriber
# may discover the publisher a little later and drops what comes before (volatile durability).
# Measured: a node on sim time lost its first 7 samples and 40 ms of /clock without this wait.
SETTLE_S = 0.5
SAMPLE_DEPTH = 100
LINGER_S = 0.5

REPLAY_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('flight', str, '', '', 'CSV, MCAP or bag flight (empty: embedded 1 g pass)',
              group='node', live=False),
    ParamSpec('rate', float, 1.0, '', 'replay speed factor (2 = twice as fast); live: goes on '
              'from the current flight time', 0.01, 1000.0, group='node'),
    ParamSpec('publish_clock', bool, False, '', 'drive /clock with flight time',
              group='node', live=False),
    ParamSpec('loop', bool, False, '', 'start over (at start_offset_s) when the flight ends',
              group='node'),
    ParamSpec('clock_rate_hz', float, 1000.0, 'Hz', '/clock and publish loop rate (wall)',
              1.0, 10000.0, group='node', live=False),
    ParamSpec('tail_s', float, 0.0, 's',
              'flight seconds to keep /clock running after the last sample', 0.0, 3600.0,
              group='node'),
    ParamSpec('lead_s', float, 0.0, 's', 'flight seconds of /clock before the first sample',
              0.0, 3600.0, group='node', live=False),
    ParamSpec('wait_for_subscriber_s', float, 10.0, 's',
              'wall seconds to wait for a mach subscriber before starting (samples sent '
              'before are lost)', 0.0, 3600.0, group='node', live=False),
    ParamSpec('mach_topic', str, MACH.bag_topic, '', 'Mach topic name inside a bag flight',
              group='node', live=False),
    ParamSpec('aoa_topic', str, ANGLE_OF_ATTACK.bag_topic, '',
              'angle-of-attack topic in a bag', group='node', live=False),
    ParamSpec('start_offset_s', float, 0.0, 's',
              'flight time to start at (the last sample at or before it goes out first)',
              0.0, 1e6, group='node', live=False),
    # the live view, as the node's
    NODE_SPECS['foxglove_port'], NODE_SPECS['foxglove_host'], NODE_SPECS['foxglove_rate_hz'],
)

SPEC_BY_NAME: dict[str, ParamSpec] = {spec.name: spec for spec in REPLAY_SPECS}


def seconds_text(ns: int) -> str:
    """Nanoseconds as exact decimal seconds (a float has only 0.2 us left at 1.8e9 s)."""
    return f'{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}'


class FlightReplay(Node):
    """Replays one flight; :attr:`done` turns true when it has ended."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        try:
            declared = declare(self, REPLAY_SPECS)
        except rclpy.exceptions.ParameterException as err:  # out of range or wrong type
            raise ParameterError(str(err)) from None
        values = {name: SPEC_BY_NAME[name].check(value) for name, value in declared.items()}
        self.rate = values['rate']
        self.publish_clock = values['publish_clock']
        self.loop = values['loop']
        self.tail_s = values['tail_s']
        self.lead_s = values['lead_s']
        self.wait_s = values['wait_for_subscriber_s']
        self.offset_s = values['start_offset_s']
        self.flight = read_flight(values['flight'] or None, values['mach_topic'],
                                  values['aoa_topic'])
        if not self.flight.time_s.size:
            raise ParameterError(f'flight {self.flight.source} has no Mach samples: it was '
                                 'recorded in the regime throughout (flight:=none)')
        # flight times from the first sample, as lead_s, tail_s and the offset count them
        self.times = self.flight.time_s - self.flight.time_s[0]
        if self.offset_s > self.times[-1]:
            raise ParameterError(
                f'start_offset_s = {self.offset_s:g} s is beyond the end of the flight '
                f'({self.times[-1]:g} s, {self.flight.source})')
        # the sample holding at the offset: the last one at or before it
        self._first = int(self.times.searchsorted(self.offset_s, side='right')) - 1
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        # reliable, keep-last: deep enough that a receiver stalled for 0.5 s at 200 samples/s
        # finds every sample still in this side's history when it asks for it again
        self.mach_pub = self.create_publisher(Float64, MACH.topic, SAMPLE_DEPTH)
        self.aoa_pub = self.create_publisher(Float64, ANGLE_OF_ATTACK.topic, SAMPLE_DEPTH)
        # docs/model.md 11: the flight's altitude and qbar columns, when it has them
        self.atmosphere = [(self.create_publisher(Float64, spec.topic, SAMPLE_DEPTH),
                            getattr(self.flight, spec.csv_columns[0]))
                           for spec in ATMOSPHERE_INPUTS
                           if getattr(self.flight, spec.csv_columns[0]) is not None]
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', 10) \
            if self.publish_clock else None
        self.create_service(Trigger, 'pause', self._on_pause)
        self.create_service(Trigger, 'resume', self._on_resume)
        self.live = self._live_view(values) if values['foxglove_port'] else None
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.done = False
        self.published = 0
        self._created = time.monotonic()
        self._started = False
        self._ready_since: float | None = None
        self._paused = False
        # replay time (flight seconds since the start) = _run_s + (now - _anchor) * rate:
        # re-anchored at every rate change and resume, so neither makes flight time jump
        self._run_s = 0.0
        self._anchor = 0.0
        self._elapsed = 0.0     # replay time of the last step, what /clock last said
        self._clock_base_ns: int | None = None
        # a wall-clock timer: this node is the clock, it must not follow /clock itself
        self.timer = self.create_timer(1.0 / values['clock_rate_hz'], self._step,
                                       clock=self._wall)
        self.get_logger().info(
            f'replaying {self.flight.source} ({self.flight.duration:.2f} s, '
            f'{self.flight.time_s.size} samples) at {self.rate:g}x'
            + (f' from flight time {self.offset_s:g} s' if self.offset_s else '')
            + (' with /clock' if self.publish_clock else ''))

    # time ---------------------------------------------------------------------------------
    def _replay_s(self, now: float) -> float:
        """Replay time (flight seconds since the (re)start) at the monotonic time ``now``."""
        if self._paused:
            return self._run_s
        return self._run_s + (now - self._anchor) * self.rate

    def flight_time(self, elapsed: float | None = None) -> float:
        """Flight time (seconds from the first sample) at replay time ``elapsed``."""
        elapsed = self._elapsed if elapsed is None else elapsed
        return self.offset_s - self.lead_s + elapsed

    def _clock_ns(self, elapsed: float) -> int:
        # B + lead_s + flight time: at the start that is B + start_offset_s
        return self._clock_base_ns + int(round((self.offset_s + elapsed) * 1e9))

    def _restart(self, now: float) -> None:
        self._run_s, self._anchor, self._elapsed = 0.0, now, 0.0
        self._next = self._first
        if self._clock_base_ns is None:
            self._clock_base_ns = time.time_ns()  # sim time starts at the wall time now
            self.get_logger().info(
                f'started at flight time {self.flight_time(0.0):.3f} s'
                + (f'; /clock = {seconds_text(self._clock_base_ns)} s + lead_s + flight time'
                   if self.publish_clock else ''))

    # the publish loop ---------------------------------------------------------------------
    def _step(self) -> None:
        if self.done or self._paused:
            return  # paused: no sample and no /clock, so a node on sim time holds
        now = time.monotonic()
        if not self._started:
            if now - self._created < self.wait_s:
                if not self._subscribers_ready():
                    self._ready_since = None
                    return
                if self._ready_since is None:
                    self._ready_since = now
                if now - self._ready_since < SETTLE_S:
                    return
            self._started = True
            self._restart(now)
        elapsed = self._replay_s(now)
        self._elapsed = elapsed
        flight_t = self.flight_time(elapsed)
        times = self.times
        # the first sample is due at the offset itself (it may lie before it)
        while self._next < times.size and \
                max(times[self._next], self.offset_s) <= flight_t:
            i = self._next
            mach, aoa = Float64(data=float(self.flight.mach[i])), \
                Float64(data=float(self.flight.aoa_rad[i]))
            self.mach_pub.publish(mach)
            self.aoa_pub.publish(aoa)
            for pub, column in self.atmosphere:
                if math.isfinite(column[i]):   # NaN: a bag's topic not started yet
                    pub.publish(Float64(data=float(column[i])))
            if self.live is not None:
                self._serve(((self.mach_pub, mach), (self.aoa_pub, aoa)), elapsed)
            self.published += 1
            self._next += 1
        if self.clock_pub is not None:
            msg = ClockMsg()
            msg.clock = rclpy.time.Time(nanoseconds=self._clock_ns(elapsed)).to_msg()
            self.clock_pub.publish(msg)
        if self._next >= times.size and flight_t >= times[-1] + self.tail_s:
            if self.loop:
                # the clock goes on from here; the flight starts over at the offset
                self._clock_base_ns += int(round(elapsed * 1e9))
                self._restart(now)
            else:
                self.done = True
                self.get_logger().info(f'flight ended after {self.published} samples')

    def _subscribers_ready(self) -> bool:
        """
        Return whether mach has a subscriber and every subscriber the graph knows is matched.

        A node on sim time subscribes ``/clock`` too, and its ``/clock`` subscription may
        match some ms after its ``mach`` one: samples sent before would reach it with no
        clock yet (collapsed into one at its first tick) and its time would start late.
        """
        if self.mach_pub.get_subscription_count() == 0:
            return False
        pubs = [self.mach_pub, self.aoa_pub] + ([self.clock_pub] if self.clock_pub else [])
        return all(pub.get_subscription_count() >= self.count_subscribers(pub.topic_name)
                   for pub in pubs)

    # the Foxglove live view --------------------------------------------------------------
    def _live_view(self, values: dict):
        """Serve mach and angle_of_attack, pause and resume; broadcast /clock's time."""
        from .live_view import LiveView  # imports foxglove-sdk only when asked for
        try:
            live = LiveView(self, values['foxglove_host'], values['foxglove_port'],
                            services={'pause': (Trigger, self._on_pause),
                                      'resume': (Trigger, self._on_resume)},
                            time_ns=self._live_time if self.publish_clock else None,
                            max_rate_hz=values['foxglove_rate_hz'])
        except RecordingError as err:
            self.get_logger().error(f'{err}; replaying without it')
            return None
        qos = qos_profile(True, SAMPLE_DEPTH)
        for pub in (self.mach_pub, self.aoa_pub):
            live.add_topic(pub.topic_name, FLOAT64, qos)
        return live

    def _live_time(self) -> int | None:
        return self._clock_ns(self._elapsed) if self._clock_base_ns is not None else None

    def _serve(self, messages, elapsed: float) -> None:
        # log time: /clock's when the replay drives it, else the wall clock
        t_ns = self._clock_ns(elapsed) if self.publish_clock else time.time_ns()
        for pub, msg in messages:
            if self.live.wants(pub.topic_name):
                self.live.write(pub.topic_name, serialize_message(msg), t_ns)

    def close(self) -> None:
        """Give the receivers up to LINGER_S to acknowledge the last samples."""
        if self.live is not None:
            self.live.close()
            self.live = None
        # run() destroys the node right after the last step: without this a subscriber
        # sometimes missed the flight's last sample. Acknowledgements wait for the
        # reader's next ACKNACK (measured 0.3 to over 1 s), so the wait is bounded.
        deadline = time.monotonic() + LINGER_S
        for pub in (self.mach_pub, self.aoa_pub, self.clock_pub):
            left = deadline - time.monotonic()
            if pub is not None and left > 0.0:
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))

    # services -----------------------------------------------------------------------------
    def _on_pause(self, request, response):
        if self.done:
            response.success, response.message = False, 'the flight has ended'
        elif self._paused:
            response.success = False
            response.message = f'already paused at flight time {self.flight_time():.3f} s'
        elif not self._started:
            self._paused = True
            response.success = True
            response.message = ('paused before the start: the replay starts after resume, '
                                f'at flight time {self.flight_time(0.0):.3f} s')
        else:
            self._step()  # publish what is due up to now; /clock then holds at this time
            self._run_s = self._elapsed
            self._paused = not self.done
            response.success = self._paused
            response.message = (f'paused at flight time {self.flight_time():.3f} s'
                                if self._paused else 'the flight has ended')
        if response.success:
            self.get_logger().info(response.message)
        return response

    def _on_resume(self, request, response):
        if self.done:
            response.success, response.message = False, 'the flight has ended'
        elif not self._paused:
            response.success = False
            response.message = ('not paused' + (f' (flight time {self.flight_time():.3f} s)'
                                                if self._started else ''))
        else:
            self._paused = False
            self._anchor = time.monotonic()
            response.success = True
            response.message = (f'resumed at flight time {self.flight_time():.3f} s at '
                                f'{self.rate:g}x' if self._started else
                                'resumed before the start: the replay starts once its '
                                'subscribers are matched (or after wait_for_subscriber_s)')
            self.get_logger().info(response.message)
        return response

    # parameters ---------------------------------------------------------------------------
    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        # rclpy has already refused read-only names, wrong types and out-of-range numbers
        for parameter in parameters:
            spec = SPEC_BY_NAME.get(parameter.name)
            if spec is None:
                continue  # use_sim_time and the like: rclpy's own
            if not spec.live:
                return SetParametersResult(
                    successful=False, reason=f'{spec.name} cannot change while replaying')
            try:
                spec.check(ros_value(parameter.value))
            except ParameterError as err:
                return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        for parameter in parameters:
            spec = SPEC_BY_NAME.get(parameter.name)
            if spec is None:
                continue
            value = spec.check(ros_value(parameter.value))
            if spec.name == 'rate':
                if self._started and not self._paused:
                    # go on from the current replay time at the new speed: no jump
                    now = time.monotonic()
                    self._run_s, self._anchor = self._replay_s(now), now
                self.rate = value
            elif spec.name == 'loop':
                self.loop = value
            elif spec.name == 'tail_s':
                self.tail_s = value
            self.get_logger().info(
                f'{spec.name} = {value}' + (f' at flight time {self.flight_time():.3f} s'
                                            if self._started else ''))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run lv_aeroelastic flight_replay``."""
    return run(NODE_NAME, FlightReplay, (FlightError, ParameterError), args)


if __name__ == '__main__':
    sys.exit(main())
