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
"""

import math

import numpy as np
from scipy.integrate import solve_ivp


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
    }


def reference_engines(vehicle: dict, commands: list, times: np.ndarray,
                      rtol: float = 1e-12, thrust_scale: list = ()) -> dict:
    """
    Integrate the vehicle's modes and actuators, sampled at ``times`` (from 0).

    ``commands``: (t, {engine: angle rad}) pairs in time order; ``thrust_scale``: (t, factor)
    pairs, every engine's thrust times the factor from t on. Returns q, qdot (N, n) and
    delta, delta_dot (N, E), and the fraction of the run each engine spent rate-limited.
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

    def law(k, d, r):
        e = engines[k]
        return e['w'] ** 2 * (cmd[k] - d) - 2 * e['z'] * e['w'] * r

    def rhs(_t, s):
        q, v = s[:n], s[n:2 * n]
        d, r = s[2 * n:2 * n + n_e], s[2 * n + n_e:]
        acc = -2 * z * w * v - w * w * q
        dd = np.zeros(n_e)
        for k, e in enumerate(engines):
            dd[k] = 0.0 if mode[k] else law(k, d[k], r[k])
            acc = acc + scale[0] * e['thrust'] * d[k] + e['swing'] * dd[k]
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

    times = np.asarray(times, dtype=float)
    t_final = float(times[-1])
    out = np.empty((times.size, y.size))
    limited_time = np.zeros(n_e)
    stops = sorted([c for c in commands if c[0] < t_final]
                   + [(t, float(f)) for t, f in thrust_scale if t < t_final],
                   key=lambda c: c[0]) + [(t_final, None)]
    t, i = 0.0, 0
    for t_stop, change in stops:
        while t < t_stop:
            decide(y)
            left.clear()
            tagged = events()
            sol = solve_ivp(rhs, (t, t_stop), y, method='DOP853', rtol=rtol, atol=1e-15,
                            dense_output=True, events=[f for f, _, _ in tagged] or None)
            end = float(sol.t[-1])
            j = int(np.searchsorted(times, end, side='right'))
            if j > i:
                out[i:j] = sol.sol(times[i:j]).T
                i = j
            limited_time += [end - t if m else 0.0 for m in mode]
            y = sol.y[:, -1].copy()
            if sol.status == 1:
                fired = [tag for tag, hit in zip(tagged, sol.t_events) if len(hit)]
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
        elif change is not None:
            for name, angle in change.items():
                k = names.index(name)
                cmd[k] = min(max(angle, -engines[k]['limit']), engines[k]['limit'])
    if i < times.size:
        out[i:] = y
    return {'q': out[:, :n], 'qdot': out[:, n:2 * n], 'delta': out[:, 2 * n:2 * n + n_e],
            'delta_dot': out[:, 2 * n + n_e:], 'limited_fraction': limited_time / t_final}
