# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The schedule as a source of the event kernel's events (docs/model.md 11).

:class:`~lv_aeroelastic.core.schedule.ScheduleClock`'s arithmetic, compiled: the update
interval holding t (the grid ``k / update_rate_hz`` cut by the row times, held before the
first row and after the last), its values at the interval's midpoint in flight time
(:meth:`~lv_aeroelastic.core.schedule.Schedule.at_one`: np.interp's own operations, so the
same bits), and from them the modal constants the kernel marches with, as the scalar solver's
ModalSystem and :meth:`~lv_aeroelastic.core.engines.Engine.modal_coefficients` compute them.

:func:`schedule_arrays` lays every case's schedule out as rows of one value table, with the
columns the kernel reads (each mode's frequency, damping, mass, fairing shape, each sensor's
slope, each engine's shape, slope and thrust; an unscheduled value is its constant on every
row); :func:`locate` sets a case's constants from it at t and returns the next update time.
"""

import math

from numba import njit
import numpy as np

from .kernel_cache import install
from .schedule import mode_column, thrust_column

install()  # numba caches these kernels keyed by all their sources (kernel_cache)


def _layout(vehicle, width: int, n_sens: int, n_eng: int) -> tuple:
    """
    Where each column of a case's value table comes from: (source, constants).

    The columns are blocks of ``width`` (one a mode, as ScheduleClock.per_mode maps a mode's
    key to its column, padded with ones: a mass of 1 divides nothing by zero): frequency,
    damping, mass, the fairing's shape, each sensor's slope, each engine's shape and slope;
    then each engine's thrust. ``source[j]``: the schedule's column of table column j, or -1
    for a constant; ``constants``: per constant column (j, mode or engine index, key,
    station), the value :func:`_constants` reads from the case's vehicle.
    """
    index = {name: k for k, name in enumerate(vehicle.schedule.names)}
    source, constants = [], []

    def block(key, station=None):
        for i in range(width):
            mode = vehicle.modes[i] if key is not None and i < len(vehicle.modes) else None
            path = None if mode is None else mode_column(mode.name, key, station)
            source.append(index.get(path, -1))
            if source[-1] < 0:
                constants.append((len(source) - 1, i if mode is not None else -1, key,
                                  station))
    sensors, engines = list(vehicle.sensors), list(vehicle.engines)
    for key in ('frequency_hz', 'damping_ratio', 'generalized_mass_kg'):
        block(key)
    block('shape', vehicle.fairing_station)
    for k in range(n_sens):
        block('slope', sensors[k].name) if k < len(sensors) else block(None)
    for key in ('shape', 'slope'):
        for k in range(n_eng):
            block(key, engines[k].station) if k < len(engines) else block(None)
    for k in range(n_eng):
        name = engines[k].name if k < len(engines) else None
        source.append(index.get(thrust_column(name), -1))
        if source[-1] < 0:
            constants.append((len(source) - 1, k if name is not None else -1, 'thrust_n',
                              None))
    return np.array(source, dtype=np.int64), constants


def _constants(vehicle, constants) -> list[float]:
    """Return the values of a case's unscheduled columns (:func:`_layout`'s ``constants``)."""
    out = []
    for _, i, key, station in constants:
        if i < 0:
            out.append(0.0 if key == 'thrust_n' else 1.0)
        elif key == 'thrust_n':
            out.append(float(vehicle.engines[i].thrust_n))
        elif station is None:
            out.append(float(getattr(vehicle.modes[i], key)))
        else:
            out.append(float(getattr(vehicle.modes[i], key)[station]))
    return out


def _structure(vehicle) -> tuple:
    """Return what :func:`_layout` depends on (the cases of one sweep share it)."""
    return (vehicle.schedule.names, tuple(m.name for m in vehicle.modes),
            vehicle.fairing_station, tuple(s.name for s in vehicle.sensors),
            tuple((e.name, e.station) for e in vehicle.engines))


def schedule_arrays(vehicles, params, width: int, n_sens: int, n_eng: int) -> tuple:
    """
    Return the kernel's schedule arrays of many cases (solve_all's ``schedules``).

    (rate, offset, thrust_scale, row_off, time_s, rows, values, slopes, engine): case c's
    ``update_rate_hz`` (0: no schedule), ``flight_time_offset_s`` and ``thrust_scale``; its
    rows ``row_off[c]:row_off[c + 1]`` of the flight times ``time_s``, the same minus the
    offset (ScheduleClock's run times), the value table (:func:`_layout`'s columns) and its
    slopes per row pair (Schedule's ``(v_j+1 - v_j) / (tau_j+1 - tau_j)``, 0 on the last
    row); ``engine[c, e]`` = (l m, I) of engine e (the inertial terms of
    Engine.modal_coefficients).
    """
    n = len(vehicles)
    q = 4 * width + n_sens * width + 2 * n_eng * width + n_eng
    rate, offset, scale = np.zeros(n), np.zeros(n), np.ones(n)
    engine = np.zeros((n, max(n_eng, 1), 2))
    offsets, times, tables = [0], [], []
    layouts = {}
    for c, (vehicle, p) in enumerate(zip(vehicles, params)):
        for e, eng in enumerate(vehicle.engines):
            engine[c, e] = eng.mass_moment, eng.inertia_kg_m2
        schedule = vehicle.schedule
        if schedule is None:
            offsets.append(offsets[-1])
            continue
        rate[c], offset[c] = schedule.update_rate_hz, float(p.flight_time_offset_s)
        scale[c] = float(p.thrust_scale)
        key = _structure(vehicle)
        if key not in layouts:
            layouts[key] = _layout(vehicle, width, n_sens, n_eng)
        source, constants = layouts[key]
        _, values = schedule.arrays()
        table = values[:, source] if values.shape[1] else np.empty((values.shape[0], q))
        if constants:
            table[:, [j for j, *_ in constants]] = _constants(vehicle, constants)
        times.append(np.asarray(schedule.time_s, dtype=float))
        tables.append(table)
        offsets.append(offsets[-1] + table.shape[0])
    row_off = np.array(offsets, dtype=np.int64)
    time_s = np.concatenate(times) if times else np.zeros(0)
    rows = time_s - np.repeat(offset, np.diff(row_off))
    values = np.concatenate(tables) if tables else np.zeros((0, q))
    slopes = np.zeros_like(values)
    with np.errstate(divide='ignore', invalid='ignore'):    # the pairs across two cases
        slopes[:-1] = (values[1:] - values[:-1]) / np.diff(time_s)[:, None]
        slopes[row_off[1:][np.diff(row_off) > 0] - 1] = 0.0    # each case's last row
    return (rate, offset, scale, row_off, time_s, rows, values, slopes, engine)


@njit(cache=True, _nrt=False)
def _after(a, x):
    """bisect.bisect_right: the number of a's (sorted) entries at or below x."""
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True, _nrt=False)
def _interval(t, rate, rows):
    """ScheduleClock.interval: (start, end) of the update interval holding t (t0 = 0)."""
    r_n = rows.size
    if t < rows[0]:
        return -math.inf, rows[0]
    if t >= rows[r_n - 1]:
        return rows[r_n - 1], math.inf
    k = math.floor(t * rate + 1e-9)
    start, end = k / rate, (k + 1.0) / rate
    r = _after(rows, t)    # rows[r - 1] <= t < rows[r]
    return max(start, rows[r - 1]), min(end, rows[r])


@njit(cache=True, _nrt=False)
def locate(t, rate, offset, thrust_scale, time_s, rows, values, slopes, engine, width, n,
           n_s, n_e, sv, omega, zeta, gain, phi, s_slope, ce, ke):
    """
    Set the constants in force at t from the value table; return the next update time.

    ScheduleClock.locate (the midpoint of the interval in flight time, the ends held), then
    ModalSystem's omega = 2 pi f, zeta, g = phi / M, the sensors' slopes and each engine's
    c = phi(x_e) T / M, k = (phi(x_e) l m - phi'(x_e) I) / M with T = thrust_n thrust_scale.
    """
    start, end = _interval(t, rate, rows)
    if math.isinf(start):
        tau = rows[0]
    elif math.isinf(end):
        tau = rows[rows.size - 1]
    else:
        tau = 0.5 * (start + end)
    x = tau + offset
    last = time_s.size - 1
    j = _after(time_s, x) - 1
    for col in range(sv.size):
        if x >= time_s[last]:
            sv[col] = values[last, col]
        elif j < 0:
            sv[col] = values[0, col]
        else:
            sv[col] = slopes[j, col] * (x - time_s[j]) + values[j, col]
    for i in range(n):
        omega[i] = 2.0 * math.pi * sv[i]
        zeta[i] = sv[width + i]
        phi[i] = sv[3 * width + i]
        gain[i] = phi[i] / sv[2 * width + i]
        for k in range(n_s):
            s_slope[k, i] = sv[(4 + k) * width + i]
    n_sens, n_eng = s_slope.shape[0], ce.shape[0]
    for e in range(n_e):
        thrust = sv[(4 + n_sens + 2 * n_eng) * width + e] * thrust_scale
        for i in range(n):
            shape = sv[(4 + n_sens + e) * width + i]
            slope = sv[(4 + n_sens + n_eng + e) * width + i]
            mass = sv[2 * width + i]
            ce[e, i] = shape * thrust / mass
            ke[e, i] = (shape * engine[e, 0] - slope * engine[e, 1]) / mass
    return end


@njit(cache=True)
def start_modes(n_modes, omega, zeta, gain, phi, s_slope, ce, ke, schedules):
    """
    Set each scheduled case's rows of omega .. ke (solve_all's) to the values in force at 0.

    What ExactSolver.reset starts from (the start amplitude of the answers is taken with
    them); the cases without a schedule keep their rows.
    """
    rate, offset, scale, row_off, time_s, rows, values, slopes, engine = schedules
    width = omega.shape[1]
    sv = np.zeros(max(values.shape[1], 1))
    for c in range(n_modes.size):
        if rate[c] > 0.0:
            a, b = row_off[c], row_off[c + 1]
            locate(0.0, rate[c], offset[c], scale[c], time_s[a:b], rows[a:b], values[a:b],
                   slopes[a:b], engine[c], width, n_modes[c], s_slope.shape[1], ce.shape[1],
                   sv, omega[c], zeta[c], gain[c], phi[c], s_slope[c], ce[c], ke[c])


__all__ = ['locate', 'schedule_arrays', 'start_modes']
