# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Lockstep: the node owns time and steps in frames the flight software answers (docs/model.md 10).

Time advances in frames of 1 / ``lockstep_rate_hz``. At frame j (t_j = j / lockstep_rate_hz,
integer nanoseconds from 0) the node has published every output sample stamped <= t_j (the
outputs on the ``rate_hz`` grid, each IMU on its own grid), then ``/clock`` = t_j; it then waits
until a ``gimbal_command`` stamped >= t_j arrives, applies it from t_j (zero-order hold) and
integrates to t_{j+1}, publishing on the way. Nothing depends on wall time or CPU load: the run
is a function of the flight software's answers only, so the same flight software gives the
same bits on every run (as PX4 SITL and gz-sim keep a controller and a simulator in step).

Frame 0 starts once a ``gimbal_command`` publisher is matched and every subscriber the graph
knows of each output is matched, so no frame is lost to discovery; outputs are reliable with a
history deeper than one frame's samples. Past ``lockstep_timeout_s`` of wall time without an
answer the node warns and says so in ``/diagnostics``, and keeps waiting. The achieved
real-time factor (simulated over wall seconds since frame 0) is in ``/diagnostics`` and logged
at the end. A live parameter change or a ``reset`` made while frame j waits applies at
t_{j+1}, after that time's IMU readings and before its outputs, as the offline replay of the
recording orders them (frame j's outputs are out already).

A frame's wall time is the node's work, the flight software's and the transport between them
in series, so the node keeps its part short: the IMU readings and ``/clock`` go out as
serialized CDR, and ``gimbal_command`` comes in as CDR bytes, read by
:func:`~lv_aeroelastic.storage.cdr_layouts.parse_joint_state` (an rclpy JointState object
costs about 60 us more CPU a message to receive); an output with no matched subscription is
not put on DDS (as gz-sim does); and when no output but the IMUs is subscribed, the frame's
outputs are packed and recorded after ``/clock``, while the flight software computes its
answer (the recorder's thread takes them in batches,
:class:`~lv_aeroelastic.storage.bags.Recorder`). What is recorded, and in which order, is the
same either way.
"""

from __future__ import annotations

import math
import struct
import time

from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg

from ..core import diagnostics
from ..storage.messages import HEADER

CLOCK_CDR = struct.Struct('<4siI')
SETTLE_S = 0.5      # as flight_replay: a matched publisher may not yet be matched back
WATCH_S = 0.05      # wall period of the readiness and timeout watch


class Lockstep:
    """The frame loop of one :class:`~lv_aeroelastic.ros.node.Runtime`."""

    def __init__(self, runtime, rate_hz: float, output_rate_hz: float, timeout_s: float):
        self.rt = runtime
        self.rate_hz = rate_hz
        self.output_rate_hz = output_rate_hz
        self.timeout_s = timeout_s
        self.frame = -1            # the frame waiting for its answer (-1: not started)
        self._out_k = 0            # next output sample index on the rate_hz grid
        self._since: float | None = None   # wall time the current frame began waiting
        self._warned = False
        self._ready_since: float | None = None
        self.started_wall: float | None = None
        self.changes: list[dict] = []   # live changes waiting for the next frame time
        self.counters = {'lockstep_frames': 0, 'lockstep_timeouts': 0,
                         'commands_before_frame': 0}
        node = runtime.node
        self.clock_pub = node.create_publisher(ClockMsg, '/clock', 10)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = node.create_timer(WATCH_S, self._watch, clock=self._wall)

    # frame times --------------------------------------------------------------------------
    def frame_ns(self, j: int) -> int:
        """t_j in integer nanoseconds."""
        return int(round(j * 1e9 / self.rate_hz))

    def _output_ns(self, k: int) -> int:
        return int(round(k * 1e9 / self.output_rate_hz))

    @property
    def t_ns(self) -> int:
        """Return the current frame's time (ns)."""
        return self.frame_ns(max(self.frame, 0))

    def wall_s(self) -> float:
        """Return the wall seconds since frame 0 (NaN before it)."""
        if self.started_wall is None:
            return math.nan
        return time.monotonic() - self.started_wall

    def real_time_factor(self, wall: float | None = None) -> float:
        """Return the simulated seconds per wall second since frame 0 (or per ``wall``)."""
        wall = self.wall_s() if wall is None else wall
        return self.t_ns * 1e-9 / wall if wall > 0 else math.nan

    # the loop -----------------------------------------------------------------------------
    def _watch(self) -> None:
        """Start frame 0 once the graph is matched; warn when an answer is late."""
        now = time.monotonic()
        if self.frame < 0:
            if not self.rt.active:
                return
            if not self._ready():
                self._ready_since = None
                return
            if self._ready_since is None:
                self._ready_since = now
            if now - self._ready_since >= SETTLE_S:
                self._begin()
            return
        self.rt.refresh_matches()
        if self.rt.done or self._since is None or self._warned:
            return
        waited = now - self._since
        if waited > self.timeout_s:
            self._warned = True
            self.counters['lockstep_timeouts'] += 1
            text = (f'lockstep: no gimbal_command stamped >= {self.t_ns * 1e-9:.6f} s '
                    f'(frame {self.frame}) for {waited:.2f} s; still waiting')
            self.rt.node.get_logger().warn(text)
            self.rt.publish_diagnostics(self.t_ns, warning=text)

    def _ready(self) -> bool:
        """Whether a command publisher and every known subscriber of each output match."""
        rt = self.rt
        if rt.command_sub.get_publisher_count() == 0:
            return False
        pubs = list(rt.pubs.values()) + [self.clock_pub]
        return all(pub.get_subscription_count() >= rt.node.count_subscribers(pub.topic_name)
                   for pub in pubs)

    def _begin(self) -> None:
        self.started_wall = time.monotonic()
        self.rt.refresh_matches()
        self.rt.start_clock(0)
        self.rt.node.get_logger().info(
            f'lockstep: frames of {1e3 / self.rate_hz:g} ms; frame 0 out, waiting for '
            'gimbal_command')
        self._open(0, self._emit_through(0))

    def _emit_through(self, t_ns: int) -> bool:
        """
        Publish every output sample up to t_ns, advancing to t_ns (IMU readings on the way).

        Return True if the sample at t_ns itself is left for after ``/clock``: no output
        but the IMUs has a subscription, so it only goes to the bag, and it is packed and
        recorded while the flight software works on its answer (the solver stays at t_ns
        until that answer is taken).
        """
        rt = self.rt
        while (out_ns := self._output_ns(self._out_k)) < t_ns:
            rt.emit(out_ns)
            self._out_k += 1
        rt.advance_to(t_ns)   # the readings due up to t_ns go out first
        while self.changes:   # live changes made while the last frame waited: from t_ns
            rt.apply_change(t_ns, self.changes.pop(0))
        if out_ns > t_ns:
            return False
        self._out_k += 1
        if not rt.outputs_matched():
            return True
        rt.publish_outputs(t_ns)
        return False

    def _open(self, j: int, outputs_due: bool) -> None:
        """Frame j: /clock = t_j, then wait for its answer (recording the outputs meanwhile)."""
        self.frame = j
        t_ns = self.frame_ns(j)
        # rosgraph_msgs/Clock serialized (CDR: header, int32 sec, uint32 nanosec)
        self.clock_pub.publish(CLOCK_CDR.pack(HEADER, *divmod(t_ns, 1_000_000_000)))
        self._since, self._warned = time.monotonic(), False
        if outputs_due:
            self.rt.publish_outputs(t_ns)
        duration = self.rt.params.duration_s
        if duration > 0.0 and t_ns * 1e-9 >= duration:
            wall = self.wall_s()
            self.rt.finish(f'lockstep: {j} frames, real-time factor '
                           f'{self.real_time_factor(wall):.4g} ({t_ns * 1e-9:.6g} s simulated '
                           f'in {wall:.4g} s wall since frame 0)')

    def answer(self, stamp_ns: int, angles: dict, command) -> bool:
        """
        Take a valid command stamped ``stamp_ns``: the current frame's answer if >= t_j.

        Applied from t_j, then the frame is integrated to t_{j+1} and the next one opened.
        Return whether it was taken (an earlier stamp answers an earlier reading).
        """
        if self.frame < 0 or self.rt.done:
            return False
        t_ns = self.frame_ns(self.frame)
        if stamp_ns < t_ns:
            self.counters['commands_before_frame'] += 1
            return False
        self.rt.apply_command(t_ns, angles, command)
        self.counters['lockstep_frames'] += 1
        self._open(self.frame + 1, self._emit_through(self.frame_ns(self.frame + 1)))
        return True

    def status(self) -> tuple[int, str, dict]:
        """(level, text, values) the diagnostics add: the frame, its wait, the factor."""
        waited = time.monotonic() - self._since if self._since is not None else 0.0
        values = dict(self.counters, lockstep_frame=str(self.frame),
                      lockstep_wait_s=f'{waited:.3f}',
                      real_time_factor=f'{self.real_time_factor():.4g}')
        if self._warned:
            return diagnostics.WARN, f'lockstep: waiting {waited:.1f} s for frame ' \
                f'{self.frame}', values
        return diagnostics.OK, '', values

    def close(self) -> None:
        """Stop the watch timer."""
        self.timer.cancel()
