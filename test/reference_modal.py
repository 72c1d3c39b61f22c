# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
An independent solution of docs/model.md section 7 (several bending modes) with scipy's solve_ivp.

It shares no code with lv_aeroelastic (which it does not import): the state is
(q_1..q_N, q'_1..q'_N, xi_A, xi_B), the modal equations

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = phi_i(x_f) (F0 xi(t) + b(t)) / M_i,   xi = xi_A + xi_B

(Eq. 1 of the paper per mode, in physical units) are integrated with DOP853, and the side forces
are ODE states moving at 1/dt_lag toward their targets (docs/model.md section 2). Threshold
crossings of the fairing deflection y_f = sum_i phi_i(x_f) q_i and ramp ends are terminal events
after which the integration restarts with the new targets; the optional piecewise-linear external
force b(t) (docs/model.md section 8, buffet) has a kink at every sample time, so the integration
also restarts there. The coupling is active throughout (no Mach regime, docs/model.md section 3 is
not modelled).

``vehicle`` is the mapping of the YAML vehicle file (docs/vehicle_file.md). Keys it may leave
out default to: generalized_mass_kg 1, initial_displacement 0, initial_velocity 0, hysteresis_m 0,
sensors none. Sensor keys other than ``name`` (noise, frame, rate) are accepted and ignored here:
the reference gives the bending contribution before noise.

A vehicle mapping's ``schedule:`` (docs/model.md section 11, docs/vehicle_file.md) makes the
modal data functions of the flight time tau = t + flight_time_offset_s, interpolated continuously
(np.interp over the rows, held at the ends; ``update_rate_hz`` is ignored), which the frozen-time
linear time-varying model

    q_i'' + 2 zeta_i(tau) w_i(tau) q_i' + w_i(tau)^2 q_i = phi_i(x_f, tau) F(t) / M_i(tau)

integrates with q and q' continuous; the thresholds act on y_f = sum_i phi_i(x_f, tau) q_i, the
sensors read the scheduled shapes and slopes at tau (no d phi / d tau terms), and the integration
restarts at every row time (the coefficients have a kink there). A key the schedule leaves out
keeps the mode's constant. The reference has no engines: a schedule of thrust is refused, and so
is ``schedule: {file: ...}`` (it reads the inline mapping only).

Initial condition (docs/model.md section 2, as test/reference_solution.py reads it): side A starts
changed when y_f(0) >= y_cr, side B when y_f(0) < -y_cr; a changed side starts with its force fully
developed, except side A exactly on its threshold (y_f(0) == y_cr, e.g. exact rest with y_cr = 0),
whose force ramps in from 0. A threshold touched at t = 0 by the start itself is not a toggle (so
exact rest with y_cr = 0 locks after the first ramp, as in the one-mode reference).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

_TWO_PI = 2.0 * math.pi

#: One mode, exactly the paper example in normalized form (docs/model.md section 6): f = 2 Hz,
#: zeta = 1 %, dt_lag = 10 ms, M = 1, phi(x_f) = 1 and F0 = w^2, so y_s = 1, z = y_f,
#: y_cr = z_cr = 0.5 and q(0) = z_ic = 1.
PAPER_MODE = {
    'fairing_station': 'fairing',
    'flow': {'force_n': (_TWO_PI * 2.0) ** 2, 'critical_deflection_m': 0.5,
             'flow_lag_s': 0.01, 'hysteresis_m': 0.0},
    'modes': [{'name': 'bending_1', 'frequency_hz': 2.0, 'damping_ratio': 0.01,
               'generalized_mass_kg': 1.0, 'shape': {'fairing': 1.0}, 'slope': {'fairing': 0.0},
               'initial_displacement': 1.0, 'initial_velocity': 0.0}],
    'sensors': [],
}

#: A plausible (illustrative, not any real vehicle's) two-mode vehicle: shapes normalized to 1 at
#: the fairing for mode 1, generalized masses of a medium launcher (some 10 t modal mass), F0 of a
#: few kN, giving y_s = 4.2 mm (mode 1 carries 94 % of it); y_cr = 2 mm (z_cr = 0.48) and
#: q_1(0) = 4 mm (z_ic = 0.95), close to the paper example. Slopes (1/m) are of the order of
#: phi / (L / pi) for a vehicle some 40 m long.
TWO_MODE = {
    'fairing_station': 'fairing',
    'flow': {'force_n': 4000.0, 'critical_deflection_m': 0.002,
             'flow_lag_s': 0.01, 'hysteresis_m': 0.0},
    'modes': [
        {'name': 'bending_1', 'frequency_hz': 1.8, 'damping_ratio': 0.01,
         'generalized_mass_kg': 8000.0,
         'shape': {'fairing': 1.0, 'imu_fwd': 0.85, 'imu_aft': -0.55},
         'slope': {'fairing': 0.065, 'imu_fwd': 0.07, 'imu_aft': 0.09},
         'initial_displacement': 0.004, 'initial_velocity': 0.0},
        {'name': 'bending_2', 'frequency_hz': 5.2, 'damping_ratio': 0.015,
         'generalized_mass_kg': 5000.0,
         'shape': {'fairing': 0.6, 'imu_fwd': 0.3, 'imu_aft': 0.8},
         'slope': {'fairing': -0.15, 'imu_fwd': -0.2, 'imu_aft': 0.3},
         'initial_displacement': 0.0, 'initial_velocity': 0.0},
    ],
    'sensors': [{'name': 'imu_fwd', 'frame_id': 'imu_fwd_link', 'rate_hz': 400},
                {'name': 'imu_aft', 'frame_id': 'imu_aft_link', 'rate_hz': 400}],
}

#: The second mode has the larger static participation phi^2 / (M w^2) at the fairing
#: (1.25e-3 against 1.01e-3 m/N, 55 % of y_s = 4.5 mm); the start is in the second mode only.
SECOND_MODE_HEAVY = {
    'fairing_station': 'fairing',
    'flow': {'force_n': 2.0, 'critical_deflection_m': 0.0018,
             'flow_lag_s': 0.01, 'hysteresis_m': 0.0},
    'modes': [
        {'name': 'bending_1', 'frequency_hz': 2.0, 'damping_ratio': 0.01,
         'shape': {'fairing': 0.4, 'imu': 0.3}, 'slope': {'fairing': 0.02, 'imu': 0.03}},
        {'name': 'bending_2', 'frequency_hz': 4.5, 'damping_ratio': 0.01,
         'shape': {'fairing': 1.0, 'imu': -0.5}, 'slope': {'fairing': -0.1, 'imu': 0.12},
         'initial_displacement': 0.004},
    ],
    'sensors': [{'name': 'imu'}],
}


class _Vehicle:
    """The vehicle mapping as arrays (one entry per mode), with the file's defaults applied."""

    def __init__(self, vehicle):
        def number(where, value, low=-math.inf, high=math.inf, low_open=False):
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f'{where} = {value!r}: must be a number') from None
            ok = math.isfinite(value) and (value > low if low_open else value >= low)
            if not ok or value > high:
                side = '(' if low_open else '['
                raise ValueError(f'{where} = {value!r}: allowed {side}{low}, {high}]')
            return value

        def need(mapping, key, where):
            if key not in mapping:
                raise ValueError(f'{where}: missing key {key!r}')
            return mapping[key]

        self.station = str(need(vehicle, 'fairing_station', 'vehicle'))
        flow = need(vehicle, 'flow', 'vehicle')
        self.force = number('flow.force_n', need(flow, 'force_n', 'flow'), 0.0)
        self.y_cr = number('flow.critical_deflection_m',
                           need(flow, 'critical_deflection_m', 'flow'), 0.0)
        self.lag = number('flow.flow_lag_s', need(flow, 'flow_lag_s', 'flow'), 0.0, low_open=True)
        self.h = number('flow.hysteresis_m', flow.get('hysteresis_m', 0.0), 0.0)
        modes = need(vehicle, 'modes', 'vehicle')
        if not modes:
            raise ValueError('vehicle.modes: at least one mode is needed')
        sensors = vehicle.get('sensors') or []
        self.names = [str(need(m, 'name', f'modes[{i}]')) for i, m in enumerate(modes)]
        self.sensor_names = [str(need(s, 'name', f'sensors[{i}]')) for i, s in enumerate(sensors)]
        f, zeta, mass, phi_f, q0, v0 = ([] for _ in range(6))
        shape = {s: [] for s in self.sensor_names}
        slope = {s: [] for s in self.sensor_names}
        for i, m in enumerate(modes):
            where = f'modes[{i}] ({self.names[i]})'
            f.append(number(f'{where}.frequency_hz', need(m, 'frequency_hz', where), 0.0,
                            low_open=True))
            zeta.append(number(f'{where}.damping_ratio', need(m, 'damping_ratio', where),
                               0.0, 1.0 - 1e-12))
            mass.append(number(f'{where}.generalized_mass_kg', m.get('generalized_mass_kg', 1.0),
                               0.0, low_open=True))
            q0.append(number(f'{where}.initial_displacement', m.get('initial_displacement', 0.0)))
            v0.append(number(f'{where}.initial_velocity', m.get('initial_velocity', 0.0)))
            m_shape, m_slope = need(m, 'shape', where), m.get('slope') or {}
            phi_f.append(number(f'{where}.shape.{self.station}',
                                need(m_shape, self.station, f'{where}.shape')))
            for s in self.sensor_names:
                shape[s].append(number(f'{where}.shape.{s}', need(m_shape, s, f'{where}.shape')))
                slope[s].append(number(f'{where}.slope.{s}', need(m_slope, s, f'{where}.slope')))
        self.f_hz = np.array(f)
        self.w = _TWO_PI * self.f_hz
        self.zeta = np.array(zeta)
        self.mass = np.array(mass)
        self.phi_f = np.array(phi_f)
        self.q0, self.v0 = np.array(q0), np.array(v0)
        self.shape = {s: np.array(v) for s, v in shape.items()}
        self.slope = {s: np.array(v) for s, v in slope.items()}
        # modal influence of one newton at the fairing: phi_i(x_f) / M_i
        self.gain = self.phi_f / self.mass
        self.schedule = None
        if vehicle.get('schedule') is not None:
            self.schedule = self._schedule(vehicle['schedule'], modes, number)

    def _schedule(self, data, modes, number):
        """Return the schedule's rows: 'time_s' (R,) and per quantity an (R, N) array."""
        where = 'schedule'
        if not isinstance(data, dict):
            raise ValueError(f'{where} = {data!r}: must be a mapping'[:200])
        if 'file' in data:
            raise ValueError(f'{where}.file: the reference reads an inline schedule only (put '
                             'the CSV columns into the mapping)')
        unknown = sorted(set(map(str, data)) - {'time_s', 'update_rate_hz', 'modes', 'engines'})
        if unknown:
            raise ValueError(f'{where}: unknown key {unknown[0]!r}')
        if data.get('engines'):
            raise ValueError(f'{where}.engines: the reference has no engines, so it refuses a '
                             'schedule of thrust (remove schedule.engines)')
        if 'time_s' not in data:
            raise ValueError(f"{where}: missing key 'time_s'")

        def column(key, values, size=None, low=-math.inf, high=math.inf, low_open=False):
            if isinstance(values, (str, bytes, dict)) or not hasattr(values, '__iter__'):
                raise ValueError(f'{where}.{key} = {values!r}: must be a list of numbers'[:200])
            out = np.array([number(f'{where}.{key}[{r}]', x, low, high, low_open)
                            for r, x in enumerate(values)], dtype=float)
            if size is not None and out.size != size:
                raise ValueError(f'{where}.{key}: {out.size} values, time_s has {size}')
            return out

        rows = column('time_s', data['time_s'])
        if rows.size == 0:
            raise ValueError(f'{where}.time_s: at least one row is needed')
        if np.any(np.diff(rows) <= 0.0):
            raise ValueError(f'{where}.time_s: must increase strictly')
        # every quantity starts as the mode's constant on every row; the schedule overwrites
        table = {
            'frequency_hz': np.tile(self.f_hz, (rows.size, 1)),
            'damping_ratio': np.tile(self.zeta, (rows.size, 1)),
            'generalized_mass_kg': np.tile(self.mass, (rows.size, 1)),
            'phi_f': np.tile(self.phi_f, (rows.size, 1)),
        }
        shape = {s: np.tile(self.shape[s], (rows.size, 1)) for s in self.sensor_names}
        slope = {s: np.tile(self.slope[s], (rows.size, 1)) for s in self.sensor_names}
        # (low, high, low open): the constants' ranges above
        ranges = {'frequency_hz': (0.0, math.inf, True),
                  'damping_ratio': (0.0, 1.0 - 1e-12, False),
                  'generalized_mass_kg': (0.0, math.inf, True)}
        scheduled = data.get('modes') or {}
        if not isinstance(scheduled, dict):
            raise ValueError(f'{where}.modes = {scheduled!r}: must be a mapping'[:200])
        for name, entry in scheduled.items():
            if str(name) not in self.names:
                raise ValueError(f'{where}.modes.{name}: no such mode (modes: '
                                 f'{", ".join(self.names)})')
            i = self.names.index(str(name))
            if not isinstance(entry, dict):
                raise ValueError(f'{where}.modes.{name} = {entry!r}: must be a mapping'[:200])
            for key, values in entry.items():
                key = str(key)
                if key in ranges:
                    low, high, low_open = ranges[key]
                    table[key][:, i] = column(f'modes.{name}.{key}', values, rows.size, low,
                                              high, low_open)
                elif key in ('shape', 'slope'):
                    known = modes[i].get(key) or {}
                    if not isinstance(values, dict):
                        raise ValueError(f'{where}.modes.{name}.{key} = {values!r}: must be a '
                                         'mapping of stations'[:200])
                    for station, station_values in values.items():
                        station = str(station)
                        if station not in known:
                            raise ValueError(f'{where}.modes.{name}.{key}.{station}: the mode has '
                                             f'no {key} at this station')
                        col = column(f'modes.{name}.{key}.{station}', station_values,
                                     rows.size)
                        if key == 'shape' and station == self.station:
                            table['phi_f'][:, i] = col
                        if station in self.sensor_names:
                            (shape if key == 'shape' else slope)[station][:, i] = col
                else:
                    raise ValueError(f'{where}.modes.{name}: unknown key {key!r}')
        return {'time_s': rows, **table, 'shape': shape, 'slope': slope}

    def at(self, tau):
        """
        Return the schedule's values at flight time(s) tau (np.interp, held at the ends).

        A dict of arrays of shape tau.shape + (N,): 'frequency_hz', 'damping_ratio',
        'generalized_mass_kg', 'phi_f', and 'shape' and 'slope' mapping each sensor to one.
        """
        tau = np.asarray(tau, dtype=float)
        rows = self.schedule['time_s']

        def interp(values):
            return np.stack([np.interp(tau, rows, values[:, i]) for i in range(values.shape[1])],
                            axis=-1)

        out = {k: interp(self.schedule[k]) for k in
               ('frequency_hz', 'damping_ratio', 'generalized_mass_kg', 'phi_f')}
        out['shape'] = {s: interp(a) for s, a in self.schedule['shape'].items()}
        out['slope'] = {s: interp(a) for s, a in self.schedule['slope'].items()}
        return out


def static_deflection(vehicle):
    """y_s = sum_i phi_i(x_f)^2 F0 / (M_i w_i^2) (m), docs/model.md section 7's normalization."""
    v = _Vehicle(vehicle)
    return float(np.sum(v.phi_f ** 2 * v.force / (v.mass * v.w ** 2)))


class _Buffet:
    """b(t): sample values at times k / rate, linear in between (a kink at every sample)."""

    def __init__(self, buffet, t_end):
        rate, values = buffet
        self.rate = float(rate)
        self.values = np.asarray(values, dtype=float)
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise ValueError(f'buffet rate = {rate!r}: allowed (0, inf)')
        if self.values.ndim != 1 or not np.all(np.isfinite(self.values)):
            raise ValueError('buffet values: must be a 1-D array of finite numbers')
        covered = (self.values.size - 1) / self.rate
        if covered < t_end - 1e-12:
            raise ValueError(f'buffet values cover [0, {covered}] s: t_end = {t_end} needs '
                             f'at least {math.ceil(t_end * self.rate - 1e-9) + 1} samples')

    def knot(self, k):
        return k / self.rate

    def segment(self, t):
        """Index k of the sample interval [k / rate, (k + 1) / rate) holding t."""
        k = int(math.floor(t * self.rate))
        # k / rate is not exactly t * rate's floor in floating point: settle on the knots
        while k > 0 and self.knot(k) > t:
            k -= 1
        while self.knot(k + 1) <= t:
            k += 1
        return min(k, self.values.size - 2)

    def linear(self, k):
        """(b at the knot k, slope) of interval k."""
        b0 = self.values[k]
        return b0, (self.values[k + 1] - b0) * self.rate

    def __call__(self, t):
        return np.interp(t, np.arange(self.values.size) / self.rate, self.values)


def _event(fun, level, direction):
    """Return a terminal solve_ivp event: fun(time, state) crossing level in direction."""
    def event(time, s):
        return fun(time, s) - level
    event.terminal, event.direction = True, direction
    return event


def _piece(rows_t, table, t):
    """
    Return (t_k, values at t_k, slopes in t, t_next) of the linear piece of table holding t.

    ``table`` (R, K) holds the schedule's values at the row times ``rows_t`` (in t, R >= 1);
    before the first row and from the last one the values are held (slope 0). t_next is the
    next row time after t (the next kink), inf on the last piece.
    """
    if t < rows_t[0]:
        return t, table[0], np.zeros(table.shape[1]), float(rows_t[0])
    if t >= rows_t[-1]:
        return t, table[-1], np.zeros(table.shape[1]), math.inf
    k = int(np.searchsorted(rows_t, t, side='right')) - 1
    t_k, t_next = float(rows_t[k]), float(rows_t[k + 1])
    return t_k, table[k], (table[k + 1] - table[k]) / (t_next - t_k), t_next


def _dynamics(d, n):
    """(phi_f / M, 2 zeta w, w^2, phi_f) from the stacked values d = (f, zeta, M, phi_f)."""
    f, zeta, mass, phi = d[:n], d[n:2 * n], d[2 * n:3 * n], d[3 * n:]
    w = _TWO_PI * f
    return phi / mass, 2.0 * zeta * w, w ** 2, phi


def reference_modal(vehicle, t_end, times=None, buffet=None, rtol=1e-11, atol_rel=1e-12,
                    method='DOP853', force_scale=None, flight_time_offset_s=0.0):
    """
    Integrate the N-mode model of docs/model.md section 7 over [0, t_end] with the coupling active.

    times: output times in [0, t_end] (default 1 kHz). buffet: optional (rate_hz, values_n), an
    external force at the fairing station with the value values_n[k] at t = k / rate_hz, linear
    in between; it must cover [0, t_end]. force_scale: optional (times_s, values), the factor
    qbar / qbar_ref (docs/model.md 11) held from each time (1 before the first) that multiplies
    the whole aerodynamic force F0 xi + b; its times are run times t, like ``times``.
    flight_time_offset_s: the flight time at t = 0, tau = t + flight_time_offset_s, at which a
    vehicle's ``schedule:`` is read (ignored without one). atol is atol_rel times each
    coordinate's scale (the larger of its static deflection under F0 and under max |b|, and its
    initial amplitude; with a schedule, the largest static deflection at the run's first and last
    flight times and the rows between, and velocities scaled by the lowest w there).

    Returns a dict of arrays over ``time_s``: 'fairing_deflection_m' (y_f), 'q', 'qdot', 'qddot'
    (n x N; q'' from the modal equation, not differenced), 'force' (xi), 'xi_a', 'xi_b',
    'external_force_n' (b), per sensor s 'rotation_<s>', 'rate_<s>' and 'accel_<s>'; and
    'events', a list of (t, kind) with kind in 'a_changes', 'a_reverts', 'b_changes',
    'b_reverts', 'a_ramp_end', 'b_ramp_end'; 'static_deflection_m' (y_s) and 'mode_names'.
    With a schedule the same keys: y_f = sum_i phi_i(x_f, tau) q_i, q'' from the modal equation
    with the coefficients at tau, rotation_<s> = sum_i phi_i'(s, tau) q_i, rate_<s> =
    sum_i phi_i'(s, tau) q_i' and accel_<s> = sum_i phi_i(s, tau) q_i'' (the frozen-time
    readings, without d phi / d tau terms), and y_s the one at the first flight time.
    """
    v = _Vehicle(vehicle)
    n = v.w.size
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > 0.0):
        raise ValueError(f't_end = {t_end!r}: allowed (0, inf)')
    if times is None:
        times = np.arange(int(math.floor(t_end * 1000.0 + 1e-9)) + 1) / 1000.0
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or np.any(np.diff(times) < 0) or (times.size and (
            times[0] < 0.0 or times[-1] > t_end)):
        raise ValueError(f'times: must be ascending within [0, {t_end}]')
    forcing = None if buffet is None else _Buffet(buffet, t_end)
    offset = float(flight_time_offset_s)
    if not math.isfinite(offset):
        raise ValueError(f'flight_time_offset_s = {flight_time_offset_s!r}: must be finite')
    sched = v.schedule

    # tolerance scale of each coordinate (docs/model.md: deflections can be millimetres)
    b_max = 0.0 if forcing is None else float(np.max(np.abs(forcing.values)))
    if sched is None:
        static = np.abs(v.gain) * max(v.force, b_max) / v.w ** 2
        scale = np.maximum.reduce([static, np.abs(v.q0), np.abs(v.v0) / v.w])
        w_low, w_high = v.w, v.w.max()
    else:
        # the values are linear between rows: their extremes over the run are at its ends or at
        # a row (the static deflection's nearly so)
        tau = sched['time_s']
        tau = np.concatenate([[offset, offset + t_end],
                              tau[(tau > offset) & (tau < offset + t_end)]])
        at = v.at(tau)
        w_at = _TWO_PI * at['frequency_hz']
        static = np.max(np.abs(at['phi_f'] / at['generalized_mass_kg'])
                        * max(v.force, b_max) / w_at ** 2, axis=0)
        scale = np.maximum.reduce([static, np.abs(v.q0), np.abs(v.v0) / w_at[0]])
        w_low, w_high = np.min(w_at, axis=0), w_at.max()
        # the stacked (f, zeta, M, phi_f) at the rows, and the row times in run time
        table = np.concatenate([sched['frequency_hz'], sched['damping_ratio'],
                                sched['generalized_mass_kg'], sched['phi_f']], axis=1)
        rows_t = sched['time_s'] - offset
    scale = np.where(scale > 0.0, scale, 1.0)
    atol = np.concatenate([scale, scale * w_low, [1.0, 1.0]]) * atol_rel
    # DOP853 finds events only from sign changes at its step ends: keep >= 32 steps a period
    # of the highest mode so that a grazing double crossing near a peak is not stepped over
    max_step = 1.0 / (32.0 * w_high / _TWO_PI)

    phi_f = v.phi_f

    def y_f(_, s):
        return float(phi_f @ s[:n])

    if sched is None:
        y0 = float(phi_f @ v.q0)
    else:
        # phi(x_f, tau) at t = 0 as the integration's coefficients have it
        t_k, d_k, slope_k, _ = _piece(rows_t, table, 0.0)
        y0 = float(_dynamics(d_k + (0.0 - t_k) * slope_k, n)[3] @ v.q0)
    a_changed = y0 >= v.y_cr
    b_changed = y0 < -v.y_cr
    xa = -1.0 if a_changed and y0 != v.y_cr else 0.0
    xb = 1.0 if b_changed else 0.0
    if y0 == 0.0 and v.y_cr == 0.0 and not np.any(v.v0):
        # exact rest at y_cr = 0, the project's resolution (docs/model.md section 2, Hopf case):
        # side A's force starts fully developed, y_f leaves rest downwards, so at 0+ side A
        # has reverted and side B changed; the forces ramp from (-1, 0) toward (0, +1)
        a_changed, b_changed, xa, xb = False, True, -1.0, 0.0
    t = 0.0
    state = np.concatenate([v.q0, v.v0, [xa, xb]])
    out = np.empty((times.size, state.size))
    filled = 0
    ignore = set()
    events_log = []
    w2, c = v.w ** 2, 2.0 * v.zeta * v.w
    s_times, s_values = ([], []) if force_scale is None else (
        [float(x) for x in force_scale[0]], [float(x) for x in force_scale[1]])
    while t < t_end:
        if forcing is None:
            t_seg, b0, b1, t_b = t_end, 0.0, 0.0, 0.0
        else:
            k = forcing.segment(t)
            t_b = forcing.knot(k)
            t_seg = min(forcing.knot(k + 1), t_end)
            b0, b1 = forcing.linear(k)
        held = [j for j, ts in enumerate(s_times) if ts <= t]
        gain_s = s_values[held[-1]] if held else 1.0
        later = [ts for ts in s_times if ts > t]
        if later:
            t_seg = min(t_seg, later[0])   # the force jumps there: integrate up to it
        ta, tb = (-1.0 if a_changed else 0.0), (1.0 if b_changed else 0.0)
        ra = 0.0 if state[-2] == ta else math.copysign(1.0 / v.lag, ta - state[-2])
        rb = 0.0 if state[-1] == tb else math.copysign(1.0 / v.lag, tb - state[-1])

        if sched is None:
            def rhs(time, s, ra=ra, rb=rb, b0=b0, b1=b1, t_b=t_b, gain_s=gain_s):
                force = gain_s * (v.force * (s[-2] + s[-1]) + b0 + b1 * (time - t_b))
                acc = v.gain * force - c * s[n:2 * n] - w2 * s[:n]
                return np.concatenate([s[n:2 * n], acc, [ra, rb]])

            fairing = y_f
        else:
            # the coefficients are linear in t up to the next row (a kink): integrate up to it
            t_k, d_k, slope_k, t_row = _piece(rows_t, table, t)
            t_seg = min(t_seg, t_row)

            def rhs(time, s, ra=ra, rb=rb, b0=b0, b1=b1, t_b=t_b, gain_s=gain_s, t_k=t_k,
                    d_k=d_k, slope_k=slope_k):
                gain_t, c_t, w2_t, _ = _dynamics(d_k + (time - t_k) * slope_k, n)
                force = gain_s * (v.force * (s[-2] + s[-1]) + b0 + b1 * (time - t_b))
                acc = gain_t * force - c_t * s[n:2 * n] - w2_t * s[:n]
                return np.concatenate([s[n:2 * n], acc, [ra, rb]])

            def fairing(time, s, t_k=t_k, phi_k=d_k[3 * n:], slope_k=slope_k[3 * n:]):
                # y_f with phi(x_f, tau): the threshold events cross the scheduled deflection
                return float((phi_k + (time - t_k) * slope_k) @ s[:n])

        level_a = v.y_cr - v.h if a_changed else v.y_cr
        level_b = -v.y_cr + v.h if b_changed else -v.y_cr
        thresholds = {'a': (level_a, -1 if a_changed else 1),
                      'b': (level_b, 1 if b_changed else -1)}
        events, kinds = [], []
        for name, (level, direction) in thresholds.items():
            if name not in ignore:
                events.append(_event(fairing, level, direction))
                kinds.append(name)
        for name, rate, target, index in (('ra', ra, ta, -2), ('rb', rb, tb, -1)):
            if rate:
                events.append(_event(lambda _, s, i=index: s[i], target, 0))
                kinds.append(name)
        sol = solve_ivp(rhs, (t, t_seg), state, method=method, rtol=rtol, atol=atol,
                        events=events, dense_output=True, max_step=max_step)
        if sol.status == -1:
            raise RuntimeError(f'solve_ivp failed at t = {sol.t[-1]}: {sol.message}')
        t_stop = float(sol.t[-1])
        upto = np.searchsorted(times, t_stop, side='right')
        if upto > filled and t_stop > t:
            out[filled:upto] = sol.sol(times[filled:upto]).T
            filled = upto
        state = sol.y[:, -1].copy()
        if t_stop >= 1e-12:
            ignore = set()
        t = t_stop
        if sol.status != 1:
            continue  # reached the segment end (a buffet knot or t_end)
        fired = [kinds[i] for i, te in enumerate(sol.t_events) if te.size]
        if t_stop < 1e-12:
            # a crossing at the initial instant: y_f starts on the level (a tie) and moves on,
            # which is consistent with the initial state, not a toggle
            ignore |= {k for k in fired if k in ('a', 'b')}
            fired = [k for k in fired if k not in ('a', 'b')]
        # solve_ivp stops at the first of simultaneous terminal events: when both sides wait on
        # one level in one direction (y_cr = 0 and h = 0), the other one fires too
        for one, other in (('a', 'b'), ('b', 'a')):
            if one in fired and other not in fired and other not in ignore:
                (l1, d1), (l2, d2) = thresholds[one], thresholds[other]
                if d1 == d2 and abs(l1 - l2) <= 1e-14 * max(1.0, abs(l1)):
                    fired.append(other)
        for k in fired:
            if k == 'a':
                a_changed = not a_changed
                events_log.append((t, 'a_changes' if a_changed else 'a_reverts'))
            elif k == 'b':
                b_changed = not b_changed
                events_log.append((t, 'b_changes' if b_changed else 'b_reverts'))
            elif k == 'ra':
                state[-2] = ta
                events_log.append((t, 'a_ramp_end'))
            elif k == 'rb':
                state[-1] = tb
                events_log.append((t, 'b_ramp_end'))
    if filled < times.size:
        raise RuntimeError(f'internal: {times.size - filled} output times not reached')

    q, qdot = out[:, :n], out[:, n:2 * n]
    xi = out[:, -2] + out[:, -1]
    b = np.zeros(times.size) if forcing is None else forcing(times)
    gains = np.ones(times.size)
    for ts, value in zip(s_times, s_values):
        gains[times >= ts] = value
    total = gains * (v.force * xi + b)
    if sched is None:
        qddot = v.gain[None, :] * total[:, None] - c * qdot - w2 * q
        result = {
            'fairing_deflection_m': q @ phi_f,
            'static_deflection_m': float(np.sum(phi_f ** 2 * v.force / (v.mass * w2))),
        }
        for s in v.sensor_names:
            result[f'rotation_{s}'] = q @ v.slope[s]
            result[f'rate_{s}'] = qdot @ v.slope[s]
            result[f'accel_{s}'] = qddot @ v.shape[s]
    else:
        # every coefficient at each output's flight time (np.interp over the rows)
        at = v.at(times + offset)
        w_t = _TWO_PI * at['frequency_hz']
        gain_t = at['phi_f'] / at['generalized_mass_kg']
        qddot = gain_t * total[:, None] - 2.0 * at['damping_ratio'] * w_t * qdot - w_t ** 2 * q
        first = v.at(offset)
        result = {
            'fairing_deflection_m': np.sum(at['phi_f'] * q, axis=1),
            'static_deflection_m': float(np.sum(
                first['phi_f'] ** 2 * v.force
                / (first['generalized_mass_kg'] * (_TWO_PI * first['frequency_hz']) ** 2))),
        }
        for s in v.sensor_names:
            result[f'rotation_{s}'] = np.sum(at['slope'][s] * q, axis=1)
            result[f'rate_{s}'] = np.sum(at['slope'][s] * qdot, axis=1)
            result[f'accel_{s}'] = np.sum(at['shape'][s] * qddot, axis=1)
    result = {
        'time_s': times,
        'fairing_deflection_m': result.pop('fairing_deflection_m'),
        'q': q, 'qdot': qdot, 'qddot': qddot,
        'force': xi, 'xi_a': out[:, -2], 'xi_b': out[:, -1],
        'external_force_n': b, 'force_scale': gains,
        'events': events_log,
        'static_deflection_m': result.pop('static_deflection_m'),
        'mode_names': list(v.names),
        **result,
    }
    return result
