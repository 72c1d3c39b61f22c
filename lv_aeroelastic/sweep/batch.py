# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Batch solver of dispersion cases: many passes through the transonic regime at once.

The scalar path (core.case.run_case: :class:`~lv_aeroelastic.core.solver.ExactSolver` driven
by :class:`~lv_aeroelastic.core.simulation.Simulation`) costs 10-20 ms of Python per case.
Here every case the kernel models goes through the one compiled event kernel
(:mod:`lv_aeroelastic.core.event_kernel`: ExactSolver's algorithm across cases, one case per
``prange`` iteration): the paper's normalized mode as a one-mode vehicle (phi = M = 1,
F0 = w^2, so q = z, :func:`solve_columns`), vehicles with sensors, buffet and engines through
:mod:`.batch_vehicle`. This module routes the cases and assembles the answers of both
(:func:`assemble`, :func:`answer_dicts`), equal to the scalar path's to about 1e-12.

The regime entry and exit are sample times of the 50 Hz flight of core.case.make_flight
(constant_acceleration_pass, or a held ``duration_s``; zero-order hold, hysteresis as
:class:`~lv_aeroelastic.core.flow_state.Regime`), found before the kernel
(:func:`regime_times`). The limit cycle (Eq. 30) and the multiple-scales envelope at exit
(Eq. 25 inverted, Eq. 32 for z_cr = 0) are vectorized too: one
:class:`~lv_aeroelastic.core.analytic.Envelope` costs about 0.25 ms, more than a whole case
in the kernel.

:func:`supports` tells which cases the kernel runs; :func:`solve_batch` gives the others
(the linearized model, faults) to the scalar path.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit, prange
import numpy as np

from ..core.case import ANSWERS, check_after_exit, FLIGHT_RATE_HZ, flight_spec, G0, run_case
from ..core.event_kernel import KERNEL_LOCK as _KERNEL_LOCK, march, MAX_EVENTS
from ..core.flow_state import MACH_LIMITS
from ..core.kernel_cache import install
from ..errors import LvAeroelasticError

install()  # numba caches these kernels keyed by all their sources (kernel_cache)

ANSWER_KEYS = ANSWERS + ('status',)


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
    Answers of docs/sweeps.md for every case, in order: the kernel's cases at once, others scalar.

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
    """Answers of paper-mode cases (with their validated flights) through the kernel."""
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
    return answer_dicts(cases, a, a['regime'][:, 2])


COLUMNS = ('frequency_hz', 'damping_ratio', 'flow_lag_s', 'critical_deflection', 'hysteresis',
           'initial_displacement', 'initial_velocity', 'bias', 'mach_start', 'mach_rate',
           'count', 'after_exit_s', 'mach_min', 'mach_max', 'mach_hysteresis', 'aoa_flags',
           'y_s', 'r_start', 'omega')


def solve_columns(cols: np.ndarray) -> dict[str, np.ndarray]:
    """
    Run paper-mode cases given as the rows of ``cols`` (:data:`COLUMNS`, shape (19, n)).

    The mode is a one-mode vehicle in normalized units (vehicle_from_parameters: phi = M = 1,
    F0 = w^2, so q = z) marched by the one event kernel. Returns :func:`assemble`'s arrays
    and ``regime`` (entry, exit sample, entries: a case entered twice goes the scalar way).
    Shared by :func:`solve_batch` and the vectorized sweep path (sweep/bulk.py).
    """
    (f, zeta, lag, zcr, hyst, z0, v0, bias, mach_start, mach_rate, count, after, mach_min,
     mach_max, band, aoa_flags, y_s, r_start, omega) = cols
    aoa_flags = aoa_flags.astype(np.int64)
    regime, entered, left, times = regime_times(count, mach_start, mach_rate, mach_min,
                                                mach_max, band, (aoa_flags & 1) > 0,
                                                (aoa_flags & 2) > 0, after)
    n = f.size
    one = np.ones((n, 1))
    # the first input moves the biased thresholds (flow.aoa_deg starts at 0): a cut at t = 0
    cut0 = (bias != 0.0) & (times[:, 0] != 0.0)
    flow = np.column_stack((omega * omega, lag, zcr, hyst, bias))
    out = march(np.ones(n, dtype=np.int64), omega.reshape(n, 1), zeta.reshape(n, 1), one, one,
                z0.reshape(n, 1), v0.reshape(n, 1), flow, cut0, times, left)
    a = assemble(out, times, entered, y_s, r_start, f, zeta, lag, zcr)
    a['regime'] = regime
    return a


# --------------------------------------------------------------------------------------------
# the answers of every kernel case
# --------------------------------------------------------------------------------------------
def regime_times(count, mach_start, mach_rate, mach_min, mach_max, band, aoa_enter, aoa_stay,
                 after) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Each case's regime from its 50 Hz flight: (regime, entered, left, times).

    ``regime``: :func:`_regime_samples`' rows; ``times``: rows (t_in, t_split, t_end), the
    entry (NaN: never), the exit or else the flight's last sample, ``after`` seconds past it.
    """
    count = np.asarray(count).astype(np.int64)
    step = 1.0 / FLIGHT_RATE_HZ
    regime = _regime_samples(count, mach_start, mach_rate, mach_min, mach_max, band,
                             aoa_enter, aoa_stay, step)
    entered, left = regime[:, 0] >= 0, regime[:, 1] >= 0
    t_in = np.where(entered, regime[:, 0] * step, np.nan)
    t_split = np.where(left, regime[:, 1] * step, (count - 1) * step)
    return regime, entered, left, np.column_stack((t_in, t_split, t_split + after))


def assemble(out, times, entered, y_s, r_start, f, zeta, lag, zcr) -> dict[str, np.ndarray]:
    """
    core.case._answers as arrays (NaN where undefined) from the kernel's rows ``out``.

    y_f over the static deflection ``y_s`` is the normalized z; an amplitude before the first
    peak is ``r_start`` (hypot(z_ic, z_ic' / w) of the dominant mode, f, zeta). Returns the
    answers by name, ``entered`` and ``out``.
    """
    z_in, z_split, z_end = (np.abs(out[:, i]) / y_s for i in (0, 3, 6))
    r_in = np.where(np.isnan(out[:, 1]), r_start, out[:, 1] / y_s)
    amp_exit = np.where(np.isnan(out[:, 4]), r_start, out[:, 4] / y_s)
    peak_in = np.maximum(np.maximum(z_in, z_split), out[:, 2] / y_s)
    peak_after = np.maximum(z_end, out[:, 5] / y_s)
    time_in = np.where(entered, times[:, 1] - times[:, 0], 0.0)
    limit = limit_cycle_many(f, zeta, lag, zcr)
    with _KERNEL_LOCK:
        envelope = envelope_many(np.where(entered, r_in, 0.0), f, zeta, lag, zcr, time_in)
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = peak_in / limit
    return {'out': out, 'entered': entered, 'limit_cycle': limit,
            'time_in_regime_s': time_in, 'peak_in_regime': peak_in,
            'amplitude_at_exit': amp_exit, 'peak_after_exit': peak_after,
            'peak_over_limit_cycle': ratio, 'envelope_at_exit': envelope}


STATUS = {1.0: f'batch kernel: more than {MAX_EVENTS} events',
          2.0: 'batch kernel: buffet samples short'}
REGIME_ANSWERS = ('time_in_regime_s', 'peak_in_regime', 'amplitude_at_exit',
                  'peak_after_exit', 'peak_over_limit_cycle', 'envelope_at_exit')


def answer_dicts(cases: list[dict], a: dict, changes, columns=None) -> list[dict]:
    """
    Each case's answer dict from :func:`assemble`'s arrays ``a``, None where undefined.

    ``changes``: the regime changes (a case entered twice is the scalar path's to answer);
    ``columns[c]``: case c's further answers (each sensor's peak rate, each load channel's
    peak) as (name, column of the kernel's row).
    """
    out, entered = a['out'], a['entered']
    answers = []
    for c in range(len(cases)):
        if changes[c] > 2:
            answers.append(_scalar_answers(cases[c]))   # entered twice: the scalar path says so
            continue
        answer = dict.fromkeys(ANSWERS)
        answer.update(time_in_regime_s=0.0, limit_cycle=_optional(a['limit_cycle'][c]),
                      status='ok')
        for name, column in (columns[c] if columns is not None else ()):
            answer[name] = float(out[c, column])
        if out[c, 8] != 0.0:
            answer['status'] = STATUS.get(float(out[c, 8]), 'batch kernel: failed')
        elif entered[c]:
            answer.update({key: float(a[key][c]) for key in REGIME_ANSWERS})
            answer['peak_over_limit_cycle'] = _optional(a['peak_over_limit_cycle'][c])
        answers.append(answer)
    return answers
