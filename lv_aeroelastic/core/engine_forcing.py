# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The modes' closed form over one segment with the engines' forcing (docs/model.md section 10).

Engine e adds to mode i the modal acceleration ``c_ie delta_e + k_ie delta_e''`` with
``c_ie = phi_i(x_e) T_e / M_i`` and ``k_ie = (phi_i(x_e) m_e l_e - phi_i'(x_e) I_e) / M_i``
(:meth:`~lv_aeroelastic.core.engines.Engine.modal_coefficients`). Over a segment the
actuator is a closed form (:class:`~lv_aeroelastic.core.actuator.Piece`), so the forcing is

* a polynomial ``c_ie (delta_0 + s R tau)`` (rate-limited, delta'' = 0) or the constant
  ``c_ie delta_c`` (free or at rest), which joins the flow and buffet force's polynomial in
  the particular solution of :class:`~lv_aeroelastic.core.segment.Segment`; plus
* for a free piece, ``Re[K_ie exp(lambda_e tau)]`` with ``K_ie = C_e (c_ie + k_ie lambda_e^2)``.

Mode i (poles mu, conj(mu), ``D(z) = (z - mu)(z - conj(mu))``) answers ``exp(lambda tau)``
from zero initial conditions with the second divided difference of ``exp(z tau)`` over
(lambda, mu, conj(mu)). Away from resonance that is the textbook particular solution
``Re[P exp(lambda tau)]``, ``P = K / D(lambda)``, plus the homogeneous solution that cancels
its value ``Re P`` and rate ``Re(P lambda)`` at tau = 0: both fold into the base segment's
closed form (its homogeneous coefficients, and one damped cosine per engine on y_f), so a
segment costs one exponential per engine, whatever the number of modes. The constants
``c_ie``, ``G_ie = c_ie + k_ie lambda_e^2`` and ``G_ie / D_i(lambda_e)`` depend on the
configuration only and are computed once (:class:`EngineModes`), not per segment.

Near resonance (``|D(lambda)| < w_i^2``: the actuator pole near a mode pole) P grows like
1 / |lambda - mu| while the response over a segment stays bounded, so the folded form would
lose digits; such a pair keeps the divided difference (:class:`_Pair`):

    X(tau) = (D1 - D2) / (lambda - conj(mu)),
    D1 = (exp(lambda tau) - exp(mu tau)) / (lambda - mu) = exp(mu tau) expm1(h tau) / h,
    D2 = exp(-sigma tau) sin(w_d tau) / w_d,                 h = lambda - mu,

with the complex expm1 accurate near 0, so D1 keeps its digits as h goes to 0 and is
``tau exp(mu tau)`` at h = 0 (the resonant solution). ``lambda - conj(mu)`` never vanishes
(both poles lie in the upper half plane). Folding is exact algebra; its round-off is
``eps |P| (1 + |lambda| / w_d)``, and with ``|D(lambda)| >= w_i^2`` that is at most
``eps |K| / w_i^2 (1 + |lambda| / w_d)``: round-off of the static response to the forcing.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from .segment import Segment

# a (mode, engine) pair folds into the closed form when |D(lambda)| >= FOLD w_i^2
FOLD = 1.0


def expm1(z):
    """Return exp(z) - 1 for complex z, accurate near 0 (a scalar: from the real expm1)."""
    if isinstance(z, complex):
        x, y = z.real, z.imag
        s = math.sin(0.5 * y)
        return complex(math.expm1(x) * math.cos(y) - 2.0 * s * s, math.exp(x) * math.sin(y))
    return np.expm1(z)


class EngineModes:
    """
    The engines' per-mode constants for one modal system (docs/model.md section 10).

    ``coeffs`` are each engine's (c_i, k_i) per mode, ``poles`` each actuator's upper pole
    lambda. As the compiled segment (:mod:`.engine_kernel`) takes them: ``modes`` (w^2,
    sigma, w_d, 2 sigma, g, phi_i(x_f)) per mode, and per (engine, mode) ``ce`` = c, ``g`` =
    c + k lambda^2 (the forcing's amplitude per unit C) and ``gd`` = g / D(lambda) (zero
    where the pair is near resonance, ``resonant`` then lists those modes with their pole
    constants per engine; None when no pair is), ``lam`` per engine. ``constants`` and
    ``force_n`` are the segments' per-mode constants and F0 (0 in the linearized regime).
    """

    __slots__ = ('ce', 'lam', 'g', 'gd', 'resonant', 'basis', 'modes', 'kernel', 'constants',
                 'force_n')

    def __init__(self, system, linear: bool, coeffs, poles):
        from . import engine_kernel  # numba: only for vehicles with engines
        self.kernel = engine_kernel
        omega, zeta = system.constants(linear)
        self.g, self.gd, self.resonant = [], [], []
        self.basis: dict = {}  # free engines -> (grid, [exp cos, exp sin]): EngineSegment
        rows, *constants = system.mode_constants(linear)
        self.constants = tuple(constants)  # sigma, w_d, w^2, 2 sigma, g: as a Segment keeps them
        self.force_n = 0.0 if linear else system.vehicle.force_n
        self.modes = np.array(rows, dtype=float).reshape(len(rows), 6)
        for (c, k), lam in zip(coeffs, poles):
            g, gd, near = [], [], []
            for i, (w, z, ph) in enumerate(zip(omega.tolist(), zeta.tolist(),
                                               system.phi.tolist())):
                sigma = z * w  # as Segment computes them, so the poles are the same doubles
                wd = w * math.sqrt(1.0 - z * z)
                mu = complex(-sigma, wd)
                gi = c[i] + k[i] * lam * lam
                d = (lam - mu) * (lam - mu.conjugate())
                g.append(gi)
                if abs(d) >= FOLD * w * w:
                    gd.append(gi / d)
                else:
                    gd.append(0j)
                    near.append((i, mu, sigma, wd, ph, 2.0 * sigma, w * w))
            self.g.append(g)
            self.gd.append(gd)
            self.resonant.append(near)
        if not any(self.resonant):
            self.resonant = None  # no pair anywhere: segments skip the look
        n = system.n
        self.ce = np.array([list(c) for c, _ in coeffs], dtype=float).reshape(-1, n)
        self.g = np.array(self.g, dtype=complex).reshape(-1, n)
        self.gd = np.array(self.gd, dtype=complex).reshape(-1, n)
        self.lam = np.array(poles, dtype=complex)


class _Pair:
    """One (mode, engine) exponential term near resonance: the divided difference."""

    __slots__ = ('i', 'lam', 'mu', 'h', 'sigma', 'wd', 'k', 'kx', 'phi', 'two_zw', 'w2')

    def __init__(self, i, lam, mu, sigma, wd, k, phi, two_zw, w2):
        self.i, self.lam, self.mu, self.sigma, self.wd = i, lam, mu, sigma, wd
        self.h = lam - mu                           # 0 at resonance: D1 = tau exp(mu tau)
        self.k = k                                  # K: the forcing's complex amplitude
        self.kx = k / (lam - mu.conjugate())        # K / (lambda - conj(mu))
        self.phi, self.two_zw, self.w2 = phi, two_zw, w2

    def _d1(self, tau, e_mu):
        if self.h == 0.0:
            return tau * e_mu
        return e_mu * expm1(self.h * tau) / self.h

    def values(self, tau: float) -> tuple[float, float, float]:
        """Return this term's q, q', q'' at one offset."""
        e_mu = cmath.exp(self.mu * tau)
        e_lam = cmath.exp(self.lam * tau)
        h = self.h
        d1 = e_mu * expm1(h * tau) / h if h else tau * e_mu
        d2 = e_mu.imag / self.wd
        d2v = (self.mu * e_mu).imag / self.wd
        x = (self.kx * (d1 - d2)).real
        xv = (self.kx * (e_lam + self.mu * d1 - d2v)).real
        xa = (self.k * e_lam).real - self.two_zw * xv - self.w2 * x
        return x, xv, xa

    def arrays(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return this term's q and q' at the offsets ``tau``."""
        e_mu = np.exp(self.mu * tau)
        e_lam = np.exp(self.lam * tau)
        d1 = self._d1(tau.astype(complex), e_mu)
        d2 = e_mu.imag / self.wd
        d2v = (self.mu * e_mu).imag / self.wd
        return (self.kx * (d1 - d2)).real, (self.kx * (e_lam + self.mu * d1 - d2v)).real


class EngineSegment(Segment):
    """
    A :class:`~lv_aeroelastic.core.segment.Segment` with the engines' forcing added.

    ``piece``, ``amp`` are the actuators' closed forms from the segment's start, as
    :class:`~lv_aeroelastic.core.actuator.ActuatorBank` starts them (:mod:`.engine_kernel`'s
    rows; :attr:`pieces` the same as objects), ``modes`` the configuration's
    :class:`EngineModes`, ``mass`` the generalized masses (for the modal forces). The
    per-mode arithmetic is :mod:`.engine_kernel`'s; ``rows`` is then an (n, 8) array, ``pp``
    each mode's (P, P lambda) per engine (zero unless free).
    """

    __slots__ = ('piece', 'amp', 'pairs', 'ea', 'eb', 'ks', 'pp', 'mass', 'modes', 'free',
                 '_pieces', '_last')

    def __init__(self, system, t0, q0, v0, xi0, xi1, bu0, bu1, linear, piece, amp, modes, mass):
        # Segment.__init__'s fields, set here with the kernel's coefficients instead of its
        # per-mode loop (a field added there belongs here too; ``linear`` is the modes')
        n, big_e = system.n, piece.shape[0]
        self.sigma, self.wd, self.w2, self.two_zw, self.gain = modes.constants
        self.t0, self.q0, self.v0 = t0, q0, v0
        self.xi0, self.xi1, self.bu0, self.bu1 = xi0, xi1, bu0, bu1
        fn = modes.force_n
        self.a = fn * xi0 + bu0
        self.b = fn * xi1 + bu1
        self.n = n
        self.piece, self.amp = piece, amp   # the actuators' pieces (ActuatorBank.start)
        self.rows = rows = np.empty((n, 8))
        terms = np.empty((n + big_e, 6))
        self.pp = np.empty((n, 2 * big_e), dtype=complex)
        self.ea, self.eb = np.empty(n), np.empty(n)
        self.ks = np.empty((big_e, n), dtype=complex)
        self.Y0, self.Y1, count = modes.kernel.fold(
            modes.modes, q0, v0, self.a, self.b, piece, amp, modes.ce, modes.g, modes.gd,
            modes.lam, rows, terms, self.pp, self.ea, self.eb, self.ks)
        self.terms = terms[:count].tolist()
        self.free = [e for e, kind in enumerate(piece[:, 0].tolist()) if kind == 1.0]  # FREE
        pairs = []
        for e in self.free if modes.resonant else ():
            for i, mu, sigma, wd, ph, two_zw, w2 in modes.resonant[e]:
                k = complex(self.ks[e, i])
                if k != 0.0:
                    pairs.append(_Pair(i, complex(modes.lam[e]), mu, sigma, wd, k, ph, two_zw,
                                       w2))
        self.phi = system.phi
        self.t_end = math.inf
        self.kind = 'open'
        self.toggles = ()
        self.amplitude = 0.0
        self.pending = None
        self._columns = None
        self.mass, self.pairs, self.modes = mass, pairs, modes
        self._pieces = None
        self._last = (math.nan, (0.0, 0.0, 0.0))

    @property
    def pieces(self) -> list:
        """Each engine's :class:`~lv_aeroelastic.core.actuator.Piece` (made when first asked)."""
        if self._pieces is None:
            from .actuator import Piece
            self._pieces = [Piece.from_arrays(self.piece, self.amp, e, complex(lam))
                            for e, lam in enumerate(self.modes.lam.tolist())]
        return self._pieces

    def columns(self) -> tuple[np.ndarray, ...]:
        """Return p0, p1, y0, c2, yv0, d2 as arrays over the modes."""
        if self._columns is None:
            self._columns = tuple(self.rows[:, k].copy() for k in range(2, 8))
        return self._columns

    def _pair_terms(self, tau: float) -> tuple[float, float, float]:
        """Return the near-resonant pairs' share of y_f, y_f', y_f'' (cached: asked twice)."""
        if self._last[0] == tau:
            return self._last[1]
        y = yd = ydd = 0.0
        for p in self.pairs:
            x, xv, xa = p.values(tau)
            y += p.phi * x
            yd += p.phi * xv
            ydd += p.phi * xa
        self._last = (tau, (y, yd, ydd))
        return y, yd, ydd

    # one offset -------------------------------------------------------------------------------
    def y(self, tau: float) -> float:
        """Fairing deflection y_f at ``t0 + tau``."""
        out = super().y(tau)
        return out + self._pair_terms(tau)[0] if self.pairs else out

    def yd(self, tau: float) -> float:
        """dy_f/dt at ``t0 + tau``."""
        out = super().yd(tau)
        return out + self._pair_terms(tau)[1] if self.pairs else out

    def ydd(self, tau: float) -> float:
        """d2y_f/dt2 at ``t0 + tau``."""
        out = super().ydd(tau)
        return out + self._pair_terms(tau)[2] if self.pairs else out

    def state(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Return q and q' of every mode at one offset."""
        q, v = np.empty(self.n), np.empty(self.n)
        self.modes.kernel.state(self.rows, self.pp, self.piece, self.modes.lam, tau, q, v)
        for p in self.pairs:
            x, xv, _ = p.values(tau)
            q[p.i] += x
            v[p.i] += xv
        return q, v

    # many offsets -----------------------------------------------------------------------------
    def modal(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return q and q' of every mode at the offsets ``tau``: two (n, N) arrays."""
        q, v = super().modal(tau)
        big_e = self.piece.shape[0]
        for e in self.free:
            ex = np.exp(self.modes.lam[e] * tau)[:, None]
            q += (ex * self.pp[:, e]).real
            v += (ex * self.pp[:, big_e + e]).real
        for p in self.pairs:
            x, xv = p.arrays(tau)
            q[:, p.i] += x
            v[:, p.i] += xv
        return q, v

    def fairing(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """y_f and y_f' at the offsets ``tau``."""
        if not self.free and not self.pairs:
            return super().fairing(tau)
        if self.pairs:
            q, v = self.modal(tau)
            return q @ self.phi, v @ self.phi
        # every term of y_f (modes and engines) is exp(-s tau) (a cos + c sin)(w tau): the
        # (N, terms) grid of exp cos and exp sin and two products give y_f and y_f'
        terms = self.terms
        coef = np.array([(a, cv) for _, _, a, _, cv, _ in terms]
                        + [(c, dv) for _, _, _, c, _, dv in terms])
        r = self._basis(tau).dot(coef)
        return self.Y0 + self.Y1 * tau + r[:, 0], self.Y1 + r[:, 1]

    def _basis(self, tau: np.ndarray):
        """
        Return [exp(-s tau) cos(w tau), exp(-s tau) sin(w tau)] on the grid: (N, 2 terms).

        They depend on the configuration's poles and the grid only, so they are kept with the
        :class:`EngineModes` for the last grid array seen (the solver passes the same array
        while the horizon repeats) and each set of free engines: the same bits, once.
        """
        key = tuple(self.free)
        hit = self.modes.basis.get(key)
        if hit is not None and hit[0] is tau:
            return hit[1]
        s, w = np.array([term[:2] for term in self.terms]).T
        t = tau[:, None]
        e = np.exp(-s * t)
        wt = w * t
        basis = np.hstack([e * np.cos(wt), e * np.sin(wt)])
        self.modes.basis[key] = (tau, basis)
        return basis

    # forcing ----------------------------------------------------------------------------------
    def engine_acceleration(self, tau):
        """Return the engines' modal acceleration per mode: c_ie delta_e + k_ie delta_e''."""
        t = np.asarray(tau, dtype=float)
        out = self.ea + self.eb * t[..., None]
        for e in self.free:
            out = out + (np.exp(self.modes.lam[e] * t)[..., None] * self.ks[e]).real
        return out

    def engine_force(self, tau):
        """Return the engines' generalized forces Q_i = M_i (c_i delta + k_i delta'') (N)."""
        return self.engine_acceleration(tau) * self.mass

    def acceleration(self, tau, q, v):
        """Return q'' of every mode from the modal equation, engines included."""
        if not isinstance(tau, float) and np.ndim(tau):
            return super().acceleration(tau, q, v) + self.engine_acceleration(tau)
        # one offset (an IMU reading): compiled (core.engine_kernel)
        out = np.empty(self.n)
        modes = self.modes
        modes.kernel.acceleration(modes.modes, self.a, self.b, self.ea, self.eb, self.ks,
                                  self.piece, modes.lam, float(tau), q, v, out)
        return out

    def third(self) -> float:
        """d3y_f/dt3 at the start, engines included."""
        f0 = self.gain * self.a + self.engine_acceleration(0.0)
        f1 = self.gain * self.b + self.eb
        for e in self.free:
            f1 = f1 + (self.ks[e] * self.modes.lam[e]).real
        qdd = f0 - self.two_zw * self.v0 - self.w2 * self.q0
        return float(self.phi @ (f1 - self.two_zw * qdd - self.w2 * self.v0))

    def gimbal(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each engine's delta and delta' at the offsets ``tau``: two (N, E) arrays."""
        angle = np.column_stack([p.angle(tau) for p in self.pieces])
        rate = np.column_stack([p.rate(tau) for p in self.pieces])
        return angle, rate
