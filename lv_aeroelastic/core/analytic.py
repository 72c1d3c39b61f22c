# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's multiple-scales results, one function per equation (docs/model.md section 5).

Notation: ``f`` frequency in Hz, ``zeta`` damping ratio, ``dt`` flow lag in seconds, ``z_cr``
critical deflection, ``r`` response amplitude. The salient ratio ``F = f dt / zeta`` appears
everywhere; with ``s = sqrt(r^2 - z_cr^2)`` the limit cycles of Eqs. (30)-(31) are
``s_lc = F (1 + u)`` and ``s_u = F (1 - u)``, u from Eq. (26).
"""

from __future__ import annotations

import functools
import math

import numpy as np

G0 = 9.80665
FT = 0.3048


def salient_ratio(f: float, zeta: float, dt: float) -> float:
    """``f dt / zeta``: the largest z_cr with a limit cycle (Eq. 26, bound of Eqs. 30-31)."""
    return f * dt / zeta


critical_deflection_max = salient_ratio


def u_parameter(f: float, zeta: float, dt: float, z_cr: float) -> float:
    """Eq. (26): ``u = sqrt(1 - (z_cr / (f dt / zeta))^2)``; NaN beyond the existence bound."""
    q = z_cr / salient_ratio(f, zeta, dt)
    return math.sqrt(1.0 - q * q) if q <= 1.0 else math.nan


def limit_cycle_amplitude(f: float, zeta: float, dt: float, z_cr: float) -> float:
    """Eq. (30): stable limit cycle amplitude r_lc (NaN when z_cr > f dt / zeta)."""
    big_f = salient_ratio(f, zeta, dt)
    return big_f * math.sqrt(2.0 * (1.0 + u_parameter(f, zeta, dt, z_cr)))


def unstable_limit_cycle_amplitude(f: float, zeta: float, dt: float, z_cr: float) -> float:
    """Eq. (31): unstable limit cycle amplitude r_u (NaN when z_cr > f dt / zeta)."""
    big_f = salient_ratio(f, zeta, dt)
    return big_f * math.sqrt(2.0 * (1.0 - u_parameter(f, zeta, dt, z_cr)))


def _pulse_ratio(r, z_cr):
    """``sqrt(r^2 - z_cr^2) / r^2``, zero below z_cr where no flow change occurs."""
    r = np.asarray(r, dtype=float)
    s = np.sqrt(np.clip(r * r - z_cr * z_cr, 0.0, None))
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(r > 0.0, s / (r * r), 0.0)


def frequency_ratio_zero_order(r, z_cr: float):
    """Eq. (27): ``w_e / w = 1 + (2/pi) sqrt(r^2 - z_cr^2) / r^2``."""
    return 1.0 + (2.0 / math.pi) * _pulse_ratio(r, z_cr)


def frequency_ratio(r, z_cr: float):
    """Eq. (29), bracket as docs/model.md reads it: ``(1 + sqrt(1 + (8/pi) s / r^2)) / 2``."""
    return 0.5 * (1.0 + np.sqrt(1.0 + (8.0 / math.pi) * _pulse_ratio(r, z_cr)))


def aerodynamic_damping(r, f: float, dt: float, z_cr: float):
    """Eq. (39): aerodynamic damping ``n_dot = -2 f dt sqrt(r^2 - z_cr^2) / r^2``."""
    return -2.0 * f * dt * _pulse_ratio(r, z_cr)


def aerodynamic_stiffness(r, z_cr: float):
    """Eq. (40): aerodynamic stiffness ``n = (4/pi) sqrt(r^2 - z_cr^2) / r^2``."""
    return (4.0 / math.pi) * _pulse_ratio(r, z_cr)


def effective_damping(r, f: float, zeta: float, dt: float, z_cr: float):
    """Eq. (42): net damping ratio ``zeta_e = zeta + n_dot`` at amplitude r (e.g. -0.025)."""
    return zeta + aerodynamic_damping(r, f, dt, z_cr)


def effective_damping_hopf(t, r_ic: float, f: float, zeta: float, dt: float):
    """Eq. (43), z_cr = 0: ``zeta_e`` along the Eq. (32) envelope at time t."""
    q = 1.0 - r_ic / (2.0 * f * dt / zeta)
    return zeta * q / (q - np.exp(zeta * 2.0 * math.pi * f * np.asarray(t, dtype=float)))


def hopf_rest_amplitude(r: float | None, dt: float) -> float:
    """
    Amplitude at which Eqs. (45)-(46) are quoted: ``r``, or ``dt`` at exact rest.

    With z_cr = 0 the flow-state force is a relay: its describing function ``4 / (pi r)``
    (Eq. 46b) and the damping ``-r_lc / r`` (Eq. 46a) are unbounded as r -> 0+, so the
    eigenvalues at exact rest are singular. The project quotes them at ``r = dt`` (the
    normalized response is of order the lag after the first cycles, Eq. 49:
    ``r < 4 pi f^2 dt t``). Only the conclusion is amplitude-free: ``zeta_e < 0`` for every
    ``r < r_lc``, so rest is unstable (subcritical Hopf bifurcation).
    """
    return dt if r is None or r <= 0.0 else r


def effective_damping_at_rest(f: float, zeta: float, dt: float, z_cr: float,
                              r: float | None = None) -> float:
    """
    Damping ratio of the rest state's eigenvalues: zeta (Eq. 44) or Eq. (46a) for z_cr = 0.

    Eq. (46a): ``zeta_e = zeta (1 - r_lc / r)``, ``r_lc = 2 f dt / zeta``, at the amplitude of
    :func:`hopf_rest_amplitude` (equal to Eq. 42 at that r).
    """
    if z_cr != 0.0:
        return zeta
    return zeta * (1.0 - (2.0 * f * dt / zeta) / hopf_rest_amplitude(r, dt))


def eigenvalues_at_rest(f: float, zeta: float, dt: float, z_cr: float,
                        r: float | None = None) -> tuple[complex, complex]:
    """
    Jacobian eigenvalues at (z, z') = (0, 0).

    Eq. (44) for z_cr != 0 (free vibration: the rest state is stable). For z_cr = 0, Eqs.
    (45)-(46) at amplitude ``r`` (default, and for r = 0: ``dt``, see
    :func:`hopf_rest_amplitude`; r -> 0+ is singular): ``zeta_e = zeta (1 - r_lc / r)``,
    ``w_e = w sqrt(1 + 4 / (pi r))``.
    """
    w = 2.0 * math.pi * f
    if z_cr != 0.0:
        root = complex(0.0, w * math.sqrt(1.0 - zeta * zeta))
        return (complex(-zeta * w) + root, complex(-zeta * w) - root)
    r = hopf_rest_amplitude(r, dt)
    zeta_e = effective_damping_at_rest(f, zeta, dt, z_cr, r)
    w_e = w * math.sqrt(1.0 + 4.0 / (math.pi * r))
    root = complex(0.0, w) * complex((w_e / w) ** 2 - zeta_e ** 2) ** 0.5
    return (complex(-zeta_e * w) + root, complex(-zeta_e * w) - root)


def amplitude_rate(r, f: float, zeta: float, dt: float, z_cr: float):
    """
    Eq. (23a) in time: ``dr/dt = zeta w [-r + 2 F sqrt(r^2 - z_cr^2) / r]``, free below z_cr.

    With z_cr = 0 the bracket's ``s / r`` is 1 for every r > 0 and is taken as its limit 1 at
    r = 0: the flow changes from rest (Eq. 47), so rest is no equilibrium of Eq. (23a).
    """
    r = np.asarray(r, dtype=float)
    w = 2.0 * math.pi * f
    s_over_r = np.where(r > 0.0, r * _pulse_ratio(r, z_cr), 1.0 if z_cr == 0.0 else 0.0)
    return zeta * w * (-r + 2.0 * salient_ratio(f, zeta, dt) * s_over_r)


def envelope_hopf(t, r_ic: float, f: float, zeta: float, dt: float):
    """Eq. (32) with Eq. (33), z_cr = 0: ``r = exp(-zeta w t)(r_ic - r_lc) + r_lc``."""
    r_lc = 2.0 * f * dt / zeta
    decay = np.exp(-zeta * 2.0 * math.pi * f * np.asarray(t, dtype=float))
    return decay * (r_ic - r_lc) + r_lc


def initial_growth(t, f: float, zeta: float, dt: float):
    """Eq. (47): envelope from rest, z_cr = 0: ``r = (2 f dt/zeta)(1 - exp(-2 pi f zeta t))``."""
    t = np.asarray(t, dtype=float)
    return (2.0 * f * dt / zeta) * (1.0 - np.exp(-2.0 * math.pi * f * zeta * t))


def growth_rate_bound(f: float, dt: float) -> float:
    """Eq. (49): ``r < (4 pi f^2 dt) t``; returns the rate ``4 pi f^2 dt`` in 1/s."""
    return 4.0 * math.pi * f * f * dt


def time_in_regime(mach_interval: float, acceleration_mps2: float = G0,
                   speed_of_sound_mps: float = 1000.0 * FT) -> float:
    """Eq. (48): ``t_max = c dM / x_ddot`` (SI units; defaults 1 g and 1000 ft/s)."""
    return speed_of_sound_mps * mach_interval / acceleration_mps2


class _ScalarMath:
    """The three functions :meth:`Envelope._time_of` needs, for Python floats (no numpy)."""

    log = staticmethod(math.log)
    absolute = staticmethod(abs)
    arctan = staticmethod(math.atan)


@functools.lru_cache(maxsize=1)
def _table_fractions() -> np.ndarray:
    """
    Fractions of the way from the goal of :class:`Envelope`'s table, from 1 down to 1e-13.

    Linear steps and, near the goal where t(s) grows logarithmically, geometric ones; built
    once (sorted and de-duplicated without numpy.unique, whose first call costs milliseconds
    that a regime entry in the real-time node must not pay).
    """
    frac = np.sort(np.concatenate((np.linspace(0.0, 1.0, 4001)[1:],
                                   np.geomspace(1e-13, 1.0, 4000))))
    frac = frac[np.concatenate(([True], np.diff(frac) > 0.0))][::-1]
    frac.setflags(write=False)
    return frac


class Envelope:
    """
    Multiple-scales envelope r(t) from r_ic: Eq. (25), inverted for r, for all cases.

    Eq. (25) gives t as a closed function of ``s = sqrt(r^2 - z_cr^2)``; it is tabulated once
    and inverted by interpolation plus Newton steps on Eq. (23a), so many times evaluate at
    once. Below z_cr no flow change occurs and r decays freely, ``r' = -zeta w r``; a response
    starting between z_cr and r_u reaches z_cr in finite time and then decays freely. Where
    Eq. (25) has no real solution (z_cr > f dt / zeta: no limit cycle, u imaginary) t(s) is
    the same integral of Eq. (24) in its arctangent form, and at z_cr = f dt / zeta (u = 0,
    the two limit cycles merge) in its double-root form: closed forms throughout, no
    quadrature. With z_cr = 0 the envelope is exactly Eq. (32), for every r_ic >= 0: from
    rest it grows as Eq. (47), since the flow changes at any z (the Hopf case).
    """

    def __init__(self, r_ic: float, f: float, zeta: float, dt: float, z_cr: float):
        self.r_ic, self.f, self.zeta, self.dt, self.z_cr = abs(r_ic), f, zeta, dt, z_cr
        self.sigma = zeta * 2.0 * math.pi * f
        self.big_f = salient_ratio(f, zeta, dt)
        self.u = u_parameter(f, zeta, dt, z_cr)
        self.r_lc = limit_cycle_amplitude(f, zeta, dt, z_cr)
        self.r_u = unstable_limit_cycle_amplitude(f, zeta, dt, z_cr)
        self._table = None
        self._fixed = None
        self._hopf = z_cr == 0.0
        if not self._hopf and self.r_ic > z_cr:
            self._s_ic = math.sqrt(self.r_ic ** 2 - z_cr ** 2)
            self._tabulate()

    def _s_rate(self, s):
        """ds/dt from Eq. (23a): ``sigma (2 F - (s^2 + z_cr^2) / s)``."""
        return self.sigma * (2.0 * self.big_f - (s * s + self.z_cr ** 2) / s)

    def _time_of(self, s, xp=np):
        """
        Time for s to go from s_ic to s: ``-(1/sigma) int s ds / (s^2 - 2 F s + z_cr^2)``.

        That is Eq. (24) with ds/dt from Eq. (23a); its closed form is Eq. (25) (log form)
        when the roots ``F (1 +- u)`` are real, ``log + F / (F - s)`` when they coincide
        (u = 0) and ``log + arctan`` when they are complex (no limit cycle).
        ``xp`` is numpy for arrays, :class:`_ScalarMath` for one float.
        """
        big_f, u, s_ic = self.big_f, self.u, self._s_ic
        if u > 0.0:
            s_lc, s_u = big_f * (1.0 + u), big_f * (1.0 - u)
            first = (1.0 + u) / (2.0 * u) * xp.log(xp.absolute((s_lc - s) / (s_lc - s_ic)))
            second = 0.0 if u == 1.0 else (1.0 - u) / (2.0 * u) * xp.log(
                xp.absolute((s_ic - s_u) / (s - s_u)))
            return -(first + second) / self.sigma
        if u == 0.0:
            integral = (xp.log(xp.absolute((s - big_f) / (s_ic - big_f)))
                        - big_f / (s - big_f) + big_f / (s_ic - big_f))
            return -integral / self.sigma
        k = math.sqrt(self.z_cr ** 2 - big_f ** 2)
        integral = (0.5 * xp.log(((s - big_f) ** 2 + k * k) / ((s_ic - big_f) ** 2 + k * k))
                    + big_f / k * (xp.arctan((s - big_f) / k) - xp.arctan((s_ic - big_f) / k)))
        return -integral / self.sigma

    def _tabulate(self):
        s_ic, u, big_f = self._s_ic, self.u, self.big_f
        for s_eq in (big_f * (1.0 + u), big_f * (1.0 - u)):  # NaN (no limit cycle) never equal
            if abs(s_ic - s_eq) < 1e-12 * (1 + s_ic):
                self._fixed = self.r_ic  # starts on a limit cycle (Eq. 25 equilibrium)
                return
        rate = float(self._s_rate(s_ic))
        if rate > 0.0 or (not math.isnan(u) and s_ic > big_f * (1.0 + u)):
            goal = big_f * (1.0 + u)  # grows toward the stable limit cycle, or decays to it
        else:
            goal = 0.0  # decays to z_cr, then freely
        s = goal + (s_ic - goal) * _table_fractions()
        with np.errstate(divide='ignore', invalid='ignore'):
            t = self._time_of(s)
        ok = np.isfinite(t)
        self._table = (t[ok], s[ok])
        self._goal = goal
        self._t_cr = float(t[ok][-1]) if goal == 0.0 else math.inf

    def __call__(self, t):
        """Envelope r at time(s) t >= 0 since r_ic."""
        t = np.asarray(t, dtype=float)
        if self._hopf:
            return envelope_hopf(t, self.r_ic, self.f, self.zeta, self.dt)
        if self._fixed is not None:
            return np.full_like(t, self._fixed)
        if self._table is None:
            return self._free(t, 0.0, self.r_ic)
        t_tab, s_tab = self._table
        s = np.interp(t, t_tab, s_tab)
        inside = t < t_tab[-1]
        with np.errstate(divide='ignore', invalid='ignore'):
            for _ in range(2):
                rate = self._s_rate(np.where(s > 0, s, 1.0))
                step = (self._time_of(s) - t) * rate
                s = np.where(inside & np.isfinite(step) & (s > 0), s - step, s)
        s = np.where(inside, s, self._goal)
        r = np.sqrt(s * s + self.z_cr ** 2)
        if self._goal == 0.0:
            r = np.where(t < self._t_cr, r, self._free(t, self._t_cr, self.z_cr))
        return r

    def at(self, t: float) -> float:
        """Envelope at one time: the scalar path of :meth:`__call__` (no numpy overhead)."""
        if self._hopf:
            return self.r_lc + (self.r_ic - self.r_lc) * math.exp(-self.sigma * t)
        if self._fixed is not None:
            return self._fixed
        if self._table is None:
            return self.r_ic * math.exp(-self.sigma * t)
        t_tab, s_tab = self._table
        if t >= t_tab[-1]:
            if self._goal == 0.0:
                return self.z_cr * math.exp(-self.sigma * (t - self._t_cr))
            return math.sqrt(self._goal ** 2 + self.z_cr ** 2)
        s = float(np.interp(t, t_tab, s_tab))
        for _ in range(2):
            if s <= 0.0:
                break
            try:
                step = (self._time_of(s, _ScalarMath) - t) * self._s_rate(s)
            except (ValueError, ZeroDivisionError):
                break  # s is on a root of Eq. (23a) to round-off: nothing to refine
            if math.isfinite(step):
                s -= step
        return math.sqrt(s * s + self.z_cr ** 2)

    def _free(self, t, t0, r0):
        """Free decay below z_cr: ``r = r0 exp(-zeta w (t - t0))``."""
        return r0 * np.exp(-self.sigma * (t - t0))
