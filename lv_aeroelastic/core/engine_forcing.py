# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The modes' closed form over one segment with the engines' forcing (MODEL.md section 10).

Engine e adds to mode i the modal acceleration ``c_ie delta_e + k_ie delta_e''`` with
``c_ie = phi_i(x_e) T_e / M_i`` and ``k_ie = (phi_i(x_e) m_e l_e - phi_i'(x_e) I_e) / M_i``
(:meth:`~lv_aeroelastic.core.engines.Engine.modal_coefficients`). Over a segment the
actuator is a closed form (:class:`~lv_aeroelastic.core.actuator.Piece`), so the forcing is

* a polynomial ``c_ie (delta_0 + s R tau)`` (rate-limited, delta'' = 0) or the constant
  ``c_ie delta_c`` (free or at rest), which joins the flow and buffet force's polynomial in
  the particular solution of :class:`~lv_aeroelastic.core.solver.Segment`; plus
* for a free piece, ``Re[K_ie exp(lambda_e tau)]`` with ``K_ie = C_e (c_ie + k_ie lambda_e^2)``.

The response of mode i (poles mu, conj(mu)) to ``exp(lambda tau)`` from zero initial
conditions is the second divided difference of ``exp(z tau)`` over (lambda, mu, conj(mu)):

    X(tau) = (D1 - D2) / (lambda - conj(mu)),
    D1 = (exp(lambda tau) - exp(mu tau)) / (lambda - mu) = exp(mu tau) expm1(h tau) / h,
    D2 = exp(-sigma tau) sin(w_d tau) / w_d,                 h = lambda - mu,

with the complex expm1 accurate near 0, so D1 keeps its digits as h goes to 0 and is
``tau exp(mu tau)`` at h = 0 (the resonant solution, when the actuator pole meets a mode pole),
where the textbook particular solution ``exp(lambda tau) / D(lambda)`` divides by zero.
``lambda - conj(mu)`` never vanishes (both poles lie in the upper half plane). The
homogeneous part is the base segment's, since X(0) = X'(0) = 0.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from .solver import Segment


def expm1(z):
    """Return exp(z) - 1 for complex z, accurate near 0 (a scalar: from the real expm1)."""
    if isinstance(z, complex):
        x, y = z.real, z.imag
        s = math.sin(0.5 * y)
        return complex(math.expm1(x) * math.cos(y) - 2.0 * s * s, math.exp(x) * math.sin(y))
    return np.expm1(z)


class _Pair:
    """One (mode, engine) exponential term of a segment."""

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
    A :class:`~lv_aeroelastic.core.solver.Segment` with the engines' forcing added.

    ``pieces`` are the actuators' closed forms from the segment's start, ``coeffs`` each
    engine's (c_i, k_i) per mode, ``mass`` the generalized masses (for the modal forces).
    """

    __slots__ = ('pieces', 'pairs', 'ea', 'eb', 'mass', 'coeffs', '_last')

    def __init__(self, system, t0, q0, v0, xi0, xi1, bu0, bu1, linear, pieces, coeffs, mass):
        n = system.n
        ea, eb = [0.0] * n, [0.0] * n
        for piece, (c, _) in zip(pieces, coeffs):
            base = piece.delta0 if piece.kind == 'limited' else piece.command
            for i in range(n):
                ea[i] += c[i] * base
                eb[i] += c[i] * piece.slope  # zero unless rate-limited
        super().__init__(system, t0, q0, v0, xi0, xi1, bu0, bu1, linear, list(zip(ea, eb)))
        self.pieces, self.coeffs, self.mass = pieces, coeffs, mass
        self.ea, self.eb = np.array(ea), np.array(eb)
        pairs = []
        for piece, (c, k) in zip(pieces, coeffs):
            if not piece.active:
                continue
            lam = piece.lam
            for i in range(n):
                amp = piece.amp * (c[i] + k[i] * lam * lam)
                if amp == 0.0:
                    continue
                sigma, wd = float(self.sigma[i]), float(self.wd[i])
                pairs.append(_Pair(i, lam, complex(-sigma, wd), sigma, wd, amp,
                                   float(self.phi[i]), float(self.two_zw[i]),
                                   float(self.w2[i])))
        self.pairs = pairs
        self._last = (math.nan, (0.0, 0.0, 0.0))

    def _fairing_terms(self, tau: float) -> tuple[float, float, float]:
        """Return the pairs' share of y_f, y_f', y_f'' at one offset (cached: asked twice)."""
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
        return out + self._fairing_terms(tau)[0] if self.pairs else out

    def yd(self, tau: float) -> float:
        """dy_f/dt at ``t0 + tau``."""
        out = super().yd(tau)
        return out + self._fairing_terms(tau)[1] if self.pairs else out

    def ydd(self, tau: float) -> float:
        """d2y_f/dt2 at ``t0 + tau``."""
        out = super().ydd(tau)
        return out + self._fairing_terms(tau)[2] if self.pairs else out

    def state(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Return q and q' of every mode at one offset."""
        q, v = super().state(tau)
        for p in self.pairs:
            x, xv, _ = p.values(tau)
            q[p.i] += x
            v[p.i] += xv
        return q, v

    # many offsets -----------------------------------------------------------------------------
    def modal(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return q and q' of every mode at the offsets ``tau``: two (n, N) arrays."""
        q, v = super().modal(tau)
        for p in self.pairs:
            x, xv = p.arrays(tau)
            q[:, p.i] += x
            v[:, p.i] += xv
        return q, v

    def fairing(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """y_f and y_f' at the offsets ``tau``."""
        if not self.pairs:
            return super().fairing(tau)
        q, v = self.modal(tau)
        return q @ self.phi, v @ self.phi

    # forcing ----------------------------------------------------------------------------------
    def engine_acceleration(self, tau):
        """Return the engines' modal acceleration per mode: c_ie delta_e + k_ie delta_e''."""
        scalar = not np.ndim(tau)
        t = tau if scalar else np.asarray(tau)[:, None]
        out = self.ea + self.eb * t
        if self.pairs:
            out = np.array(out, dtype=float) if scalar else out
            for p in self.pairs:
                if scalar:
                    out[p.i] += (p.k * cmath.exp(p.lam * tau)).real
                else:
                    out[:, p.i] += (p.k * np.exp(p.lam * np.asarray(tau))).real
        return out

    def engine_force(self, tau):
        """Return the engines' generalized forces Q_i = M_i (c_i delta + k_i delta'') (N)."""
        return self.engine_acceleration(tau) * self.mass

    def acceleration(self, tau, q, v):
        """Return q'' of every mode from the modal equation, engines included."""
        return super().acceleration(tau, q, v) + self.engine_acceleration(tau)

    def third(self) -> float:
        """d3y_f/dt3 at the start, engines included."""
        f0 = self.gain * self.a + self.engine_acceleration(0.0)
        f1 = self.gain * self.b + self.eb
        for p in self.pairs:
            f1[p.i] += (p.k * p.lam).real
        qdd = f0 - self.two_zw * self.v0 - self.w2 * self.q0
        return float(self.phi @ (f1 - self.two_zw * qdd - self.w2 * self.v0))

    def gimbal(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each engine's delta and delta' at the offsets ``tau``: two (N, E) arrays."""
        angle = np.column_stack([p.angle(tau) for p in self.pieces])
        rate = np.column_stack([p.rate(tau) for p in self.pieces])
        return angle, rate
