# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The gimbal actuator of one engine, in closed form between events (docs/model.md section 10).

    delta'' = w_a^2 (delta_c - delta) - 2 zeta_a w_a delta'

with the command delta_c clamped to +-position_limit and the rate held at +-rate_limit: while
|delta'| = rate_limit and the law would increase |delta'|, delta'' = 0. Between events the
angle is therefore one of three closed forms (a :class:`Piece`):

* ``free``: ``delta = delta_c + Re[C exp(lambda tau)]``, lambda the actuator's upper pole;
* ``limited``: ``delta = delta_0 + s R tau`` (s = +-1, R the rate limit), until the law's
  delta'' reverses sign, at the known time ``tau_x = (delta_c - delta_0) / (s R) - 2 zeta / w``;
* ``rest``: ``delta = delta_c`` (a free piece whose C is zero to round-off).

Entering the rate limit is an event found like a threshold crossing: the first root of
``|delta'| = R`` on sub-steps of at most 1/32 of the actuator's damped period, a grazing
maximum of |delta'| inside a sub-step included. The solver asks :class:`ActuatorBank` for
every engine's piece at a segment's start, their first event, and their state at the
segment's end (an event or a cut). Those are the compiled functions of :mod:`.engine_kernel`,
the very ones the sweeps' batch kernel calls: one actuator algorithm for the scalar and the
batch path. Here: the state they keep, each engine's command and saturation, and the pieces'
values on a grid of offsets for the offline columns.
"""

from __future__ import annotations

import dataclasses
import typing

import numpy as np

from .event_search import SIMULTANEOUS


@dataclasses.dataclass
class Piece:
    """delta(tau) of one engine from a segment's start: ``free``, ``limited`` or ``rest``."""

    kind: str
    command: float
    delta0: float
    rate0: float
    lam: complex = 0j
    amp: complex = 0j
    slope: float = 0.0

    @classmethod
    def from_arrays(cls, piece: np.ndarray, amp: np.ndarray, e: int, lam: complex) -> 'Piece':
        """Return engine ``e``'s piece of the kernel's rows ``piece`` and ``amp``."""
        kind, command, delta0, rate0, slope = piece[e].tolist()
        kind = KINDS[int(kind)]
        return cls(kind, command, delta0, rate0, lam if kind == 'free' else 0j,
                   complex(amp[e]), slope)

    # the offline columns' values on a grid of offsets (numpy); one offset is the kernel's
    def angle(self, tau: np.ndarray) -> np.ndarray:
        """Gimbal angle delta (rad) at the offsets ``tau``."""
        if self.kind == 'limited':
            return self.delta0 + self.slope * tau
        if self.kind == 'rest':
            return self.command + 0.0 * tau
        return self.command + (self.amp * np.exp(self.lam * tau)).real

    def rate(self, tau: np.ndarray) -> np.ndarray:
        """Gimbal rate delta' (rad/s) at the offsets ``tau``."""
        if self.kind != 'free':
            return (self.slope if self.kind == 'limited' else 0.0) + 0.0 * tau
        return (self.amp * self.lam ** 1 * np.exp(self.lam * tau)).real


class GimbalState(typing.NamedTuple):
    """One engine's actuator now: angle, rate, lateral thrust T delta, saturation flags."""

    name: str
    angle_rad: float
    rate_rad_s: float
    lateral_force_n: float
    command_rad: float
    requested_rad: float
    rate_limited: bool
    position_limited: bool


KINDS = ('rest', 'free', 'limited')   # engine_kernel's REST_KIND, FREE, LIMITED_KIND


class GimbalActuator:
    """
    One engine's actuator state, its command (zero-order hold) and its closed-form pieces.

    ``delta = delta' = 0`` at the start (docs/model.md section 10); a command is clamped to the
    position limit, the request kept for the saturation flag. Its state and constants are row
    ``index`` of :class:`ActuatorBank`'s ``state`` and ``const`` (:mod:`.engine_kernel`'s
    layouts).
    """

    def __init__(self, engine, state: np.ndarray, index: int, const: np.ndarray):
        from . import engine_kernel  # numba: only for vehicles with engines
        self._kernel = engine_kernel
        self.engine = engine
        self.name = engine.name
        self.lam = engine.actuator.pole
        self.position_limit = engine.actuator.position_limit
        self.thrust_n = engine.thrust_n  # T_e: the solver sets it from thrust_scale
        self.index = index
        self.state, self.const = state, const
        const[index] = engine_kernel.actuator_constants(engine)
        self.reset()

    def reset(self) -> None:
        """Back to rest at zero with a zero command."""
        self.state[self.index] = 0.0
        self.requested = 0.0

    # the state, as the kernel keeps it ---------------------------------------------------
    def _get(column: int):
        def get(self) -> float:
            return float(self.state[self.index, column])

        def put(self, value: float) -> None:
            self.state[self.index, column] = value
        return property(get, put)

    delta = _get(0)       #: gimbal angle (rad)
    rate = _get(1)        #: gimbal rate (rad/s)
    command = _get(2)     #: the held command, clamped (rad)
    del _get

    @property
    def limited(self) -> int:
        """+1 or -1 while held at that sign's rate limit, else 0."""
        return int(self.state[self.index, 3])

    def set_command(self, angle: float) -> bool:
        """Hold ``angle`` (rad, clamped) from now; return whether the held command changed."""
        self.requested = float(angle)
        return self._kernel.act_command(self.state, self.const, self.index, self.requested)

    @property
    def position_limited(self) -> bool:
        """Whether the request exceeds the position limit (the command is clamped)."""
        return abs(self.requested) > self.position_limit

    def gimbal_state(self, delta: float, rate: float, limited: bool) -> GimbalState:
        """Return the :class:`GimbalState` of this engine at angle ``delta``, rate ``rate``."""
        return GimbalState(self.name, delta, rate, self.thrust_n * delta, self.command,
                           self.requested, limited, self.position_limited)


class ActuatorBank:
    """
    Every engine's actuator of one solver, their state and constants as the kernel's arrays.

    A segment's pieces are two arrays (:mod:`.engine_kernel`'s rows and amplitudes), started,
    searched for their next event and finished for all the engines in one compiled call each.
    """

    def __init__(self, engines):
        from . import engine_kernel  # numba: only for vehicles with engines
        self.kernel = engine_kernel
        count = len(engines)
        self.state = np.zeros((count, 5))
        self.const = np.zeros((count, 7))
        self.actuators = [GimbalActuator(e, self.state, k, self.const)
                          for k, e in enumerate(engines)]
        self._times = np.empty(count)
        self._no_events = np.zeros(count, dtype=np.bool_)
        self._values = np.empty((count, 3))   # delta, delta', rate-limited: states()

    def reset(self) -> None:
        """Every actuator back to rest at zero with a zero command."""
        for actuator in self.actuators:
            actuator.reset()

    def start(self) -> tuple[np.ndarray, np.ndarray, bool, float]:
        """
        Start every engine's piece from its state: (rows, amplitudes, forcing, window).

        ``forcing``: any engine not at rest at zero; ``window``: the shortest damped period
        of the free pieces (inf: none), which the sub-steps must resolve.
        """
        count = len(self.actuators)
        piece, amp = np.empty((count, 5)), np.empty(count, dtype=complex)
        forcing, window = self.kernel.start_all(count, self.state, self.const, piece, amp)
        return piece, amp, forcing, window

    def first_event(self, piece: np.ndarray, amp: np.ndarray, limit: float):
        """Return the pieces' first event within ``limit`` and the engines that have it then."""
        times = self._times
        first = self.kernel.event_times(piece, amp, self.const, float(limit), times)
        if not first < limit:
            return first, ()
        return first, tuple(k for k, t in enumerate(times.tolist()) if t - first <= SIMULTANEOUS)

    def finish(self, piece: np.ndarray, amp: np.ndarray, tau: float, events=()) -> None:
        """Move every actuator to offset ``tau`` of its piece; ``events``: those that toggle."""
        flags = self._no_events
        if events:
            flags = flags.copy()
            flags[list(events)] = True
        self.kernel.finish_all(len(self.actuators), self.state, piece, amp, self.const,
                               float(tau), flags, True)

    def states(self, piece: np.ndarray | None, amp, tau: float) -> list[GimbalState]:
        """Every engine's :class:`GimbalState` at offset ``tau`` of the pieces (None: stored)."""
        if piece is None:
            return [a.gimbal_state(a.delta, a.rate, bool(a.limited)) for a in self.actuators]
        self.kernel.gimbal_at(piece, amp, self.const, float(tau), self._values)
        return [a.gimbal_state(d, r, lim == 1.0) for a, (d, r, lim) in zip(
            self.actuators, self._values.tolist())]
