# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The closed form of the modal equations over one segment (docs/model.md sections 1, 7, 8).

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = g_i F(t),   g_i = phi_i(x_f) / M_i

with the total force F linear over the segment: the damped homogeneous oscillation plus the
particular solution ``g (a + b tau) / w^2 - 2 zeta g b / w^3`` (the paper's "rigorous
numerical solution" works on the same piecewise linear force). :class:`ModalSystem` holds a
configuration's constants, :class:`Segment` one segment's coefficients and the closed form
at one offset or many; :mod:`.engine_forcing` adds the engines' forcing to it and
:class:`~lv_aeroelastic.core.solver.ExactSolver` strings segments together.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from . import analytic
from .vehicle import Vehicle
from ..errors import ParameterError


@dataclasses.dataclass(frozen=True)
class ModalSystem:
    """
    The constants of the modal equations the solver integrates (docs/model.md section 7).

    ``frequency_scale`` multiplies every mode frequency (a fault: the model error flight
    software must tolerate); the thresholds and the normalization y_s stay the nominal ones.
    ``linearized`` replaces, in the regime, the flow-state force by the constant aerodynamic
    damping and stiffness of Eqs. (39)-(40) at that amplitude, acting on the dominant mode
    (the single-mode approximation of docs/model.md section 7; exact for one mode).
    """

    vehicle: Vehicle
    frequency_scale: float = 1.0
    linearized: float | None = None
    # y_s of a scheduled run: the nominal vehicle's, so z and the thresholds keep one scale
    static_deflection_m: float | None = None
    # a schedule's values in force (core.schedule.InForce): the modes' constants, which the
    # vehicle's (then the nominal one: force_n) would give, without building that vehicle
    in_force: Any = None

    def __post_init__(self):
        # in plain floats, then arrays once: a schedule update builds a system 100 times a
        # second (the same operations as numpy's elementwise ones, so the same bits)
        v = self.vehicle
        scale = self.frequency_scale
        if self.in_force is not None:
            # the linearized model reads the vehicle in force (its dominant mode's frequency)
            assert self.linearized is None, 'in_force with the linearized model'
            f = self.in_force
            omega = [2.0 * math.pi * hz * scale for hz in f.frequency_hz]   # Mode.omega's
            zeta, phi = list(f.damping_ratio), list(f.fairing)
            gain = [p / m for p, m in zip(phi, f.generalized_mass_kg)]
        else:
            modes = v.modes
            omega = [m.omega * scale for m in modes]
            zeta = [m.damping_ratio for m in modes]
            phi = [m.shape[v.fairing_station] for m in modes]
            gain = [p / m.generalized_mass_kg for p, m in zip(phi, modes)]
        fields = self.__dict__   # frozen: set once, here
        # one array, its rows the per-mode arrays (one numpy call, not four)
        fields['phi'], fields['gain'], fields['omega'], fields['zeta'] = np.array(
            [phi, gain, omega, zeta])
        fields.update(n=len(phi), y_s=self.static_deflection_m or v.static_deflection_m)
        lin_w, lin_z = omega, zeta
        if self.linearized is not None:
            lin_w, lin_z = self._linearize(omega, zeta)
            fields['lin_omega'], fields['lin_zeta'] = np.array([lin_w, lin_z])
        else:   # the structure's own (read, never written)
            fields['lin_omega'], fields['lin_zeta'] = self.omega, self.zeta
        wd = max(w * math.sqrt(1.0 - z * z) for w, z in zip(omega + lin_w, zeta + lin_z))
        fields['window'] = 2.0 * math.pi / wd
        plain = self._mode_constants(False)
        fields['_modes_False'] = plain
        # without the linearized model the regime's constants are the structure's
        fields['_modes_True'] = self._mode_constants(True) if self.linearized is not None \
            else plain

    def _linearize(self, omega: list, zeta: list) -> tuple[list, list]:
        """Return omega and zeta with the dominant mode's by Eqs. (39)-(40) at ``linearized``."""
        v = self.vehicle
        d = v.dominant_mode
        z_cr = v.critical_deflection
        r = self.linearized
        n_stiff = float(analytic.aerodynamic_stiffness(r, z_cr))
        n_damp = float(analytic.aerodynamic_damping(r, v.modes[d].frequency_hz, v.flow_lag_s,
                                                    z_cr))
        # the share of the fairing force's feedback on the dominant mode's own deflection
        kappa = float(self.gain[d]) * v.force_n * float(self.phi[d]) / self.y_s
        w2 = omega[d] ** 2 + kappa * n_stiff
        c = 2.0 * zeta[d] * omega[d] + 2.0 * kappa * n_damp / omega[d]
        if w2 <= 0.0:
            raise ParameterError(f'linearized model: negative stiffness at r = {r:g}')
        lin_w, lin_z = list(omega), list(zeta)
        lin_w[d] = math.sqrt(w2)
        lin_z[d] = c / (2.0 * lin_w[d])
        if not abs(lin_z[d]) < 1.0:
            raise ParameterError(f'linearized model: damping ratio {lin_z[d]:g} at r = '
                                 f'{r:g} is not within (-1, 1)')
        return lin_w, lin_z

    def constants(self, linear: bool):
        """(omega, zeta) in force: the linearized ones inside the regime when linear."""
        return (self.lin_omega, self.lin_zeta) if linear else (self.omega, self.zeta)

    def _mode_constants(self, linear: bool):
        """Return per mode (w^2, sigma, w_d, 2 sigma, g, phi); sigma, w_d, w^2, 2 sigma, g."""
        omega, zeta = self.constants(linear)
        rows = []
        for w, z, g, ph in zip(omega.tolist(), zeta.tolist(), self.gain.tolist(),
                               self.phi.tolist()):
            sigma = z * w
            rows.append((w * w, sigma, w * math.sqrt(1.0 - z * z), 2.0 * sigma, g, ph))
        arrays = np.array(list(zip(*rows)))   # a row per constant, one numpy call
        arrays.flags.writeable = False  # shared by every segment of this configuration
        w2, sigma, wd, two_zw, gain, _ = arrays
        return rows, sigma, wd, w2, two_zw, gain

    def mode_constants(self, linear: bool):
        """Return the segments' per-mode constants (computed once per configuration)."""
        return getattr(self, f'_modes_{linear}')


class Segment:
    """Closed-form solution of every mode from ``t0`` with total force ``a + b (t - t0)``."""

    __slots__ = ('t0', 'q0', 'v0', 'xi0', 'xi1', 'bu0', 'bu1', 'a', 'b', 'sigma', 'wd', 'w2',
                 'two_zw', 'gain', 'phi', 'Y0', 'Y1', 'terms', 't_end', 'kind', 'toggles',
                 'amplitude', 'n', 'rows', 'pending', '_columns')

    def __init__(self, system: ModalSystem, t0, q0, v0, xi0, xi1, bu0, bu1, linear=False,
                 extra=None):
        # extra: per mode (a_i, b_i, x_i, v_i): a modal acceleration a_i + b_i tau added to
        # g_i F, and the value x_i and rate v_i at tau = 0 of a particular solution added
        # outside (the engines' polynomial and exponential parts, core.engine_forcing)
        rows, self.sigma, self.wd, self.w2, self.two_zw, self.gain = \
            system.mode_constants(bool(linear))
        self.t0, self.q0, self.v0 = t0, q0, v0
        self.xi0, self.xi1, self.bu0, self.bu1 = xi0, xi1, bu0, bu1
        fn = 0.0 if linear else system.vehicle.force_n
        a = fn * xi0 + bu0
        b = fn * xi1 + bu1
        self.a, self.b = a, b
        self.n = system.n
        # per mode in plain floats: a handful of modes costs less than numpy's call overhead
        own = []
        terms = []
        Y0 = Y1 = 0.0
        for k, ((w2, sigma, wd, two_zw, g, ph), qi, vi) in enumerate(zip(
                rows, q0.tolist(), v0.tolist())):
            if extra is None:
                p1 = g * b / w2
                p0 = g * a / w2 - two_zw * p1 / w2
                y0 = qi - p0
                yv0 = vi - p1
            else:
                ea, eb, ex, ev = extra[k]
                p1 = (g * b + eb) / w2
                p0 = (g * a + ea) / w2 - two_zw * p1 / w2
                y0 = qi - p0 - ex
                yv0 = vi - p1 - ev
            c2 = (yv0 + sigma * y0) / wd
            d2 = -(sigma * yv0 + w2 * y0) / wd
            own.append((sigma, wd, p0, p1, y0, c2, yv0, d2))
            Y0 += ph * p0
            Y1 += ph * p1
            terms.append((sigma, wd, ph * y0, ph * c2, ph * yv0, ph * d2))
        # (sigma, wd, p0, p1, y0, c2, yv0, d2) of each mode, for state() at one offset
        self.rows = own
        self.phi = system.phi
        self.Y0, self.Y1, self.terms = Y0, Y1, terms
        self.t_end = math.inf
        self.kind = 'open'
        self.toggles: tuple[int, ...] = ()
        self.amplitude = 0.0
        self.pending = None  # a peak's bracket whose root waits until it is needed
        self._columns = None

    def columns(self) -> tuple[np.ndarray, ...]:
        """Return p0, p1, y0, c2, yv0, d2 as arrays over the modes (made when first asked)."""
        if self._columns is None:
            self._columns = tuple(np.array(c) for c in zip(*self.rows))[2:]
        return self._columns

    # y_f and its derivatives at one offset (root finding) ---------------------------------
    def y(self, tau: float) -> float:
        """Fairing deflection y_f at ``t0 + tau``."""
        out = self.Y0 + self.Y1 * tau
        for s, w, a, c, _, _ in self.terms:
            wt = w * tau
            out += math.exp(-s * tau) * (a * math.cos(wt) + c * math.sin(wt))
        return out

    def yd(self, tau: float) -> float:
        """dy_f/dt at ``t0 + tau``."""
        out = self.Y1
        for s, w, _, _, c, d in self.terms:
            wt = w * tau
            out += math.exp(-s * tau) * (c * math.cos(wt) + d * math.sin(wt))
        return out

    def ydd(self, tau: float) -> float:
        """d2y_f/dt2 at ``t0 + tau``."""
        out = 0.0
        for s, w, _, _, c, d in self.terms:
            wt = w * tau
            out += math.exp(-s * tau) * ((w * d - s * c) * math.cos(wt)
                                         - (s * d + w * c) * math.sin(wt))
        return out

    # many offsets at once ------------------------------------------------------------------
    def fairing(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """y_f and y_f' at the offsets ``tau`` (one mode: without the (n, N) detour)."""
        if self.n == 1:
            s, w, a, c, cv, dv = self.terms[0]
            e = np.exp(-s * tau)
            cos = np.cos(w * tau)
            sin = np.sin(w * tau)
            return (self.Y0 + self.Y1 * tau + e * (a * cos + c * sin),
                    self.Y1 + e * (cv * cos + dv * sin))
        q, v = self.modal(tau)
        return q @ self.phi, v @ self.phi

    def modal(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return q and q' of every mode at the offsets ``tau``: two (n, N) arrays."""
        t = tau[:, None]
        p0, p1, y0, c2, yv0, d2 = self.columns()
        e = np.exp(-self.sigma * t)
        c = np.cos(self.wd * t)
        s = np.sin(self.wd * t)
        q = p0 + p1 * t + e * (y0 * c + c2 * s)
        v = p1 + e * (yv0 * c + d2 * s)
        return q, v

    def state(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Return q and q' of every mode at one offset."""
        q, v = [], []
        for s, w, p0, p1, y0, c2, yv0, d2 in self.rows:
            e = math.exp(-s * tau)
            cos, sin = math.cos(w * tau), math.sin(w * tau)
            q.append(p0 + p1 * tau + e * (y0 * cos + c2 * sin))
            v.append(p1 + e * (yv0 * cos + d2 * sin))
        return np.array(q), np.array(v)

    def force_at(self, tau):
        """Total force F (N) at the offsets ``tau``."""
        return self.a + self.b * tau

    def acceleration(self, tau, q, v):
        """Return q'' of every mode from the modal equation (exact, no differencing)."""
        f = np.asarray(self.force_at(tau))[..., None] if np.ndim(tau) else self.force_at(tau)
        return self.gain * f - self.two_zw * v - self.w2 * q

    def third(self) -> float:
        """d3y_f/dt3 at the start (which way y leaves a state where y' = y'' = 0)."""
        return float(self.phi @ (self.gain * self.b - self.two_zw * (
            self.gain * self.a - self.two_zw * self.v0 - self.w2 * self.q0) - self.w2 * self.v0))
