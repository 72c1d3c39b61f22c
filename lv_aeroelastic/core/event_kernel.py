# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The compiled event kernel: arrays of cases, N modes sharing the fairing flow state.

Every batch case marches here: a vehicle with its IMUs, buffet and engines, and the paper's
mode as a one-mode vehicle in normalized units (phi = M = 1, F0 = w^2: its run equals the
normalized one). One case per ``prange`` iteration, the algorithm of
:class:`~lv_aeroelastic.core.solver.ExactSolver` (docs/model.md sections 4-10):

* every mode in the closed form of the solver's Segment over each stretch where the total
  force ``F0 xi + b`` is linear (flow-state ramps, buffet samples held linear), with the
  Segment's coefficients in the same order;
* the events as the solver finds them on sub-steps of 1/32 of the horizon (the window of
  the highest mode, the next buffet sample, a ramp end): the sign of y_f' and the side of
  each threshold at the sub-step ends, then the solver's safeguarded Newton/bisection on
  the closed form (1e-13 s) for a peak or a crossing; the same tie rules at a segment start;
* the events of each segment as :mod:`.segment_events` finds them, the readings as
  :mod:`.segment_readings` takes them;
* the regime entry, exit and end as cuts at their sample times (docs/sweeps.md), the buffet
  interval index and its Mach scale as :class:`~lv_aeroelastic.core.buffet_force.BuffetForce`
  steps it, and each sensor's bending rate ``sum phi_i'(x_s) q_i'`` at its grid times
  ``k / rate`` (core.timegrid), evaluated on the segment that holds the time, before any cut
  at it;
* engines (docs/model.md sec. 10, :mod:`.engine_kernel`'s actuator, the scalar
  solver's own, and :mod:`.engine_pairs`' forcing): at each segment start every actuator's
  piece (GimbalActuator.start) and the forcing's polynomial part and pairs
  (EngineSegment); a free actuator's damped period bounds the horizon, its next event
  (entering or leaving the rate limit) ends the segment like a ramp end; the flight's gimbal
  commands are cuts at their times (after a regime change at the same time) when they change
  a held command (ExactSolver.set_commands).

Output row per case: y_f at entry, |y_f| of the latest peak at entry (NaN: none), the largest
peak |y_f| in the regime, y_f at the split (exit or flight end), the amplitude there, the
largest peak after it, y_f at the end, events, status, then each sensor's peak rate, then
each load channel's peak |sum_i c_i q_i| on the grid ``k / rate_hz`` (stations' bending
moment and shear, the mode-displacement method).
"""

import math
import os
import threading

import numba
from numba import njit, prange
import numpy as np

from .engine_kernel import act_command, act_event_quick, act_event_time, COMMAND, \
    finish_all, FREE, KIND, PLIM, start_all, WINDOW as ACT_WINDOW
from .engine_pairs import add_modal, pieces_forcing, third_terms
from .event_search import MAX_INSTANT_TOGGLES, ROOT_XTOL, SIMULTANEOUS, SUBSTEPS_PER_PERIOD
from .kernel_cache import first_call_lock, install
from .schedule_source import locate as schedule_locate
from .segment_events import _dot, _first_event, _ramp_move, _ramp_slope, _y, ACTUATOR, \
    BUFFET, CROSSING, NONE, PEAK, RAMP, SCHEDULE, WINDOW
from .segment_readings import _loads_until, _sensors_until, _state

install()  # numba caches these kernels keyed by all their sources (kernel_cache)

OUT_FIXED = 9
MAX_EVENTS = 10_000_000         # a guard against a case that would never end
if 'NUMBA_THREADING_LAYER' not in os.environ:
    # numba would pick GNU OpenMP here, which aborts every fork()ed child of a process that
    # has used it ("fork() called from a process already using GNU OpenMP"): the local sweep
    # engine forks its workers, a test process forks after running the kernel. The workqueue
    # layer survives fork (as fast here); it runs one parallel kernel at a time, hence the lock.
    numba.config.THREADING_LAYER = 'workqueue'
KERNEL_LOCK = threading.Lock()


@njit(cache=True, _nrt=False)
def _next_cut(ci, n_cmd, n_e, cmd_t, cmd_v, cmd_has, act, const, stop):
    """
    Return the next cut that certainly comes: ``stop`` (a regime change, the end) or a command.

    A command cuts where it changes a held command (ExactSolver.set_commands); commands that
    do not change one leave the held commands as they are, so the first that does is found by
    comparing each with the commands held now.
    """
    for k in range(ci, n_cmd):
        if cmd_t[k] >= stop:
            break
        for e in range(n_e):
            if cmd_has[e]:
                limit = const[e, PLIM]
                if min(max(cmd_v[k, e], -limit), limit) != act[e, COMMAND]:
                    return cmd_t[k]
    return stop


@njit(cache=True, _nrt=False)
def _engines_start(n_e, n, act, piece, amp, const, ce, ke, sg, wd, phi, tz, w2, ea, eb, pz, pf):
    """
    ExactSolver._build_engines' pieces and forcing: (engines on, number of pairs).

    Every actuator's piece from its state (start_all, the scalar solver's, may change it);
    all at rest at zero: no forcing (the plain segment).
    """
    on, _ = start_all(n_e, act, const, piece, amp)
    if not on:
        return False, 0
    return True, pieces_forcing(n_e, n, piece, amp, const, ce, ke, sg, wd, phi, tz, w2, ea, eb,
                                pz, pf)


@njit(cache=True)
def _scratch(n, n_s, n_e, n_l, n_q):
    """
    Return the working arrays of one case (:func:`_solve_case`'s ``scratch``), zeroed.

    Rows of ``work`` per mode; ``E`` (n + 1) and ``rot`` (3 n + 1) start NaN (nothing kept
    yet); the sensors' next grid index, next time and peak, the actuators' state and piece,
    the engine pairs (rows of pz, pf, pg), the load channels' peaks and next sample (k, time),
    the schedule's values in force (``n_q`` columns).
    """
    big_e, pairs = max(n_e, 1), max(n_e * n, 1)
    return (np.zeros((31, n)), np.full(n + 1, math.nan), np.full(3 * n + 1, math.nan),
            np.zeros(n_s, dtype=np.int64), np.zeros((2, n_s)), np.zeros(n_s, dtype=np.bool_),
            np.zeros((big_e, 5)), np.zeros((big_e, 5)), np.zeros(big_e, dtype=np.complex128),
            np.zeros(big_e, dtype=np.bool_), np.zeros(big_e),
            np.zeros((pairs, 7), dtype=np.complex128), np.zeros((pairs, 6)),
            np.zeros((pairs, 4), dtype=np.complex128), np.zeros(max(n_l, 1)), np.zeros(2),
            np.zeros(max(n_q, 1)))


@njit(cache=True, _nrt=False)
def _mode_constants(n, omega, zeta, w2, sg, wd, tz):
    """Set each mode's w^2, sigma = zeta w, w_d, 2 sigma (ModalSystem's); return the window."""
    window_w = 0.0
    for i in range(n):
        w2[i] = omega[i] * omega[i]
        sg[i] = zeta[i] * omega[i]
        wd[i] = omega[i] * math.sqrt(1.0 - zeta[i] * zeta[i])
        tz[i] = 2.0 * sg[i]
        window_w = max(window_w, wd[i])
    return 2.0 * math.pi / window_w


# allocates nothing: no reference counts at each of its calls per event (half the time)
@njit(cache=True, _nrt=False)
def _solve_case(n, omega, zeta, gain, phi, q, v, force_n, lag, ycr, hyst, bias, cut0, t_in,
                t_split, left, t_end, b_rate, b_gain, u, scale, n_s, s_rate, s_slope, nsub,
                xtol, simultaneous, max_instant, max_events, out, n_e, const, ce, ke, cmd_t,
                cmd_v, cmd_has, n_l, l_rate, l_coef, sched, scratch):
    """
    Run one case from t = 0 to t_end (docs/sweeps.md): free, in the regime from t_in, ring-down.

    ``q``, ``v``: the initial modal state (overwritten). ``b_rate`` 0: no buffet; else ``u``
    holds the unit samples u_0.. and ``scale`` each interval's Mach scale. ``cut0``: the
    first input cuts at t = 0 (an angle of attack that moves the biased thresholds).
    ``n_e`` engines: actuator constants ``const``, modal coefficients ``ce``, ``ke`` (engine,
    mode), commands ``cmd_v[k, e]`` held from ``cmd_t[k]`` for the engines ``cmd_has``.
    ``n_l`` load channels ``l_coef`` (channel, mode) sampled at ``k / l_rate``.
    ``sched``: the case's schedule (:func:`~.schedule_source.schedule_arrays`' rate 0: none),
    whose updates set omega .. phi, s_slope, ce and ke (overwritten) at their times.
    ``scratch``: :func:`_scratch`'s arrays.
    """
    (work, E, rot, s_k, sens, skip, act, piece, amp_e, act_ev, ev_t, pz, pf, pg, l_peaks,
     l_at, sv) = scratch
    u_rate, u_offset, u_scale, u_time, u_rows, u_values, u_slopes, u_engine, u_width = sched
    u_next = math.inf           # the next schedule update
    if u_rate > 0.0:            # the values in force at 0 (ExactSolver: ScheduleClock.locate)
        u_next = schedule_locate(0.0, u_rate, u_offset, u_scale, u_time, u_rows, u_values,
                                 u_slopes, u_engine, u_width, n, n_s, n_e, sv, omega, zeta,
                                 gain, phi, s_slope, ce, ke)
    sg, wd, w2, tz = work[0], work[1], work[2], work[3]
    p0, p1, y0, c2, yv0, d2 = work[4], work[5], work[6], work[7], work[8], work[9]
    ta, tc, tcv, tdv, r1, r2 = work[10], work[11], work[12], work[13], work[14], work[15]
    ec, es, C, S, vel, amp_v = work[16], work[17], work[18], work[19], work[20], work[21]
    eh, ch, sh = work[22], work[23], work[24]
    ea, eb, acc0, f1 = work[25], work[26], work[27], work[28]
    l_q, l_v = work[29], work[30]
    s_next, peaks = sens[0], sens[1]
    last_limit = math.nan
    window = _mode_constants(n, omega, zeta, w2, sg, wd, tz)
    inv_lag = 1.0 / lag
    # typed values, not literals: a literal 0 or False handed to a helper before the loop
    # unifies it compiles that helper once more for the literal (seconds of a cold compile)
    yes, no = np.bool_(True), np.bool_(False)
    ci = np.int64(0)            # the next command
    n_cmd = cmd_t.size
    t = 0.0
    amp = math.nan              # |y| at the latest peak (NaN before the first)
    fa = fb = ta_ = tb_ = 0.0
    cha = chb = active = no
    at_peak = _dot(n, phi, v) == 0.0
    instant = np.int64(0)
    entered = t_in == t_in
    bk = 0                      # buffet interval
    if cut0:
        phase, mark = -1, 0.0   # -1 the cut at 0, 0 before the regime, 1 in it, 2 after
    elif entered:
        phase, mark = 0, t_in
    else:
        phase, mark = 2, t_end
    y_in = r_in = y_split = amp_split = y_end = math.nan
    peak_in = peak_after = 0.0
    events = 0
    status = 0
    while True:
        # -- a new segment from (t, q, v): ExactSolver._build, Segment.__init__
        sa = _ramp_slope(fa, ta_, inv_lag)
        sb = _ramp_slope(fb, tb_, inv_lag)
        bu0 = bu1 = 0.0
        horizon = window
        b_next = math.inf
        if b_rate > 0.0:
            if bk + 1 >= u.size:
                status = 2
                break
            u0, u1 = u[bk], u[bk + 1]
            slope = (u1 - u0) * b_rate
            s = scale[bk] * b_gain
            bu0, bu1 = s * (u0 + slope * (t - bk / b_rate)), s * slope
            b_next = (bk + 1) / b_rate
            horizon = min(horizon, b_next - t)
        horizon = min(horizon, u_next - t)
        on, n_p = no, np.int64(0)
        if n_e:
            on, n_p = _engines_start(n_e, n, act, piece, amp_e, const, ce, ke, sg, wd, phi, tz,
                                     w2, ea, eb, pz, pf)
            if on:
                for e in range(n_e):
                    if piece[e, KIND] == FREE:
                        horizon = min(horizon, const[e, ACT_WINDOW])
                for i in range(n):
                    acc0[i] = ea[i] + eb[i] * 0.0
                    f1[i] = 0.0
                third_terms(n_p, pz, pf, acc0, f1)
        a = force_n * (fa + fb) + bu0
        b = force_n * (sa + sb) + bu1
        Y0 = Y1 = motion3 = 0.0
        for i in range(n):
            if on:
                p1[i] = (gain[i] * b + eb[i]) / w2[i]
                p0[i] = (gain[i] * a + ea[i]) / w2[i] - tz[i] * p1[i] / w2[i]
            else:
                p1[i] = gain[i] * b / w2[i]
                p0[i] = gain[i] * a / w2[i] - tz[i] * p1[i] / w2[i]
            y0[i] = q[i] - p0[i]
            yv0[i] = v[i] - p1[i]
            c2[i] = (yv0[i] + sg[i] * y0[i]) / wd[i]
            d2[i] = -(sg[i] * yv0[i] + w2[i] * y0[i]) / wd[i]
            Y0 += phi[i] * p0[i]
            Y1 += phi[i] * p1[i]
            ta[i], tc[i] = phi[i] * y0[i], phi[i] * c2[i]
            tcv[i], tdv[i] = phi[i] * yv0[i], phi[i] * d2[i]
            r1[i] = wd[i] * tdv[i] - sg[i] * tcv[i]
            r2[i] = sg[i] * tdv[i] + wd[i] * tcv[i]
            if on:      # EngineSegment.third
                qdd = gain[i] * a + acc0[i] - tz[i] * v[i] - w2[i] * q[i]
                motion3 += phi[i] * ((gain[i] * b + eb[i] + f1[i]) - tz[i] * qdd - w2[i] * v[i])
            else:
                motion3 += phi[i] * (gain[i] * b - tz[i] * (gain[i] * a - tz[i] * v[i]
                                                            - w2[i] * q[i]) - w2[i] * v[i])
        ramp = math.inf
        if fa != ta_:
            ramp = abs(ta_ - fa) * lag
        if fb != tb_:
            ramp = min(ramp, abs(tb_ - fb) * lag)
        limit = min(horizon, ramp)
        act_kind = False
        if on:          # the actuators' next events end the segment like a ramp end
            first = math.inf
            for e in range(n_e):
                searched, ev_t[e] = act_event_quick(piece, amp_e, const, e)
                if searched:
                    ev_t[e] = act_event_time(piece, amp_e, const, e, limit)
                first = min(first, ev_t[e])
            if first < limit:
                limit = max(first, 0.0)
                act_kind = True
            for e in range(n_e):
                act_ev[e] = act_kind and ev_t[e] - first <= simultaneous
        if active:
            # FairingFlow.crossings: a changed side reverts, a nominal one changes
            lev_a = (ycr + bias) - hyst if cha else ycr + bias
            lev_b = (-ycr + bias) + hyst if chb else -ycr + bias
        else:
            lev_a = lev_b = 0.0
        if limit != last_limit:  # the closed form's factors at the segment's end, if no event
            last_limit = limit  # (most buffet intervals have the same length: kept)
            for i in range(n):
                eh[i] = math.exp(-sg[i] * limit)
                wt = wd[i] * limit
                ch[i], sh[i] = math.cos(wt), math.sin(wt)
        stop = t_end if phase == 1 and not left else mark
        if ci < n_cmd:
            stop = _next_cut(ci, n_cmd, n_e, cmd_t, cmd_v, cmd_has, act, const, stop)
        kind, tau_end, tog_a, tog_b = _first_event(
            limit, nsub, n, omega, Y0, Y1, sg, wd, ta, tc, tcv, tdv, r1, r2, motion3, at_peak,
            instant, max_instant, active, lev_a, not cha, lev_b, chb, xtol, simultaneous,
            ec, es, E, C, S, eh, ch, sh, n_p, pz, pf, pg, stop - t)
        if kind == NONE:
            if act_kind:
                kind = ACTUATOR
            elif ramp <= horizon:
                kind = RAMP
            elif b_rate > 0.0 and limit == b_next - t:
                kind = BUFFET
            elif limit == u_next - t:
                kind = SCHEDULE
            else:
                kind = WINDOW
            tau_end = limit
        seg_t0 = t
        if kind == BUFFET:
            seg_end = b_next
        elif kind == SCHEDULE:
            seg_end = u_next
        else:
            seg_end = min(t + tau_end, b_next)
        seg_end = min(seg_end, u_next)
        # -- the regime entry, exit and the end inside this segment: Simulation.apply_inputs
        # at the sample, after the events and readings up to it
        cut = False
        done = False
        tau_m = 0.0
        while True:
            t_cmd = cmd_t[ci] if ci < n_cmd else math.inf
            if not (mark < seg_end or t_cmd < seg_end):
                break
            if t_cmd < mark:
                # a gimbal command (Simulation.command, after a regime change at its time):
                # the readings up to it, then a cut if a held command changes
                ci += 1
                changed = False
                for e in range(n_e):
                    if cmd_has[e] and act_command(act, const, e, cmd_v[ci - 1, e]):
                        changed = True
                if not changed:
                    continue
                if n_s:
                    _sensors_until(t_cmd, yes, seg_t0, n, p1, yv0, d2, sg, wd, n_s, s_rate,
                                   s_slope, s_k, s_next, peaks, vel, skip, amp_v, rot, n_p,
                                   pz, pf)
                if n_l:
                    _loads_until(t_cmd, yes, seg_t0, n, p0, p1, y0, c2, yv0, d2, sg, wd, n_l,
                                 l_rate, l_coef, l_at, l_peaks, l_q, l_v, n_p, pz, pf)
                tau_m = t_cmd - seg_t0
                _state(tau_m, n, p0, p1, y0, c2, yv0, d2, sg, wd, q, v, n_p, pz, pf)
                fa = _ramp_move(fa, ta_, sa, tau_m, no)
                fb = _ramp_move(fb, tb_, sb, tau_m, no)
                t = t_cmd
                cut = True
                break
            if n_s:
                _sensors_until(mark, yes, seg_t0, n, p1, yv0, d2, sg, wd, n_s, s_rate,
                               s_slope, s_k, s_next, peaks, vel, skip, amp_v, rot, n_p, pz, pf)
            if n_l:
                _loads_until(mark, yes, seg_t0, n, p0, p1, y0, c2, yv0, d2, sg, wd, n_l,
                             l_rate, l_coef, l_at, l_peaks, l_q, l_v, n_p, pz, pf)
            tau_m = mark - seg_t0
            _state(tau_m, n, p0, p1, y0, c2, yv0, d2, sg, wd, q, v, n_p, pz, pf)
            ym, vm = _dot(n, phi, q), _dot(n, phi, v)
            t_mark = mark
            if phase == -1:
                phase = 0 if entered else 2
                mark = t_in if entered else t_end
                t = t_mark
                cut = True
                break
            if phase == 0:
                # entry: sides set from y, forces ramp in from 0 (FairingFlow.set_inputs)
                phase = 1
                y_in = ym
                r_in = amp
                active = True
                cha = ym >= ycr + bias
                chb = ym < -ycr + bias
                ta_ = -1.0 if cha else 0.0
                tb_ = 1.0 if chb else 0.0
                if ycr == 0.0 and vm == 0.0 and fa + fb == 0.0 and ym == ycr + bias and \
                        ycr + bias == -ycr + bias:
                    # docs/model.md's degenerate exact rest (FairingFlow._develop_tie_break)
                    if cha:
                        fa = ta_
                    if chb:
                        fb = tb_
                t = t_mark
                mark = t_split
                cut = True
                break
            if phase == 1:
                phase = 2
                y_split = ym
                amp_split = amp
                if left:
                    # exit: every target 0, forces ramp out from where they are
                    fa = _ramp_move(fa, ta_, sa, tau_m, no)
                    fb = _ramp_move(fb, tb_, sb, tau_m, no)
                    active = cha = chb = no
                    ta_ = tb_ = 0.0
                    t = t_mark
                    mark = t_end
                    cut = True
                    break
                mark = t_end  # never left: nothing changes here
                continue
            y_end = ym
            done = True
            break
        if done:
            break
        if cut:
            at_peak = False
            if on:      # ExactSolver._cut: the actuators' state now
                finish_all(n_e, act, piece, amp_e, const, tau_m, act_ev, no)
            continue
        # -- close the segment at its event: ExactSolver._close
        if n_s:
            _sensors_until(seg_end, no, seg_t0, n, p1, yv0, d2, sg, wd, n_s, s_rate,
                           s_slope, s_k, s_next, peaks, vel, skip, amp_v, rot, n_p, pz, pf)
        if n_l:
            _loads_until(seg_end, no, seg_t0, n, p0, p1, y0, c2, yv0, d2, sg, wd, n_l,
                         l_rate, l_coef, l_at, l_peaks, l_q, l_v, n_p, pz, pf)
        tau = seg_end - seg_t0
        if tau == limit:
            for i in range(n):
                q[i] = p0[i] + p1[i] * tau + eh[i] * (y0[i] * ch[i] + c2[i] * sh[i])
                v[i] = p1[i] + eh[i] * (yv0[i] * ch[i] + d2[i] * sh[i])
            add_modal(n_p, pz, pf, tau, q, v)
        else:
            _state(tau, n, p0, p1, y0, c2, yv0, d2, sg, wd, q, v, n_p, pz, pf)
        if on:
            finish_all(n_e, act, piece, amp_e, const, tau, act_ev, kind == ACTUATOR)
        t = seg_end
        fa = _ramp_move(fa, ta_, sa, tau, kind == RAMP)
        fb = _ramp_move(fb, tb_, sb, tau, kind == RAMP)
        at_peak = kind == PEAK
        instant = instant + 1 if tau == 0.0 else 0
        events += 1
        if events > max_events:
            status = 1
            break
        if kind == CROSSING:
            if tog_a:
                cha = not cha
            if tog_b:
                chb = not chb
            ta_ = -1.0 if (active and cha) else 0.0
            tb_ = 1.0 if (active and chb) else 0.0
        elif kind == PEAK:
            amp = abs(_y(tau, n, Y0, Y1, sg, wd, ta, tc, n_p, pz, pf))
            if phase == 1:
                peak_in = max(peak_in, amp)
            elif phase == 2:
                peak_after = max(peak_after, amp)
        elif kind == BUFFET:
            bk += 1
        if t >= u_next:
            # ExactSolver._reschedule: the values of the new interval from now (q, q'
            # continuous); a threshold the new fairing shape moves y_f across changes its side
            # now (FairingFlow.reconcile), as no crossing inside a segment would find it
            u_next = schedule_locate(t, u_rate, u_offset, u_scale, u_time, u_rows, u_values,
                                     u_slopes, u_engine, u_width, n, n_s, n_e, sv, omega,
                                     zeta, gain, phi, s_slope, ce, ke)
            window = _mode_constants(n, omega, zeta, w2, sg, wd, tz)
            # the factors kept by step length (the segment end's, the sub-steps', the
            # readings') are of the old sigma and w_d
            last_limit = E[n] = rot[0] = math.nan
            if active:
                ym = _dot(n, phi, q)
                change_a, change_b = ycr + bias, -ycr + bias
                cha = ym >= (change_a - hyst if cha else change_a)
                chb = ym < (change_b + hyst if chb else change_b)
                ta_ = -1.0 if cha else 0.0
                tb_ = 1.0 if chb else 0.0
    out[0] = y_in
    out[1] = r_in
    out[2] = peak_in
    out[3] = y_split
    out[4] = amp_split
    out[5] = peak_after
    out[6] = y_end
    out[7] = events
    out[8] = status
    for s in range(n_s):
        out[OUT_FIXED + s] = peaks[s]
    for k in range(n_l):
        out[OUT_FIXED + s_rate.size + k] = l_peaks[k]


@njit(cache=True, parallel=True)
def solve_all(n_modes, omega, zeta, gain, phi, q0, v0, flow, cut0, times, left, b_rate, b_gain,
              u, u_off, scale, n_s, s_rate, s_slope, nsub, xtol, simultaneous, max_instant,
              max_events, engines, loads, schedules):
    """
    Every case, in parallel across cases; one row of results per case.

    Per case c: ``n_modes[c]`` modes in the rows of omega .. v0 (padded), ``flow[c]`` =
    (F0, lag, y_cr, h, bias), ``times[c]`` = (t_in, t_split, t_end), buffet samples
    ``u[u_off[c]:u_off[c + 1]]`` and their scales at the same offsets (``b_rate[c]`` 0: none),
    ``n_s[c]`` sensors with rates ``s_rate[c]`` and slopes ``s_slope[c]`` (sensor, mode).
    ``engines``: :func:`~.engine_pairs.engine_arrays`' tuple (n_e, const, ce, ke, cmd_off,
    cmd_t, cmd_v, cmd_has): ``n_e[c]`` engines, commands ``cmd_t[cmd_off[c]:cmd_off[c + 1]]``.
    ``loads``: (n_l, l_rate, l_coef): ``n_l[c]`` load channels (bending moment and shear of
    each station), coefficients ``l_coef[c]`` (channel, mode), sampled at ``k / l_rate[c]``;
    their peaks follow the sensors' in the row. ``schedules``:
    :func:`~.schedule_source.schedule_arrays`' tuple (a case's modal constants, sensor slopes
    and engine coefficients are its own copies, which its schedule's updates overwrite).
    """
    n_e, const, ce, ke, cmd_off, cmd_t, cmd_v, cmd_has = engines
    n_l, l_rate, l_coef = loads
    sc_rate, sc_offset, sc_scale, sc_off, sc_time, sc_rows, sc_values, sc_slopes, sc_engine = \
        schedules
    width = omega.shape[1]
    cases = n_modes.size
    out = np.full((cases, OUT_FIXED + s_rate.shape[1] + l_coef.shape[1]), np.nan)
    for c in prange(cases):
        n = n_modes[c]
        a, b = u_off[c], u_off[c + 1]
        r0, r1 = sc_off[c], sc_off[c + 1]
        sched = (sc_rate[c], sc_offset[c], sc_scale[c], sc_time[r0:r1], sc_rows[r0:r1],
                 sc_values[r0:r1], sc_slopes[r0:r1], sc_engine[c], width)
        _solve_case(n, omega[c, :n].copy(), zeta[c, :n].copy(), gain[c, :n].copy(),
                    phi[c, :n].copy(), q0[c, :n].copy(), v0[c, :n].copy(), flow[c, 0],
                    flow[c, 1], flow[c, 2], flow[c, 3],
                    flow[c, 4], cut0[c], times[c, 0], times[c, 1], left[c], times[c, 2],
                    b_rate[c], b_gain[c], u[a:b], scale[a:b], n_s[c], s_rate[c],
                    s_slope[c, :, :n].copy(), nsub, xtol, simultaneous, max_instant, max_events,
                    out[c], n_e[c], const[c], ce[c, :, :n].copy(), ke[c, :, :n].copy(),
                    cmd_t[cmd_off[c]:cmd_off[c + 1]], cmd_v[cmd_off[c]:cmd_off[c + 1]],
                    cmd_has[c], n_l[c], l_rate[c], l_coef[c, :, :n], sched,
                    _scratch(n, n_s[c], n_e[c], n_l[c], sc_values.shape[1]))
    return out


def no_engines(cases: int, width: int) -> tuple:
    """:func:`~.engine_pairs.engine_arrays`' tuple for ``cases`` cases without engines."""
    return (np.zeros(cases, dtype=np.int64), np.ones((cases, 1, 7)),
            np.zeros((cases, 1, width)), np.zeros((cases, 1, width)),
            np.zeros(cases + 1, dtype=np.int64), np.zeros(0), np.zeros((0, 1)),
            np.zeros((cases, 1), dtype=np.bool_))


def no_schedules(cases: int) -> tuple:
    """:func:`~.schedule_source.schedule_arrays`' tuple for ``cases`` cases without one."""
    return (np.zeros(cases), np.zeros(cases), np.ones(cases),
            np.zeros(cases + 1, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros((0, 1)),
            np.zeros((0, 1)), np.zeros((cases, 1, 2)))


def march(n_modes, omega, zeta, gain, phi, q0, v0, flow, cut0, times, left, buffet=None,
          sensors=None, engines=None, loads=None, schedules=None) -> np.ndarray:
    """
    Run cases through :func:`solve_all` (one at a time per process): one row per case.

    The arrays are :func:`solve_all`'s, (cases, modes) for the modes; the sources a case
    does not have may be left out: ``buffet`` (b_rate, b_gain, u, u_off, scale), ``sensors``
    (n_s, s_rate, s_slope), ``engines`` (:func:`~.engine_pairs.engine_arrays`' tuple),
    ``loads`` (n_l, l_rate, l_coef), ``schedules``
    (:func:`~.schedule_source.schedule_arrays`' tuple). The paper's mode is a one-mode
    vehicle in normalized units (phi = M = 1, F0 = w^2).
    """
    cases, width = omega.shape
    if buffet is None:
        buffet = (np.zeros(cases), np.ones(cases), np.zeros(0),
                  np.zeros(cases + 1, dtype=np.int64), np.zeros(0))
    if sensors is None:
        sensors = (np.zeros(cases, dtype=np.int64), np.ones((cases, 1)),
                   np.zeros((cases, 1, width)))
    if engines is None:
        engines = no_engines(cases, width)
    if loads is None:
        loads = (np.zeros(cases, dtype=np.int64), np.ones(cases), np.zeros((cases, 1, width)))
    if schedules is None:
        schedules = no_schedules(cases)
    with KERNEL_LOCK, first_call_lock():
        return solve_all(n_modes, omega, zeta, gain, phi, q0, v0, flow, cut0, times, left,
                         *buffet, *sensors, SUBSTEPS_PER_PERIOD, ROOT_XTOL, SIMULTANEOUS,
                         MAX_INSTANT_TOGGLES, MAX_EVENTS, engines, loads, schedules)
