# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The engines' compiled arithmetic (docs/model.md section 10): the gimbal actuator, one segment.

One algorithm for the scalar solver and the sweeps' batch kernel, which both call these.

The actuator (:class:`~lv_aeroelastic.core.actuator.GimbalActuator` holds its arrays):
:func:`act_start` the closed-form piece from the state (free, rate-limited or at rest),
:func:`act_event_time` its next event (the rate limit's closed-form exit; the entry found on
32 sub-steps of the actuator's damped period with the solver's safeguarded Newton/bisection,
a grazing maximum included), :func:`act_finish` the state at the piece's end, entering or
leaving the limit. Per engine ``e`` (the functions take the arrays and ``e``: no views, no
reference counts) the actuator state is a row of ``state`` (:data:`DELTA`, :data:`RATE`,
:data:`COMMAND`, :data:`LIMITED` (+-1 or 0), :data:`LEFT` (1: just left the limit)), its
constants a row of ``const`` (:data:`W`, :data:`ZETA`, :data:`LAM_RE`, :data:`LAM_IM`,
:data:`RLIM`, :data:`PLIM`, :data:`WINDOW`), its piece a row of ``piece`` (:data:`KIND`,
:data:`P_COMMAND`, :data:`DELTA0`, :data:`RATE0`, :data:`SLOPE`) and a complex amplitude C
(``delta = command + Re[C exp(lambda tau)]`` for a free piece).

One engine segment (:class:`~lv_aeroelastic.core.engine_forcing.EngineSegment`): a closed
loop cuts a segment at every gimbal command (400 a second in a HIL bench), and each is
sampled a few times (ticks, IMU readings). :func:`fold` fills its coefficients: the
forcing's polynomial part (:func:`polynomial_forcing`, where the batch kernel's pairs start
too) in each mode's particular solution, and each free engine's ``Re[P_i exp(lambda tau)]``
folded into the homogeneous part (Segment's rows and y_f terms);
:func:`state` gives q and q' at one offset, :func:`acceleration` q'' from the modal equation.
Their layouts: ``modes`` (n, 6) per mode (w^2, sigma, w_d, 2 sigma, g, phi_i(x_f)); ``ce``
(E, n) the modal coefficients c_ie, ``g`` and ``gd`` (E, n) the complex ``c_ie + k_ie
lambda_e^2`` and ``g / D_i(lambda_e)`` (0 near resonance), ``lam`` (E) the actuators' poles.
Out: ``rows`` (n, 8) Segment.rows, ``terms`` (n + E, 6) Segment.terms (the first
``count``), ``pp`` (n, 2E) each mode's P and P lambda per engine (0 unless free), ``ea``,
``eb`` (n) and ``ks`` (E, n) the engines' modal acceleration ``ea + eb tau + Re[ks
exp(lambda tau)]``.

Everything here allocates nothing but the sub-step grids of the entry search, and most is
compiled without numba's reference counting (``_nrt=False``): a call from Python costs well
under a microsecond, and the kernel's atomic increments of every array handed on would cost
more than the arithmetic.
"""

import cmath
import math

from numba import njit
import numpy as np

from .event_search import ROOT_XTOL
from .kernel_cache import install

install()  # numba caches these kernels keyed by all their sources (kernel_cache)

SUBSTEPS = 32  # sub-steps of the actuator's damped period in the entry search
REST = 1e-13   # a free piece within this fraction of the position limit is at rest
# |delta'| within this fraction of the rate limit is at the limit: the one band in which
# act_start decides entering or leaving and _entry follows that decision
AT_LIMIT = 1e-12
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
    """
    Return the first offset in [start, horizon] where sign delta' reaches R from below, or inf.

    On sub-steps of 1/32 of the damped period delta' has at most one extremum each: an end
    beyond R brackets the one crossing, and a maximum of sign delta' inside a sub-step whose
    ends are below R is checked too (a grazing entry).
    """
    big_r = const[e, RLIM]
    n = SUBSTEPS
    # one pass over the sub-steps, keeping the values at the lower end (nothing allocated):
    # sub-steps ending below R are checked for a grazing maximum in order, the first ending
    # at or beyond R brackets the crossing
    tau_lo = start + (0 * (1.0 / n)) * (horizon - start)
    acc_lo = sign * act_derivative(piece, amp, const, e, tau_lo, 2)
    for k in range(n):
        tau_hi = start + ((k + 1) * (1.0 / n)) * (horizon - start) if k + 1 < n else \
            start + 1.0 * (horizon - start)
        r_hi = sign * act_derivative(piece, amp, const, e, tau_hi, 1)
        acc_hi = sign * act_derivative(piece, amp, const, e, tau_hi, 2)
        last = r_hi >= big_r
        lo, hi = tau_lo, tau_hi
        tau_lo, acc_peak, acc_lo = tau_hi, acc_lo, acc_hi
        if not (last or (acc_peak > 0.0 and acc_hi < 0.0)):
            continue
        if not last:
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
    """
    Return the first offset in [0, horizon] where |delta'| reaches R from inside, or inf.

    Each limit, +R and -R, is searched on its own. A piece that starts at the limit s R is
    leaving it (act_start decided so): s delta' falls away from R first (its delta'' is the
    law's, zero or inward but for round-off), so a return to s R counts only after the first
    minimum of s delta'; the opposite limit counts from the start.
    """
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
    act_event_time where no search is needed: (searched, time) of engine e.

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


# every engine of a segment at once (the scalar solver's calls) -----------------------------
@njit(cache=True, _nrt=False)
def start_all(n_e, state, const, piece, amp):
    """
    act_start engines 0..n_e-1; return (any not at rest at zero, shortest free window).

    None at rest at zero means no forcing: the plain segment. The window is the damped
    period of the free pieces (inf: none), which the segment's sub-steps must resolve.
    """
    forcing = False
    window = math.inf
    for e in range(n_e):
        act_start(state, const, piece, amp, e)
        if piece[e, KIND] == FREE:
            window = min(window, const[e, WINDOW])
        if piece[e, KIND] != REST_KIND or piece[e, P_COMMAND] != 0.0:
            forcing = True
    return forcing, window


@njit(cache=True)
def event_times(piece, amp, const, horizon, times):
    """act_event_time of every engine into ``times``; return the first."""
    first = math.inf
    for e in range(piece.shape[0]):
        times[e] = act_event_time(piece, amp, const, e, horizon)
        first = min(first, times[e])
    return first


@njit(cache=True, _nrt=False)
def finish_all(n_e, state, piece, amp, const, tau, events, toggle):
    """
    act_finish engines 0..n_e-1 at offset ``tau``.

    With ``toggle`` (the segment ended at an actuator event), engine e enters or leaves the
    rate limit where ``events[e]``.
    """
    for e in range(n_e):
        act_finish(state, piece, amp, const, e, tau, toggle and events[e])


@njit(cache=True, _nrt=False)
def gimbal_at(piece, amp, const, tau, out):
    """Every engine's delta, delta' and rate-limited flag (1, 0) at offset ``tau`` into ``out``."""
    for e in range(piece.shape[0]):
        out[e, 0] = act_angle(piece, amp, const, e, tau)
        out[e, 1] = act_derivative(piece, amp, const, e, tau, 1)
        out[e, 2] = 1.0 if piece[e, KIND] == LIMITED_KIND else 0.0


# one engine segment -----------------------------------------------------------------------
@njit(cache=True, _nrt=False)
def polynomial_forcing(n_e, n, piece, ce, ea, eb):
    """
    Fill the engines' polynomial forcing ``ea + eb tau`` per mode: c_ie times delta's line.

    That line is delta_0 + slope tau rate-limited, else the command (the free pieces'
    exponentials are apart); the batch kernel's pairs and the scalar fold both start here.
    """
    for i in range(n):
        ea[i] = 0.0
        eb[i] = 0.0
    for e in range(n_e):
        base = piece[e, DELTA0] if piece[e, KIND] == LIMITED_KIND else piece[e, P_COMMAND]
        for i in range(n):
            ea[i] += ce[e, i] * base
            eb[i] += ce[e, i] * piece[e, SLOPE]


@njit(cache=True, _nrt=False)
def fold(modes, q0, v0, a, b, piece, amp, ce, g, gd, lam, rows, terms, pp, ea, eb, ks):
    """Fill the segment's coefficients; return (Y0, Y1, count of y_f terms)."""
    n, big_e = q0.shape[0], piece.shape[0]
    polynomial_forcing(big_e, n, piece, ce, ea, eb)
    y_0 = y_1 = 0.0
    for i in range(n):
        w2, sigma, wd, two_zw, gain, ph = (modes[i, 0], modes[i, 1], modes[i, 2],
                                           modes[i, 3], modes[i, 4], modes[i, 5])
        xq = xv = 0.0
        for e in range(big_e):
            if piece[e, KIND] == FREE:
                p = amp[e] * gd[e, i]
                pl = p * lam[e]
                xq += p.real    # the particular solution's value and rate at tau = 0,
                xv += pl.real   # which the homogeneous part cancels
                ks[e, i] = amp[e] * g[e, i]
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
        if piece[e, KIND] != FREE:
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
def state(rows, pp, piece, lam, tau, q, v):
    """Segment.state with the free engines' terms: q and q' of every mode at ``tau``."""
    n, big_e = rows.shape[0], piece.shape[0]
    for i in range(n):
        s, w = rows[i, 0], rows[i, 1]
        e = math.exp(-s * tau)
        cos, sin = math.cos(w * tau), math.sin(w * tau)
        qi = rows[i, 2] + rows[i, 3] * tau + e * (rows[i, 4] * cos + rows[i, 5] * sin)
        vi = rows[i, 3] + e * (rows[i, 6] * cos + rows[i, 7] * sin)
        for k in range(big_e):
            if piece[k, KIND] == FREE:
                ek = cmath.exp(lam[k] * tau)
                qi += (pp[i, k] * ek).real
                vi += (pp[i, big_e + k] * ek).real
        q[i] = qi
        v[i] = vi


@njit(cache=True, _nrt=False)
def acceleration(modes, a, b, ea, eb, ks, piece, lam, tau, q, v, out):
    """Return q'' of every mode at ``tau`` (the modal equation, the engines' forcing in it)."""
    n, big_e = q.shape[0], piece.shape[0]
    f = a + b * tau
    for i in range(n):
        ei = ea[i] + eb[i] * tau
        for k in range(big_e):
            if piece[k, KIND] == FREE:
                ei += (ks[k, i] * cmath.exp(lam[k] * tau)).real
        out[i] = modes[i, 4] * f - modes[i, 3] * v[i] - modes[i, 0] * q[i] + ei


_WARM = []


def warm_up() -> None:
    """Load (or compile) what the scalar solver calls now, not at the first command of a run."""
    if _WARM:
        return
    n, big_e = 1, 1
    state_row = np.zeros((big_e, 5))
    const = np.array([[1.0, 0.5, -0.5, 0.8660254037844386, 1.0, 1.0, 7.255197456936871]])
    piece = np.zeros((big_e, 5))
    amp = np.zeros(big_e, dtype=complex)
    act_command(state_row, const, 0, 0.5)
    start_all(big_e, state_row, const, piece, amp)
    event_times(piece, amp, const, 1.0, np.zeros(big_e))
    finish_all(big_e, state_row, piece, amp, const, 0.1, np.zeros(big_e, dtype=np.bool_), True)
    gimbal_at(piece, amp, const, 0.1, np.zeros((big_e, 3)))
    modes = np.ones((n, 6))
    z = np.zeros((big_e, n), dtype=complex)
    lam = np.array([-0.5 + 0.8660254037844386j])
    rows, terms = np.zeros((n, 8)), np.zeros((n + big_e, 6))
    pp = np.zeros((n, 2 * big_e), dtype=complex)
    ea, eb, q, v = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    fold(modes, q, v, 0.0, 0.0, piece, amp, np.zeros((big_e, n)), z, z, lam, rows, terms, pp,
         ea, eb, z.copy())
    state(rows, pp, piece, lam, 0.0, q, v)
    acceleration(modes, 0.0, 0.0, ea, eb, z, piece, lam, 0.0, q, v, np.zeros(n))
    _WARM.append(True)
