# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``flight_software_example``: an example flight computer that closes the loop (docs/model.md 10).

An example to copy from, not flight software: a rate loop on one IMU's gyro, with an optional
bending filter, commanding one engine's gimbal. For each reading of ``imu/<imu>`` (the
``axis`` component of angular_velocity, rad/s) it computes

    delta_c = gain * N(z) omega

and publishes it on ``gimbal_command`` (sensor_msgs/JointState: ``name`` = [engine],
``position`` = [delta_c] rad). ``gain`` > 0 is the sign of rigid-body rate damping in the
convention of docs/model.md section 10 (a positive delta turns the thrust toward +y at the tail,
rotating the nose toward -y, so delta = +K theta' damps a rigid rotation rate theta'). N(z) is
1, or with ``notch`` the classic second-order bending filter

    N(s) = (s^2 + 2 zeta_z w_n s + w_n^2) / (s^2 + 2 zeta_p w_n s + w_n^2),

w_n = 2 pi ``notch_frequency_hz``, zeta_z = ``notch_depth``, zeta_p = ``notch_width``,
discretized at the IMU rate ``imu_rate_hz`` by the bilinear transform prewarped at w_n (so the
notch sits exactly at its frequency).

Lockstep-aware: free-running, it answers every reading, stamping the command with the
reading's stamp. Once it hears ``/clock`` (an aeroelastic_node in lockstep owns time) it
answers every frame t_j instead, stamped t_j, as soon as the reading due at the last IMU grid
time <= t_j has arrived (so a frame between readings is answered with the command held from
the last one, and the answer never depends on which topic DDS delivered first). Readings are
processed in stamp order, so the same readings give the same commands, bit for bit. So
``imu_rate_hz`` must be the sensor's rate: a frame waiting for a reading the sensor never
takes (a slower sensor) waits for ever, and after WAIT_WARN_S the node says so.

A repeat is a re-offer: a node whose frame waits past its ``lockstep_timeout_s`` publishes
that frame's readings and ``/clock`` again (for a flight software started meanwhile), and
they change nothing here (each reading is taken once, by its stamp). ``/clock`` going back
means the simulation started again (a lifecycle cleanup and configure, or a new node): the
loop starts over from its initial state, as a fresh process would, so the new run gives the
bits a fresh pair gives; the newest reading that came just before that ``/clock`` (it looked
old) is taken then.

The three topics travel as their CDR bytes (rclpy's ``raw=True`` and serialized publishing):
the loop reads one stamp and three rates of each Imu and the stamp of each Clock
(:mod:`lv_aeroelastic.storage.cdr_layouts`: ``imu_angular_velocity``, ``clock_ns``), and
packs its JointState by ``command_layout`` (the message's CDR, padding zeroed). Measured on
2 shared cores, an rclpy Imu object costs about 140 us of CPU to receive and a JointState
object about 50 us to publish, more than the rest of a frame's answer: in a loop that answers
every frame, that is needless work. A flight computer that wants the message objects
subscribes and publishes them as usual; the node takes either.

A frame's wall time is the node's work, this node's and the messages between them in series.
So while the frames heard on ``/clock`` are evenly spaced (400 Hz frames: 2.5 ms exactly), a
reading stamped at the next frame time is answered at once, without waiting for that frame's
``/clock``: the command is the one the ``/clock`` would have released (the same readings), and
the node takes it once the frame is open, so the run is the same, only sooner.
"""

from __future__ import annotations

import math
import sys
import time

import rclpy
from rclpy.clock import Clock as WallClock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from .main import run
from .parameters import declare
from ..core.flight_software import FSW_SPECS, fsw_values, NODE_NAME, notch_coefficients, \
    NotchSchedule
from ..errors import ParameterError
from ..storage import inputs, topics
from ..storage.cdr_layouts import clock_ns, command_layout, imu_angular_velocity

DEPTH = 100   # reliable keep-last: deeper than any frame's readings
WAIT_WARN_S = 2.0   # wall seconds a frame waits for its reading before the hint


class Biquad:
    """A second-order section y = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2) x."""

    def __init__(self, b: tuple[float, float, float], a: tuple[float, float]):
        self.b, self.a = b, a
        self.x1 = self.x2 = self.y1 = self.y2 = 0.0

    @classmethod
    def notch(cls, frequency_hz: float, depth: float, width: float, rate_hz: float):
        """Return the notch N(s) by the bilinear transform prewarped at its frequency."""
        b0, b1, b2, a1, a2 = notch_coefficients(frequency_hz, depth, width, rate_hz)
        return cls((b0, b1, b2), (a1, a2))

    def step(self, x: float) -> float:
        """Filter one sample."""
        b, a = self.b, self.a
        y = b[0] * x + b[1] * self.x1 + b[2] * self.x2 - a[0] * self.y1 - a[1] * self.y2
        self.x2, self.x1, self.y2, self.y1 = self.x1, x, self.y1, y
        return y


class FlightSoftwareExample(Node):
    """Rate loop with an optional notch: imu/<imu> in, gimbal_command out."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        try:
            declared = declare(self, FSW_SPECS)
        except rclpy.exceptions.ParameterException as err:
            raise ParameterError(str(err)) from None
        p = fsw_values(declared)
        self.axis, self.gain = 'xyz'.index(p['axis']), p['gain']
        self.engine = p['engine']
        self.rate_hz = p['imu_rate_hz']
        self.filter = Biquad.notch(p['notch_frequency_hz'], p['notch_depth'],
                                   p['notch_width'], self.rate_hz) if p['notch'] else None
        # docs/model.md 11: the notch follows flight time; the latency shifts what is due
        self.schedule = NotchSchedule.from_values(p)
        self.notch_shape = (p['notch_depth'], p['notch_width'])
        self.notch_hz = p['notch_frequency_hz']
        self.origin_ns = None          # the stamp of the first reading: t = 0 of the run
        self.latency_ns = int(round(p['imu_latency_s'] * 1e9))
        self.command = 0.0
        self.last_reading_ns = -1
        self.lockstep = False
        self.frames: list[int] = []    # frame times heard on /clock, not yet answered
        self.answered_ns = -1
        self.last_frame_ns = -1        # the latest frame time heard on /clock
        self.frame_step_ns = None      # their spacing while even (0: uneven, never predicted)
        self.readings = 0
        self._behind = None   # the newest reading older than the last taken: (stamp, rates)
        self._waiting = (None, 0.0, False)   # (frame, wall time it began waiting, warned)
        self.create_timer(0.5, self._watch, clock=WallClock(clock_type=ClockType.STEADY_TIME))
        self.pub = self.create_publisher(JointState, inputs.GIMBAL_COMMAND.topic, DEPTH)
        # the JointState (name [engine], position [delta_c]; empty without an engine) as CDR
        self.pack = command_layout([self.engine] if self.engine else []).packer()
        reliable = QoSProfile(depth=DEPTH)
        self.create_subscription(Imu, topics.imu_topic(p['imu']), self._on_reading, reliable,
                                 raw=True)
        self.create_subscription(Clock, '/clock', self._on_clock, reliable, raw=True)
        self.get_logger().info(
            f'rate loop on imu/{p["imu"]} angular_velocity.{p["axis"]}, gain {self.gain:g} '
            f'rad/(rad/s), ' + (('notch scheduled over flight time' if self.schedule else
                                 f'notch at {p["notch_frequency_hz"]:g} Hz') if self.filter
                                else 'no filter') + f', commanding {self.engine or "nothing"}')

    def _on_reading(self, data: bytes) -> None:
        try:
            t_ns, rates = imu_angular_velocity(data)   # the stamp, angular_velocity x, y, z
        except ValueError as err:
            self.get_logger().warn(f'dropped reading: {err}', throttle_duration_sec=1.0)
            return
        if t_ns <= self.last_reading_ns:
            # a repeat (a re-offer): the loop runs on each reading once; an older one may be
            # the first of a simulation started again (taken if /clock then goes back)
            if t_ns < self.last_reading_ns and (self._behind is None
                                                or t_ns >= self._behind[0]):
                self._behind = (t_ns, rates)
            return
        self._take(t_ns, rates)

    def _take(self, t_ns: int, rates) -> None:
        """Run the loop on one new reading; answer the frames it completes."""
        self._behind = None
        self.last_reading_ns = t_ns
        self.readings += 1
        omega = rates[self.axis]
        if self.schedule is not None:
            self._schedule_notch(t_ns)
        self.command = self.gain * (self.filter.step(omega) if self.filter else omega)
        if not self.lockstep:
            self._publish(t_ns)
            return
        self._answer_frames()
        acts_ns = t_ns + self.latency_ns   # the frame this reading is delivered in
        if self.frame_step_ns and acts_ns == self.last_frame_ns + self.frame_step_ns and \
                acts_ns > self.answered_ns:
            # this reading lands on the next frame: its answer needs nothing more, so it
            # goes now instead of after that frame's /clock (the node holds it for that
            # frame: a shorter frame, the same command and stamp, the same bits)
            self._publish(acts_ns)
            self.answered_ns = acts_ns

    def _schedule_notch(self, t_ns: int) -> None:
        """Move the notch to its frequency at this reading's flight time (state kept)."""
        if self.origin_ns is None:
            self.origin_ns = t_ns
        f = self.schedule.frequency_hz((t_ns - self.origin_ns) * 1e-9)
        if f != self.notch_hz:
            self.notch_hz = f
            b0, b1, b2, a1, a2 = notch_coefficients(f, *self.notch_shape, self.rate_hz)
            self.filter.b, self.filter.a = (b0, b1, b2), (a1, a2)

    def _on_clock(self, data: bytes) -> None:
        t_ns = clock_ns(data)
        self.lockstep = True
        if t_ns < self.last_frame_ns:
            self._start_over(t_ns)
        if t_ns > self.last_frame_ns >= 0:
            step = t_ns - self.last_frame_ns
            self.frame_step_ns = step if self.frame_step_ns in (None, step) else 0
        self.last_frame_ns = max(self.last_frame_ns, t_ns)
        if t_ns > self.answered_ns and t_ns not in self.frames:
            self.frames.append(t_ns)
        self._answer_frames()

    def _start_over(self, t_ns: int) -> None:
        """Start the loop over from its initial state: the simulation's time went back to t_ns."""
        self.get_logger().info(f'/clock went back to {t_ns * 1e-9:.6f} s: the simulation '
                               'started again, so does the loop')
        if self.filter is not None:
            self.filter.x1 = self.filter.x2 = self.filter.y1 = self.filter.y2 = 0.0
        self.command = 0.0
        self.origin_ns = None
        self.last_reading_ns = self.answered_ns = self.last_frame_ns = -1
        self.frames, self.frame_step_ns = [], None
        behind, self._behind = self._behind, None
        if behind is not None and behind[0] <= t_ns:
            self._take(*behind)

    def _due_ns(self, t_ns: int) -> int:
        """
        Stamp of the last reading delivered by frame t_ns: the last IMU grid time <= t_ns - L.

        Readings are at k / imu_rate_hz from 0, each delivered ``imu_latency_s`` = L later; a
        frame before the first delivery is due nothing (answered with the held command).
        """
        k = math.floor((t_ns - self.latency_ns) * self.rate_hz / 1e9 + 1e-6)
        return int(round(k * 1e9 / self.rate_hz))

    def _answer_frames(self) -> None:
        while self.frames and self.last_reading_ns >= self._due_ns(self.frames[0]):
            t_ns = self.frames.pop(0)
            self._publish(t_ns)
            self.answered_ns = t_ns

    def _watch(self) -> None:
        """
        Say why a frame is not answered: its reading never came (imu_rate_hz not the sensor's).

        The frame waits for the reading at the last grid time k / imu_rate_hz <= t_j; a sensor
        slower than that grid has none there, so the frame (and the node in lockstep) waits
        for ever. The answer is not guessed (a late reading would change the run): it is said.
        """
        frame = self.frames[0] if self.frames else None
        since, warned = self._waiting[1:] if frame == self._waiting[0] else (time.monotonic(),
                                                                             False)
        if frame is not None and not warned and time.monotonic() - since > WAIT_WARN_S:
            warned = True
            self.get_logger().warn(
                f'frame {frame * 1e-9:.6f} s waits for the imu reading stamped '
                f'{self._due_ns(frame) * 1e-9:.6f} s (the imu_rate_hz = {self.rate_hz:g} Hz '
                f'grid); the last came at {self.last_reading_ns * 1e-9:.6f} s. If the sensor '
                'runs at another rate, set imu_rate_hz to it')
        self._waiting = (frame, since, warned)

    def _publish(self, t_ns: int) -> None:
        self.pub.publish(self.pack(t_ns, [self.command] if self.engine else []))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run lv_aeroelastic flight_software_example``."""
    return run(NODE_NAME, FlightSoftwareExample, (ParameterError,), args)


if __name__ == '__main__':
    sys.exit(main())
