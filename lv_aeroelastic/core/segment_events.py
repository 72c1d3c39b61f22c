# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Events of one segment of several modes, compiled: ExactSolver._first_event for the kernel.

The segment is the closed form of core.segment.Segment: ``y_f(tau) = Y0 + Y1 tau + sum_i
exp(-sigma_i tau) (ta_i cos(wd_i tau) + tc_i sin(wd_i tau))`` and its derivatives, with the
per-mode terms already multiplied by phi_i(x_f) as the Segment keeps them. The sub-step values
that bracket events come from a rotation recurrence (one exp, cos and sin per mode and
segment instead of 33); every event is then located on the exact closed form by the solver's
safeguarded Newton/bisection, so a sub-step value that differs from the scalar path's in the
last bits can move a bracket by one sub-step, not the event.

With engines (docs/model.md section 10) the segment also holds ``n_p`` pairs ``Re[K exp(lambda
tau)]`` of the free actuators (:mod:`.engine_pairs`, rows of ``pz``, ``pf``): y_f and its
derivatives add their share (:func:`~.engine_pairs.fairing_terms`) as
core.engine_forcing.EngineSegment adds it; with pairs the sub-step walk is always taken.

The helpers called per segment allocate nothing and are compiled without numba's reference
counting (``_nrt=False``): its atomic increment and decrement of every array argument took
half of the kernel's time (measured with perf); the arithmetic is the same, bit for bit.
"""

import enum
import math

from numba import njit

from .engine_pairs import fairing_terms, grid_rotate, grid_start, pair_xyz
from .kernel_cache import install

install()  # numba caches these kernels keyed by all their sources (kernel_cache)


class EventKind(enum.IntEnum):
    """What ends a segment (ExactSolver's ``'crossing'``, ``'peak'``, ``'ramp'``, ...)."""

    NONE = 0        # no event in the horizon (the search's answer only)
    CROSSING = 1    # a flow-state threshold
    PEAK = 2        # y_f' = 0
    RAMP = 3        # a flow-state force reaches its target
    WINDOW = 4      # the longest segment (the highest mode's damped period)
    BUFFET = 5      # the next buffet sample
    ACTUATOR = 6    # an actuator enters or leaves its rate limit
    SCHEDULE = 7    # the next schedule update (modal data and thrust: docs/model.md 11)


# the kernels compare plain integers (numba freezes these globals as constants)
NONE, CROSSING, PEAK, RAMP, WINDOW, BUFFET, ACTUATOR, SCHEDULE = (int(k) for k in EventKind)


@njit(cache=True)
def _sign(x):
    """np.sign for a float: -1, 0, +1 (NaN stays NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x


@njit(cache=True, _nrt=False)
def _on(y, level, up):
    """Whether y is on the changed side of a crossing (rising >=, falling <)."""
    return y >= level if up else y < level


@njit(cache=True, _nrt=False)
def _y(tau, n, Y0, Y1, sg, wd, ta, tc, n_p, pz, pf):
    """Segment.y: y_f at offset tau (EngineSegment.y with pairs)."""
    out = Y0 + Y1 * tau
    for i in range(n):
        wt = wd[i] * tau
        out += math.exp(-sg[i] * tau) * (ta[i] * math.cos(wt) + tc[i] * math.sin(wt))
    if n_p:
        out += fairing_terms(n_p, pz, pf, tau)[0]
    return out


@njit(cache=True, _nrt=False)
def _yd(tau, n, Y1, sg, wd, tcv, tdv, n_p, pz, pf):
    """Segment.yd: dy_f/dt at offset tau."""
    out = Y1
    for i in range(n):
        wt = wd[i] * tau
        out += math.exp(-sg[i] * tau) * (tcv[i] * math.cos(wt) + tdv[i] * math.sin(wt))
    if n_p:
        out += fairing_terms(n_p, pz, pf, tau)[1]
    return out


@njit(cache=True, _nrt=False)
def _ydd(tau, n, sg, wd, r1, r2, n_p, pz, pf):
    """Segment.ydd: d2y_f/dt2 at offset tau (r1 = w d - s c, r2 = s d + w c)."""
    out = 0.0
    for i in range(n):
        wt = wd[i] * tau
        out += math.exp(-sg[i] * tau) * (r1[i] * math.cos(wt) - r2[i] * math.sin(wt))
    if n_p:
        out += fairing_terms(n_p, pz, pf, tau)[2]
    return out


@njit(cache=True, _nrt=False, inline='always')   # per Newton step: no call of many arrays
def _pair(tau, peak, n, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2, n_p, pz, pf):
    """
    Return (y_f', y_f'') for a peak, else (y_f, y_f'), at offset tau.

    Segment.yd and .ydd (resp. .y and .yd) term for term, sharing one exp, cos and sin per
    mode.
    """
    if peak:
        f, d = Y1, 0.0
    else:
        f, d = Y0 + Y1 * tau, Y1
    for i in range(n):
        wt = wd[i] * tau
        e = math.exp(-sg[i] * tau)
        cos, sin = math.cos(wt), math.sin(wt)
        if peak:
            f += e * (tcv[i] * cos + tdv[i] * sin)
            d += e * (r1[i] * cos - r2[i] * sin)
        else:
            f += e * (ta[i] * cos + tc[i] * sin)
            d += e * (tcv[i] * cos + tdv[i] * sin)
    if n_p:     # fairing_terms written out (no array handed on in the Newton loop)
        y = yd = ydd = 0.0
        for p in range(n_p):
            x, xv, xa = pair_xyz(pz[p, 0], pz[p, 1], pz[p, 2], pz[p, 3], pz[p, 4], pf[p, 2],
                                 pf[p, 3], pf[p, 4], tau)
            y += pf[p, 1] * x
            yd += pf[p, 1] * xv
            ydd += pf[p, 1] * xa
        if peak:
            f, d = f + yd, d + ydd
        else:
            f, d = f + y, d + yd
    return f, d


@njit(cache=True, _nrt=False)
def _root(peak, lo, hi, f_lo, level, n, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2, xtol, n_p,
          pz, pf):
    """event_search._root on y_f - level (derivative y_f') or, for a peak, on y_f' (y_f'')."""
    neg = f_lo < 0.0
    x = 0.5 * (lo + hi)
    for _ in range(200):
        fx, d = _pair(x, peak, n, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2, n_p, pz, pf)
        if not peak:
            fx -= level
        if fx == 0.0:
            return x
        if (fx < 0.0) == neg:
            lo = x
        else:
            hi = x
        step = fx / d if d != 0.0 else math.inf
        xn = x - step
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= xtol or hi - lo <= xtol:
            return xn
        x = xn
    return x


@njit(cache=True, _nrt=False)
def _crossing_root(lo, hi, level, n, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2, xtol, n_p, pz,
                   pf):
    """ExactSolver._earliest for one bracket: lo itself when y_f(lo) is on the level."""
    g_lo = _y(lo, n, Y0, Y1, sg, wd, ta, tc, n_p, pz, pf) - level
    if g_lo == 0.0:
        return lo
    return _root(False, lo, hi, g_lo, level, n, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2,
                 xtol, n_p, pz, pf)


@njit(cache=True, _nrt=False, inline='always')   # per sub-step: no call of many arrays
def _grid(k, nsub, horizon, n, Y0, Y1, ec, es, ta, tc, tcv, tdv, n_p, pz, pf, pg):
    """y_f and y_f' at sub-step point k from the recurrence state (e cos, e sin per mode)."""
    tau = horizon if k == nsub else (k * (1.0 / nsub)) * horizon
    y = Y0 + Y1 * tau
    v = Y1
    for i in range(n):
        y += ta[i] * ec[i] + tc[i] * es[i]
        v += tcv[i] * ec[i] + tdv[i] * es[i]
    # the pairs' values from their recurrence (a bracket, not an event): grid_terms written
    # out, since handing the arrays on would cost their reference counts at every sub-step
    for p in range(n_p):
        if pf[p, 5] * horizon < 0.5:
            x, xv, _ = pair_xyz(pz[p, 0], pz[p, 1], pz[p, 2], pz[p, 3], pz[p, 4], pf[p, 2],
                                pf[p, 3], pf[p, 4], tau)
        else:
            mu, kx, wd = pz[p, 1], pz[p, 4], pf[p, 4]
            e_mu, e_lam = pg[p, 2], pg[p, 3]
            diff = e_lam - e_mu
            x = (pz[p, 5] * diff).real - kx.real * (e_mu.imag / wd)
            xv = (kx * e_lam).real + (pz[p, 6] * diff).real - kx.real * ((mu * e_mu).imag / wd)
        y += pf[p, 1] * x
        v += pf[p, 1] * xv
    return tau, y, v


@njit(cache=True, _nrt=False, inline='always')
def _rotate(n, ec, es, E, C, S):
    """Advance every mode's (e cos, e sin) by one sub-step."""
    for i in range(n):
        c, s = ec[i], es[i]
        ec[i] = E[i] * (c * C[i] - s * S[i])
        es[i] = E[i] * (s * C[i] + c * S[i])


@njit(cache=True, _nrt=False, inline='always')
def _quiet(horizon, n, omega, Y0, Y1, ta, tc, tcv, tdv, r1, r2, active, lev_a, up_a, lev_b,
           up_b, eh, ch, sh):
    """
    Whether the segment provably has no event in [0, horizon], so the sub-step walk is moot.

    The third derivative of y_f is bounded by ``B3 = sum w_i hypot(r1_i, r2_i)`` (the decay
    factors are <= 1), so y_f' stays within ``B3 tau^2 / 2`` of its tangent
    ``y_f'(0) + y_f''(0) tau``: while the tangent keeps its sign over [0, horizon] with at
    least ``B3 horizon^2 / 2`` to spare (and a margin far above the round-off of the sub-step
    values), y_f' has no zero, so no peak, and y_f is monotone: then no threshold is crossed
    if y_f(horizon) is on the same side of each level as y_f(0) (a start exactly on a level
    takes the walk's tie rules). The walk would find no event either: the result is the
    same, without 33 evaluations. ``eh``, ``ch``, ``sh``: exp(-sigma_i horizon), cos and
    sin(wd_i horizon), as Segment.y uses them.
    """
    v0 = Y1
    a0 = 0.0
    big_b = 0.0
    scale = abs(Y1)
    for i in range(n):
        v0 += tcv[i]
        a0 += r1[i]
        big_b += omega[i] * math.sqrt(r1[i] * r1[i] + r2[i] * r2[i])
        scale += abs(tcv[i]) + abs(tdv[i])
    v1 = v0 + a0 * horizon
    spare = 0.5 * big_b * horizon * horizon * (1.0 + 1e-6) + 1e-9 * scale
    if not (v0 * v1 > 0.0 and min(abs(v0), abs(v1)) > spare):
        return False
    if not active:
        return True
    y0 = Y0
    for i in range(n):
        y0 += ta[i]
    if y0 == lev_a or y0 == lev_b:
        return False
    y1 = Y0 + Y1 * horizon
    for i in range(n):
        y1 += eh[i] * (ta[i] * ch[i] + tc[i] * sh[i])
    return _on(y0, lev_a, up_a) == _on(y1, lev_a, up_a) and \
        _on(y0, lev_b, up_b) == _on(y1, lev_b, up_b)


@njit(cache=True, _nrt=False)
def _first_event(horizon, nsub, n, omega, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2, motion3,
                 at_peak, instant, max_instant, active, lev_a, up_a, lev_b, up_b, xtol,
                 simultaneous, ec, es, E, C, S, eh, ch, sh, n_p, pz, pf, pg, stop):
    """
    Earliest peak or threshold crossing in [0, horizon]: ExactSolver._first_event.

    The sub-step grid is walked from the start and the walk stops at the first sub-step that
    holds an event: a crossing before the first peak step, or, within the peak step, a
    crossing between its start and the peak (else the peak). A state exactly on a level that
    moves into the changed side toggles at once (at most ``max_instant`` times in a row).
    Returns (kind, tau, toggle A, toggle B). ``stop``: the offset of a cut that certainly
    comes (a command that changes a held command, a regime change): the walk ends after the
    sub-step past it, since an event there or later never happens (the answer is the same).
    """
    if not at_peak and n_p == 0 and _quiet(horizon, n, omega, Y0, Y1, ta, tc, tcv, tdv, r1, r2,
                                           active, lev_a, up_a, lev_b, up_b, eh, ch, sh):
        return NONE, horizon, False, False
    h = horizon / nsub
    for i in range(n):
        ec[i] = 1.0
        es[i] = 0.0
    if E[n] != h:   # the rotation of the last sub-step this long is kept (E[n] holds its h)
        E[n] = h
        for i in range(n):
            E[i] = math.exp(-sg[i] * h)
            C[i] = math.cos(wd[i] * h)
            S[i] = math.sin(wd[i] * h)
    grid_start(n_p, pz, pg, h)
    tau_lo, y_lo, v_lo = _grid(0, nsub, horizon, n, Y0, Y1, ec, es, ta, tc, tcv, tdv, n_p, pz,
                               pf, pg)
    _rotate(n, ec, es, E, C, S)
    grid_rotate(n_p, pg)
    tau_hi, y_hi, v_hi = _grid(1, nsub, horizon, n, Y0, Y1, ec, es, ta, tc, tcv, tdv, n_p, pz,
                               pf, pg)
    sv_lo = _sign(v_lo)
    if at_peak or sv_lo == 0.0:
        # at a peak y' is zero but for round-off: the way the first sub-step shows, else y''
        sv_lo = _sign(v_hi)
        if sv_lo == 0.0:
            sv_lo = _sign(_ydd(0.0, n, sg, wd, r1, r2, n_p, pz, pf))
    if sv_lo == 0.0:
        # np.sign's zero takes sv[-1]
        sv_lo = _sign(_yd(horizon, n, Y1, sg, wd, tcv, tdv, n_p, pz, pf))
    hit_a = hit_b = False
    if active:
        now_a = now_b = False
        hit_a = _on(y_lo, lev_a, up_a)
        hit_b = _on(y_lo, lev_b, up_b)
        if y_lo == lev_a or y_lo == lev_b:
            # which way y leaves its start: by y', else y'', else the third derivative
            motion = _sign(v_lo)
            if motion == 0.0:
                motion = _sign(_ydd(0.0, n, sg, wd, r1, r2, n_p, pz, pf))
                if motion == 0.0:
                    motion = _sign(motion3)
            if y_lo == lev_a:
                hit_a = _on(lev_a + motion, lev_a, up_a)  # the state at 0+
                now_a = hit_a and instant < max_instant
            if y_lo == lev_b:
                hit_b = _on(lev_b + motion, lev_b, up_b)
                now_b = hit_b and instant < max_instant
        if now_a or now_b:
            return CROSSING, 0.0, now_a, now_b
    for k in range(nsub):
        if k > 0:
            _rotate(n, ec, es, E, C, S)
            grid_rotate(n_p, pg)
            tau_hi, y_hi, v_hi = _grid(k + 1, nsub, horizon, n, Y0, Y1, ec, es, ta, tc, tcv,
                                       tdv, n_p, pz, pf, pg)
        sv_hi = _sign(v_hi)
        if sv_hi == 0.0:
            sv_hi = sv_lo  # a peak on a grid point counts in the step after it
        cross_a = cross_b = False
        next_a = next_b = False
        if active:
            next_a = _on(y_hi, lev_a, up_a)
            next_b = _on(y_hi, lev_b, up_b)
            cross_a = next_a and not hit_a
            cross_b = next_b and not hit_b
        if sv_hi * sv_lo < 0.0:
            # a peak in this sub-step; a crossing before it comes first
            v_lo = _yd(tau_lo, n, Y1, sg, wd, tcv, tdv, n_p, pz, pf)
            t_peak = tau_lo
            # a peak on a grid point (each free half period of one mode puts it there): the
            # exact y_f' at tau_lo may have turned where the recurrence's value had not, and
            # then the peak is at tau_lo, not at the far end of a bracket without a root
            if v_lo != 0.0 and _sign(v_lo) != sv_hi:
                t_peak = _root(True, tau_lo, tau_hi, v_lo, 0.0, n, Y0, Y1, sg, wd, ta, tc, tcv,
                               tdv, r1, r2, xtol, n_p, pz, pf)
            cross_a = cross_b = False
            if active:
                y_start = _y(tau_lo, n, Y0, Y1, sg, wd, ta, tc, n_p, pz, pf)
                y_peak = _y(t_peak, n, Y0, Y1, sg, wd, ta, tc, n_p, pz, pf)
                cross_a = (not _on(y_start, lev_a, up_a)) and _on(y_peak, lev_a, up_a)
                cross_b = (not _on(y_start, lev_b, up_b)) and _on(y_peak, lev_b, up_b)
            if not (cross_a or cross_b):
                return PEAK, t_peak, False, False
            tau_hi = t_peak
        if cross_a or cross_b:
            root_a = root_b = math.inf
            if cross_a:
                root_a = _crossing_root(tau_lo, tau_hi, lev_a, n, Y0, Y1, sg, wd, ta, tc, tcv,
                                        tdv, r1, r2, xtol, n_p, pz, pf)
            if cross_b:
                root_b = _crossing_root(tau_lo, tau_hi, lev_b, n, Y0, Y1, sg, wd, ta, tc, tcv,
                                        tdv, r1, r2, xtol, n_p, pz, pf)
            first = min(root_a, root_b)
            return (CROSSING, first, root_a - first <= simultaneous,
                    root_b - first <= simultaneous)
        if tau_hi > stop:
            break
        tau_lo, y_lo, v_lo, sv_lo = tau_hi, y_hi, v_hi, sv_hi
        hit_a, hit_b = next_a, next_b
    return NONE, horizon, False, False


@njit(cache=True)
def _ramp_slope(force, target, inv_lag):
    """d(xi_side)/dt: +-1/dt while ramping toward the target, else 0 (FairingFlow.slopes)."""
    if force == target:
        return 0.0
    return math.copysign(inv_lag, target - force)


@njit(cache=True)
def _ramp_move(force, target, slope, dtau, ramp_end):
    """Move one side's force along its ramp by dtau, snap at the target (FairingFlow.advance)."""
    if slope != 0.0:
        force += slope * dtau
        over = (force - target) * math.copysign(1.0, slope)
        if over >= 0.0 or (ramp_end and abs(force - target) < 1e-9):
            force = target
    return force


@njit(cache=True, _nrt=False)
def _dot(n, a, b):
    out = 0.0
    for i in range(n):
        out += a[i] * b[i]
    return out
