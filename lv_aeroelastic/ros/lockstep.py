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
history deeper than one frame's samples. Until then the node says what frame 0 waits for, at
once (a log line, ``/diagnostics``). The achieved real-time factor (simulated over wall
seconds since frame 0) is in ``/diagnostics`` and logged at the end. A live parameter change
or a ``reset`` made while frame j waits applies at t_{j+1}, after that time's IMU readings and
output sample (a sample at an event's time shows the state just before it), as the offline
replay of the recording orders them (frame j's outputs are out already).

Which command answers which frame. Frame j is [t_j, t_{j+1}): a command answers the frame its
stamp falls in. One stamped for a later frame (a flight software with sensor latency sends
early) is held for that frame and answers it when it opens; one stamped before the open frame
is stale (a second flight software's answer, a repeat): refused and counted; one stamped at or
beyond the run's end, or AHEAD_S or more ahead of the open frame (wall-clock time, INT32_MAX),
is refused and counted; a second answer held for the same frame is refused and counted. More
than one matched ``gimbal_command`` publisher is warned of (once per change) and shown in
``/diagnostics``.

Nothing waits for good. Past ``lockstep_timeout_s`` of wall time without an answer the node
warns, says so in ``/diagnostics``, and offers the frame again: its IMU readings and
``/clock`` are published again with the same stamps and bytes (not recorded again), so a
flight software that was restarted meanwhile can answer it; this repeats at each further
timeout. A flight software takes each reading once by its stamp, so a repeat changes nothing
for one that was only slow. The lifecycle (:mod:`.managed`): an answer that comes while the
node is inactive is held, and activation offers the open frame again and takes it; a cleanup
and configure starts again from frame 0 (a flight software sees ``/clock`` go back).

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
# a command stamped this far (simulated s) or more ahead of the open frame is refused: no
# sensor latency is that long, and the commands held for later frames stay few
AHEAD_S = 1.0
WAITING_DIAG_S = 1.0   # wall period of /diagnostics while frame 0 waits
REPEAT_LOG_S = 10.0    # wall seconds between the log lines of a frame that keeps waiting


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
        self._offers = 0           # timeouts of the current frame (each offered it again)
        self._logged = 0.0         # wall time of the current frame's last timeout line
        self._ready_since: float | None = None
        self._ready_count = 0
        self._waiting_for: str | None = None   # what frame 0 waits for, as last said
        self._waiting_diag = 0.0
        self._publishers: int | None = None    # matched gimbal_command publishers, as said
        self.started_wall: float | None = None
        self.changes: list[dict] = []   # live changes waiting for the next frame time
        self._held: dict[int, tuple] = {}   # frame -> (angles, command) stamped in it
        self._open_ns = self._next_ns = 0   # the open frame's [t_j, t_{j+1}) (ns)
        self._clock = b''                   # the open frame's /clock, as published
        self._readings: dict[str, list] = {}   # each IMU's last frame of readings (pub, data)
        self.counters = {'lockstep_frames': 0, 'lockstep_timeouts': 0, 'lockstep_offers': 0,
                         'commands_stale': 0, 'commands_early': 0, 'commands_refused': 0,
                         'commands_duplicate': 0}
        node = runtime.node
        self.clock_pub = node.create_publisher(ClockMsg, '/clock', 10)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = node.create_timer(WATCH_S, self._watch, clock=self._wall)

    # frame times --------------------------------------------------------------------------
    def frame_ns(self, j: int) -> int:
        """t_j in integer nanoseconds."""
        return int(round(j * 1e9 / self.rate_hz))

    def frame_of(self, t_ns: int) -> int:
        """Return the frame j whose [t_j, t_{j+1}) holds t_ns (t_ns >= 0)."""
        j = int(t_ns * self.rate_hz // 1e9)
        while j > 0 and self.frame_ns(j) > t_ns:
            j -= 1
        while self.frame_ns(j + 1) <= t_ns:
            j += 1
        return j

    def end_frame(self) -> int | None:
        """Return the frame at which the run ends (never integrated), None without duration_s."""
        duration = self.rt.params.duration_s
        if duration <= 0.0:
            return None
        # the first frame _open finishes at
        j = max(math.ceil(duration * self.rate_hz) - 1, 0)
        while self.frame_ns(j) * 1e-9 < duration:
            j += 1
        while j > 0 and self.frame_ns(j - 1) * 1e-9 >= duration:
            j -= 1
        return j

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

    # the watch ----------------------------------------------------------------------------
    def _watch(self) -> None:
        """Start frame 0 once the graph is matched; offer a frame again when its answer is late."""
        now = time.monotonic()
        if not self.rt.active:
            return
        self._check_publishers()
        if self.frame < 0:
            self._watch_start(now)
            return
        self.rt.refresh_matches()
        if self.rt.done or self._since is None:
            return
        waited = now - self._since
        if waited <= self.timeout_s * (self._offers + 1):
            return
        self._offers += 1
        if self._offers == 1:
            self.counters['lockstep_timeouts'] += 1
        self.offer()
        text = (f'lockstep: no gimbal_command stamped in [{self.t_ns * 1e-9:.6f}, '
                f'{self.frame_ns(self.frame + 1) * 1e-9:.6f}) s (frame {self.frame}) for '
                f'{waited:.2f} s; still waiting, /clock and the readings offered again')
        if self._offers == 1 or now - self._logged >= REPEAT_LOG_S:
            self._logged = now
            self.rt.node.get_logger().warn(text + (f' ({self._offers} times)'
                                                   if self._offers > 1 else ''))
        self.rt.publish_diagnostics(self.t_ns, warning=text)

    def _watch_start(self, now: float) -> None:
        """Frame 0: start once ready for SETTLE_S; meanwhile say what it waits for."""
        missing = self._missing()
        if missing is not None:
            self._ready_since = None
            if missing != self._waiting_for:
                self._waiting_for = missing
                self.rt.node.get_logger().warn(f'lockstep: frame 0 waits for {missing}')
                self._waiting_diag = 0.0
            if now - self._waiting_diag >= WAITING_DIAG_S:
                self._waiting_diag = now
                self.rt.publish_diagnostics(0, warning=f'lockstep: waiting for {missing} '
                                            'before frame 0', record=False)
            return
        # a publisher matched meanwhile (a second flight software) settles again, so frame 0
        # does not start with one of two and leave the other's warning to the end
        count = self.rt.command_sub.get_publisher_count()
        if self._ready_since is None or count != self._ready_count:
            self._ready_since, self._ready_count = now, count
        if now - self._ready_since >= SETTLE_S:
            self._begin()

    def _missing(self) -> str | None:
        """Return what frame 0 still waits for (a command publisher, a subscriber), or None."""
        rt = self.rt
        if rt.command_sub.get_publisher_count() == 0:
            return 'a gimbal_command publisher (the flight software)'
        for pub in list(rt.pubs.values()) + [self.clock_pub]:
            known = rt.node.count_subscribers(pub.topic_name)
            if pub.get_subscription_count() < known:
                return f'the subscribers of {pub.topic_name} to match'
        return None

    def _check_publishers(self) -> None:
        """Warn once per change of the number of matched gimbal_command publishers."""
        count = self.rt.command_sub.get_publisher_count()
        if count == self._publishers:
            return
        before, self._publishers = self._publishers, count
        log = self.rt.node.get_logger()
        if count > 1:
            log.warn(f'lockstep: {count} publishers on gimbal_command: each frame takes the '
                     'first command stamped in it, the others are refused (commands_stale, '
                     'commands_duplicate in /diagnostics)')
        elif count == 0 and self.frame >= 0:
            log.warn(f'lockstep: no gimbal_command publisher any more (frame {self.frame} '
                     'waits; /clock and its readings are offered again every '
                     'lockstep_timeout_s)')
        elif count == 1 and before is not None and before != 1:
            log.info('lockstep: one gimbal_command publisher')
        if self.frame >= 0:
            self.rt.publish_diagnostics(self.t_ns)

    # the loop -----------------------------------------------------------------------------
    def _begin(self) -> None:
        self.started_wall = time.monotonic()
        self.rt.refresh_matches()
        self.rt.start_clock(0)
        self.rt.node.get_logger().info(
            f'lockstep: frames of {1e3 / self.rate_hz:g} ms; frame 0 out, waiting for '
            'gimbal_command')
        self._open(0, self._emit_frame(0))

    def _emit_frame(self, t_ns: int) -> bool:
        """:meth:`_emit_through` t_ns, keeping each IMU's readings of the frame to offer again."""
        sent = self.rt.imu_sent = {}
        outputs_due = self._emit_through(t_ns)
        self.rt.imu_sent = None
        self._readings.update(sent)   # a sensor with none this frame keeps its last ones
        return outputs_due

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
        if out_ns > t_ns:
            self._apply_changes(t_ns)
            return False
        self._out_k += 1
        if not rt.outputs_matched():
            return True   # _open publishes the sample, then applies the changes
        rt.publish_outputs(t_ns)
        self._apply_changes(t_ns)
        return False

    def _apply_changes(self, t_ns: int) -> None:
        """
        Apply the live changes made while the last frame waited, from t_ns.

        After t_ns's readings and output sample: a sample at an event's time is its left limit
        (core.simulation), as the offline replay of the recording takes it.
        """
        while self.changes:
            self.rt.apply_change(t_ns, self.changes.pop(0))

    def _open(self, j: int, outputs_due: bool) -> None:
        """Frame j: /clock = t_j, then wait for its answer (recording the outputs meanwhile)."""
        self.frame = j
        t_ns = self._open_ns = self.frame_ns(j)
        self._next_ns = self.frame_ns(j + 1)
        # rosgraph_msgs/Clock serialized (CDR: header, int32 sec, uint32 nanosec)
        self._clock = CLOCK_CDR.pack(HEADER, *divmod(t_ns, 1_000_000_000))
        self.clock_pub.publish(self._clock)
        self._since, self._offers = time.monotonic(), 0
        if outputs_due:
            self.rt.publish_outputs(t_ns)
            self._apply_changes(t_ns)
        duration = self.rt.params.duration_s
        if duration > 0.0 and t_ns * 1e-9 >= duration:
            # a publisher matched since the last watch (a short run outpaces the watch's
            # timer) is still said before the summary
            self._check_publishers()
            placed = ', '.join(f'{k} {v}' for k, v in self.counters.items()
                               if k.startswith('commands_') and v)
            wall = self.wall_s()
            self.rt.finish(f'lockstep: {j} frames, real-time factor '
                           f'{self.real_time_factor(wall):.4g} ({t_ns * 1e-9:.6g} s simulated '
                           f'in {wall:.4g} s wall since frame 0)'
                           + (f'; {placed}' if placed else ''))
            self.rt.publish_diagnostics(t_ns, record=False)

    def offer(self) -> None:
        """Publish the open frame's readings and /clock again: the same bytes, not recorded."""
        if self.frame < 0:
            return
        self.counters['lockstep_offers'] += 1
        for sent in self._readings.values():
            for pub, data in sent:
                pub.publish(data)
        self.clock_pub.publish(self._clock)

    def resume(self) -> None:
        """On activation: offer the open frame again, and take an answer held meanwhile."""
        if self.frame < 0 or self.rt.done:
            return
        self._since, self._offers = time.monotonic(), 0
        self._publishers = None   # said again: the graph may have changed meanwhile
        self.offer()
        held = self._held.pop(self.frame, None)
        if held is not None:
            self._take(*held)

    def answer(self, stamp_ns: int, angles: dict, command) -> bool:
        """
        Take a valid command stamped ``stamp_ns`` as the answer of the frame it falls in.

        The open frame's answer is applied from t_j, the frame integrated to t_{j+1} and the
        next one opened; a later frame's is held for it (inactive: the open frame's too).
        Return whether it was taken or held; a refused one is counted (:meth:`status`).
        """
        if self.rt.done:
            return False
        if self.frame < 0 or stamp_ns < self._open_ns:
            self.counters['commands_stale'] += 1   # no frame open, or one already answered
            return False
        if stamp_ns < self._next_ns and self.rt.active and self.frame not in self._held:
            self._take(angles, command)   # the open frame's answer (the usual case)
            return True
        k = self.frame_of(stamp_ns) if stamp_ns < self._open_ns + AHEAD_S * 1e9 else None
        end = self.end_frame()
        if k is None or (end is not None and k >= end):
            self.counters['commands_refused'] += 1
            return False
        if k in self._held:
            self.counters['commands_duplicate'] += 1
            return False
        if k > self.frame or not self.rt.active:
            self._held[k] = (angles, command)
            self.counters['commands_early'] += k > self.frame
            return True
        self._take(angles, command)
        return True

    def _take(self, angles: dict, command) -> None:
        """Apply the open frame's answer and go on, through the frames answered ahead."""
        while True:
            self.rt.apply_command(self.t_ns, angles, command)
            self.counters['lockstep_frames'] += 1
            self._open(self.frame + 1, self._emit_frame(self.frame_ns(self.frame + 1)))
            if self.rt.done or not self.rt.active or self.frame not in self._held:
                return
            angles, command = self._held.pop(self.frame)

    def status(self) -> tuple[int, str, dict]:
        """(level, text, values) the diagnostics add: the frame, its wait, the factor."""
        publishers = str(self.rt.command_sub.get_publisher_count())
        if self.frame < 0:
            return diagnostics.OK, '', {'lockstep_frame': '-1', 'command_publishers':
                                        publishers, 'lockstep_waiting_for':
                                        self._waiting_for or ''}
        waited = time.monotonic() - self._since if self._since is not None else 0.0
        values = dict(self.counters, lockstep_frame=str(self.frame),
                      lockstep_wait_s=f'{waited:.3f}', command_publishers=publishers,
                      lockstep_held=str(len(self._held)),
                      real_time_factor=f'{self.real_time_factor():.4g}')
        if self._offers:
            return diagnostics.WARN, f'lockstep: waiting {waited:.1f} s for frame ' \
                f'{self.frame}', values
        if int(publishers) > 1:
            return diagnostics.WARN, f'lockstep: {publishers} gimbal_command publishers', \
                values
        return diagnostics.OK, '', values

    def close(self) -> None:
        """Stop the watch timer."""
        self.timer.cancel()
        self.rt.node.destroy_timer(self.timer)
