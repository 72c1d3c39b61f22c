# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The engines' forcing in the compiled vehicle kernel (docs/model.md section 10): the pairs.

The actuator is the core's own (:mod:`lv_aeroelastic.core.engine_kernel`: the scalar solver
calls the same compiled functions). Here the forcing as the kernel takes it, beside the
scalar segment's folded form: :func:`pieces_forcing` gives each mode's polynomial part
(``ea + eb tau``) and the ``Re[K exp(lambda tau)]`` pairs of the free pieces (K,
K / (lambda - conj(mu)), h = lambda - mu), :func:`pair_values` a pair's q, q', q'' by the
divided differences (resonance included), :func:`fairing_terms` the pairs' share of y_f and
its two derivatives (what the kernel's root finding adds to the modes' closed form).
:func:`engine_arrays` packs many cases' engines and commands. The helpers that allocate
nothing are compiled without numba's reference counting (``_nrt=False``).

A pair is a row of ``pz`` (lambda, mu, h, K, kx = K / (lambda - conj(mu)), kx / h, kx mu / h)
and of ``pf`` (mode, phi_i(x_f), 2 zeta_i w_i, w_i^2, w_d,i, |h|): the last two of ``pz`` and
``|h|`` spare the sub-step values and the readings a complex division each (0 at resonance).
"""

import cmath
import math

from numba import njit
import numpy as np

from .engine_kernel import actuator_constants, FREE, KIND, LAM_IM, LAM_RE, \
    polynomial_forcing
from .kernel_cache import install

install()  # numba caches these kernels keyed by all their sources (kernel_cache)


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


# the forcing ----------------------------------------------------------------------------------
@njit(cache=True, _nrt=False)
def pieces_forcing(n_e, n, piece, amp, const, ce, ke, sg, wd, phi, tz, w2, ea, eb, pz, pf):
    """
    EngineSegment.__init__: each mode's polynomial part ``ea + eb tau`` and the pairs.

    ``ce``, ``ke``: (engine, mode) modal coefficients. Returns the number of pairs (rows of
    ``pz``, ``pf``); engines in file order, modes within each, as the scalar segment keeps them.
    """
    polynomial_forcing(n_e, n, piece, ce, ea, eb)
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


@njit(cache=True, _nrt=False, inline='always')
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


__all__ = ['add_modal', 'engine_arrays', 'fairing_terms', 'pair_values', 'pair_velocity',
           'pair_xyz', 'pieces_forcing', 'third_terms']
