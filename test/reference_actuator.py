# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A reference for the compiled gimbal actuator (core.engine_kernel): the same law in plain Python.

Shares no code with lv_aeroelastic. The actuator of docs/model.md section 10,

    delta'' = w_a^2 (delta_c - delta) - 2 zeta_a w_a delta',

the command clamped, the rate held at +-R while the law pushes outward, in closed form
between events (``free``: ``delta_c + Re[C exp(lambda tau)]``; ``limited``: a line until the
law's delta'' reverses sign, at a known time; ``rest``), entering the limit found on
sub-steps of 1/32 of the damped period by a safeguarded Newton/bisection, a grazing maximum
of |delta'| inside a sub-step included. This is the package's own scalar actuator as it was
before the scalar solver took the compiled one: the kernel must give its pieces, event
times and states to round-off (``test_batch_engines``), with a closed-form bound on the
largest |delta'| that the kernel does not have (a different path to the same "no entry").
The independent check of the physics is ``reference_engines`` (scipy DOP853 with events).
"""

import cmath
import dataclasses
import math

import numpy as np

SUBSTEPS = 32
REST = 1e-13  # a free piece within this fraction of the position limit is at rest
# |delta'| within this fraction of the rate limit is at the limit: the one band in which
# start() decides entering or leaving and _entry() follows that decision
AT_LIMIT = 1e-12
GRID = np.linspace(0.0, 1.0, SUBSTEPS + 1)
# a free piece whose closed-form largest |delta'| stays this fraction below the rate limit
# cannot enter it (far above the round-off of that bound): no search
BOUND_MARGIN = 1e-9
XTOL = 1e-13


def root(f, df, lo: float, hi: float, f_lo: float) -> float:
    """Return the root of f in [lo, hi] (f(lo), f(hi) of opposite signs) to XTOL."""
    neg = f_lo < 0.0
    x = 0.5 * (lo + hi)
    for _ in range(200):
        fx = f(x)
        if fx == 0.0:
            return x
        if (fx < 0.0) == neg:
            lo = x
        else:
            hi = x
        d = df(x)
        step = fx / d if d != 0.0 else math.inf
        xn = x - step
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= XTOL or hi - lo <= XTOL:
            return xn
        x = xn
    return x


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

    @property
    def active(self) -> bool:
        """Whether delta carries the exponential term (a free piece not at rest)."""
        return self.kind == 'free'

    def angle(self, tau):
        """Gimbal angle delta (rad) at the offsets ``tau`` (a float or an array)."""
        if self.kind == 'limited':
            return self.delta0 + self.slope * tau
        if self.kind == 'rest':
            return self.command + 0.0 * tau
        if isinstance(tau, float):
            return self.command + (self.amp * cmath.exp(self.lam * tau)).real
        return self.command + (self.amp * np.exp(self.lam * tau)).real

    def derivative(self, tau, order: int):
        """d^order delta / dt^order (order >= 1) at the offsets ``tau``."""
        if self.kind != 'free':
            value = self.slope if (order == 1 and self.kind == 'limited') else 0.0
            return value + 0.0 * tau
        c = self.amp * self.lam ** order
        if isinstance(tau, float):
            return (c * cmath.exp(self.lam * tau)).real
        return (c * np.exp(self.lam * tau)).real

    def rate(self, tau):
        """Gimbal rate delta' (rad/s)."""
        return self.derivative(tau, 1)

    def at(self, tau: float) -> tuple[float, float]:
        """
        Return delta and delta' at one offset, with one exponential (as :meth:`angle`).

        The scalar exponential (cmath), as :meth:`GimbalActuator.finish` takes it: the
        array path of the offline columns (numpy's) may differ from it in the last bit.
        """
        if self.kind != 'free':
            rate = self.slope if self.kind == 'limited' else 0.0
            base = self.delta0 + self.slope * tau if self.kind == 'limited' else \
                self.command + 0.0 * tau
            return base, rate + 0.0 * tau
        e = cmath.exp(self.lam * tau)
        return self.command + (self.amp * e).real, ((self.amp * self.lam ** 1) * e).real

    def acceleration(self, tau):
        """Gimbal acceleration delta'' (rad/s^2)."""
        return self.derivative(tau, 2)


class ReferenceActuator:
    """
    One engine's actuator in plain Python: state, command (zero-order hold), closed-form pieces.

    Takes only the engine's actuator numbers (``frequency_hz``, ``damping_ratio``,
    ``rate_limit_deg_s``, ``position_limit_deg``) and ``root``, a bracketed root finder.
    """

    def __init__(self, frequency_hz, damping_ratio, rate_limit_deg_s, position_limit_deg):
        self.w = 2.0 * math.pi * frequency_hz
        self.zeta = damping_ratio
        z = damping_ratio
        self.lam = complex(-z * self.w, self.w * math.sqrt(1.0 - z * z))
        self.rate_limit = math.radians(rate_limit_deg_s)
        self.position_limit = math.radians(position_limit_deg)
        self.window = 2.0 * math.pi / self.lam.imag
        self.reset()

    def reset(self) -> None:
        """Back to rest at zero with a zero command."""
        self.delta = 0.0
        self.rate = 0.0
        self.command = 0.0
        self.requested = 0.0
        self.limited = 0
        self._left = False

    def set_command(self, angle: float) -> bool:
        """Hold ``angle`` (rad, clamped) from now; return whether the held command changed."""
        self.requested = float(angle)
        limit = self.position_limit
        clamped = min(max(self.requested, -limit), limit)
        changed = clamped != self.command
        self.command = clamped
        return changed

    @property
    def position_limited(self) -> bool:
        """Whether the request exceeds the position limit (the command is clamped)."""
        return abs(self.requested) > self.position_limit

    def law(self, delta: float, rate: float) -> float:
        """Return the second-order law's delta'' at (delta, delta')."""
        return self.w * self.w * (self.command - delta) - 2.0 * self.zeta * self.w * rate

    # pieces -------------------------------------------------------------------------------
    def start(self) -> Piece:
        """Return the closed form from the current state (deciding rate-limited or free)."""
        d, r, big_r = self.delta, self.rate, self.rate_limit
        if not self.limited and not self._left and abs(r) >= big_r * (1.0 - AT_LIMIT):
            s = 1 if r > 0.0 else -1
            if s * self.law(d, s * big_r) > 0.0:
                self.limited = s  # at the limit (a command change) and pushed outward
        self._left = False
        if self.limited:
            s = self.limited
            # held while the law pushes outward, until tau_x (> 0: not a round-off sliver)
            if (self.command - d) / (s * big_r) - 2.0 * self.zeta / self.w > 0.0:
                self.rate = s * big_r
                return Piece('limited', self.command, d, s * big_r, slope=s * big_r)
            self.limited = 0
        err = d - self.command
        limit = self.position_limit
        if abs(err) <= REST * limit and abs(r) <= REST * limit * self.w:
            self.delta, self.rate = self.command, 0.0
            return Piece('rest', self.command, self.command, 0.0)
        lam = self.lam
        return Piece('free', self.command, d, r, lam,
                     complex(err, (err * lam.real - r) / lam.imag))

    def event_time(self, piece: Piece, horizon: float, root) -> float:
        """
        Offset of the piece's next event within ``horizon`` (inf when none).

        Limited: where the law's delta'' reverses sign (closed form). Free: the first entry
        into ``|delta'| = R`` (``root`` is the solver's bracketed root finder).
        """
        if piece.kind == 'limited':
            return (piece.command - piece.delta0) / piece.slope - 2.0 * self.zeta / self.w
        if piece.kind != 'free':
            return math.inf
        a = piece.amp * piece.lam  # delta' = Re[a exp(lambda tau)]
        if abs(a) < self.rate_limit or self._peak_rate(piece, a) < self.rate_limit * (
                1.0 - BOUND_MARGIN):
            return math.inf  # |delta'| stays inside for ever
        return self._entry(piece, min(horizon, self.window), root)

    @staticmethod
    def _peak_rate(piece: Piece, a: complex) -> float:
        """
        Return the largest |delta'| of a free piece over tau >= 0, in closed form.

        delta' = |a| exp(-zeta w tau) cos(w_d tau + arg a): its extrema are pi / w_d apart,
        each smaller than the one before by exp(-zeta w pi / w_d), and it is monotone
        between them, so the largest |delta'| is at tau = 0 or at the first extremum, where
        ``Re[a lambda exp(lambda tau)] = 0``.
        """
        lam = piece.lam
        first = ((0.5 * math.pi - cmath.phase(a * lam)) % math.pi) / lam.imag
        return max(abs(piece.rate0), abs(a.real), abs((a * cmath.exp(lam * first)).real))

    def _entry(self, piece: Piece, horizon: float, root) -> float:
        """
        First offset in [0, horizon] where |delta'| reaches R from inside, or inf.

        Each limit, +R and -R, is searched on its own. A piece that starts at the limit s R
        is leaving it (:meth:`start` decided so): s delta' falls away from R first (its
        delta'' is the law's, zero or inward but for round-off), so a return to s R counts
        only after the first minimum of s delta'; the opposite limit counts from the start.
        """
        big_r = self.rate_limit
        r0 = piece.rate0
        if abs(r0) < big_r * (1.0 - AT_LIMIT):
            return min(self._search(piece, 0.0, horizon, root, 1.0),
                       self._search(piece, 0.0, horizon, root, -1.0))
        s = 1.0 if r0 > 0.0 else -1.0
        first = self._search(piece, 0.0, horizon, root, -s)
        tau = GRID * horizon
        acc = s * piece.acceleration(tau)
        inward = np.flatnonzero(acc < 0.0)
        if not inward.size:
            return first
        back = np.flatnonzero(acc[inward[0]:] >= 0.0)
        if not back.size:
            return first  # s delta' falls through the whole horizon: no return to s R
        m = int(inward[0] + back[0])
        lo, hi = float(tau[m - 1]), float(tau[m])
        a_lo = piece.acceleration(lo)
        t_min = lo if a_lo == 0.0 else root(piece.acceleration,
                                            lambda x: piece.derivative(x, 3), lo, hi, a_lo)
        if s * piece.rate(t_min) >= big_r:
            return first  # a round-off graze of the limit, not a return
        return min(first, self._search(piece, t_min, horizon, root, s))

    def _search(self, piece: Piece, start: float, horizon: float, root, sign: float) -> float:
        """
        First offset in [start, horizon] where sign delta' reaches R from below, or inf.

        On sub-steps of 1/32 of the damped period delta' has at most one extremum each: an
        end beyond R brackets the one crossing, and a maximum of sign delta' inside a
        sub-step whose ends are below R is checked too (a grazing entry).
        """
        big_r = self.rate_limit
        tau = start + GRID * (horizon - start)
        r = sign * piece.rate(tau)
        acc = sign * piece.acceleration(tau)
        r[0] = min(r[0], big_r * (1.0 - AT_LIMIT))
        over = np.flatnonzero(r[1:] >= big_r)
        last = int(over[0]) if over.size else SUBSTEPS
        peaks = np.flatnonzero((acc[:last] > 0.0) & (acc[1:last + 1] < 0.0)).tolist()

        def g(x):
            return sign * piece.rate(x) - big_r

        def dg(x):
            return sign * piece.acceleration(x)

        for k in peaks + [last]:
            if k == SUBSTEPS:
                return math.inf
            lo, hi = float(tau[k]), float(tau[k + 1])
            if k != last:
                a_lo = piece.acceleration(lo)
                t_peak = lo if a_lo == 0.0 else root(
                    piece.acceleration, lambda x: piece.derivative(x, 3), lo, hi, a_lo)
                if g(t_peak) < 0.0:
                    continue
                hi = t_peak
            g_lo = g(lo)
            if g_lo >= 0.0:
                return lo
            return root(g, dg, lo, hi, g_lo)
        return math.inf

    def finish(self, piece: Piece, tau: float, event: bool) -> None:
        """Move the state to the piece's offset ``tau``; ``event``: enter or leave the limit."""
        if piece.kind == 'free' and isinstance(tau, float):
            e = cmath.exp(piece.lam * tau)  # once for both: the bits of angle() and rate()
            self.delta = piece.command + (piece.amp * e).real
            self.rate = ((piece.amp * piece.lam ** 1) * e).real
        else:
            self.delta = float(piece.angle(tau))
            self.rate = float(piece.rate(tau))
        if not event:
            return
        if piece.kind == 'limited':
            self.limited = 0
            self._left = True  # the law's delta'' is zero here and turns inward
        else:
            s = 1 if self.rate > 0.0 else -1
            self.limited = s
            self.rate = s * self.rate_limit
