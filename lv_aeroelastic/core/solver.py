# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Exact event-to-event solution of the bending-mode equation, Eq. (1).

    z'' + 2 zeta w z' + w^2 z = w^2 xi(t)

Between events the force xi is linear in time, so Eq. (1) has a closed-form solution: the
damped homogeneous oscillation plus the particular solution ``a + b tau - 2 zeta b / w`` for
forcing ``w^2 (a + b tau)``. This is the paper's "rigorous numerical solution" (section
"Comparisons with Numerical Results"): the response is computed over each piecewise linear
force segment and the time at which z reaches a threshold is located, here by bracketed root
finding on the closed form. Events are threshold crossings, ramp ends, peaks of z (for the
simulated envelope) and input changes. There is no time step: the trajectory depends on the
events alone, never on the rate at which it is sampled (MODEL.md section 4).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .flow_state import FairingFlow

SUBSTEPS_PER_PERIOD = 32
ROOT_XTOL = 1e-13
SIMULTANEOUS = 1e-12


def _triggered(z: np.ndarray, c) -> np.ndarray:
    """Whether each z is on the changed side of a crossing's level (A-type >=, B-type <)."""
    g = (z - c.level) * c.direction
    return g >= 0.0 if c.direction > 0 else g > 0.0


class Segment:
    """Closed-form solution of Eq. (1) from ``t0`` with force ``xi = a + b (t - t0)``."""

    __slots__ = ('t0', 'z0', 'v0', 'a', 'b', 'sigma', 'wd', 'w2', 'p0', 'y0', 'c2', 'yv0', 'd2',
                 't_end', 'kind', 'toggles', 'amplitude')

    def __init__(self, t0, z0, v0, a, b, omega, zeta):
        self.t0, self.z0, self.v0, self.a, self.b = t0, z0, v0, a, b
        self.sigma = zeta * omega
        self.wd = omega * math.sqrt(1.0 - zeta * zeta)
        self.w2 = omega * omega
        self.p0 = a - 2.0 * zeta * b / omega
        self.y0 = z0 - self.p0
        self.yv0 = v0 - b
        self.c2 = (self.yv0 + self.sigma * self.y0) / self.wd
        self.d2 = -(self.sigma * self.yv0 + self.w2 * self.y0) / self.wd
        self.t_end = math.inf
        self.kind = 'open'
        self.toggles: tuple[int, ...] = ()
        self.amplitude = 0.0

    def z(self, tau: float) -> float:
        """Displacement at ``t0 + tau``."""
        e = math.exp(-self.sigma * tau)
        wt = self.wd * tau
        return self.p0 + self.b * tau + e * (self.y0 * math.cos(wt) + self.c2 * math.sin(wt))

    def v(self, tau: float) -> float:
        """Velocity at ``t0 + tau``."""
        e = math.exp(-self.sigma * tau)
        wt = self.wd * tau
        return self.b + e * (self.yv0 * math.cos(wt) + self.d2 * math.sin(wt))

    def arrays(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacement and velocity at many offsets at once."""
        e = np.exp(-self.sigma * tau)
        c = np.cos(self.wd * tau)
        s = np.sin(self.wd * tau)
        z = self.p0 + self.b * tau + e * (self.y0 * c + self.c2 * s)
        v = self.b + e * (self.yv0 * c + self.d2 * s)
        return z, v


class ExactSolver:
    """
    March Eq. (1) with the two-sided flow-state force of Fig. 2 from event to event.

    :meth:`advance` moves to any later time exactly; :meth:`sample` evaluates many times at
    once. The flow state (sides, ramps, regime flag, angle-of-attack bias) is a
    :class:`~lv_aeroelastic.flow_state.FairingFlow`; inputs change it through
    :meth:`set_inputs`. The simulated response amplitude (peak envelope) is ``|z|`` at the
    latest peak of z. With ``record`` the peaks and every flow-state change are kept in
    :attr:`peaks` and :attr:`toggles` (offline runs and tests; the node does not record).
    """

    def __init__(self, params, active: bool = True, aoa_deg: float = 0.0, t0: float = 0.0,
                 record: bool = False):
        self.params = params
        self.flow = FairingFlow(params.critical_deflection, params.hysteresis,
                                params.flow_lag_s, params.aoa_per_unit_z_deg)
        self.record = record
        self.reset(t0, active, aoa_deg)

    # set-up -------------------------------------------------------------------------------
    def _set_mode(self, params) -> None:
        self.omega = 2.0 * math.pi * params.frequency_hz
        self.zeta = params.damping_ratio
        period = 2.0 * math.pi / (self.omega * math.sqrt(1.0 - self.zeta ** 2))
        self.window = period
        self.grid = np.linspace(0.0, 1.0, SUBSTEPS_PER_PERIOD + 1)

    def reset(self, t0: float = 0.0, active: bool | None = None,
              aoa_deg: float | None = None) -> None:
        """Return to the initial condition (z_ic, v_ic) at time ``t0``."""
        params = self.params
        self._set_mode(params)
        self.t = t0
        self.z = params.initial_displacement
        self.v = params.initial_velocity
        self.amplitude = math.hypot(self.z, self.v / self.omega)
        self.peaks: list[tuple[float, float]] = []
        self.toggles: list[tuple[float, bool, str]] = []
        self.events = 0
        flow = self.flow
        flow.active = flow.active if active is None else active
        flow.aoa_deg = flow.aoa_deg if aoa_deg is None else aoa_deg
        flow.start(self.z)
        self._segment: Segment | None = None
        self._at_peak = self.v == 0.0

    def reconfigure(self, params) -> None:
        """Apply new parameters at the current time without a jump in z, z' or xi."""
        self._cut()
        self.params = params
        self._set_mode(params)
        self.flow.configure(params.critical_deflection, params.hysteresis, params.flow_lag_s,
                            params.aoa_per_unit_z_deg)
        self.flow.reconcile(self.z)

    def set_inputs(self, active: bool, aoa_deg: float) -> None:
        """Apply the regime flag and angle of attack at the current time."""
        flow = self.flow
        if active == flow.active and (flow.aoa_per_z == 0.0 or aoa_deg == flow.aoa_deg):
            flow.aoa_deg = aoa_deg
            return  # nothing that shapes the trajectory changes
        self._cut()
        flow.set_inputs(active, aoa_deg, self.z)
        if self.record:
            self.toggles.append((self.t, flow.active, flow.describe()))

    # state --------------------------------------------------------------------------------
    @property
    def force(self) -> float:
        """Total force xi now (the flow's side forces are only brought up to date at events)."""
        seg = self._segment
        if seg is None:
            return self.flow.force
        return seg.a + seg.b * (self.t - seg.t0)

    def advance(self, t: float) -> None:
        """Move the state to time ``t`` (>= the current time) exactly."""
        if t < self.t:
            raise ValueError(f'cannot go back in time from {self.t} to {t}')
        while True:
            seg = self._current()
            if t < seg.t_end:
                break
            self._close(seg)
        self._move_within(seg, t)

    def sample(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """Advance through increasing ``times``, returning z, z', xi and amplitude at each."""
        times = np.asarray(times, dtype=float)
        n = times.size
        if n and times[0] < self.t:
            raise ValueError(f'cannot sample at {times[0]} before the current time {self.t}')
        out = {k: np.empty(n) for k in ('displacement', 'velocity', 'force', 'amplitude')}
        i = 0
        while i < n:
            seg = self._current()
            j = int(np.searchsorted(times, seg.t_end, side='left'))
            if j > i:
                tau = times[i:j] - seg.t0
                out['displacement'][i:j], out['velocity'][i:j] = seg.arrays(tau)
                out['force'][i:j] = seg.a + seg.b * tau
                out['amplitude'][i:j] = seg.amplitude
                i = j
            if i < n:
                self._close(seg)
        if n:
            self.advance(times[-1])
        return out

    # segments -----------------------------------------------------------------------------
    def _move_within(self, seg: Segment, t: float) -> None:
        tau = t - seg.t0
        self.z, self.v = seg.z(tau), seg.v(tau)
        self.t = t

    def _cut(self) -> None:
        """End the current segment at the current time (inputs or parameters change)."""
        seg = self._segment
        if seg is not None:
            self.flow.advance(self.t - seg.t0)
            self._segment = None
            self._at_peak = False

    def _current(self) -> Segment:
        if self._segment is None:
            self._segment = self._build()
        return self._segment

    def _build(self) -> Segment:
        flow = self.flow
        slope_a, slope_b = flow.slopes()
        seg = Segment(self.t, self.z, self.v, flow.force, slope_a + slope_b, self.omega,
                      self.zeta)
        seg.amplitude = self.amplitude
        ramp = flow.time_to_ramp_end()
        horizon = min(self.window, ramp)
        kind, tau_end, toggles = self._first_event(seg, horizon)
        if kind is None:
            kind, tau_end = ('ramp' if ramp <= self.window else 'window'), horizon
        seg.kind, seg.t_end, seg.toggles = kind, self.t + tau_end, toggles
        return seg

    def _first_event(self, seg: Segment, horizon: float):
        """
        Earliest peak or threshold crossing in (0, horizon], found on sub-steps.

        Within one sub-step (<= 1/32 of a period) z' changes sign at most once, so a grazing
        double crossing near a peak shows up as a peak first; between peaks z is monotone and
        a sign change of ``z - level`` at the sub-step ends brackets the single crossing.
        """
        tau = self.grid * horizon
        z, v = seg.arrays(tau)
        crossings = list(self.flow.crossings())
        sv = np.sign(v)
        if self._at_peak or sv[0] == 0.0:
            # starting at a peak, where z' is zero but for round-off: the motion goes the
            # way z'' points
            sv[0] = np.sign(self.omega * (seg.a - seg.z0) - 2.0 * self.zeta * seg.v0) or sv[1]
        if not sv.all():
            for k in np.flatnonzero(sv == 0.0):
                sv[k] = sv[k - 1]  # a peak on a grid point counts in the step after it
        peak_steps = np.flatnonzero(sv[1:] * sv[:-1] < 0.0)
        # which way z leaves its start: by z', else z'' (xi - z), else the third derivative (xi')
        motion = float(np.sign(seg.v0) or np.sign(seg.a - seg.z0) or np.sign(seg.b))
        last = len(tau) - 1
        first = int(peak_steps[0]) if peak_steps.size else last
        hits = []
        for c in crossings:
            # a transition into the changed side between sub-step ends; a state that starts
            # on its level (a tie) and moves on is consistent, not a new crossing
            hit = _triggered(z, c)
            if z[0] == c.level:
                hit[0] = _triggered(np.array([c.level + motion]), c)[0]  # the state at 0+
            k = np.flatnonzero(hit[1:] & ~hit[:-1])
            if k.size and k[0] < first:
                hits.append((int(k[0]), c))
        if hits:
            k0 = min(k for k, _ in hits)
            return self._earliest(seg, [(c, tau[k], tau[k + 1]) for k, c in hits if k == k0])
        if first == last:
            return None, horizon, ()
        lo, hi = tau[first], tau[first + 1]
        v_lo = seg.v(lo)
        t_peak = lo if v_lo == 0.0 else brentq(seg.v, lo, hi, xtol=ROOT_XTOL)
        z_peak = seg.z(t_peak)
        before_peak = [(c, lo, t_peak) for c in crossings
                       if _triggered(np.array([seg.z(lo), z_peak]), c).tolist() == [False, True]]
        if before_peak:
            return self._earliest(seg, before_peak)
        return 'peak', t_peak, ()

    @staticmethod
    def _earliest(seg: Segment, brackets):
        roots = []
        for c, lo, hi in brackets:
            def g(x, level=c.level):
                return seg.z(x) - level
            root = lo if g(lo) == 0.0 else brentq(g, lo, hi, xtol=ROOT_XTOL)
            roots.append((root, c.side))
        first = min(r for r, _ in roots)
        return 'crossing', first, tuple(s for r, s in roots if r - first <= SIMULTANEOUS)

    def _close(self, seg: Segment) -> None:
        """Move to the end of ``seg`` and apply its event."""
        tau = seg.t_end - seg.t0
        self.z, self.v = seg.z(tau), seg.v(tau)
        self.t = seg.t_end
        self.flow.advance(tau, ramp_end=seg.kind == 'ramp')
        self._segment = None
        self.events += 1
        self._at_peak = seg.kind == 'peak'
        if seg.kind == 'crossing':
            for index in seg.toggles:
                self.flow.toggle(index)
            if self.record:
                self.toggles.append((self.t, self.flow.active, self.flow.describe()))
        elif seg.kind == 'peak':
            self.amplitude = abs(self.z)
            if self.record:
                self.peaks.append((self.t, self.z))
