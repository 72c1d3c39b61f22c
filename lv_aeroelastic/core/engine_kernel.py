# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The compiled arithmetic of one engine segment (MODEL.md section 10, core.engine_forcing).

A closed loop cuts a segment at every gimbal command (400 a second in a HIL bench), and each
segment is sampled a few times (ticks, IMU readings): in plain Python that costs more than
all the rest of the node's simulation. These three functions are the per-mode loops of
:class:`~lv_aeroelastic.core.engine_forcing.EngineSegment`, operation for operation, on
arrays: :func:`fold` its coefficients (the forcing's polynomial part in each mode's
particular solution, each free engine's ``Re[P_i exp(lambda tau)]`` folded into the
homogeneous part, Segment's rows and y_f terms), :func:`state` q and q' at one offset,
:func:`acceleration` q'' from the modal equation. They allocate nothing (no reference
counting), so a call from Python costs well under a microsecond.

Layouts: ``modes`` (n, 6) per mode (w^2, sigma, w_d, 2 sigma, g, phi_i(x_f)); ``pieces``
(E, 5) per engine (kind, base, slope, Re C, Im C) with kind :data:`FREE` for a free piece,
base its constant forcing angle (delta_0 rate-limited, else the command) and slope its rate
(rate-limited) or 0; ``ce`` (E, n) the modal coefficients c_ie, ``g`` and ``gd`` (E, n) the
complex ``c_ie + k_ie lambda_e^2`` and ``g / D_i(lambda_e)`` (0 near resonance), ``lam`` (E)
the actuators' poles. Out: ``rows`` (n, 8) Segment.rows, ``terms`` (n + E, 6) Segment.terms
(the first ``count``), ``pp`` (n, 2E) each mode's P and P lambda per engine (0 unless free),
``ea``, ``eb`` (n) and ``ks`` (E, n) the engines' modal acceleration
``ea + eb tau + Re[ks exp(lambda tau)]``.
"""

import cmath
import math

from numba import njit
import numpy as np

FREE = 1.0


@njit(cache=True, _nrt=False)
def fold(modes, q0, v0, a, b, pieces, ce, g, gd, lam, rows, terms, pp, ea, eb, ks):
    """Fill the segment's coefficients; return (Y0, Y1, count of y_f terms)."""
    n, big_e = q0.shape[0], pieces.shape[0]
    for i in range(n):
        ea[i] = 0.0
        eb[i] = 0.0
    for e in range(big_e):
        for i in range(n):
            ea[i] += ce[e, i] * pieces[e, 1]
            eb[i] += ce[e, i] * pieces[e, 2]
    y_0 = y_1 = 0.0
    for i in range(n):
        w2, sigma, wd, two_zw, gain, ph = (modes[i, 0], modes[i, 1], modes[i, 2],
                                           modes[i, 3], modes[i, 4], modes[i, 5])
        xq = xv = 0.0
        for e in range(big_e):
            if pieces[e, 0] == FREE:
                amp = complex(pieces[e, 3], pieces[e, 4])
                p = amp * gd[e, i]
                pl = p * lam[e]
                xq += p.real    # the particular solution's value and rate at tau = 0,
                xv += pl.real   # which the homogeneous part cancels
                ks[e, i] = amp * g[e, i]
            else:
                p = pl = 0j
                ks[e, i] = 0j
            pp[i, e] = p
            pp[i, big_e + e] = pl
        p1 = (gain * b + eb[i]) / w2
        p0 = (gain * a + ea[i]) / w2 - two_zw * p1 / w2
        y0 = q0[i] - p0 - xq
        yv0 = v0[i] - p1 - xv
        c2 = (yv0 + sigma * y0) / wd
        d2 = -(sigma * yv0 + w2 * y0) / wd
        rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3] = sigma, wd, p0, p1
        rows[i, 4], rows[i, 5], rows[i, 6], rows[i, 7] = y0, c2, yv0, d2
        y_0 += ph * p0
        y_1 += ph * p1
        terms[i, 0], terms[i, 1], terms[i, 2] = sigma, wd, ph * y0
        terms[i, 3], terms[i, 4], terms[i, 5] = ph * c2, ph * yv0, ph * d2
    count = n
    for e in range(big_e):
        if pieces[e, 0] != FREE:
            continue
        # Re[P_y exp(lambda tau)] on y_f, P_y = sum_i phi_i P_i: a term like a mode's
        py = pyl = 0j
        for i in range(n):
            py += modes[i, 5] * pp[i, e]
            pyl += modes[i, 5] * pp[i, big_e + e]
        terms[count, 0], terms[count, 1] = -lam[e].real, lam[e].imag
        terms[count, 2], terms[count, 3] = py.real, -py.imag
        terms[count, 4], terms[count, 5] = pyl.real, -pyl.imag
        count += 1
    return y_0, y_1, count


@njit(cache=True, _nrt=False)
def state(rows, pp, pieces, lam, tau, q, v):
    """Segment.state with the free engines' terms: q and q' of every mode at ``tau``."""
    n, big_e = rows.shape[0], pieces.shape[0]
    for i in range(n):
        s, w = rows[i, 0], rows[i, 1]
        e = math.exp(-s * tau)
        cos, sin = math.cos(w * tau), math.sin(w * tau)
        qi = rows[i, 2] + rows[i, 3] * tau + e * (rows[i, 4] * cos + rows[i, 5] * sin)
        vi = rows[i, 3] + e * (rows[i, 6] * cos + rows[i, 7] * sin)
        for k in range(big_e):
            if pieces[k, 0] == FREE:
                ek = cmath.exp(lam[k] * tau)
                qi += (pp[i, k] * ek).real
                vi += (pp[i, big_e + k] * ek).real
        q[i] = qi
        v[i] = vi


@njit(cache=True, _nrt=False)
def acceleration(modes, a, b, ea, eb, ks, pieces, lam, tau, q, v, out):
    """Return q'' of every mode at ``tau`` (the modal equation, the engines' forcing in it)."""
    n, big_e = q.shape[0], pieces.shape[0]
    f = a + b * tau
    for i in range(n):
        ei = ea[i] + eb[i] * tau
        for k in range(big_e):
            if pieces[k, 0] == FREE:
                ei += (ks[k, i] * cmath.exp(lam[k] * tau)).real
        out[i] = modes[i, 4] * f - modes[i, 3] * v[i] - modes[i, 0] * q[i] + ei


def warm_up() -> None:
    """Load (or compile) the three functions now, not at the first command of a run."""
    n, big_e = 1, 1
    modes = np.ones((n, 6))
    pieces = np.array([[FREE, 0.0, 0.0, 1.0, 0.0]])
    z = np.zeros((big_e, n), dtype=complex)
    lam = np.array([-1.0 + 1.0j])
    rows, terms = np.zeros((n, 8)), np.zeros((n + big_e, 6))
    pp = np.zeros((n, 2 * big_e), dtype=complex)
    ea, eb, q, v = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    fold(modes, q, v, 0.0, 0.0, pieces, np.zeros((big_e, n)), z, z, lam, rows, terms, pp,
         ea, eb, z.copy())
    state(rows, pp, pieces, lam, 0.0, q, v)
    acceleration(modes, 0.0, 0.0, ea, eb, z, pieces, lam, 0.0, q, v, np.zeros(n))
