# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Exact event-to-event solution of the bending equations: Eq. (1) and its several-mode form.

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = g_i F(t),   g_i = phi_i(x_f) / M_i,
    F(t) = F0 xi(t) + b(t)                               (MODEL.md sections 1, 7, 8)

The paper's normalized mode is the one-mode case phi = M = 1, F0 = w^2 (so q = z and this is
Eq. 1). Between events the total force F is linear in time (the flow force ramps linearly,
the buffet force is linear between its samples), so each mode has a closed-form solution: the
damped homogeneous oscillation plus the particular solution
``g (a + b tau) / w^2 - 2 zeta g b / w^3`` for forcing ``g (a + b tau)``. This is the
paper's "rigorous numerical solution" (section "Comparisons with Numerical Results"): the
response is computed over each piecewise linear force segment and the time at which the
fairing deflection y_f = sum phi_i q_i reaches a threshold is located, here by safeguarded
Newton iteration on the closed form. Events are threshold crossings, ramp ends, peaks of y_f
(for the simulated envelope), buffet samples and input changes. There is no time step: the
trajectory depends on the events alone, never on the rate at which it is sampled (MODEL.md
section 4).
"""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np

from . import analytic
from .actuator import GimbalActuator, GimbalState
from .flow_state import FairingFlow
from .timegrid import grid_index, grid_time
from .vehicle import Vehicle, vehicle_from_parameters
from ..errors import ParameterError, SolverError

SUBSTEPS_PER_PERIOD = 32
ROOT_XTOL = 1e-13
SIMULTANEOUS = 1e-12
BUFFET_PAGE = 4096
MAX_INSTANT_TOGGLES = 4
# zero-length events in a row after which the solver gives up (no progress in time: a bug)
MAX_STALLED_EVENTS = 1000


def _triggered(z: np.ndarray, c) -> np.ndarray:
    """Whether each y is on the changed side of a crossing's level (A-type >=, B-type <)."""
    g = (z - c.level) * c.direction
    return g >= 0.0 if c.direction > 0 else g > 0.0


def _root(f, df, lo: float, hi: float, f_lo: float) -> float:
    """
    Return the root of f in [lo, hi] (f(lo) and f(hi) of opposite signs) to ROOT_XTOL.

    Newton steps on the closed form converge quadratically; a step that leaves the bracket is
    replaced by bisection, so the iteration cannot fail.
    """
    neg = f_lo < 0.0
    x = 0.5 * (lo + hi)
    for _ in range(200):
        fx = f(x)
        if fx == 0.0:
            return x
        if (fx < 0.0) == neg:
            lo = x
        else:
            hi = x
        d = df(x)
        step = fx / d if d != 0.0 else math.inf
        xn = x - step
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= ROOT_XTOL or hi - lo <= ROOT_XTOL:
            return xn
        x = xn
    return x


@dataclasses.dataclass(frozen=True)
class ModalSystem:
    """
    The constants of the modal equations the solver integrates (MODEL.md section 7).

    ``frequency_scale`` multiplies every mode frequency (a fault: the model error flight
    software must tolerate); the thresholds and the normalization y_s stay the nominal ones.
    ``linearized`` replaces, in the regime, the flow-state force by the constant aerodynamic
    damping and stiffness of Eqs. (39)-(40) at that amplitude, acting on the dominant mode
    (the single-mode approximation of MODEL.md section 7; exact for one mode).
    """

    vehicle: Vehicle
    frequency_scale: float = 1.0
    linearized: float | None = None

    def __post_init__(self):
        v = self.vehicle
        modes = v.modes
        omega = np.array([m.omega for m in modes]) * self.frequency_scale
        zeta = np.array([m.damping_ratio for m in modes])
        object.__setattr__(self, 'phi', np.array(v.fairing_shape))
        object.__setattr__(self, 'gain', self.phi / np.array([m.generalized_mass_kg
                                                              for m in modes]))
        object.__setattr__(self, 'omega', omega)
        object.__setattr__(self, 'zeta', zeta)
        object.__setattr__(self, 'y_s', v.static_deflection_m)
        object.__setattr__(self, 'n', len(modes))
        lin_w, lin_z = omega.copy(), zeta.copy()
        if self.linearized is not None:
            d = v.dominant_mode
            z_cr = v.critical_deflection
            r = self.linearized
            n_stiff = float(analytic.aerodynamic_stiffness(r, z_cr))
            n_damp = float(analytic.aerodynamic_damping(r, modes[d].frequency_hz,
                                                        v.flow_lag_s, z_cr))
            # the share of the fairing force's feedback on the dominant mode's own deflection
            kappa = self.gain[d] * v.force_n * self.phi[d] / self.y_s
            w2 = omega[d] ** 2 + kappa * n_stiff
            c = 2.0 * zeta[d] * omega[d] + 2.0 * kappa * n_damp / omega[d]
            if w2 <= 0.0:
                raise ParameterError(f'linearized model: negative stiffness at r = {r:g}')
            lin_w[d] = math.sqrt(w2)
            lin_z[d] = c / (2.0 * lin_w[d])
            if not abs(lin_z[d]) < 1.0:
                raise ParameterError(f'linearized model: damping ratio {lin_z[d]:g} at r = '
                                     f'{r:g} is not within (-1, 1)')
        object.__setattr__(self, 'lin_omega', lin_w)
        object.__setattr__(self, 'lin_zeta', lin_z)
        wd = omega * np.sqrt(1.0 - zeta ** 2)
        object.__setattr__(self, 'window', float(2.0 * math.pi / max(wd.max(), (
            lin_w * np.sqrt(1.0 - lin_z ** 2)).max())))

        for linear in (False, True):
            object.__setattr__(self, f'_modes_{linear}', self._mode_constants(linear))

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
        arrays = [np.array(col) for col in zip(*rows)]
        for array in arrays:
            array.flags.writeable = False  # shared by every segment of this configuration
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


class BuffetForce:
    """
    The buffet force b(t) as the solver consumes it (MODEL.md section 8).

    Sample k is at ``t0 + k / rate``; on [t_k, t_k+1] the force is
    ``s_k (u_k + (u_k+1 - u_k)(t - t_k) rate)``: the generator's unit samples u linear between
    them, times the RMS scale s_k at the Mach received before t_k. It therefore depends on
    the seed and the inputs only, never on how the run is cut into blocks or sampled.
    """

    def __init__(self, generator, spec, t0: float, gain: float = 1.0):
        self.generator, self.spec, self.t0 = generator, spec, t0
        self.rate = spec.rate_hz
        self.gain = gain
        self.mach = math.nan
        self._page_k = -1
        self._page = np.empty(0)
        self.k = 0
        self.scale_k = spec.scale(math.nan)
        # live runs compute the next page on a thread while this one is in use, so a tick
        # never waits for a page's FFT (the generator is thread-safe; the values are the same)
        self.prefetch = False

    def _u(self, k: int) -> float:
        page = k // BUFFET_PAGE
        if page != self._page_k:
            self._page = self.generator.unit_samples(page * BUFFET_PAGE,
                                                     (page + 1) * BUFFET_PAGE + 1)
            self._page_k = page
            if self.prefetch:
                nxt = (page + 1) * BUFFET_PAGE
                threading.Thread(target=self.generator.unit_samples,
                                 args=(nxt, nxt + BUFFET_PAGE + 1), daemon=True).start()
        return float(self._page[k - page * BUFFET_PAGE])

    def warm(self) -> None:
        """Compute the current page and the next one now (before a real-time run)."""
        self._u(self.k)
        nxt = (self.k // BUFFET_PAGE + 1) * BUFFET_PAGE
        self.generator.unit_samples(nxt, nxt + BUFFET_PAGE + 1)

    def time(self, k: int) -> float:
        """Time of sample k."""
        return grid_time(self.t0, k, self.rate)

    def locate(self, t: float) -> None:
        """Put the current interval at the one that holds t (start, reset)."""
        self.k = grid_index(self.t0, self.rate, t)
        self.scale_k = self.spec.scale(self.mach)

    def step(self) -> None:
        """Move to the next interval; its scale is the one at the latest Mach."""
        self.k += 1
        self.scale_k = self.spec.scale(self.mach)

    def value_and_slope(self, t: float) -> tuple[float, float]:
        """b(t) and db/dt on the current interval (N, N/s)."""
        u0, u1 = self._u(self.k), self._u(self.k + 1)
        slope = (u1 - u0) * self.rate
        s = self.scale_k * self.gain
        return s * (u0 + slope * (t - self.time(self.k))), s * slope

    def next_time(self) -> float:
        """End of the current interval."""
        return self.time(self.k + 1)


class ExactSolver:
    """
    March the modal equations with the two-sided flow-state force of Fig. 2 event to event.

    :meth:`advance` moves to any later time exactly; :meth:`sample` evaluates many times at
    once. The flow state (sides, ramps, regime flag, angle-of-attack bias, faults) is a
    :class:`~lv_aeroelastic.flow_state.FairingFlow` that senses y_f; inputs change it through
    :meth:`set_inputs`. ``z = y_f / y_s`` is the paper's normalized displacement, and the
    simulated response amplitude (peak envelope) is ``|z|`` at the latest peak of y_f. With
    ``record`` the peaks and every flow-state change are kept in :attr:`peaks` and
    :attr:`toggles` (offline runs, cases and tests; the node does not record).
    """

    def __init__(self, params, active: bool = True, aoa_deg: float = 0.0, t0: float = 0.0,
                 record: bool = False, vehicle: Vehicle | None = None, buffet=None):
        self.params = params
        self.vehicle = vehicle if vehicle is not None else vehicle_from_parameters(params)
        self.flow = FairingFlow(0.0, 0.0, 1.0)
        self.record = record
        self.live = False  # set by Simulation.go_live: buffet pages computed ahead
        self._buffet_source = buffet
        # one actuator per engine (MODEL.md section 10); none: the solver of sections 1-8
        self.actuators = [GimbalActuator(e) for e in self.vehicle.engines]
        self._engine_segment = None
        if self.actuators:
            from .engine_forcing import EngineModes, EngineSegment
            self._engine_segment = EngineSegment
            self._engine_modes_of = EngineModes
            self._mass = np.array([m.generalized_mass_kg for m in self.vehicle.modes])
        self._configure(params)
        self.reset(t0, active, aoa_deg)

    # set-up -------------------------------------------------------------------------------
    def _configure(self, params) -> None:
        v = self.vehicle
        linear = None
        if params.model == 'linearized':
            z_cr = v.critical_deflection
            dom = v.modes[v.dominant_mode]
            r = params.linearized_amplitude or analytic.limit_cycle_amplitude(
                dom.frequency_hz, dom.damping_ratio, v.flow_lag_s, z_cr)
            if not r > 0.0 or math.isnan(r):
                raise ParameterError('linearized model: no limit cycle (z_cr > f dt / zeta); '
                                     'set linearized_amplitude')
            linear = float(r)
        self.system = ModalSystem(v, params.fault_frequency_scale, linear)
        self._engine_modes = {}  # linear flag -> the engines' EngineModes of this system
        # the engines' thrust T_e = thrust_n thrust_scale (live: from the next segment)
        scale = params.thrust_scale
        self._engine_coeffs = [e.modal_coefficients(v.modes, scale) for e in v.engines]
        for actuator, engine in zip(self.actuators, v.engines):
            actuator.thrust_n = engine.thrust(scale)
        self.linear = linear is not None
        y_s = self.system.y_s
        self.flow.configure(v.critical_deflection_m, v.hysteresis_m, v.flow_lag_s,
                            params.aoa_per_unit_z_deg / y_s)
        self.flow.fault = 'off' if self.linear else params.fault_flow_state
        dom = v.dominant_mode
        self.omega = float(self.system.omega[dom])
        self.zeta = float(self.system.zeta[dom])
        self.window = self.system.window
        self.grid = np.linspace(0.0, 1.0, SUBSTEPS_PER_PERIOD + 1)
        self._grid_horizon, self._grid_tau = math.nan, self.grid

    def reset(self, t0: float = 0.0, active: bool | None = None,
              aoa_deg: float | None = None) -> None:
        """Return to the initial condition at time ``t0``."""
        self.t = t0
        self.q = np.array([m.initial_displacement for m in self.vehicle.modes], dtype=float)
        self.qd = np.array([m.initial_velocity for m in self.vehicle.modes], dtype=float)
        y, yd = self._fairing(self.q, self.qd)
        self.amplitude = math.hypot(y, yd / self.omega) / self.system.y_s
        self.peaks: list[tuple[float, float]] = []
        self.toggles: list[tuple[float, bool, str]] = []
        self.events = 0
        flow = self.flow
        flow.active = flow.active if active is None else active
        flow.aoa_deg = flow.aoa_deg if aoa_deg is None else aoa_deg
        flow.start(y, yd)
        self.buffet = None
        if self._buffet_source is not None:
            generator, spec, gain = self._buffet_source
            self.buffet = BuffetForce(generator, spec, t0, gain)
            self.buffet.prefetch = self.live
            self.buffet.locate(t0)
        self._segment: Segment | None = None
        self._at: Segment | None = None
        self._qdd = (None, math.nan, None)
        self._at_peak = yd == 0.0
        for actuator in self.actuators:
            actuator.reset()
        self._instant = 0

    def _fairing(self, q, qd) -> tuple[float, float]:
        phi = self.system.phi
        return float(phi @ q), float(phi @ qd)

    def reconfigure(self, params) -> None:
        """Apply new parameters at the current time without a jump in q, q' or xi."""
        self._cut()
        self.params = params
        if self.vehicle.source == 'parameters':
            # the normalized mode is made of the parameters (q = z, so the state carries over);
            # without this a live frequency_hz, damping_ratio, flow_lag_s, critical_deflection
            # or hysteresis changed nothing. Its buffet is in units of F0 = w^2.
            self.vehicle = vehicle_from_parameters(params, self.vehicle.buffet)
            if self._buffet_source is not None:
                generator, spec, _ = self._buffet_source
                self._buffet_source = (generator, spec, self.vehicle.force_unit_n)
                if self.buffet is not None:
                    self.buffet.gain = self.vehicle.force_unit_n
        self._configure(params)
        self.flow.reconcile(self.y)

    def set_inputs(self, active: bool, aoa_deg: float, mach: float = math.nan) -> None:
        """Apply the regime flag, angle of attack (and Mach, for buffet) at the current time."""
        flow = self.flow
        if self.buffet is not None:
            self.buffet.mach = mach
        if active == flow.active and (flow.aoa_per_z == 0.0 or aoa_deg == flow.aoa_deg):
            flow.aoa_deg = aoa_deg
            return  # nothing that shapes the trajectory changes
        self._cut()
        was = self.linear_active
        flow.set_inputs(active, aoa_deg, self.y, self.yd)
        if self.record:
            self.toggles.append((self.t, flow.active, flow.describe()))
        if was != self.linear_active:
            self._at_peak = False

    def set_fault(self, fault: str) -> None:
        """Inject a flow-state fault (see :meth:`FairingFlow.set_fault`) now."""
        if self.linear:
            return
        self._cut()
        if self.flow.set_fault(fault, self.y) and self.record:
            self.toggles.append((self.t, self.flow.active, self.flow.describe()))

    def set_commands(self, angles: dict[int, float]) -> None:
        """Hold gimbal commands (engine index: rad, finite; clamped) from the current time."""
        if any(min(max(v, -self.actuators[k].position_limit), self.actuators[k].position_limit)
               != self.actuators[k].command for k, v in angles.items()):
            self._cut()  # the actuators' state now, under the old commands
        for k, value in angles.items():
            self.actuators[k].set_command(value)

    def gimbal_states(self) -> list[GimbalState]:
        """Each engine's actuator now (angle, rate, lateral thrust, saturation)."""
        seg = self._segment
        pieces = getattr(seg, 'pieces', None) or [None] * len(self.actuators)
        tau = self.t - seg.t0 if seg is not None else 0.0
        return [a.state(a.name, p, tau) for a, p in zip(self.actuators, pieces)]

    # state --------------------------------------------------------------------------------
    @property
    def linear_active(self) -> bool:
        """Whether the linearized constants are in force (linearized model, in the regime)."""
        return self.linear and self.flow.active

    @property
    def y(self) -> float:
        """Fairing deflection y_f (m; normalized runs: z)."""
        return float(self.system.phi @ self.q)

    @property
    def yd(self) -> float:
        """dy_f/dt."""
        return float(self.system.phi @ self.qd)

    @property
    def z(self) -> float:
        """Displacement z = y_f / y_s, normalized by the static deflection (Eq. 1)."""
        return self.y / self.system.y_s

    @property
    def v(self) -> float:
        """dz/dt (1/s)."""
        return self.yd / self.system.y_s

    @property
    def force(self) -> float:
        """Flow-state force xi now, normalized (side forces are updated at events only)."""
        seg = self._segment
        if seg is None:
            return self.flow.force
        return seg.xi0 + seg.xi1 * (self.t - seg.t0)

    @property
    def buffet_force(self) -> float:
        """Buffet force b now (N)."""
        seg = self._segment
        if seg is None:
            return self.buffet.value_and_slope(self.t)[0] if self.buffet else 0.0
        return seg.bu0 + seg.bu1 * (self.t - seg.t0)

    def acceleration(self) -> np.ndarray:
        """Return q'' of every mode now, from the modal equation (read-only)."""
        seg = self._current()
        kept = self._qdd
        if kept[0] is seg and kept[1] == self.t and self._at is seg:
            return kept[2]  # several sensors read at one time: one evaluation
        qdd = seg.acceleration(self.t - seg.t0, self.q, self.qd)
        qdd.flags.writeable = False
        self._qdd = (seg, self.t, qdd)
        return qdd

    def advance(self, t: float) -> None:
        """Move the state to time ``t`` (>= the current time) exactly."""
        if t < self.t:
            raise ValueError(f'cannot go back in time from {self.t} to {t}')
        if t == self.t and self._at is not None and self._at is self._segment:
            return  # the state is already this segment's at t (moved there): the same bits
        while True:
            seg = self._current()
            if t < seg.t_end:
                break
            if seg.kind == 'pending':
                self._resolve(seg)
            else:
                self._close(seg)
        self._move_within(seg, t)

    def sample(self, times: np.ndarray, modal: bool = False) -> dict[str, np.ndarray]:
        """
        Advance through increasing ``times``, returning the outputs at each.

        Always: ``displacement`` z, ``velocity`` z', ``force`` xi, ``amplitude``,
        ``fairing_deflection`` y_f, ``buffet`` b (N). With ``modal``: ``q``, ``qdot``,
        ``qddot`` and ``total_force`` F (N) as (n, N) and (n,) arrays.
        """
        times = np.asarray(times, dtype=float)
        n = times.size
        if n and times[0] < self.t:
            raise ValueError(f'cannot sample at {times[0]} before the current time {self.t}')
        keys = ['displacement', 'velocity', 'force', 'amplitude', 'fairing_deflection',
                'buffet']
        out = {k: np.empty(n) for k in keys}
        if modal:
            big = self.system.n
            out.update(q=np.empty((n, big)), qdot=np.empty((n, big)),
                       qddot=np.empty((n, big)), total_force=np.empty(n))
        engines = len(self.actuators)
        if engines:
            out.update(gimbal=np.empty((n, engines)), gimbal_rate=np.empty((n, engines)))
            if modal:
                out['engine_force'] = np.empty((n, self.system.n))
        y_s = self.system.y_s
        phi = self.system.phi
        i = 0
        while i < n:
            seg = self._current()
            while seg.kind == 'pending' and seg.t_end <= times[-1]:
                # resolved before evaluating: the samples of one segment in one array, as
                # without the wait (numpy's last bit depends on how an array is cut)
                self._resolve(seg)
            j = int(np.searchsorted(times, seg.t_end, side='left'))
            if j > i:
                tau = times[i:j] - seg.t0
                if modal:
                    q, v = seg.modal(tau)
                    y, yd = q @ phi, v @ phi
                else:
                    y, yd = seg.fairing(tau)
                out['fairing_deflection'][i:j] = y
                out['displacement'][i:j] = y / y_s
                out['velocity'][i:j] = yd / y_s
                out['force'][i:j] = seg.xi0 + seg.xi1 * tau
                out['buffet'][i:j] = seg.bu0 + seg.bu1 * tau
                out['amplitude'][i:j] = seg.amplitude
                if modal:
                    out['q'][i:j], out['qdot'][i:j] = q, v
                    out['qddot'][i:j] = seg.acceleration(tau, q, v)
                    out['total_force'][i:j] = seg.force_at(tau)
                if engines and hasattr(seg, 'pieces'):
                    out['gimbal'][i:j], out['gimbal_rate'][i:j] = seg.gimbal(tau)
                    if modal:
                        out['engine_force'][i:j] = seg.engine_force(tau)
                elif engines:  # all at rest at zero
                    out['gimbal'][i:j] = out['gimbal_rate'][i:j] = 0.0
                    if modal:
                        out['engine_force'][i:j] = 0.0
                i = j
            if i < n:
                self._close(seg)
        if n:
            self.advance(times[-1])
        return out

    # segments -----------------------------------------------------------------------------
    def _move_within(self, seg: Segment, t: float) -> None:
        self.q, self.qd = seg.state(t - seg.t0)
        self.t = t
        self._at = seg  # the segment the state was last evaluated on, at self.t

    def _cut(self) -> None:
        """End the current segment at the current time (inputs or parameters change)."""
        seg = self._segment
        if seg is not None:
            self.flow.advance(self.t - seg.t0)
            for actuator, piece in zip(self.actuators, getattr(seg, 'pieces', ())):
                actuator.finish(piece, self.t - seg.t0, False)
            self._segment = None
            self._at_peak = False

    def _current(self) -> Segment:
        if self._segment is None:
            self._segment = self._build()
        return self._segment

    def _build(self) -> Segment:
        flow = self.flow
        slope_a, slope_b = flow.slopes()
        horizon = self.window
        bu0 = bu1 = 0.0
        if self.buffet is not None:
            bu0, bu1 = self.buffet.value_and_slope(self.t)
            horizon = min(horizon, self.buffet.next_time() - self.t)
        ramp = flow.time_to_ramp_end()
        engine_events = ()
        if self.actuators:
            seg, horizon, limit, engine_events = self._build_engines(
                horizon, ramp, flow.force, slope_a + slope_b, bu0, bu1)
        else:
            seg = Segment(self.system, self.t, self.q, self.qd, flow.force,
                          slope_a + slope_b, bu0, bu1, self.linear_active)
            limit = min(horizon, ramp)
        seg.amplitude = self.amplitude
        quiet = self._quiet_time(seg, limit) if self.live else 0.0
        if quiet > 0.0:
            # no peak or crossing can come before quiet: the search waits until the run gets
            # there (the same search, the same bits); a closed loop's next command usually
            # cuts the segment first
            seg.pending = ('search', limit, ramp, horizon, engine_events)
            self._set_end(seg, 'pending', quiet, ())
        else:
            self._search(seg, limit, ramp, horizon, engine_events)
        return seg

    def _quiet_time(self, seg: Segment, limit: float) -> float:
        """
        Return half an offset before which y_f has neither a peak nor a crossing (0: unknown).

        Every term of y_f is ``exp(-s tau) (a cos + c sin)(w tau)`` (Segment.terms), so on
        [0, limit] ``|y_f'| <= M1`` and ``|y_f''| <= M2`` with each term's amplitude (grown
        by ``exp(-s limit)`` if s < 0); y_f' keeps its sign while ``|y_f'(0)| > M2 tau`` and
        y_f stays off a level while ``|y_f(0) - level| > M1 tau``. Half of that leaves the
        bound's round-off far behind.
        """
        if self._at_peak or getattr(seg, 'pairs', None):
            return 0.0
        m1, m2 = abs(seg.Y1), 0.0
        y0, yd0 = seg.Y0, seg.Y1   # y_f and y_f' at 0: each term's a and cv
        for s, w, a, _, cv, dv in seg.terms:
            amp = math.hypot(cv, dv) * (math.exp(-s * limit) if s < 0.0 else 1.0)
            m1 += amp
            m2 += amp * math.hypot(s, w)
            y0 += a
            yd0 += cv
        quiet = min(limit, abs(yd0) / m2 if m2 > 0.0 else math.inf)
        for c in self.flow.crossings():
            quiet = min(quiet, abs(y0 - c.level) / m1 if m1 > 0.0 else math.inf)
        return 0.5 * quiet if math.isfinite(quiet) else 0.0

    def _search(self, seg: Segment, limit: float, ramp: float, horizon: float,
                engine_events: tuple) -> None:
        """Find the segment's first event in [0, limit] and set its end."""
        kind, tau_end, toggles = self._first_event(seg, limit)
        if kind is None:
            if engine_events:
                kind, toggles = 'actuator', engine_events
            elif ramp <= horizon:
                kind = 'ramp'
            elif self.buffet is not None and limit == self.buffet.next_time() - seg.t0:
                kind = 'buffet'
            else:
                kind = 'window'
            tau_end = limit
        elif kind == 'pending':
            # a peak lies in [lo, hi]: the segment holds at least to lo, and its root (and
            # whether a crossing comes before it) is found only if the run gets there; a
            # closed loop's next command usually cuts the segment first
            seg.pending, toggles = toggles, ()
        self._set_end(seg, kind, tau_end, toggles)

    def _set_end(self, seg: Segment, kind: str, tau_end: float, toggles: tuple) -> None:
        if kind == 'buffet':
            seg.t_end = self.buffet.next_time()  # exactly the sample time, no round-off
        else:
            seg.t_end = seg.t0 + tau_end
            if self.buffet is not None:
                # t + tau may round past the sample that bounds the segment (core.timegrid)
                seg.t_end = min(seg.t_end, self.buffet.next_time())
        seg.kind, seg.toggles = kind, toggles

    def _resolve(self, seg: Segment) -> None:
        """Do the pending search or peak of ``seg`` (nothing they read has changed since)."""
        pending, seg.pending = seg.pending, None
        if pending[0] == 'search':
            self._search(seg, *pending[1:])
        else:
            self._set_end(seg, *self._peak(seg, *pending))

    def _build_engines(self, horizon, ramp, xi0, xi1, bu0, bu1):
        """
        Return the segment with the engines' forcing, its horizon and limit, the engines' events.

        A free actuator adds its damped oscillation to the modes, so the sub-steps must
        resolve its period too; an actuator's next event (entering or leaving the rate
        limit) ends the segment like a ramp end.
        """
        pieces = [a.start() for a in self.actuators]
        if all(p.kind == 'rest' and p.command == 0.0 for p in pieces):
            # every engine at rest at zero: no forcing, the plain segment (and its cost)
            seg = Segment(self.system, self.t, self.q, self.qd, xi0, xi1, bu0, bu1,
                          self.linear_active)
            return seg, horizon, min(horizon, ramp), ()
        for actuator, piece in zip(self.actuators, pieces):
            if piece.active:
                horizon = min(horizon, actuator.window)
        linear = self.linear_active
        modes = self._engine_modes.get(linear)
        if modes is None:  # once per configuration, not per segment
            modes = self._engine_modes[linear] = self._engine_modes_of(
                self.system, linear, self._engine_coeffs, [a.lam for a in self.actuators])
        seg = self._engine_segment(self.system, self.t, self.q, self.qd, xi0, xi1, bu0, bu1,
                                   linear, pieces, modes, self._mass)
        limit = min(horizon, ramp)
        times = [a.event_time(p, limit, _root) for a, p in zip(self.actuators, pieces)]
        first = min(times)
        events = ()
        if first < limit:
            limit = max(first, 0.0)
            events = tuple(k for k, t in enumerate(times) if t - first <= SIMULTANEOUS)
        return seg, horizon, limit, events

    def _first_event(self, seg: Segment, horizon: float):
        """
        Earliest peak or threshold crossing in [0, horizon], found on sub-steps.

        Within one sub-step (<= 1/32 of the shortest period) y_f' changes sign at most once,
        so a grazing double crossing near a peak shows up as a peak first; between peaks y_f
        is monotone and a sign change of ``y_f - level`` at the sub-step ends brackets the
        single crossing. A state that starts exactly on a level is resolved by the motion at
        0+: moving into the changed side of a crossing toggles the side at once.
        """
        if horizon != self._grid_horizon:
            # the same array while the horizon repeats (a closed loop's cuts): an engine
            # segment keeps its grid's exponentials with it (core.engine_forcing)
            self._grid_horizon, self._grid_tau = horizon, self.grid * horizon
        tau = self._grid_tau
        z, yd = seg.fairing(tau)
        sv = np.sign(yd)
        crossings = list(self.flow.crossings())
        if self._at_peak or sv[0] == 0.0:
            # starting at a peak, where y' is zero but for round-off: the motion goes the way
            # the first sub-step shows (y' may only graze zero again: no peak is ever found in
            # the very step a peak was left, which could repeat it with zero length), else
            # the way y'' points
            sv[0] = sv[1] or np.sign(seg.ydd(0.0))
        if not sv.all():
            for k in np.flatnonzero(sv == 0.0):
                sv[k] = sv[k - 1]  # a peak on a grid point counts in the step after it
        peak_steps = np.flatnonzero(sv[1:] * sv[:-1] < 0.0)
        last = len(tau) - 1
        first = int(peak_steps[0]) if peak_steps.size else last
        hits, instant = [], []
        if crossings:
            # grid points 0..first lie before the first peak: y is monotone there, so each
            # side's state along them changes at most once, and a bisection finds where
            zl = z[:first + 1].tolist()
            for c in crossings:
                level, up = c.level, c.direction > 0

                def on(y, level=level, up=up):
                    return y >= level if up else y < level  # the changed side (tie-break)
                start = on(zl[0])
                if zl[0] == level:
                    start = on(level + self._motion(seg))  # the state at 0+
                    if start and self._instant < MAX_INSTANT_TOGGLES:
                        instant.append(c.side)  # it moves into the changed side at once
                if start or not on(zl[-1]):
                    continue
                lo, hi = 0, len(zl) - 1  # on(zl[lo]) false, on(zl[hi]) true
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if on(zl[mid]):
                        hi = mid
                    else:
                        lo = mid
                hits.append((lo, c))
        if instant:
            return 'crossing', 0.0, tuple(instant)
        if hits:
            k0 = min(k for k, _ in hits)
            return self._earliest(seg, [(c, tau[k], tau[k + 1]) for k, c in hits if k == k0])
        if first == last:
            return None, horizon, ()
        lo, hi = float(tau[first]), float(tau[first + 1])  # plain floats: the same bits
        return 'pending', lo, (lo, hi, crossings)

    def _peak(self, seg: Segment, lo: float, hi: float, crossings):
        """Return the peak of y_f in [lo, hi] or a crossing before it: kind, offset, toggles."""
        v_lo = seg.yd(lo)
        t_peak = lo if v_lo == 0.0 else _root(seg.yd, seg.ydd, lo, hi, v_lo)
        z_peak = seg.y(t_peak)
        before_peak = [(c, lo, t_peak) for c in crossings
                       if _triggered(np.array([seg.y(lo), z_peak]), c).tolist() == [False, True]]
        if before_peak:
            return self._earliest(seg, before_peak)
        return 'peak', t_peak, ()

    @staticmethod
    def _motion(seg: Segment) -> float:
        """Which way y leaves its start: by y', else y'', else the third derivative."""
        sign = math.copysign
        yd0, ydd0 = seg.yd(0.0), seg.ydd(0.0)
        if yd0:
            return sign(1.0, yd0)
        if ydd0:
            return sign(1.0, ydd0)
        third = seg.third()
        return sign(1.0, third) if third else 0.0

    @staticmethod
    def _earliest(seg: Segment, brackets):
        roots = []
        for c, lo, hi in brackets:
            def g(x, level=c.level):
                return seg.y(x) - level
            g_lo = g(lo)
            root = lo if g_lo == 0.0 else _root(g, seg.yd, lo, hi, g_lo)
            roots.append((root, c.side))
        first = min(r for r, _ in roots)
        return 'crossing', first, tuple(s for r, s in roots if r - first <= SIMULTANEOUS)

    def _close(self, seg: Segment) -> None:
        """Move to the end of ``seg`` and apply its event."""
        tau = seg.t_end - seg.t0
        if tau == 0.0 and self._instant + 1 >= MAX_STALLED_EVENTS:
            # the same instant over and over: refuse (state unchanged) rather than spin
            raise SolverError(f'solver makes no progress: {self._instant + 1} events in a row '
                              f'at t = {self.t!r} s (the last: {seg.kind})')
        self.q, self.qd = seg.state(tau)
        self.t = seg.t_end
        self.flow.advance(tau, ramp_end=seg.kind == 'ramp')
        self._segment = None
        self.events += 1
        self._at_peak = seg.kind == 'peak'
        self._instant = self._instant + 1 if tau == 0.0 else 0
        if self.actuators:
            events = seg.toggles if seg.kind == 'actuator' else ()
            for k, (actuator, piece) in enumerate(zip(self.actuators,
                                                      getattr(seg, 'pieces', ()))):
                actuator.finish(piece, tau, k in events)
        if seg.kind == 'crossing':
            for index in seg.toggles:
                self.flow.toggle(index)
            if self.record:
                self.toggles.append((self.t, self.flow.active, self.flow.describe()))
        elif seg.kind == 'peak':
            self.amplitude = abs(seg.y(tau)) / self.system.y_s
            if self.record:
                self.peaks.append((self.t, seg.y(tau) / self.system.y_s))
        elif seg.kind == 'buffet':
            self.buffet.step()
