# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The node's input subscriptions, read by bounded takes instead of one callback per message.

The events executor queues one event per message that arrives and runs them in order: a
flood faster than it can take them (tens of kHz from one Python publisher) queues the tick's
timer behind an ever longer backlog, whatever the callback does. A
:class:`PolledSubscription` is a real subscription of the node (its name resolved and remapped
as any; ``ros2 node info`` lists it) that the executor does not serve: the node takes its
messages itself, as CDR bytes, at most ``limit`` per poll, from a poll timer and the tick.
What a flood sends beyond that stays in the DDS history of ``depth`` messages, whose oldest
DDS drops. So input costs the node a bounded amount of work per poll, whatever arrives.

:class:`Refusals` counts refused messages per input and logs one summary line per input at
most once a second, from a timer, never one line per message: a throttled rclpy warning
still costs some 300-500 us per call.
"""

from __future__ import annotations

import struct
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile

from ..errors import bounded

SUMMARY_PERIOD_S = 1.0
_FLOAT64 = {1: struct.Struct('<d'), 0: struct.Struct('>d')}


class PolledSubscription:
    """A subscription of ``node`` that the executor does not serve: :meth:`take` reads it."""

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile):
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, msg_type, topic,
                                              qos.get_c_qos_profile())
        self.msg_type = msg_type
        self.depth = max(1, qos.depth)

    def take(self, limit: int | None = None) -> list[bytes]:
        """Return the messages waiting (oldest first, at most ``limit``: default the depth)."""
        take, msg_type = self.handle.take_message, self.msg_type
        out = []
        for _ in range(self.depth if limit is None else limit):
            got = take(msg_type, True)
            if got is None:
                break
            out.append(got[0])
        return out

    def drain(self) -> int:
        """Discard every message waiting; return how many."""
        count = 0
        while True:
            batch = self.take()
            if not batch:
                return count
            count += len(batch)

    def destroy(self) -> None:
        """Destroy the subscription (safe to call twice)."""
        if self.handle is not None:
            self.handle.destroy_when_not_in_use()
            self.handle = None


def float64_value(data: bytes) -> float:
    """Read a std_msgs/Float64 from its CDR bytes; ValueError if it is not one."""
    if len(data) < 12 or data[0] != 0 or data[1] > 1:
        raise ValueError('not a plain-CDR Float64')
    return _FLOAT64[data[1]].unpack_from(data, 4)[0]


class Budget:
    """A token bucket: at most ``rate`` a second on the steady clock, ``burst`` at once."""

    def __init__(self, rate: float, burst: int):
        self.rate, self.burst = float(rate), burst
        self._tokens = float(burst)
        self._at = time.monotonic()

    def take(self, wanted: int) -> int:
        """Return how many of ``wanted`` may go now (and spend them)."""
        now = time.monotonic()
        self._tokens = min(self.burst, self._tokens + (now - self._at) * self.rate)
        self._at = now
        granted = min(wanted, int(self._tokens))
        self._tokens -= granted
        return granted


class Refusals:
    """Refused messages per input: counted in ``counters``, summarised in the log at most 1/s."""

    def __init__(self, logger, counters: dict):
        self.logger = logger
        self.counters = counters
        self._last: dict[str, tuple[str, object]] = {}   # counter: (what, last reason)
        self._logged: dict[str, int] = {}
        self._due = time.monotonic() + SUMMARY_PERIOD_S

    def refuse(self, counter: str, what: str, reason) -> None:
        """Count one refused message of ``what`` (the reason is formatted only if logged)."""
        self.counters[counter] += 1
        self._last[counter] = (what, reason)

    def summarise(self) -> None:
        """Log what was refused since the last summary: one line per input, at most 1/s."""
        now = time.monotonic()
        if now < self._due:
            return
        self._due = now + SUMMARY_PERIOD_S
        for counter, (what, reason) in self._last.items():
            count = self.counters[counter] - self._logged.get(counter, 0)
            if count > 0:
                self._logged[counter] = self.counters[counter]
                self.logger.warn(f'dropped {count} {what} message{"s" if count > 1 else ""} '
                                 f'(counted in /diagnostics {counter}); the last: '
                                 f'{bounded(reason, 300)}')
