# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The exact solver's event search on one segment: peaks and threshold crossings of y_f.

A segment's first event in [0, limit] is found on sub-steps of at most 1/32 of the shortest
period (y_f' changes sign at most once in one) and located by safeguarded Newton iteration on
the closed form (:func:`_root`), as the paper's numerical solution locates the time the
fairing deflection reaches a threshold. Live, the quiet-time bound defers the search until
the run gets near an event (:meth:`EventSearch._quiet_time`). A mixin of
:class:`~lv_aeroelastic.core.solver.ExactSolver` (its flow state, buffet and flags).
"""

from __future__ import annotations

import math

import numpy as np

from .segment import Segment

SUBSTEPS_PER_PERIOD = 32
ROOT_XTOL = 1e-13
SIMULTANEOUS = 1e-12
MAX_INSTANT_TOGGLES = 4
# a live search waits again (from where the run got) while the wait covers this much of the
# segment at least; the search itself costs about as much as a hundred such bounds
QUIET_STEP = 0.01


def _triggered(z: np.ndarray, c) -> np.ndarray:
    """Whether each y is on the changed side of a crossing's level (A-type >=, B-type <)."""
    g = (z - c.level) * c.direction
    return g >= 0.0 if c.direction > 0 else g > 0.0


def _root(f, df, lo: float, hi: float, f_lo: float) -> float:
    """
    Return the root of f in [lo, hi] (f(lo) and f(hi) of opposite signs) to ROOT_XTOL.

    Newton steps on the closed form converge quadratically; a step that leaves the bracket is
    replaced by bisection, so the iteration cannot fail.
    """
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
        if abs(xn - x) <= ROOT_XTOL or hi - lo <= ROOT_XTOL:
            return xn
        x = xn
    return x


class EventSearch:
    """The event search of :class:`~lv_aeroelastic.core.solver.ExactSolver` (a mixin)."""

    def _quiet_time(self, seg: Segment, limit: float, tau: float = 0.0) -> float:
        """
        Return an offset before which y_f has neither a peak nor a crossing (0: unknown).

        Every term of y_f is ``exp(-s tau) (a cos + c sin)(w tau)`` (Segment.terms), so on
        [0, limit] ``|y_f'| <= M1`` and ``|y_f''| <= M2`` with each term's amplitude (grown
        by ``exp(-s limit)`` if s < 0); from ``tau`` (where the run got, quiet before it),
        y_f' keeps its sign while ``|y_f'(tau)| > M2 d`` and y_f stays off a level while
        ``|y_f(tau) - level| > M1 d``. Half of that bound d leaves the bound's round-off far
        behind; ``limit`` itself when half of d still reaches it (the search would find
        nothing: the segment ends at limit without one).
        """
        if self._at_peak or getattr(seg, 'pairs', None):
            return 0.0
        m1, m2 = abs(seg.Y1), 0.0
        y, yd = seg.Y0 + seg.Y1 * tau, seg.Y1   # y_f and y_f' at tau, term by term
        for s, w, a, c, cv, dv in seg.terms:
            amp = math.hypot(cv, dv) * (math.exp(-s * limit) if s < 0.0 else 1.0)
            m1 += amp
            m2 += amp * math.hypot(s, w)
            if tau == 0.0:
                y += a
                yd += cv
            else:
                e, wt = math.exp(-s * tau), w * tau
                cos, sin = math.cos(wt), math.sin(wt)
                y += e * (a * cos + c * sin)
                yd += e * (cv * cos + dv * sin)
        bound = abs(yd) / m2 if m2 > 0.0 else math.inf
        for crossing in self.flow.crossings():
            bound = min(bound, abs(y - crossing.level) / m1 if m1 > 0.0 else math.inf)
        if bound > 0.0 and 0.5 * bound >= limit - tau:
            return limit
        return tau + 0.5 * bound if math.isfinite(bound) else 0.0

    def _search(self, seg: Segment, limit: float, ramp: float, horizon: float,
                engine_events: tuple, quiet: bool = False) -> None:
        """Find the segment's first event in [0, limit] and set its end (``quiet``: none)."""
        kind, tau_end, toggles = (None, limit, ()) if quiet else self._first_event(seg, limit)
        if kind is None:
            if engine_events:
                kind, toggles = 'actuator', engine_events
            elif ramp <= horizon:
                kind = 'ramp'
            elif self.buffet is not None and limit == self.buffet.next_time() - seg.t0:
                kind = 'buffet'
            elif self._clock is not None and limit == self._clock.next_time - seg.t0:
                kind = 'schedule'
            else:
                kind = 'window'
            tau_end = limit
        elif kind == 'pending':
            # a peak lies in [lo, hi]: the segment holds at least to lo, and its root (and
            # whether a crossing comes before it) is found only if the run gets there; a
            # closed loop's next command usually cuts the segment first
            seg.pending, toggles = toggles, ()
        self._set_end(seg, kind, tau_end, toggles)

    def _set_end(self, seg: Segment, kind: str, tau_end: float, toggles: tuple) -> None:
        if kind == 'buffet':
            seg.t_end = self.buffet.next_time()  # exactly the sample time, no round-off
        elif kind == 'schedule':
            seg.t_end = self._clock.next_time
        else:
            seg.t_end = seg.t0 + tau_end
            if self.buffet is not None:
                # t + tau may round past the sample that bounds the segment (core.timegrid)
                seg.t_end = min(seg.t_end, self.buffet.next_time())
        if self._clock is not None:
            seg.t_end = min(seg.t_end, self._clock.next_time)
        seg.kind, seg.toggles = kind, toggles

    def _resolve(self, seg: Segment) -> None:
        """Do the pending search or peak of ``seg`` (nothing they read has changed since)."""
        pending, seg.pending = seg.pending, None
        if pending[0] == 'search':
            limit, tau = pending[1], seg.t_end - seg.t0
            quiet = self._quiet_time(seg, limit, tau)
            if quiet >= limit:   # none in [0, limit]: what the search would find
                self._search(seg, *pending[1:], quiet=True)
            elif quiet - tau > QUIET_STEP * limit:   # wait again, from where the run is
                seg.pending = pending
                self._set_end(seg, 'pending', quiet, ())
            else:
                self._search(seg, *pending[1:])
        else:
            self._set_end(seg, *self._peak(seg, *pending))

    def _first_event(self, seg: Segment, horizon: float):
        """
        Earliest peak or threshold crossing in [0, horizon], found on sub-steps.

        Within one sub-step (<= 1/32 of the shortest period) y_f' changes sign at most once,
        so a grazing double crossing near a peak shows up as a peak first; between peaks y_f
        is monotone and a sign change of ``y_f - level`` at the sub-step ends brackets the
        single crossing. A state that starts exactly on a level is resolved by the motion at
        0+: moving into the changed side of a crossing toggles the side at once.
        """
        if horizon != self._grid_horizon:
            # the same array while the horizon repeats (a closed loop's cuts): an engine
            # segment keeps its grid's exponentials with it (core.engine_forcing)
            self._grid_horizon, self._grid_tau = horizon, self.grid * horizon
        tau = self._grid_tau
        z, yd = seg.fairing(tau)
        sv = np.sign(yd)
        crossings = list(self.flow.crossings())
        if self._at_peak or sv[0] == 0.0:
            # starting at a peak, where y' is zero but for round-off: the motion goes the way
            # the first sub-step shows (y' may only graze zero again: no peak is ever found in
            # the very step a peak was left, which could repeat it with zero length), else
            # the way y'' points
            sv[0] = sv[1] or np.sign(seg.ydd(0.0))
        if not sv.all():
            for k in np.flatnonzero(sv == 0.0):
                sv[k] = sv[k - 1]  # a peak on a grid point counts in the step after it
        peak_steps = np.flatnonzero(sv[1:] * sv[:-1] < 0.0)
        last = len(tau) - 1
        first = int(peak_steps[0]) if peak_steps.size else last
        hits, instant = [], []
        if crossings:
            # grid points 0..first lie before the first peak: y is monotone there, so each
            # side's state along them changes at most once, and a bisection finds where
            zl = z[:first + 1].tolist()
            for c in crossings:
                level, up = c.level, c.direction > 0

                def on(y, level=level, up=up):
                    return y >= level if up else y < level  # the changed side (tie-break)
                start = on(zl[0])
                if zl[0] == level:
                    start = on(level + self._motion(seg))  # the state at 0+
                    if start and self._instant < MAX_INSTANT_TOGGLES:
                        instant.append(c.side)  # it moves into the changed side at once
                if start or not on(zl[-1]):
                    continue
                lo, hi = 0, len(zl) - 1  # on(zl[lo]) false, on(zl[hi]) true
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if on(zl[mid]):
                        hi = mid
                    else:
                        lo = mid
                hits.append((lo, c))
        if instant:
            return 'crossing', 0.0, tuple(instant)
        if hits:
            k0 = min(k for k, _ in hits)
            return self._earliest(seg, [(c, tau[k], tau[k + 1]) for k, c in hits if k == k0])
        if first == last:
            return None, horizon, ()
        lo, hi = float(tau[first]), float(tau[first + 1])  # plain floats: the same bits
        return 'pending', lo, (lo, hi, crossings)

    def _peak(self, seg: Segment, lo: float, hi: float, crossings):
        """Return the peak of y_f in [lo, hi] or a crossing before it: kind, offset, toggles."""
        v_lo = seg.yd(lo)
        t_peak = lo if v_lo == 0.0 else _root(seg.yd, seg.ydd, lo, hi, v_lo)
        z_peak = seg.y(t_peak)
        before_peak = [(c, lo, t_peak) for c in crossings
                       if _triggered(np.array([seg.y(lo), z_peak]), c).tolist() == [False, True]]
        if before_peak:
            return self._earliest(seg, before_peak)
        return 'peak', t_peak, ()

    @staticmethod
    def _motion(seg: Segment) -> float:
        """Which way y leaves its start: by y', else y'', else the third derivative."""
        sign = math.copysign
        yd0, ydd0 = seg.yd(0.0), seg.ydd(0.0)
        if yd0:
            return sign(1.0, yd0)
        if ydd0:
            return sign(1.0, ydd0)
        third = seg.third()
        return sign(1.0, third) if third else 0.0

    @staticmethod
    def _earliest(seg: Segment, brackets):
        roots = []
        for c, lo, hi in brackets:
            def g(x, level=c.level):
                return seg.y(x) - level
            g_lo = g(lo)
            root = lo if g_lo == 0.0 else _root(g, seg.yd, lo, hi, g_lo)
            roots.append((root, c.side))
        first = min(r for r, _ in roots)
        return 'crossing', first, tuple(s for r, s in roots if r - first <= SIMULTANEOUS)
