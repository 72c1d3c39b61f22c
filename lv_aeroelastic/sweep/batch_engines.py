# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Engines in the compiled vehicle kernel (MODEL.md section 10): actuator pieces, forcing terms.

The scalar physics, transcribed operation for operation so that the kernel meets the same
events as the scalar event solver:

* the actuator of :mod:`lv_aeroelastic.core.actuator`: :func:`act_start` is
  ``GimbalActuator.start`` (free, rate-limited or at rest), :func:`act_event_time` its
  ``event_time`` (the rate limit's closed-form exit; the entry found on 32 sub-steps of the
  actuator's damped period with the solver's safeguarded Newton/bisection, a grazing maximum
  included), :func:`act_finish` its ``finish``;
* the forcing of :mod:`lv_aeroelastic.core.engine_forcing`: :func:`pieces_forcing` gives each
  mode's polynomial part (``ea + eb tau``) and the ``Re[K exp(lambda tau)]`` pairs of the free
  pieces (K, K / (lambda - conj(mu)), h = lambda - mu), :func:`pair_values` a pair's q, q', q''
  by the divided differences (resonance included), :func:`fairing_terms` the pairs' share of
  y_f and its two derivatives (what the kernel's root finding adds to the modes' closed form).

Per engine ``e`` (the functions take the arrays and ``e``: no views, no reference counts)
the actuator state is a row of ``state`` (:data:`DELTA`, :data:`RATE`,
:data:`COMMAND`, :data:`LIMITED` (+-1 or 0), :data:`LEFT` (1: just left the limit)), its
constants a row of ``const`` (:data:`W`, :data:`ZETA`, :data:`LAM_RE`, :data:`LAM_IM`,
:data:`RLIM`, :data:`PLIM`, :data:`WINDOW`), its piece a row of ``piece`` (:data:`KIND`,
:data:`P_COMMAND`, :data:`DELTA0`, :data:`RATE0`, :data:`SLOPE`) and a complex amplitude.
The helpers that allocate nothing are compiled without numba's reference counting
(``_nrt=False``, as the kernel's own): its atomic increment and decrement of every array
handed on would cost more than their arithmetic.

A pair is a row of ``pz`` (lambda, mu, h, K, kx = K / (lambda - conj(mu)), kx / h, kx mu / h)
and of ``pf`` (mode, phi_i(x_f), 2 zeta_i w_i, w_i^2, w_d,i, |h|): the last two of ``pz`` and
``|h|`` spare the sub-step values and the readings a complex division each (0 at resonance).
"""

import cmath
import math

from numba import njit
import numpy as np

from .kernel_cache import install
from ..core.actuator import AT_LIMIT, REST, SUBSTEPS
from ..core.event_search import ROOT_XTOL

install()  # numba caches these kernels keyed by all their sources (kernel_cache)

REST_KIND, FREE, LIMITED_KIND = 0, 1, 2
DELTA, RATE, COMMAND, LIMITED, LEFT = 0, 1, 2, 3, 4
W, ZETA, LAM_RE, LAM_IM, RLIM, PLIM, WINDOW = 0, 1, 2, 3, 4, 5, 6
KIND, P_COMMAND, DELTA0, RATE0, SLOPE = 0, 1, 2, 3, 4


def actuator_constants(engine) -> np.ndarray:
    """Return the row of ``const`` of one :class:`~lv_aeroelastic.core.engines.Engine`."""
    spec = engine.actuator
    lam = spec.pole
    return np.array([spec.omega, spec.damping_ratio, lam.real, lam.imag, spec.rate_limit,
                     spec.position_limit, 2.0 * math.pi / lam.imag])


def engine_arrays(vehicles, flights, t_end, width: int, thrust_scales=None) -> tuple:
    """
    Return the vehicle kernel's engine arrays of many cases (solve_all's ``engines``).

    Per case its vehicle's engines (actuator constants, modal coefficients c, k per mode,
    padded to ``width`` modes; c with the case's parameter ``thrust_scale``, default 1) and
    the flight's gimbal commands at or before ``t_end[c]`` (core.case: the rows of
    ``flight['commands']``; an engine without a column keeps 0).
    """
    n = len(vehicles)
    n_e = np.array([len(v.engines) for v in vehicles], dtype=np.int64)
    big_e = max(int(n_e.max()) if n else 0, 1)
    const = np.ones((n, big_e, 7))
    ce, ke = np.zeros((n, big_e, width)), np.zeros((n, big_e, width))
    cmd_has = np.zeros((n, big_e), dtype=np.bool_)
    offsets, parts_t, parts_v = [0], [], []
    arrays = {}    # each commands table as arrays once (a sweep's cases share one)
    for c, (vehicle, flight) in enumerate(zip(vehicles, flights)):
        for e, engine in enumerate(vehicle.engines):
            const[c, e] = actuator_constants(engine)
            cc, kk = engine.modal_coefficients(
                vehicle.modes, 1.0 if thrust_scales is None else thrust_scales[c])
            ce[c, e, :len(cc)], ke[c, e, :len(kk)] = cc, kk
        commands = (flight or {}).get('commands')
        if not commands or not vehicle.engines:
            offsets.append(offsets[-1])
            continue
        if id(commands) not in arrays:
            arrays[id(commands)] = (commands, {k: np.asarray(v, dtype=float)
                                               for k, v in commands.items()})
        table = arrays[id(commands)][1]
        times = table['time_s']
        keep = times <= t_end[c]
        values = np.zeros((int(keep.sum()), big_e))
        for e, engine in enumerate(vehicle.engines):
            if engine.name in table:
                values[:, e] = table[engine.name][keep]
                cmd_has[c, e] = True
        parts_t.append(times[keep])
        parts_v.append(values)
        offsets.append(offsets[-1] + values.shape[0])
    cmd_t = np.concatenate(parts_t) if parts_t else np.zeros(0)
    cmd_v = np.concatenate(parts_v) if parts_v else np.zeros((0, big_e))
    return n_e, const, ce, ke, np.array(offsets, dtype=np.int64), cmd_t, cmd_v, cmd_has


# the actuator ---------------------------------------------------------------------------------
@njit(cache=True, _nrt=False)
def act_start(state, const, piece, amp, e):
    """GimbalActuator.start: the piece from the state (deciding rate-limited or free)."""
    d, r, big_r = state[e, DELTA], state[e, RATE], const[e, RLIM]
    w, zeta, command = const[e, W], const[e, ZETA], state[e, COMMAND]
    if state[e, LIMITED] == 0.0 and state[e, LEFT] == 0.0 and \
            abs(r) >= big_r * (1.0 - AT_LIMIT):
        s = 1.0 if r > 0.0 else -1.0
        if s * (w * w * (command - d) - 2.0 * zeta * w * (s * big_r)) > 0.0:
            state[e, LIMITED] = s
    state[e, LEFT] = 0.0
    piece[e, P_COMMAND] = command
    piece[e, SLOPE] = 0.0
    amp[e] = 0j
    if state[e, LIMITED] != 0.0:
        s = state[e, LIMITED]
        if (command - d) / (s * big_r) - 2.0 * zeta / w > 0.0:
            state[e, RATE] = s * big_r
            piece[e, KIND], piece[e, DELTA0] = LIMITED_KIND, d
            piece[e, RATE0], piece[e, SLOPE] = s * big_r, s * big_r
            return
        state[e, LIMITED] = 0.0
    err = d - command
    limit = const[e, PLIM]
    if abs(err) <= REST * limit and abs(r) <= REST * limit * w:
        state[e, DELTA], state[e, RATE] = command, 0.0
        piece[e, KIND], piece[e, DELTA0], piece[e, RATE0] = REST_KIND, command, 0.0
        return
    piece[e, KIND], piece[e, DELTA0], piece[e, RATE0] = FREE, d, r
    amp[e] = complex(err, (err * const[e, LAM_RE] - r) / const[e, LAM_IM])


@njit(cache=True, _nrt=False)
def _lam(const, e):
    return complex(const[e, LAM_RE], const[e, LAM_IM])


@njit(cache=True, _nrt=False)
def act_angle(piece, amp, const, e, tau):
    """Piece.angle at one offset."""
    if piece[e, KIND] == LIMITED_KIND:
        return piece[e, DELTA0] + piece[e, SLOPE] * tau
    if piece[e, KIND] == REST_KIND:
        return piece[e, P_COMMAND] + 0.0 * tau
    return piece[e, P_COMMAND] + (amp[e] * cmath.exp(_lam(const, e) * tau)).real


@njit(cache=True, _nrt=False)
def act_derivative(piece, amp, const, e, tau, order):
    """Piece.derivative: d^order delta / dt^order (order 1, 2 or 3) at one offset."""
    if piece[e, KIND] != FREE:
        value = piece[e, SLOPE] if (order == 1 and piece[e, KIND] == LIMITED_KIND) else 0.0
        return value + 0.0 * tau
    lam = _lam(const, e)
    power = lam                  # lam ** order as CPython's complex power takes it
    if order == 2:
        power = lam * lam
    elif order == 3:
        power = lam * (lam * lam)
    return (amp[e] * power * cmath.exp(lam * tau)).real


@njit(cache=True, _nrt=False)
def _act_g(x, kind, sign, big_r, piece, amp, const, e):
    """Return the root finder's (f, f'): kind 0: sign delta' - R, else delta''."""
    if kind == 0:
        return sign * act_derivative(piece, amp, const, e, x, 1) - big_r, \
            sign * act_derivative(piece, amp, const, e, x, 2)
    return act_derivative(piece, amp, const, e, x, 2), \
        act_derivative(piece, amp, const, e, x, 3)


@njit(cache=True, _nrt=False)
def _act_root(kind, sign, big_r, lo, hi, f_lo, piece, amp, const, e):
    """event_search._root on sign delta' - R (kind 0) or on delta'' (kind 1)."""
    neg = f_lo < 0.0
    x = 0.5 * (lo + hi)
    for _ in range(200):
        fx, d = _act_g(x, kind, sign, big_r, piece, amp, const, e)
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
        if abs(xn - x) <= ROOT_XTOL or hi - lo <= ROOT_XTOL:
            return xn
        x = xn
    return x


@njit(cache=True)
def _search(piece, amp, const, e, start, horizon, sign):
    """GimbalActuator._search: first offset in [start, horizon] where sign delta' reaches R."""
    big_r = const[e, RLIM]
    n = SUBSTEPS
    tau = np.empty(n + 1)
    r = np.empty(n + 1)
    acc = np.empty(n + 1)
    for k in range(n + 1):
        tau[k] = start + (k * (1.0 / n)) * (horizon - start) if k < n else \
            start + 1.0 * (horizon - start)
        r[k] = sign * act_derivative(piece, amp, const, e, tau[k], 1)
        acc[k] = sign * act_derivative(piece, amp, const, e, tau[k], 2)
    r[0] = min(r[0], big_r * (1.0 - AT_LIMIT))
    last = n
    for k in range(n):
        if r[k + 1] >= big_r:
            last = k
            break
    for k in range(last + 1):
        is_peak = k < last and acc[k] > 0.0 and acc[k + 1] < 0.0
        if not (is_peak or k == last):
            continue
        if k == n:
            return math.inf
        lo, hi = tau[k], tau[k + 1]
        if k != last:
            a_lo = act_derivative(piece, amp, const, e, lo, 2)
            t_peak = lo if a_lo == 0.0 else _act_root(1, sign, big_r, lo, hi, a_lo, piece, amp,
                                                      const, e)
            if sign * act_derivative(piece, amp, const, e, t_peak, 1) - big_r < 0.0:
                continue
            hi = t_peak
        g_lo = sign * act_derivative(piece, amp, const, e, lo, 1) - big_r
        if g_lo >= 0.0:
            return lo
        return _act_root(0, sign, big_r, lo, hi, g_lo, piece, amp, const, e)
    return math.inf


@njit(cache=True)
def _entry(piece, amp, const, e, horizon):
    """GimbalActuator._entry: first offset in [0, horizon] where |delta'| reaches R, or inf."""
    big_r = const[e, RLIM]
    r0 = piece[e, RATE0]
    if abs(r0) < big_r * (1.0 - AT_LIMIT):
        return min(_search(piece, amp, const, e, 0.0, horizon, 1.0),
                   _search(piece, amp, const, e, 0.0, horizon, -1.0))
    s = 1.0 if r0 > 0.0 else -1.0
    first = _search(piece, amp, const, e, 0.0, horizon, -s)
    n = SUBSTEPS
    inward = -1
    m = -1
    for k in range(n + 1):
        tau = (k * (1.0 / n)) * horizon if k < n else 1.0 * horizon
        acc = s * act_derivative(piece, amp, const, e, tau, 2)
        if inward < 0:
            if acc < 0.0:
                inward = k
        elif acc >= 0.0:
            m = k
            break
    if m < 0:
        return first        # never inward, or s delta' falls through the whole horizon
    lo = ((m - 1) * (1.0 / n)) * horizon
    hi = (m * (1.0 / n)) * horizon if m < n else 1.0 * horizon
    a_lo = act_derivative(piece, amp, const, e, lo, 2)
    t_min = lo if a_lo == 0.0 else _act_root(1, s, big_r, lo, hi, a_lo, piece, amp, const, e)
    if s * act_derivative(piece, amp, const, e, t_min, 1) >= big_r:
        return first        # a round-off graze of the limit, not a return
    return min(first, _search(piece, amp, const, e, t_min, horizon, s))


@njit(cache=True, _nrt=False)
def act_event_quick(piece, amp, const, e):
    """
    GimbalActuator.event_time where no search is needed: (searched, time) of engine e.

    Rate-limited: the closed-form exit; at rest, or free with ``|C lambda| < R``: none (inf).
    A leaf (no arrays handed on), for the kernel's every segment.
    """
    if piece[e, KIND] == LIMITED_KIND:
        return False, (piece[e, P_COMMAND] - piece[e, DELTA0]) / piece[e, SLOPE] - \
            2.0 * const[e, ZETA] / const[e, W]
    if piece[e, KIND] != FREE or \
            abs(amp[e] * complex(const[e, LAM_RE], const[e, LAM_IM])) < const[e, RLIM]:
        return False, math.inf
    return True, math.inf


@njit(cache=True)
def act_event_time(piece, amp, const, e, horizon):
    """GimbalActuator.event_time: the piece's next event within ``horizon`` (inf: none)."""
    searched, quick = act_event_quick(piece, amp, const, e)
    if not searched:
        return quick
    return _entry(piece, amp, const, e, min(horizon, const[e, WINDOW]))


@njit(cache=True, _nrt=False)
def act_finish(state, piece, amp, const, e, tau, event):
    """GimbalActuator.finish: the state at the piece's offset ``tau``; enter or leave the limit."""
    state[e, DELTA] = act_angle(piece, amp, const, e, tau)
    state[e, RATE] = act_derivative(piece, amp, const, e, tau, 1)
    if not event:
        return
    if piece[e, KIND] == LIMITED_KIND:
        state[e, LIMITED] = 0.0
        state[e, LEFT] = 1.0
    else:
        s = 1.0 if state[e, RATE] > 0.0 else -1.0
        state[e, LIMITED] = s
        state[e, RATE] = s * const[e, RLIM]


@njit(cache=True, _nrt=False)
def act_command(state, const, e, value):
    """GimbalActuator.set_command's clamp; return whether the held command changes."""
    limit = const[e, PLIM]
    clamped = min(max(value, -limit), limit)
    changed = clamped != state[e, COMMAND]
    state[e, COMMAND] = clamped
    return changed


# the forcing ----------------------------------------------------------------------------------
@njit(cache=True, _nrt=False)
def pieces_forcing(n_e, n, piece, amp, const, ce, ke, sg, wd, phi, tz, w2, ea, eb, pz, pf):
    """
    EngineSegment.__init__: each mode's polynomial part ``ea + eb tau`` and the pairs.

    ``ce``, ``ke``: (engine, mode) modal coefficients. Returns the number of pairs (rows of
    ``pz``, ``pf``); engines in file order, modes within each, as the scalar segment keeps them.
    """
    for i in range(n):
        ea[i] = 0.0
        eb[i] = 0.0
    for e in range(n_e):
        base = piece[e, DELTA0] if piece[e, KIND] == LIMITED_KIND else piece[e, P_COMMAND]
        for i in range(n):
            ea[i] += ce[e, i] * base
            eb[i] += ce[e, i] * piece[e, SLOPE]
    count = 0
    for e in range(n_e):
        if piece[e, KIND] != FREE:
            continue
        lam = complex(const[e, LAM_RE], const[e, LAM_IM])
        for i in range(n):
            kl = complex(ke[e, i] * lam.real, ke[e, i] * lam.imag) * lam
            k = amp[e] * complex(ce[e, i] + kl.real, kl.imag)
            if k == 0.0:
                continue
            mu = complex(-sg[i], wd[i])
            pz[count, 0] = lam
            pz[count, 1] = mu
            pz[count, 2] = lam - mu
            pz[count, 3] = k
            kx = k / (lam - mu.conjugate())
            pz[count, 4] = kx
            h = lam - mu
            pz[count, 5] = kx / h if h != 0.0 else 0j
            pz[count, 6] = kx * mu / h if h != 0.0 else 0j
            pf[count, 0] = i
            pf[count, 1] = phi[i]
            pf[count, 2] = tz[i]
            pf[count, 3] = w2[i]
            pf[count, 4] = wd[i]
            pf[count, 5] = abs(h)
            count += 1
    return count


@njit(cache=True, _nrt=False)
def _expm1(z):
    """engine_forcing.expm1 for one complex value."""
    x, y = z.real, z.imag
    s = math.sin(0.5 * y)
    return complex(math.expm1(x) * math.cos(y) - 2.0 * s * s, math.exp(x) * math.sin(y))


@njit(cache=True, _nrt=False)
def pair_values(pz, pf, p, tau):
    """_Pair.values: pair p's q, q', q'' at one offset."""
    return pair_xyz(pz[p, 0], pz[p, 1], pz[p, 2], pz[p, 3], pz[p, 4], pf[p, 2], pf[p, 3],
                    pf[p, 4], tau)


@njit(cache=True, _nrt=False)
def pair_xyz(lam, mu, h, k, kx, tz, w2, wd, tau):
    """
    _Pair.values of one pair given as numbers: q, q', q'' at one offset.

    Numbers, not rows: numba counts a reference of every array a function hands on to
    another, two atomic operations per array and call, which in the sub-step and Newton
    loops cost more than the arithmetic.
    """
    e_mu = cmath.exp(mu * tau)
    e_lam = cmath.exp(lam * tau)
    if h != 0.0:
        d1 = e_mu * _expm1(h * tau) / h
    else:
        d1 = tau * e_mu
    d2 = e_mu.imag / wd
    d2v = (mu * e_mu).imag / wd
    x = (kx * (d1 - d2)).real
    xv = (kx * (e_lam + mu * d1 - d2v)).real
    xa = (k * e_lam).real - tz * xv - w2 * x
    return x, xv, xa


@njit(cache=True, _nrt=False)
def pair_velocity(mu, h, kx, kxmuh, abs_h, wd, tau, e_mu, e_lam):
    """
    One pair's q' at one offset from exp(mu tau) and exp(lambda tau) (a sensor's reading).

    The kernel takes exp(mu tau) from the mode's kept exp, cos, sin (the same bits as
    cmath.exp) and exp(lambda tau) once per engine; ``kx D1 = (kx / h) (exp(lambda tau) -
    exp(mu tau))`` where ``|h| tau >= 1/2`` (round-off at most twice the divided
    difference's: a reading's value, no event), else as :func:`pair_xyz` takes it.
    """
    if abs_h * tau >= 0.5:
        return (kx * e_lam).real + (kxmuh * (e_lam - e_mu)).real - kx.real * (
            (mu * e_mu).imag / wd)
    if h != 0.0:
        d1 = e_mu * _expm1(h * tau) / h
    else:
        d1 = tau * e_mu
    return (kx * (e_lam + mu * d1 - (mu * e_mu).imag / wd)).real


@njit(cache=True, _nrt=False)
def fairing_terms(n_p, pz, pf, tau):
    """EngineSegment._fairing_terms: the pairs' share of y_f, y_f', y_f'' at one offset."""
    y = yd = ydd = 0.0
    for p in range(n_p):
        x, xv, xa = pair_xyz(pz[p, 0], pz[p, 1], pz[p, 2], pz[p, 3], pz[p, 4], pf[p, 2],
                             pf[p, 3], pf[p, 4], tau)
        phi = pf[p, 1]
        y += phi * x
        yd += phi * xv
        ydd += phi * xa
    return y, yd, ydd


@njit(cache=True, _nrt=False)
def grid_start(n_p, pz, pg, step):
    """Start the sub-step recurrence of every pair: exp(mu step), exp(lambda step), 1, 1."""
    for p in range(n_p):
        pg[p, 0] = cmath.exp(pz[p, 1] * step)
        pg[p, 1] = cmath.exp(pz[p, 0] * step)
        pg[p, 2] = 1.0
        pg[p, 3] = 1.0


@njit(cache=True, _nrt=False)
def grid_rotate(n_p, pg):
    """Advance every pair's exp(mu tau), exp(lambda tau) by one sub-step."""
    for p in range(n_p):
        pg[p, 2] = pg[p, 2] * pg[p, 0]
        pg[p, 3] = pg[p, 3] * pg[p, 1]


@njit(cache=True, _nrt=False)
def add_modal(n_p, pz, pf, tau, q, v):
    """EngineSegment.state's pair terms: add each pair's q and q' to its mode."""
    for p in range(n_p):
        x, xv, _ = pair_values(pz, pf, p, tau)
        i = int(pf[p, 0])
        q[i] += x
        v[i] += xv


@njit(cache=True, _nrt=False)
def third_terms(n_p, pz, pf, acc0, f1):
    """
    EngineSegment.third's pair terms at tau = 0: Re K into ``acc0``, Re(K lambda) into ``f1``.

    ``acc0`` holds ``ea + eb 0`` (engine_acceleration(0.0) before its pairs), ``f1`` the
    force's slope ``g b + eb``.
    """
    for p in range(n_p):
        i = int(pf[p, 0])
        acc0[i] += (pz[p, 3] * complex(1.0, 0.0)).real
        f1[i] += (pz[p, 3] * pz[p, 0]).real


__all__ = ['act_command', 'act_event_time', 'act_finish', 'act_start', 'actuator_constants',
           'add_modal', 'engine_arrays', 'fairing_terms', 'pair_values', 'pair_velocity',
           'pair_xyz', 'pieces_forcing', 'third_terms']
