# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Batch solver of dispersion cases: many passes through the transonic regime at once (issue 10).

The scalar path (core.case.run_case: :class:`~lv_aeroelastic.core.solver.ExactSolver` driven
by :class:`~lv_aeroelastic.core.simulation.Simulation`) costs 10-20 ms of Python per case.
This module runs the *same* event-to-event algorithm for the paper's normalized mode,
compiled with numba across cases (``prange``, one case per iteration) on flat float64 arrays
of per-case parameters, and gives the same answers (in practice to the last bit):

* Eq. (1), ``z'' + 2 zeta w z' + w^2 z = w^2 xi``, in the modal closed form of the solver's
  Segment over each stretch where the force xi of Fig. 2 is linear in time (docs/model.md
  section 4), with its coefficients computed in the same order;
* the events as the solver finds them: sub-steps of 1/32 of the damped period (a grazing
  double crossing near a peak shows up as a peak first), threshold crossings and peaks
  (z' = 0) located by the solver's safeguarded Newton/bisection on the closed form (1e-13 s),
  ramp ends, windows, the regime entry and exit and the end time; the same tie rules at a
  segment start (the state at 0+, toggles at once into a changed side);
* the two-sided flow state with hysteresis and the angle-of-attack bias (docs/model.md sections
  2-3), including CASE.md's degenerate exact rest at a regime entry with z_cr = 0 (the
  tie-break side's force fully developed, then A reverts and B changes at that instant).

The regime entry and exit are sample times of the 50 Hz flight of core.case.make_flight
(constant_acceleration_pass, or a held ``duration_s``; zero-order hold, hysteresis as
:class:`~lv_aeroelastic.core.flow_state.Regime`), found before the kernel. The limit cycle
(Eq. 30) and the multiple-scales envelope at exit (Eq. 25 inverted, Eq. 32 for z_cr = 0) are
vectorized too: one :class:`~lv_aeroelastic.core.analytic.Envelope` costs about 0.25 ms,
more than a whole case in the kernel (about 0.1 ms of one core).

:func:`supports` tells which cases a kernel runs; :func:`solve_batch` gives vehicles and buffet
to the vehicle kernel (:mod:`.batch_vehicle`) and the others (the linearized model, faults) to
the scalar path.
"""

from __future__ import annotations

import math
import os
import threading
from typing import Any

import numba
from numba import njit, prange
import numpy as np

from ..core.case import ANSWERS, check_after_exit, FLIGHT_RATE_HZ, flight_spec, G0, run_case
from ..core.event_search import MAX_INSTANT_TOGGLES, ROOT_XTOL, SIMULTANEOUS, SUBSTEPS_PER_PERIOD
from ..core.flow_state import MACH_LIMITS
from ..core.kernel_cache import install
from ..errors import LvAeroelasticError

install()  # numba caches these kernels keyed by all their sources (kernel_cache)

MAX_EVENTS = 10_000_000         # a guard against a case that would never end

if 'NUMBA_THREADING_LAYER' not in os.environ:
    # numba would pick GNU OpenMP here, which aborts every fork()ed child of a process that
    # has used it ("fork() called from a process already using GNU OpenMP"): the local sweep
    # engine forks its workers, a test process forks after running the kernel. The workqueue
    # layer survives fork (as fast here); it runs one parallel kernel at a time, hence the lock.
    numba.config.THREADING_LAYER = 'workqueue'
_KERNEL_LOCK = threading.Lock()
ANSWER_KEYS = ANSWERS + ('status',)

# event kinds of a segment (ExactSolver's 'crossing', 'peak', 'ramp', 'window')
_NONE, _CROSSING, _PEAK, _RAMP, _WINDOW = 0, 1, 2, 3, 4


# --------------------------------------------------------------------------------------------
# which cases
# --------------------------------------------------------------------------------------------
def _check(case: dict) -> tuple[str | None, dict | None]:
    """(why no kernel runs ``case`` or None, its validated flight spec)."""
    reason, spec, _ = _route(case)
    return reason, spec


def _route(case: dict) -> tuple[str | None, dict | None, str]:
    """
    (why no kernel runs ``case`` or None, its flight spec, ``paper`` or ``vehicle``).

    A vehicle or buffet goes to the vehicle kernel (:mod:`.batch_vehicle`), the paper's own
    mode without buffet to this module's.
    """
    p = case.get('params')
    if p is None:
        return 'no params', None, 'paper'
    kind = 'vehicle' if case.get('vehicle') is not None or len(p.buffet_psd) > 0 else 'paper'
    if kind == 'vehicle':
        from . import batch_vehicle
        reason = batch_vehicle.reason(case)
    elif p.vehicle != '':
        reason = 'a vehicle file (several modes, sensors)'
    elif p.model != 'nonlinear':
        reason = f'the {p.model} model'
    elif p.fault_flow_state != 'none' or p.fault_frequency_scale != 1.0:
        reason = 'a fault'
    else:
        reason = None
    if reason is not None:
        return reason, None, kind
    try:
        spec = flight_spec(case.get('flight'))
        check_after_exit(case.get('after_exit_s'))
    except LvAeroelasticError as err:
        return f'refused: {err}', None, kind
    count, rate, _ = _flight_samples(spec)
    last_mach = spec['mach_start'] + rate * ((count - 1) * (1.0 / FLIGHT_RATE_HZ))
    if count < 1 or not MACH_LIMITS[0] <= last_mach <= MACH_LIMITS[1]:
        return 'refused: Mach leaves its range during the flight', None, kind
    return None, spec, kind


def unsupported_reason(case: dict) -> str | None:
    """Why the kernel does not run ``case`` (None if it does): what only the scalar path models."""
    return _check(case)[0]


def _flight_samples(spec: dict) -> tuple[int, float, float]:
    """
    Count core.case.make_flight's samples without building it: (count, Mach rate, aoa deg).

    ``numpy.arange(0, T + 0.01, 0.02)`` has ``ceil((T + 0.01) / 0.02)`` samples ``i * 0.02``
    (T: the duration, ``(mach_end - mach_start) / (a / c)`` unless ``duration_s``); Mach is
    ``mach_start + (a / c) t``; the angle of attack goes through radians and back as the
    flight and Regime.update take it.
    """
    rate = spec['acceleration_g'] * G0 / spec['speed_of_sound_mps']
    duration = spec['duration_s']
    if duration is None:
        duration = (spec['mach_end'] - spec['mach_start']) / rate
    count = math.ceil((duration + 0.5 / FLIGHT_RATE_HZ) / (1.0 / FLIGHT_RATE_HZ))
    return max(count, 0), rate, math.degrees(math.radians(spec['aoa_deg']))


def supports(case: dict) -> bool:
    """Whether :func:`solve_batch` runs ``case`` in a kernel (this one or the vehicle kernel)."""
    return unsupported_reason(case) is None


# --------------------------------------------------------------------------------------------
# the kernel: ExactSolver's algorithm, one case per prange iteration
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _sign(x):
    """np.sign for a float: -1, 0, +1 (NaN stays NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x


@njit(cache=True)
def _triggered(z, level, direction):
    """Whether z is on the changed side of a crossing's level (A-type >=, B-type <)."""
    g = (z - level) * direction
    return g >= 0.0 if direction > 0.0 else g > 0.0


@njit(cache=True)
def _zv(tau, p0, p1, y0, c2, yv0, d2, sigma, wd):
    """Evaluate Eq. (1)'s closed form on a segment: z, z' at offset tau (Segment.y, .yd)."""
    e = math.exp(-sigma * tau)
    wt = wd * tau
    c = math.cos(wt)
    s = math.sin(wt)
    return p0 + p1 * tau + e * (y0 * c + c2 * s), p1 + e * (yv0 * c + d2 * s)


@njit(cache=True)
def _zdd(tau, q1, q2, sigma, wd):
    """Evaluate z'' at offset tau (Segment.ydd): q1 = wd d2 - sigma yv0, q2 = sigma d2 + wd yv0."""
    wt = wd * tau
    return math.exp(-sigma * tau) * (q1 * math.cos(wt) - q2 * math.sin(wt))


@njit(cache=True)
def _root(peak, lo, hi, f_lo, level, p0, p1, y0, c2, yv0, d2, sigma, wd, q1, q2, xtol):
    """
    Root of z - level (or of z' for a ``peak``) in [lo, hi]: event_search._root, step for step.

    f(lo) and f(hi) have opposite signs; Newton steps on the closed form (derivative z',
    resp. z'') converge quadratically, and a step that leaves the shrinking bracket is
    replaced by bisection, to ``xtol`` (ROOT_XTOL, 1e-13 s).
    """
    neg = f_lo < 0.0
    x = 0.5 * (lo + hi)
    for _ in range(200):
        z, v = _zv(x, p0, p1, y0, c2, yv0, d2, sigma, wd)
        if peak:
            fx = v
        else:
            fx = z - level
        if fx == 0.0:
            return x
        if (fx < 0.0) == neg:
            lo = x
        else:
            hi = x
        d = _zdd(x, q1, q2, sigma, wd) if peak else v
        step = fx / d if d != 0.0 else math.inf
        xn = x - step
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= xtol or hi - lo <= xtol:
            return xn
        x = xn
    return x


@njit(cache=True)
def _crossing_root(lo, hi, level, p0, p1, y0, c2, yv0, d2, sigma, wd, q1, q2, xtol):
    """ExactSolver._earliest for one bracket: lo itself when z(lo) is on the level."""
    z_lo, _ = _zv(lo, p0, p1, y0, c2, yv0, d2, sigma, wd)
    g_lo = z_lo - level
    if g_lo == 0.0:
        return lo
    return _root(False, lo, hi, g_lo, level, p0, p1, y0, c2, yv0, d2, sigma, wd, q1, q2, xtol)


@njit(cache=True)
def _first_event(horizon, nsub, z0, v0, a, b, w2, two_zw, at_peak, instant, max_instant,
                 active, lev_a, dir_a, lev_b, dir_b, p0, p1, y0, c2, yv0, d2, sigma, wd, q1,
                 q2, xtol, simultaneous):
    """
    Earliest peak or threshold crossing in [0, horizon]: ExactSolver._first_event.

    The sub-step grid (tau_k = (k/32) horizon) is walked from the start and the walk stops at
    the first sub-step holding an event, which is the sub-step the scalar solver picks from
    its whole grid: a crossing counts only in a sub-step before the first peak step; within a
    peak step a crossing between its start and the peak comes first. A state exactly on a
    level that moves into the changed side toggles at once (at most ``max_instant`` times in
    a row). Returns (kind, tau, toggle A, toggle B).
    """
    step = 1.0 / nsub
    tau_lo = 0.0
    z_lo, v_lo = _zv(0.0, p0, p1, y0, c2, yv0, d2, sigma, wd)
    tau_hi = step * horizon if nsub > 1 else horizon
    z_hi, v_hi = _zv(tau_hi, p0, p1, y0, c2, yv0, d2, sigma, wd)
    sv_lo = _sign(v_lo)
    ydd0 = _zdd(0.0, q1, q2, sigma, wd)
    if at_peak or sv_lo == 0.0:
        # at a peak z' is zero but for round-off: the motion goes the way the first
        # sub-step shows (z' may only graze zero), else the way z'' points (the scalar rule)
        sv_lo = _sign(v_hi)
        if sv_lo == 0.0:
            sv_lo = _sign(ydd0)
    if sv_lo == 0.0:
        # np.sign's zero at index 0 takes the value at index -1 (the grid's end)
        _, v_end = _zv(horizon, p0, p1, y0, c2, yv0, d2, sigma, wd)
        sv_lo = _sign(v_end)
    hit_a = hit_b = False
    if active:
        # which way z leaves its start: by z', else z'', else the third derivative
        _, yd0 = _zv(0.0, p0, p1, y0, c2, yv0, d2, sigma, wd)
        motion = _sign(yd0)
        if motion == 0.0:
            motion = _sign(ydd0)
            if motion == 0.0:
                motion = _sign(b - two_zw * (a - two_zw * v0 - w2 * z0) - w2 * v0)
        now_a = now_b = False
        hit_a = _triggered(z_lo, lev_a, dir_a)
        if z_lo == lev_a:
            hit_a = _triggered(lev_a + motion, lev_a, dir_a)  # the state at 0+
            now_a = hit_a and instant < max_instant
        hit_b = _triggered(z_lo, lev_b, dir_b)
        if z_lo == lev_b:
            hit_b = _triggered(lev_b + motion, lev_b, dir_b)
            now_b = hit_b and instant < max_instant
        if now_a or now_b:
            return _CROSSING, 0.0, now_a, now_b
    # the sub-step grid's exp(-sigma tau), cos(wd tau), sin(wd tau) by the rotation
    # recurrence, three products per step instead of three transcendentals: the grid values
    # only bracket the events (their signs), every root and every state comes from _zv
    if nsub > 1:
        h = step * horizon
        e_step, c_step, s_step = math.exp(-sigma * h), math.cos(wd * h), math.sin(wd * h)
        e_k, c_k, s_k = math.exp(-sigma * tau_hi), math.cos(wd * tau_hi), math.sin(wd * tau_hi)
    for k in range(nsub):
        if k > 0:
            if k + 1 == nsub:
                tau_hi = horizon
                z_hi, v_hi = _zv(tau_hi, p0, p1, y0, c2, yv0, d2, sigma, wd)
            else:
                tau_hi = ((k + 1) * step) * horizon
                e_k *= e_step
                c_k, s_k = c_k * c_step - s_k * s_step, s_k * c_step + c_k * s_step
                z_hi = p0 + p1 * tau_hi + e_k * (y0 * c_k + c2 * s_k)
                v_hi = p1 + e_k * (yv0 * c_k + d2 * s_k)
        sv_hi = _sign(v_hi)
        if sv_hi == 0.0:
            sv_hi = sv_lo  # a peak on a grid point counts in the step after it
        cross_a = cross_b = False
        next_a = next_b = False
        if active:
            next_a = _triggered(z_hi, lev_a, dir_a)
            next_b = _triggered(z_hi, lev_b, dir_b)
            cross_a = next_a and not hit_a
            cross_b = next_b and not hit_b
        if sv_hi * sv_lo < 0.0:
            # a peak in this sub-step; a crossing before it comes first
            t_peak = tau_lo
            if v_lo != 0.0:
                t_peak = _root(True, tau_lo, tau_hi, v_lo, 0.0, p0, p1, y0, c2, yv0, d2,
                               sigma, wd, q1, q2, xtol)
            z_peak, _ = _zv(t_peak, p0, p1, y0, c2, yv0, d2, sigma, wd)
            cross_a = cross_b = False
            if active:
                cross_a = (not _triggered(z_lo, lev_a, dir_a)) and \
                    _triggered(z_peak, lev_a, dir_a)
                cross_b = (not _triggered(z_lo, lev_b, dir_b)) and \
                    _triggered(z_peak, lev_b, dir_b)
            if not (cross_a or cross_b):
                return _PEAK, t_peak, False, False
            tau_hi = t_peak
        if cross_a or cross_b:
            root_a = root_b = math.inf
            if cross_a:
                root_a = _crossing_root(tau_lo, tau_hi, lev_a, p0, p1, y0, c2, yv0, d2, sigma,
                                        wd, q1, q2, xtol)
            if cross_b:
                root_b = _crossing_root(tau_lo, tau_hi, lev_b, p0, p1, y0, c2, yv0, d2, sigma,
                                        wd, q1, q2, xtol)
            first = min(root_a, root_b)
            return (_CROSSING, first, root_a - first <= simultaneous,
                    root_b - first <= simultaneous)
        tau_lo, z_lo, v_lo, sv_lo = tau_hi, z_hi, v_hi, sv_hi
        hit_a, hit_b = next_a, next_b
    return _NONE, horizon, False, False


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


@njit(cache=True)
def _solve_case(omega, zeta, window, lag, zcr, hyst, bias, cut0, z0, v0, t_in, t_split, left,
                t_end, nsub, xtol, simultaneous, max_instant, max_events, out):
    """
    Run one case from t = 0 to t_end (CASE.md): free, in the regime from t_in, ring-down.

    The state is the normalized mode of vehicle_from_parameters (phi = M = 1, F0 = w^2, so
    q = z). ``cut0``: the first input cuts the segment at t = 0 (an angle of attack that moves
    the biased thresholds, ExactSolver.set_inputs), which restarts it from z(0+). ``out``
    receives: z(t_in), the amplitude at t_in (NaN: no peak yet), the largest |z| of the peaks
    in [t_in, t_split], z(t_split), the amplitude at t_split, the largest |z| of the peaks in
    (t_split, t_end], z(t_end), the number of events and a status code.
    """
    sigma = zeta * omega
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    w2 = omega * omega          # also the force F0 of the normalized mode
    two_zw = 2.0 * zeta * omega
    inv_lag = 1.0 / lag
    t, z, v = 0.0, z0, v0
    amp = math.nan              # |z| at the latest peak (NaN before the first)
    fa = fb = ta = tb = 0.0
    cha = chb = active = False
    at_peak = v0 == 0.0
    instant = 0                 # zero-length segments closed in a row
    entered = t_in == t_in      # not NaN
    phase = -1 if cut0 else 0   # 0 before the regime, 1 in it, 2 after it
    mark = 0.0 if cut0 else t_in
    z_in = r_in = z_split = amp_split = z_end = math.nan
    peak_in = peak_after = 0.0
    events = 0
    status = 0
    while entered:  # a case that never enters the regime has no answer to simulate
        # -- a new segment from (t, z, v): ExactSolver._build, Segment.__init__
        sa = _ramp_slope(fa, ta, inv_lag)
        sb = _ramp_slope(fb, tb, inv_lag)
        a = w2 * (fa + fb) + 0.0
        b = w2 * (sa + sb) + 0.0
        p1 = 1.0 * b / w2
        p0 = 1.0 * a / w2 - two_zw * p1 / w2
        y0 = z - p0
        yv0 = v - p1
        c2 = (yv0 + sigma * y0) / wd
        d2 = -(sigma * yv0 + w2 * y0) / wd
        q1 = wd * d2 - sigma * yv0
        q2 = sigma * d2 + wd * yv0
        ramp = math.inf
        if fa != ta:
            ramp = abs(ta - fa) * lag
        if fb != tb:
            ramp = min(ramp, abs(tb - fb) * lag)
        horizon = min(window, ramp)
        if active:
            # FairingFlow.crossings: a changed side reverts, a nominal one changes
            lev_a = (zcr + bias) - hyst if cha else zcr + bias
            dir_a = -1.0 if cha else 1.0
            lev_b = (-zcr + bias) + hyst if chb else -zcr + bias
            dir_b = 1.0 if chb else -1.0
        else:
            lev_a = lev_b = dir_a = dir_b = 0.0
        kind, tau_end, tog_a, tog_b = _first_event(
            horizon, nsub, z, v, a, b, w2, two_zw, at_peak, instant, max_instant, active,
            lev_a, dir_a, lev_b, dir_b, p0, p1, y0, c2, yv0, d2, sigma, wd, q1, q2, xtol,
            simultaneous)
        if kind == _NONE:
            kind = _RAMP if ramp <= window else _WINDOW
            tau_end = horizon
        seg_t0 = t
        seg_end = t + tau_end
        # -- regime entry, exit and the end inside this segment (Simulation.apply_inputs at
        # the sample, after the events up to it)
        cut = False
        done = False
        while mark < seg_end:
            tau_m = mark - seg_t0
            zm, vm = _zv(tau_m, p0, p1, y0, c2, yv0, d2, sigma, wd)
            if phase == -1:
                phase = 0
                t, z, v = mark, zm, vm
                mark = t_in
                cut = True
                break
            if phase == 0:
                # entry: sides set from z, forces ramp in from 0 (FairingFlow.set_inputs)
                phase = 1
                z_in = zm
                r_in = amp
                active = True
                cha = zm >= zcr + bias
                chb = zm < -zcr + bias
                ta = -1.0 if cha else 0.0
                tb = 1.0 if chb else 0.0
                if zcr == 0.0 and vm == 0.0 and fa + fb == 0.0 and zm == zcr + bias and \
                        zcr + bias == -zcr + bias:
                    # CASE.md's degenerate exact rest: the tie-break side's force starts fully
                    # developed (FairingFlow._develop_tie_break); the next segment's tie rule
                    # then reverts A and changes B at that same instant
                    if cha:
                        fa = ta
                    if chb:
                        fb = tb
                t, z, v = mark, zm, vm
                mark = t_split
                cut = True
                break
            if phase <= 1:
                phase = 2
                z_split = zm
                amp_split = amp
                if entered and left:
                    # exit: every target 0, forces ramp out from where they are
                    fa = _ramp_move(fa, ta, sa, tau_m, False)
                    fb = _ramp_move(fb, tb, sb, tau_m, False)
                    active = cha = chb = False
                    ta = tb = 0.0
                    t, z, v = mark, zm, vm
                    mark = t_end
                    cut = True
                    break
                mark = t_end  # never left (or never entered): nothing changes here
                continue
            z_end = zm
            done = True
            break
        if done:
            break
        if cut:
            at_peak = False
            continue
        # -- close the segment at its event: ExactSolver._close
        tau = seg_end - seg_t0
        z, v = _zv(tau, p0, p1, y0, c2, yv0, d2, sigma, wd)
        t = seg_end
        fa = _ramp_move(fa, ta, sa, tau, kind == _RAMP)
        fb = _ramp_move(fb, tb, sb, tau, kind == _RAMP)
        at_peak = kind == _PEAK
        instant = instant + 1 if tau == 0.0 else 0
        events += 1
        if events > max_events:
            status = 1
            break
        if kind == _CROSSING:
            if tog_a:
                cha = not cha
            if tog_b:
                chb = not chb
            ta = -1.0 if (active and cha) else 0.0
            tb = 1.0 if (active and chb) else 0.0
        elif kind == _PEAK:
            amp = abs(z)
            if phase == 1:
                peak_in = max(peak_in, amp)
            elif phase == 2:
                peak_after = max(peak_after, amp)
    out[0] = z_in
    out[1] = r_in
    out[2] = peak_in
    out[3] = z_split
    out[4] = amp_split
    out[5] = peak_after
    out[6] = z_end
    out[7] = events
    out[8] = status


@njit(cache=True, parallel=True)
def _solve_all(omega, zeta, window, lag, zcr, hyst, bias, cut0, z0, v0, t_in, t_split, left,
               t_end, nsub, xtol, simultaneous, max_instant, max_events):
    """Every case, in parallel across cases; one row of results per case."""
    n = omega.size
    out = np.empty((n, 9))
    for i in prange(n):
        _solve_case(omega[i], zeta[i], window[i], lag[i], zcr[i], hyst[i], bias[i], cut0[i],
                    z0[i], v0[i], t_in[i], t_split[i], left[i], t_end[i], nsub, xtol,
                    simultaneous, max_instant, max_events, out[i])
    return out


# --------------------------------------------------------------------------------------------
# the regime from the flight samples (before the kernel)
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _regime_samples(count, mach_start, mach_rate, mach_min, mach_max, band, aoa_enter,
                    aoa_stay, dt):
    """
    Find each case's first entry and exit sample: Regime.update on every 50 Hz sample.

    Sample i is at ``t_i = i * dt`` (np.arange's values, dt = 0.02 s) with Mach
    ``M0 + (a/c) t_i``. Returns (entry index, exit index, regime changes), -1 for none.
    """
    n = count.size
    res = np.full((n, 3), -1, dtype=np.int64)
    for j in range(n):
        active = False
        changes = 0
        for i in range(count[j]):
            mach = mach_start[j] + mach_rate[j] * (i * dt)
            if active:
                now = (mach_min[j] - band[j] <= mach <= mach_max[j] + band[j]) and aoa_stay[j]
            else:
                now = (mach_min[j] <= mach <= mach_max[j]) and aoa_enter[j]
            if now != active:
                changes += 1
                if now and res[j, 0] < 0:
                    res[j, 0] = i
                elif not now and res[j, 1] < 0:
                    res[j, 1] = i
            active = now
        res[j, 2] = changes
    return res


# --------------------------------------------------------------------------------------------
# Eq. (25) inverted, many cases at once
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _time_of(s, s_ic, big_f, u, zcr, sigma):
    """Envelope._time_of: time for s = sqrt(r^2 - z_cr^2) to go from s_ic to s (Eqs. 24-25)."""
    if u > 0.0:
        s_lc, s_u = big_f * (1.0 + u), big_f * (1.0 - u)
        first = (1.0 + u) / (2.0 * u) * math.log(abs((s_lc - s) / (s_lc - s_ic)))
        second = 0.0 if u == 1.0 else (1.0 - u) / (2.0 * u) * math.log(
            abs((s_ic - s_u) / (s - s_u)))
        return -(first + second) / sigma
    if u == 0.0:
        integral = (math.log(abs((s - big_f) / (s_ic - big_f)))
                    - big_f / (s - big_f) + big_f / (s_ic - big_f))
        return -integral / sigma
    k = math.sqrt(zcr * zcr - big_f * big_f)
    integral = (0.5 * math.log(((s - big_f) ** 2 + k * k) / ((s_ic - big_f) ** 2 + k * k))
                + big_f / k * (math.atan((s - big_f) / k) - math.atan((s_ic - big_f) / k)))
    return -integral / sigma


@njit(cache=True)
def _envelope_one(r_ic, f, zeta, dt, zcr, t):
    """
    Envelope(r_ic, f, zeta, dt, z_cr)(t): the multiple-scales amplitude after time t.

    Eq. (32) for z_cr = 0; free decay from r_ic <= z_cr; otherwise Eq. (25) (log, double-root
    or arctangent form, as Envelope._time_of) solved for s by safeguarded Newton/bisection
    between s_ic and the goal (the stable limit cycle, or 0 and then free decay from z_cr),
    with Envelope's table limits (fraction 1e-13 of the way) and fixed points.
    """
    r_ic = abs(r_ic)
    sigma = zeta * 2.0 * math.pi * f
    if zcr == 0.0:  # envelope_hopf
        r_lc = 2.0 * f * dt / zeta
        return math.exp(-zeta * 2.0 * math.pi * f * t) * (r_ic - r_lc) + r_lc
    if not r_ic > zcr:
        return r_ic * math.exp(-sigma * (t - 0.0))
    big_f = f * dt / zeta
    q = zcr / big_f
    u = math.sqrt(1.0 - q * q) if q <= 1.0 else math.nan
    s_ic = math.sqrt(r_ic ** 2 - zcr ** 2)
    if u == u:
        for s_eq in (big_f * (1.0 + u), big_f * (1.0 - u)):
            if abs(s_ic - s_eq) < 1e-12 * (1 + s_ic):
                return r_ic
    rate = sigma * (2.0 * big_f - (s_ic * s_ic + zcr ** 2) / s_ic)
    if rate > 0.0 or (u == u and s_ic > big_f * (1.0 + u)):
        goal = big_f * (1.0 + u)
    else:
        goal = 0.0
    s_last = goal + (s_ic - goal) * 1e-13   # Envelope's table ends here
    t_last = _time_of(s_last, s_ic, big_f, u, zcr, sigma)
    if not t < t_last:
        if goal == 0.0:
            return zcr * math.exp(-sigma * (t - t_last))
        return math.sqrt(goal * goal + zcr ** 2)
    # t(s) is monotone from t(s_ic) = 0 to t(s_last) = t_last: bracket and refine
    lo, hi = (s_ic, s_last) if s_ic < s_last else (s_last, s_ic)
    s = s_ic
    for _ in range(300):
        g = _time_of(s, s_ic, big_f, u, zcr, sigma) - t
        if g == 0.0:
            break
        # t grows from s_ic toward the goal: g < 0 means s has not gone far enough
        if (g < 0.0) == (s_ic < goal):
            lo = max(lo, s)
        else:
            hi = min(hi, s)
        ds = sigma * (2.0 * big_f - (s * s + zcr ** 2) / s) if s > 0.0 else math.nan
        ns = s - g * ds
        if not lo < ns < hi:
            ns = 0.5 * (lo + hi)
        if abs(ns - s) <= 1e-15 * (1.0 + abs(s)) or hi - lo <= 1e-15 * (1.0 + abs(s)):
            s = ns
            break
        s = ns
    return math.sqrt(s * s + zcr ** 2)


@njit(cache=True, parallel=True)
def envelope_many(r_ic, f, zeta, dt, zcr, t):
    """Vectorized :class:`~lv_aeroelastic.core.analytic.Envelope` at one time per case."""
    n = r_ic.size
    out = np.empty(n)
    for i in prange(n):
        out[i] = _envelope_one(r_ic[i], f[i], zeta[i], dt[i], zcr[i], t[i])
    return out


def limit_cycle_many(f, zeta, dt, zcr) -> np.ndarray:
    """Eq. (30) for arrays (as analytic.limit_cycle_amplitude; NaN when z_cr > f dt / zeta)."""
    big_f = f * dt / zeta
    q = zcr / big_f
    with np.errstate(invalid='ignore'):
        u = np.where(q <= 1.0, np.sqrt(1.0 - q * q), np.nan)
    return big_f * np.sqrt(2.0 * (1.0 + u))


# --------------------------------------------------------------------------------------------
# the public entry
# --------------------------------------------------------------------------------------------
def _scalar_answers(case: dict) -> dict[str, Any]:
    """Answer a case the kernel does not run through the scalar path (core.case.run_case)."""
    try:
        answers = run_case(case['params'], case['flight'], case['after_exit_s'],
                           vehicle=case.get('vehicle'))
    except Exception as err:  # a failing case is that case's status, never the batch's end
        return {**dict.fromkeys(ANSWERS), 'status': str(err) or type(err).__name__}
    return {**dict.fromkeys(ANSWERS), **answers}


def _optional(x: float) -> float | None:
    """Return a float answer, None (null) where it is undefined (NaN)."""
    return float(x) if x == x else None


def solve_batch(cases: list[dict]) -> list[dict]:
    """
    Answers of CASE.md for every case, in order: the kernel's cases at once, others scalar.

    A case is ``{'params': Parameters, 'flight': {mach_start, mach_end, acceleration_g,
    speed_of_sound_mps, aoa_deg[, duration_s]}, 'after_exit_s': float}`` (the flight keys of
    core.case.flight_spec). Each answer has :data:`ANSWER_KEYS`, None where undefined: the
    limit cycle beyond the existence bound z_cr > f dt / zeta, every regime answer of a case
    that never enters the regime. They equal core.case.run_case's (to ~1e-12).
    """
    results: list[dict | None] = [None] * len(cases)
    chosen: dict[str, tuple[list, list]] = {'paper': ([], []), 'vehicle': ([], [])}
    for i, case in enumerate(cases):
        reason, spec, kind = _route(case)
        if reason is None:
            chosen[kind][0].append(i)
            chosen[kind][1].append(spec)
        else:
            results[i] = _scalar_answers(case)
    for kind, (index, specs) in chosen.items():
        if not index:
            continue
        if kind == 'paper':
            answers = _kernel_answers([cases[i] for i in index], specs)
        else:
            from . import batch_vehicle
            answers = batch_vehicle.solve([cases[i] for i in index], specs)
        for i, answer in zip(index, answers):
            results[i] = answer
    return results


def _kernel_answers(cases: list[dict], specs: list[dict]) -> list[dict]:
    """Answers of supported cases (with their validated flights) through the kernel."""
    n = len(cases)
    cols = np.empty((19, n))
    for j, (case, spec) in enumerate(zip(cases, specs)):
        p = case['params']
        count, rate, aoa_deg = _flight_samples(spec)
        w = 2.0 * math.pi * p.frequency_hz
        # y_s of vehicle_from_parameters (F0 = w^2 times 1 / w^2: 1 to round-off), by which
        # the solver divides y for z and the bias for its thresholds
        y_s = w * w * (1.0 ** 2 / (1.0 * w ** 2))
        k = p.aoa_per_unit_z_deg / y_s
        # Regime.update's angle-of-attack tests (constant aoa): to enter (1), to stay in (2)
        aoa_flags = (abs(aoa_deg) <= p.aoa_max_deg) + 2 * (
            abs(aoa_deg) <= p.aoa_max_deg + p.aoa_hysteresis_deg)
        cols[:, j] = (p.frequency_hz, p.damping_ratio, p.flow_lag_s, p.critical_deflection,
                      p.hysteresis, p.initial_displacement, p.initial_velocity,
                      -aoa_deg / k if k > 0.0 else 0.0,     # FairingFlow.bias
                      spec['mach_start'], rate, count, float(case['after_exit_s']),
                      p.mach_min, p.mach_max, p.mach_hysteresis, aoa_flags, y_s,
                      math.hypot(p.initial_displacement, p.initial_velocity / w), w)
    a = solve_columns(cols)
    regime, out, entered, limit = a['regime'], a['out'], a['entered'], a['limit_cycle']
    time_in, peak_in, amp_exit = a['time_in_regime_s'], a['peak_in_regime'], a[
        'amplitude_at_exit']
    peak_after, ratio, envelope = a['peak_after_exit'], a['peak_over_limit_cycle'], a[
        'envelope_at_exit']
    answers = []
    for j in range(n):
        if regime[j, 2] > 2:
            # entered twice: impossible for a monotone Mach ramp; the scalar path says so
            answers.append(_scalar_answers(cases[j]))
            continue
        answer = dict.fromkeys(ANSWERS)
        answer['time_in_regime_s'] = 0.0
        answer['limit_cycle'] = _optional(limit[j])
        answer['status'] = 'ok'
        if out[j, 8] != 0.0:
            answer['status'] = f'batch kernel: more than {MAX_EVENTS} events'
        elif entered[j]:
            answer.update(
                time_in_regime_s=float(time_in[j]),
                peak_in_regime=float(peak_in[j]),
                amplitude_at_exit=float(amp_exit[j]),
                peak_after_exit=float(peak_after[j]),
                peak_over_limit_cycle=_optional(ratio[j]),
                envelope_at_exit=float(envelope[j]))
        answers.append(answer)
    return answers


COLUMNS = ('frequency_hz', 'damping_ratio', 'flow_lag_s', 'critical_deflection', 'hysteresis',
           'initial_displacement', 'initial_velocity', 'bias', 'mach_start', 'mach_rate',
           'count', 'after_exit_s', 'mach_min', 'mach_max', 'mach_hysteresis', 'aoa_flags',
           'y_s', 'r_start', 'omega')


def solve_columns(cols: np.ndarray) -> dict[str, np.ndarray]:
    """
    Run the kernel on cases given as the rows of ``cols`` (:data:`COLUMNS`, shape (19, n)).

    Returns the answer arrays (NaN where undefined), ``entered``, the raw kernel output
    ``out`` and ``regime`` (entry, exit sample, entries: a case entered twice goes the scalar
    way). Shared by :func:`solve_batch` and the vectorized sweep path (sweep/bulk.py).
    """
    (f, zeta, lag, zcr, hyst, z0, v0, bias, mach_start, mach_rate, count, after, mach_min,
     mach_max, band, aoa_flags, y_s, r_start, omega) = cols
    count = count.astype(np.int64)
    aoa_flags = aoa_flags.astype(np.int64)
    step = 1.0 / FLIGHT_RATE_HZ
    regime = _regime_samples(count, mach_start, mach_rate, mach_min, mach_max, band,
                             (aoa_flags & 1) > 0, (aoa_flags & 2) > 0, step)
    entered = regime[:, 0] >= 0
    left = regime[:, 1] >= 0
    t_in = np.where(entered, regime[:, 0] * step, np.nan)
    t_split = np.where(left, regime[:, 1] * step, (count - 1) * step)
    t_end = t_split + after
    window = 2.0 * math.pi / (omega * np.sqrt(1.0 - zeta ** 2))   # ModalSystem.window
    # the first input moves the biased thresholds (flow.aoa_deg starts at 0): a cut at t = 0
    cut0 = (bias != 0.0) & (t_in != 0.0)
    with _KERNEL_LOCK:
        out = _solve_all(omega, zeta, window, lag, zcr, hyst, bias, cut0, z0, v0, t_in,
                         t_split, left, t_end, SUBSTEPS_PER_PERIOD, ROOT_XTOL, SIMULTANEOUS,
                         MAX_INSTANT_TOGGLES, MAX_EVENTS)
    # z = y / y_s; an amplitude before the first peak is hypot(z_ic, v_ic / w) (core.case)
    z_in, z_split, z_end = (np.abs(out[:, i]) / y_s for i in (0, 3, 6))
    r_in = np.where(np.isnan(out[:, 1]), r_start, out[:, 1] / y_s)
    amp_exit = np.where(np.isnan(out[:, 4]), r_start, out[:, 4] / y_s)
    peak_in = np.maximum(np.maximum(z_in, z_split), out[:, 2] / y_s)
    peak_after = np.maximum(z_end, out[:, 5] / y_s)
    time_in = np.where(entered, t_split - t_in, 0.0)
    limit = limit_cycle_many(f, zeta, lag, zcr)
    with _KERNEL_LOCK:
        envelope = envelope_many(np.where(entered, r_in, 0.0), f, zeta, lag, zcr, time_in)
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = peak_in / limit
    return {'regime': regime, 'out': out, 'entered': entered, 'limit_cycle': limit,
            'time_in_regime_s': time_in, 'peak_in_regime': peak_in,
            'amplitude_at_exit': amp_exit, 'peak_after_exit': peak_after,
            'peak_over_limit_cycle': ratio, 'envelope_at_exit': envelope}
