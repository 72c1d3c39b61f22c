# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
An independent solution of docs/model.md sections 1-2 with scipy's event-located solve_ivp.

It shares no code with lv_aeroelastic: the state is (z, z', xi_A, xi_B), the side forces are
integrated as ODE states moving at 1/dt toward their targets, and threshold crossings and ramp
ends are terminal events after which the integration restarts. Used by the tests (accuracy)
and by the benchmark (baseline).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def _event(index, level, direction):
    """Return a terminal solve_ivp event: state[index] crossing level in direction."""
    def event(_, s):
        return s[index] - level
    event.terminal, event.direction = True, direction
    return event


def reference_trajectory(f, zeta, dt, z_cr, z0, v0=0.0, h=0.0, t_end=10.0, times=None,
                         rtol=1e-11, atol=1e-12, method='DOP853'):
    """z(t) at ``times`` (default: 1 kHz) with the coupling active throughout."""
    w = 2 * math.pi * f
    times = np.arange(0.0, t_end + 1e-12, 1e-3) if times is None else np.asarray(times)
    # side states: A changed when z >= z_cr (reverts below z_cr - h); B when z < -z_cr
    a_changed = z0 >= z_cr
    b_changed = z0 < -z_cr
    xa = -1.0 if a_changed and z0 != z_cr else 0.0
    xb = 1.0 if b_changed else 0.0
    if z0 == 0.0 and v0 == 0.0 and z_cr == 0.0:
        # the project's resolution of exact rest at z_cr = 0 (docs/model.md section 2): side
        # A's force starts fully developed, so z leaves rest downwards and at 0+ side A has
        # reverted and B changed; the forces ramp from (-1, 0) toward (0, +1)
        a_changed, b_changed, xa, xb = False, True, -1.0, 0.0
    t, y = 0.0, np.array([z0, v0, xa, xb])
    out = np.empty(times.size)
    filled = 0
    ignore = set()
    while t < t_end:
        ta, tb = (-1.0 if a_changed else 0.0), (1.0 if b_changed else 0.0)
        ra = 0.0 if y[2] == ta else math.copysign(1.0 / dt, ta - y[2])
        rb = 0.0 if y[3] == tb else math.copysign(1.0 / dt, tb - y[3])

        def rhs(_, s, ra=ra, rb=rb):
            return [s[1], w * w * (s[2] + s[3] - s[0]) - 2 * zeta * w * s[1], ra, rb]

        level_a = z_cr - h if a_changed else z_cr
        level_b = -z_cr + h if b_changed else -z_cr
        ev_a = _event(0, level_a, -1 if a_changed else 1)
        ev_b = _event(0, level_b, 1 if b_changed else -1)
        events, kinds = [], []
        for name, ev in (('a', ev_a), ('b', ev_b)):
            if name not in ignore:
                events.append(ev)
                kinds.append(name)
        for name, rate, index, target in (('ra', ra, 2, ta), ('rb', rb, 3, tb)):
            if rate:
                events.append(_event(index, target, 0))
                kinds.append(name)
        sol = solve_ivp(rhs, (t, t_end), y, method=method, rtol=rtol, atol=atol,
                        events=events, dense_output=True)
        t_stop = sol.t[-1]
        upto = np.searchsorted(times, t_stop, side='right')
        if upto > filled:
            out[filled:upto] = sol.sol(times[filled:upto])[0]
            filled = upto
        y = sol.y[:, -1].copy()
        if t_stop >= 1e-12:
            ignore = set()
        if sol.status != 1:
            break
        fired = [kinds[i] for i, te in enumerate(sol.t_events) if te.size]
        if t_stop < 1e-12:
            # a crossing at the initial instant: z starts on the level (a tie) and moves on,
            # which is consistent with the initial state, not a toggle
            ignore |= {k for k in fired if k in ('a', 'b')}
            fired = [k for k in fired if k not in ('a', 'b')]
        t = t_stop
        same = abs(level_a - level_b) < 1e-12 and ev_a.direction == ev_b.direction
        if same and ('a' in fired) != ('b' in fired):
            # both sides cross one level together (z_cr = h = 0); the solver stops at one
            fired.append('b' if 'a' in fired else 'a')
        for k in fired:
            if k == 'a':
                a_changed = not a_changed
            elif k == 'b':
                b_changed = not b_changed
            elif k == 'ra':
                y[2] = ta
            elif k == 'rb':
                y[3] = tb
    return times, out
