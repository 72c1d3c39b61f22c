# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Independent reference for the engines (docs/model.md section 10): modes and gimbal actuators.

Shares no code with lv_aeroelastic: a plain mapping in the vehicle file's key names goes in,
scipy's ``solve_ivp`` (DOP853, tight tolerances) integrates the state
``[q_1..q_n, q_1'..q_n', delta_1..delta_E, delta_1'..delta_E']`` of

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i
        = sum_e [phi_i(x_e) (T_e delta_e + m_e l_e delta_e'') - phi_i'(x_e) I_e delta_e''] / M_i
    delta_e'' = w_a^2 (delta_c - delta_e) - 2 zeta_a w_a delta_e'     (free)
    delta_e'' = 0, delta_e' = s R                                      (rate-limited)

with the command clamped, entering the limit at |delta'| = R (an event with a direction),
leaving it where the law's delta'' reverses sign (another event), commands held from their
times. The flow-state force is not included (the regime stays inactive in these runs).
An entry into the limit where delta' only grazes R, above it for less than one of solve_ivp's
steps (no sign change at step ends for the event to see), is found too: every extreme of a
free actuator's delta' is a non-terminal event, and one beyond R sends the integration back to
the entry, located on the dense output. (Before, such an entry was stepped over and delta'
overshot R; every run without one gives the same bits as before.)

A vehicle mapping's ``schedule:`` (docs/model.md section 11, docs/vehicle_file.md) makes the
modal data and the thrust functions of the flight time tau = t + flight_time_offset_s,
interpolated continuously (np.interp over the rows, held at the ends; ``update_rate_hz`` is
ignored): w_i, zeta_i, M_i, the shapes and slopes (at the gimbal stations, the fairing and the
sensors) and T_e at tau in the equations above (frozen-time coefficients, no d / d tau terms),
q and q' continuous; the integration restarts at every row time (a kink of the coefficients).
A key the schedule leaves out keeps the file's constant; ``schedule: {file: ...}`` is refused
(the inline mapping only). ``thrust_scale`` multiplies the scheduled thrust.

Readouts: y_f = sum_i phi_i(x_f) q_i, and per sensor s (every mode giving its shape and slope
there) the rotation sum_i phi_i'(s) q_i, the gyro's rate sum_i phi_i'(s) q_i' and the
accelerometer's sum_i phi_i(s) q_i'' (q'' from the equation above, not differenced), all with
the shapes and slopes at each sample's tau. A sample at a command's or an event's time is taken
before it.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

_MODE_KEYS = {'frequency_hz': 'f', 'damping_ratio': 'z', 'generalized_mass_kg': 'M'}


def _engine(e, modes):
    act = e['actuator']
    w = 2 * math.pi * act['frequency_hz']
    ml = e.get('mass_kg', 0.0) * e.get('cg_offset_m', 0.0)
    inertia = e.get('inertia_kg_m2', 0.0)
    st = e['station']
    return {
        'w': w, 'z': act['damping_ratio'], 'rate': math.radians(act['rate_limit_deg_s']),
        'limit': math.radians(act['position_limit_deg']),
        'thrust': np.array([m['shape'][st] * e['thrust_n'] / m.get('generalized_mass_kg', 1.0)
                            for m in modes]),
        'swing': np.array([(m['shape'][st] * ml - m['slope'][st] * inertia)
                           / m.get('generalized_mass_kg', 1.0) for m in modes]),
        'ml': ml, 'inertia': inertia, 'station': st,
    }


def _readout_stations(vehicle, modes):
    """Return (fairing station or None, sensors with a shape and a slope in every mode)."""
    fairing = vehicle.get('fairing_station')
    if fairing is not None and not all(fairing in m['shape'] for m in modes):
        fairing = None
    sensors = [s['name'] for s in vehicle.get('sensors') or []
               if all(s['name'] in m['shape'] and s['name'] in (m.get('slope') or {})
                      for m in modes)]
    return fairing, sensors


class _Table:
    """
    The schedule's rows (flight time) and a column per value, the file's constant where unset.

    Columns are named by tuples: ('f' | 'z' | 'M', mode), ('shape' | 'slope', station, mode),
    ('T', engine).
    """

    def __init__(self, data, vehicle, stations):
        modes = vehicle['modes']
        engines = vehicle.get('engines') or []
        if not isinstance(data, dict):
            raise ValueError(f'schedule = {data!r}: must be a mapping'[:200])
        if 'file' in data:
            raise ValueError('schedule.file: the reference reads an inline schedule only (put '
                             'the CSV columns into the mapping)')
        unknown = sorted(set(map(str, data)) - {'time_s', 'update_rate_hz', 'modes', 'engines'})
        if unknown:
            raise ValueError(f'schedule: unknown key {unknown[0]!r}')
        self.time_s = np.array([float(x) for x in data['time_s']], dtype=float)
        rows = self.time_s.size
        if rows == 0 or np.any(np.diff(self.time_s) <= 0.0) \
                or not np.all(np.isfinite(self.time_s)):
            raise ValueError('schedule.time_s: at least one row, finite, strictly increasing')
        names = [m['name'] for m in modes]
        constants = {}
        for i, m in enumerate(modes):
            constants['f', i] = m['frequency_hz']
            constants['z', i] = m['damping_ratio']
            constants['M', i] = m.get('generalized_mass_kg', 1.0)
            for st in stations:
                for key in ('shape', 'slope'):
                    if st in (m.get(key) or {}):
                        constants[key, st, i] = m[key][st]
        for k, e in enumerate(engines):
            constants['T', k] = e['thrust_n']
        self.columns = {name: np.full(rows, float(value)) for name, value in constants.items()}

        def column(where, values):
            if isinstance(values, (str, bytes, dict)) or not hasattr(values, '__iter__'):
                raise ValueError(f'{where} = {values!r}: must be a list of numbers'[:200])
            out = np.array([float(x) for x in values], dtype=float)
            if out.size != rows or not np.all(np.isfinite(out)):
                raise ValueError(f'{where}: {out.size} values (finite), time_s has {rows}')
            return out

        for name, entry in (data.get('modes') or {}).items():
            if name not in names:
                raise ValueError(f'schedule.modes.{name}: no such mode ({", ".join(names)})')
            i = names.index(name)
            for key, values in entry.items():
                where = f'schedule.modes.{name}.{key}'
                if key in _MODE_KEYS:
                    self.columns[_MODE_KEYS[key], i] = column(where, values)
                elif key in ('shape', 'slope'):
                    for st, station_values in values.items():
                        if st not in (modes[i].get(key) or {}):
                            raise ValueError(f'{where}.{st}: the mode has no {key} there')
                        col = column(f'{where}.{st}', station_values)
                        if (key, st, i) in self.columns:  # else read nowhere
                            self.columns[key, st, i] = col
                else:
                    raise ValueError(f'{where}: unknown key')
        engine_names = [e['name'] for e in engines]
        for name, entry in (data.get('engines') or {}).items():
            if name not in engine_names:
                raise ValueError(f'schedule.engines.{name}: no such engine')
            for key, values in entry.items():
                if key != 'thrust_n':
                    raise ValueError(f'schedule.engines.{name}.{key}: unknown key')
                self.columns['T', engine_names.index(name)] = column(
                    f'schedule.engines.{name}.thrust_n', values)
        self.names = list(self.columns)
        self.values = np.column_stack([self.columns[c] for c in self.names])

    def index(self, *names):
        """Column indices of ``names`` (an array of the same shape)."""
        return np.array([self.names.index(c) for c in names], dtype=int)

    def piece(self, rows_t, t):
        """(t_k, values at t_k, slopes in t) of the linear piece holding run time t."""
        if t < rows_t[0]:
            return t, self.values[0], np.zeros(self.values.shape[1])
        if t >= rows_t[-1]:
            return t, self.values[-1], np.zeros(self.values.shape[1])
        k = int(np.searchsorted(rows_t, t, side='right')) - 1
        return (float(rows_t[k]), self.values[k],
                (self.values[k + 1] - self.values[k]) / (rows_t[k + 1] - rows_t[k]))

    def at(self, tau):
        """Every column at the flight times tau: (N, C), np.interp held at the ends."""
        return np.column_stack([np.interp(tau, self.time_s, self.values[:, c])
                                for c in range(self.values.shape[1])])


def reference_engines(vehicle: dict, commands: list, times: np.ndarray,
                      rtol: float = 1e-12, thrust_scale: list = (),
                      flight_time_offset_s: float = 0.0) -> dict:
    """
    Integrate the vehicle's modes and actuators, sampled at ``times`` (from 0).

    ``commands``: (t, {engine: angle rad}) pairs in time order; ``thrust_scale``: (t, factor)
    pairs, every engine's thrust times the factor from t on. ``flight_time_offset_s``: the
    flight time at t = 0, at which a ``schedule:`` is read (ignored without one). Returns q,
    qdot, qddot (N, n) and delta, delta_dot (N, E), the fraction of the run each engine spent
    rate-limited, and the readouts (module docstring): 'fairing_deflection_m', per sensor s
    'rotation_<s>', 'rate_<s>', 'accel_<s>' (N,).
    """
    modes = vehicle['modes']
    n = len(modes)
    w = np.array([2 * math.pi * m['frequency_hz'] for m in modes])
    z = np.array([m['damping_ratio'] for m in modes])
    engines = [_engine(e, modes) for e in vehicle.get('engines', [])]
    names = [e['name'] for e in vehicle.get('engines', [])]
    n_e = len(engines)
    cmd = np.zeros(n_e)
    scale = [1.0]
    mode = [0] * n_e  # 0 free, +-1 rate-limited
    y = np.zeros(2 * n + 2 * n_e)
    y[:n] = [m.get('initial_displacement', 0.0) for m in modes]
    y[n:2 * n] = [m.get('initial_velocity', 0.0) for m in modes]
    fairing, sensors = _readout_stations(vehicle, modes)
    offset = float(flight_time_offset_s)
    table = None
    if vehicle.get('schedule') is not None:
        stations = {e['station'] for e in engines} | set(sensors) | (
            {fairing} if fairing is not None else set())
        table = _Table(vehicle['schedule'], vehicle, sorted(stations))
        rows_t = table.time_s - offset
        i_f, i_z, i_m = (table.index(*[(key, i) for i in range(n)]) for key in 'fzM')
        i_phi = np.array([table.index(*[('shape', e['station'], i) for i in range(n)])
                          for e in engines], dtype=int).reshape(n_e, n)
        i_dphi = np.array([table.index(*[('slope', e['station'], i) for i in range(n)])
                           for e in engines], dtype=int).reshape(n_e, n)
        i_t = table.index(*[('T', k) for k in range(n_e)])
        ml = np.array([e['ml'] for e in engines])
        inertia = np.array([e['inertia'] for e in engines])
    piece = [0.0, None, None]  # the schedule's linear piece of the current integration

    def coefficients(t):
        """(w, zeta, per engine phi T / M and (phi m l - phi' I) / M) at run time t."""
        if table is None:
            return w, z, [e['thrust'] for e in engines], [e['swing'] for e in engines]
        v = piece[1] + (t - piece[0]) * piece[2]
        mass = v[i_m]
        phi, dphi = v[i_phi], v[i_dphi]
        return (2 * math.pi * v[i_f], v[i_z], phi * v[i_t][:, None] / mass,
                (phi * ml[:, None] - dphi * inertia[:, None]) / mass)

    def law(k, d, r):
        e = engines[k]
        return e['w'] ** 2 * (cmd[k] - d) - 2 * e['z'] * e['w'] * r

    def rhs(t, s):
        w_t, z_t, thrust_t, swing_t = coefficients(t)
        q, v = s[:n], s[n:2 * n]
        d, r = s[2 * n:2 * n + n_e], s[2 * n + n_e:]
        acc = -2 * z_t * w_t * v - w_t * w_t * q
        dd = np.zeros(n_e)
        for k, e in enumerate(engines):
            dd[k] = 0.0 if mode[k] else law(k, d[k], r[k])
            acc = acc + scale[0] * thrust_t[k] * d[k] + swing_t[k] * dd[k]
        return np.concatenate([v, acc, r, dd])

    left = set()  # engines that have just left the limit (the law's delta'' is 0 there)

    def decide(s):
        for k, e in enumerate(engines):
            d, r = s[2 * n + k], s[2 * n + n_e + k]
            if mode[k] == 0 and k not in left and abs(r) >= e['rate'] * (1 - 1e-9):
                sign = 1 if r > 0 else -1
                if sign * law(k, d, sign * e['rate']) > 0:
                    mode[k] = sign
            if mode[k]:
                if mode[k] * law(k, d, mode[k] * e['rate']) > 0:
                    s[2 * n + n_e + k] = mode[k] * e['rate']
                else:
                    mode[k] = 0

    def events():
        """Terminal events of the current modes, with (engine, kind) tags."""
        out = []
        for k, e in enumerate(engines):
            if mode[k] == 0:
                for sign in (1, -1):
                    def enter(_t, s, k=k, e=e, sign=sign):
                        return sign * s[2 * n + n_e + k] - e['rate']
                    enter.terminal, enter.direction = True, 1
                    out.append((enter, k, sign))
            else:
                def leave(_t, s, k=k, e=e):
                    return mode[k] * law(k, s[2 * n + k], mode[k] * e['rate'])
                leave.terminal, leave.direction = True, -1
                out.append((leave, k, 0))
        return out

    def extrema():
        """
        Non-terminal events at the extremes of each free engine's delta' (its delta'' = 0).

        Tagged (engine, +1 at a maximum of delta', -1 at a minimum). solve_ivp sees an entry
        into the rate limit only as a sign change of |delta'| - R between two of its steps: a
        grazing entry, delta' above R for less than a step, would be stepped over. The
        extremes of delta' are isolated (the free actuator's are half its damped period
        apart, many steps), so none is missed, and an extreme beyond R reveals such an entry.
        Non-terminal events change neither the steps nor the terminal events' roots.
        """
        out = []
        for k in range(n_e):
            if mode[k] == 0:
                for kind in (1, -1):
                    def extreme(_t, s, k=k):
                        return law(k, s[2 * n + k], s[2 * n + n_e + k])
                    extreme.terminal, extreme.direction = False, -kind
                    out.append((extreme, k, kind))
        return out

    def missed_entry(sol, t0, found):
        """
        Return (time, engine, sign) of the first rate-limit entry solve_ivp stepped over, or None.

        ``found``: the extrema() tags with their event times. For each engine the first
        extreme of sign delta' beyond R (a peak, kind == sign); the entry is the root of
        sign delta' = R on the dense output between the last opposite extreme before it (or
        t0) and the peak, where sign delta' increases.
        """
        best = None
        for (_, k, kind), hits in found:
            sign = kind
            rate = engines[k]['rate']
            # (beyond R by more than round-off: a peak of 1e-12 R is no entry to speak of)
            peaks = [tp for tp in hits
                     if sign * sol.sol(tp)[2 * n + n_e + k] > rate * (1 + 1e-12)]
            if not peaks:
                continue
            t_peak = peaks[0]
            lows = [te for (_, kk, kd), other in found if kk == k and kd == -kind
                    for te in other if te < t_peak]
            t_low = max([t0] + lows)

            def above(tt, k=k, sign=sign, rate=rate):
                return sign * sol.sol(tt)[2 * n + n_e + k] - rate
            t_in = t_low if above(t_low) >= 0.0 else brentq(
                above, t_low, t_peak, xtol=4 * np.finfo(float).eps,
                rtol=4 * np.finfo(float).eps)
            if best is None or t_in < best[0]:
                best = (t_in, k, sign)
        return best

    def accelerations(ts, states):
        """Return q'' of the modal equation at the times ts (the current piece, modes, command)."""
        return np.array([rhs(tt, st)[n:2 * n] for tt, st in zip(ts, states)]).reshape(-1, n)

    times = np.asarray(times, dtype=float)
    t_final = float(times[-1])
    out = np.empty((times.size, y.size))
    qddot = np.empty((times.size, n))
    limited_time = np.zeros(n_e)
    kinks = [] if table is None else [(float(t), 'row') for t in rows_t if 0.0 < t < t_final]
    stops = sorted([c for c in commands if c[0] < t_final]
                   + [(t, float(f)) for t, f in thrust_scale if t < t_final] + kinks,
                   key=lambda c: c[0]) + [(t_final, None)]
    t, i = 0.0, 0
    for t_stop, change in stops:
        while t < t_stop:
            decide(y)
            left.clear()
            if table is not None:
                piece[:] = table.piece(rows_t, t)
            tagged = events()
            watch = extrema()
            sol = solve_ivp(rhs, (t, t_stop), y, method='DOP853', rtol=rtol, atol=1e-15,
                            dense_output=True,
                            events=[f for f, _, _ in tagged + watch] or None)
            end = float(sol.t[-1])
            status, fired = sol.status, None
            if status == 1:
                fired = [tag for tag, hit in zip(tagged, sol.t_events) if len(hit)]
            missed = missed_entry(sol, t, list(zip(watch, sol.t_events[len(tagged):]))) \
                if watch else None
            if missed is not None:   # a grazing entry stepped over: the limit from there
                end, status, fired = missed[0], 1, [(None, missed[1], missed[2])]
            j = int(np.searchsorted(times, end, side='right'))
            if j > i:
                out[i:j] = sol.sol(times[i:j]).T
                qddot[i:j] = accelerations(times[i:j], out[i:j])
                i = j
            limited_time += [end - t if m else 0.0 for m in mode]
            y = sol.y[:, -1].copy() if missed is None else sol.sol(end)
            if status == 1:
                for _, k, sign in fired:
                    if sign:
                        mode[k] = sign
                        y[2 * n + n_e + k] = sign * engines[k]['rate']
                    else:
                        mode[k] = 0
                        left.add(k)
            else:
                end = t_stop
            t = end
        if isinstance(change, float):
            scale[0] = change
        elif isinstance(change, dict):
            for name, angle in change.items():
                k = names.index(name)
                cmd[k] = min(max(angle, -engines[k]['limit']), engines[k]['limit'])
    if i < times.size:
        out[i:] = y
        if table is not None:
            piece[:] = table.piece(rows_t, t)
        qddot[i:] = accelerations(times[i:], out[i:])
    q, qdot = out[:, :n], out[:, n:2 * n]
    result = {'q': q, 'qdot': qdot, 'qddot': qddot, 'delta': out[:, 2 * n:2 * n + n_e],
              'delta_dot': out[:, 2 * n + n_e:], 'limited_fraction': limited_time / t_final}
    if table is None:
        def station(key, st):
            return np.array([m[key][st] for m in modes])[None, :]
    else:
        at = table.at(times + offset)

        def station(key, st):
            return at[:, table.index(*[(key, st, i) for i in range(n)])]
    if fairing is not None:
        result['fairing_deflection_m'] = np.sum(station('shape', fairing) * q, axis=1)
    for s in sensors:
        slope, shape = station('slope', s), station('shape', s)
        result[f'rotation_{s}'] = np.sum(slope * q, axis=1)
        result[f'rate_{s}'] = np.sum(slope * qdot, axis=1)
        result[f'accel_{s}'] = np.sum(shape * qddot, axis=1)
    return result
