# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What the event kernel reads off a segment: the modal state, sensor rates, load channels.

Each reading is taken on its own grid (core.timegrid: ``k / rate``) on the segment that holds
the time, before any cut at it (:mod:`.event_kernel`): the modes' q and q' from the segment's
closed form (Segment.state, EngineSegment.state with the engine pairs of
:mod:`.engine_pairs`), each IMU's bending rate ``sum phi_i'(x_s) q_i'`` and each load channel
``sum_i c_i q_i`` (a station's bending moment or shear, the mode-displacement method), of
which the kernel keeps the largest magnitude.
"""

import cmath
import math

from numba import njit

from .engine_pairs import add_modal, pair_velocity
from .kernel_cache import install

install()  # numba caches these kernels keyed by all their sources (kernel_cache)


@njit(cache=True, _nrt=False)   # allocates nothing: no reference counts
def _sensors_until(limit, inclusive, seg_t0, n, p1, yv0, d2, sg, wd, n_s, s_rate, s_slope,
                   s_k, s_next, peaks, vel, skip, amp_v, rot, n_p, pz, pf):
    """
    Take every reading due before ``limit`` (or at it, ``inclusive``) on the current segment.

    Sensors on the same grid share one evaluation of the modal velocities (Segment.state).
    A sensor whose rate cannot reach its peak so far on this segment (``|sum s_i p1_i| +
    sum |s_i| hypot(yv0_i, d2_i)`` bounds it, the decay factors being <= 1) skips the
    evaluation: the maximum is the same. ``rot`` keeps exp, cos and sin of the last offset
    (offset, then n of each): the readings fall at the same offsets of most segments. With
    engine pairs (``n_p``) every reading is taken.
    """
    for i in range(n):
        amp_v[i] = math.sqrt(yv0[i] * yv0[i] + d2[i] * d2[i])
    for s in range(n_s):
        bound = 0.0
        drift = 0.0
        for i in range(n):
            drift += s_slope[s, i] * p1[i]
            bound += abs(s_slope[s, i]) * amp_v[i]
        skip[s] = n_p == 0 and (abs(drift) + bound) * (1.0 + 1e-9) < peaks[s]
    while True:
        t = math.inf
        for s in range(n_s):
            t = min(t, s_next[s])
        if not (t < limit or (inclusive and t == limit)):
            return
        need = False
        for s in range(n_s):
            if s_next[s] == t and not skip[s]:
                need = True
        if need:
            tau = t - seg_t0
            if tau != rot[0]:
                rot[0] = tau
                for i in range(n):
                    wt = wd[i] * tau
                    rot[1 + i] = math.exp(-sg[i] * tau)
                    rot[1 + n + i], rot[1 + 2 * n + i] = math.cos(wt), math.sin(wt)
            for i in range(n):
                e, cos, sin = rot[1 + i], rot[1 + n + i], rot[1 + 2 * n + i]
                vel[i] = p1[i] + e * (yv0[i] * cos + d2[i] * sin)
            lam_now = complex(math.nan, 0.0)
            e_lam = complex(0.0, 0.0)
            for p in range(n_p):    # the engine pairs (written out: no array handed on)
                i = int(pf[p, 0])
                if pz[p, 0] != lam_now:
                    lam_now = pz[p, 0]
                    e_lam = cmath.exp(lam_now * tau)
                e = rot[1 + i]
                e_mu = complex(e * rot[1 + n + i], e * rot[1 + 2 * n + i])
                vel[i] += pair_velocity(pz[p, 1], pz[p, 2], pz[p, 4], pz[p, 6], pf[p, 5],
                                        pf[p, 4], tau, e_mu, e_lam)
        for s in range(n_s):
            if s_next[s] == t:
                if not skip[s]:
                    rate = 0.0
                    for i in range(n):
                        rate += vel[i] * s_slope[s, i]
                    peaks[s] = max(peaks[s], abs(rate))
                s_k[s] += 1
                s_next[s] = s_k[s] / s_rate[s]


@njit(cache=True, _nrt=False)   # allocates nothing: no reference counts
def _state(tau, n, p0, p1, y0, c2, yv0, d2, sg, wd, q, v, n_p, pz, pf):
    """Segment.state (EngineSegment.state): q and q' of every mode at offset tau, into q, v."""
    for i in range(n):
        e = math.exp(-sg[i] * tau)
        wt = wd[i] * tau
        cos, sin = math.cos(wt), math.sin(wt)
        q[i] = p0[i] + p1[i] * tau + e * (y0[i] * cos + c2[i] * sin)
        v[i] = p1[i] + e * (yv0[i] * cos + d2[i] * sin)
    add_modal(n_p, pz, pf, tau, q, v)


@njit(cache=True, _nrt=False)   # allocates nothing: no reference counts
def _loads_until(limit, inclusive, seg_t0, n, p0, p1, y0, c2, yv0, d2, sg, wd, n_l, l_rate,
                 l_coef, l_at, l_peaks, q, v, n_p, pz, pf):
    """
    Take every load sample due before ``limit`` (or at it, ``inclusive``) on this segment.

    The loads' grid is ``k / l_rate`` (``l_at`` = [k, its time]); at each time q from the
    segment's closed form (Segment.state), each channel ``sum_i c_i q_i`` (the
    mode-displacement method) and its largest magnitude so far.
    """
    if n_l == 0:
        return
    while l_at[1] < limit or (inclusive and l_at[1] == limit):
        _state(l_at[1] - seg_t0, n, p0, p1, y0, c2, yv0, d2, sg, wd, q, v, n_p, pz, pf)
        for k in range(n_l):
            value = 0.0
            for i in range(n):
                value += l_coef[k, i] * q[i]
            l_peaks[k] = max(l_peaks[k], abs(value))
        l_at[0] += 1.0
        l_at[1] = l_at[0] / l_rate
