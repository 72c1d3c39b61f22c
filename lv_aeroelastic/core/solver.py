# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Exact event-to-event solution of the bending equations: Eq. (1) and its several-mode form.

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = g_i F(t),   g_i = phi_i(x_f) / M_i,
    F(t) = F0 xi(t) + b(t)                               (docs/model.md sections 1, 7, 8)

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
trajectory depends on the events alone, never on the rate at which it is sampled (docs/model.md
section 4).
"""

from __future__ import annotations

import math

import numpy as np

from . import analytic
from .actuator import ActuatorBank, GimbalState
from .buffet_force import BuffetForce
from .engine_forcing import EngineModes, EngineSegment
from .event_search import EventSearch, SUBSTEPS_PER_PERIOD
from .flow_state import FairingFlow
from .schedule import ScheduleClock
from .segment import ModalSystem, Segment
from .sensors import station_matrices
from .vehicle import Vehicle, vehicle_from_parameters
from ..errors import ParameterError, SolverError

# zero-length events in a row after which the solver gives up (no progress in time: a bug)
MAX_STALLED_EVENTS = 1000


class ExactSolver(EventSearch):
    """
    March the modal equations with the two-sided flow-state force of Fig. 2 event to event.

    :meth:`advance` moves to any later time exactly; :meth:`sample` evaluates many times at
    once. The flow state (sides, ramps, regime flag, angle-of-attack bias, faults) is a
    :class:`~lv_aeroelastic.core.flow_state.FairingFlow` that senses y_f; inputs change it through
    :meth:`set_inputs`. ``z = y_f / y_s`` is the paper's normalized displacement, and the
    simulated response amplitude (peak envelope) is ``|z|`` at the latest peak of y_f. With
    ``record`` the peaks and every flow-state change are kept in :attr:`peaks` and
    :attr:`toggles` (offline runs, cases and tests; the node does not record).
    """

    def __init__(self, params, active: bool = True, aoa_deg: float = 0.0, t0: float = 0.0,
                 record: bool = False, vehicle: Vehicle | None = None, buffet=None):
        self.params = params
        self._vehicle = self._in_force = None
        self.vehicle = vehicle if vehicle is not None else vehicle_from_parameters(params)
        # a scheduled vehicle's modal data and thrust change at the schedule's update times,
        # events like buffet samples (docs/model.md 11); self.vehicle is the one in force
        self.nominal = self.vehicle
        self._clock = None
        if self.vehicle.schedule is not None:
            self._clock = ScheduleClock(self.vehicle, params.flight_time_offset_s, t0)
            self.vehicle = self._clock.locate(t0)
        self.schedule_epoch = 0   # counts the updates applied (their readers refresh on it)
        self.flow = FairingFlow(0.0, 0.0, 1.0)
        self.record = record
        self.live = False  # set by Simulation.go_live: buffet pages computed ahead
        # qbar / qbar_ref (docs/model.md 11): the flow-state force and the buffet scale with it
        self.force_scale = 1.0
        self._buffet_source = buffet
        # one actuator per engine (docs/model.md section 10); none: the solver of sections 1-8
        self._bank = ActuatorBank(self.vehicle.engines) if self.vehicle.engines else None
        self.actuators = self._bank.actuators if self._bank else []
        if self.actuators:
            from . import engine_kernel  # numba, loaded now rather than at the first command
            engine_kernel.warm_up()
        self._configure(params)
        self.reset(t0, active, aoa_deg)

    # set-up -------------------------------------------------------------------------------
    def _configure(self, params) -> None:
        v = self.vehicle
        self._linearized = None
        if params.model == 'linearized':
            z_cr = v.critical_deflection
            dom = v.modes[v.dominant_mode]
            r = params.linearized_amplitude or analytic.limit_cycle_amplitude(
                dom.frequency_hz, dom.damping_ratio, v.flow_lag_s, z_cr)
            if not r > 0.0 or math.isnan(r):
                raise ParameterError('linearized model: no limit cycle (z_cr > f dt / zeta); '
                                     'set linearized_amplitude')
            self._linearized = float(r)
        self.linear = self._linearized is not None
        # the nominal vehicle's y_s (a scheduled run keeps one scale) and dominant mode
        self._nominal_ys = self.nominal.static_deflection_m if self._clock is not None else None
        self._dominant = self.nominal.dominant_mode
        self._build_system()
        y_s = self.system.y_s
        self.flow.configure(v.critical_deflection_m, v.hysteresis_m, v.flow_lag_s,
                            params.aoa_per_unit_z_deg / y_s)
        self.flow.fault = 'off' if self.linear else params.fault_flow_state
        self.grid = np.linspace(0.0, 1.0, SUBSTEPS_PER_PERIOD + 1)
        self._grid_horizon, self._grid_tau = math.nan, self.grid

    def _build_system(self) -> None:
        """Build the modal constants and the engines' coefficients of the vehicle in force."""
        if self._in_force is not None and self._linearized is not None:
            self.vehicle = self.vehicle   # built: the linearized model reads its dominant mode
        f = self._in_force
        v = self.nominal if f is not None else self.vehicle
        self.system = ModalSystem(v, self.params.fault_frequency_scale, self._linearized,
                                  self._nominal_ys, f)
        self._engine_modes = {}  # linear flag -> the engines' EngineModes of this system
        # the engines' thrust T_e = thrust_n thrust_scale (live: from the next segment)
        scale = self.params.thrust_scale
        if f is None:
            thrusts = [e.thrust(scale) for e in v.engines]
            self._engine_coeffs = [e.modal_coefficients(v.modes, scale) for e in v.engines]
        else:
            thrusts = [t * scale for t in f.thrust_n]    # Engine.thrust's
            self._engine_coeffs = [e.coefficients(*f.stations[e.station],
                                                  f.generalized_mass_kg, t)
                                   for e, t in zip(v.engines, thrusts)]
        for actuator, thrust in zip(self.actuators, thrusts):
            actuator.thrust_n = thrust
        if self.actuators:
            self._mass = np.array(f.generalized_mass_kg if f is not None else
                                  [m.generalized_mass_kg for m in v.modes])
        dom = self._dominant
        self.omega = float(self.system.omega[dom])
        self.zeta = float(self.system.zeta[dom])
        self.window = self.system.window

    @property
    def vehicle(self) -> Vehicle:
        """Return the vehicle in force (a scheduled one built when asked, once per update)."""
        if self._vehicle is None:
            self._vehicle = self._clock.vehicle_in_force()
        return self._vehicle

    @vehicle.setter
    def vehicle(self, vehicle: Vehicle) -> None:
        self._vehicle = vehicle
        self._in_force = None

    def station(self, sensor) -> tuple[np.ndarray, np.ndarray]:
        """Return (phi'(x_s), phi(x_s)) of every mode in force (sensors.station_matrices)."""
        if self._in_force is None:
            return station_matrices(self.vehicle, sensor)
        shape, slope = self._in_force.stations[sensor.name]
        return np.array(slope), np.array(shape)

    def _reschedule(self) -> None:
        """Apply the schedule's values from now (q and q' continuous: docs/model.md 11)."""
        self._cut()
        # the values alone: the vehicle in force is built only if something asks for it
        self._in_force = self._clock.advance(self.t)
        self._vehicle = None
        self._build_system()
        self.schedule_epoch += 1
        # a new shape at the fairing moves y_f = sum phi_i q_i: a threshold it jumps over
        # changes its side now (no crossing inside a segment would find it)
        if self.flow.reconcile(self.y) and self.record:
            self.toggles.append((self.t, self.flow.active, self.flow.describe()))

    def reset(self, t0: float = 0.0, active: bool | None = None,
              aoa_deg: float | None = None) -> None:
        """Return to the initial condition at time ``t0``."""
        self.t = t0
        if self._clock is not None:
            self.vehicle = self._clock.locate(t0)
            self._build_system()
            self.schedule_epoch += 1
        self.q = np.array([m.initial_displacement for m in self.vehicle.modes], dtype=float)
        self.qd = np.array([m.initial_velocity for m in self.vehicle.modes], dtype=float)
        y, yd = self._fairing(self.q, self.qd)
        self.amplitude = math.hypot(y, yd / self.omega) / self.system.y_s
        self.start_amplitude = self.amplitude   # r at t0, before any peak (Eq. 25's r_0)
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
        if self._bank is not None:
            self._bank.reset()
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
            self.vehicle = self.nominal = vehicle_from_parameters(params, self.vehicle.buffet)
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

    def set_force_scale(self, scale: float) -> None:
        """
        Scale the aerodynamic forces by ``scale`` = qbar / qbar_ref from the current time.

        F = scale (F0 xi + b) (docs/model.md 11): the flow-state force and the buffet follow
        the dynamic pressure, held from each input like Mach; the engines' forcing does not.
        A change ends the segment (the force jumps, q and q' are continuous).
        """
        if not (math.isfinite(scale) and scale >= 0.0):
            raise ValueError(f'force scale {scale!r} is not a finite non-negative number')
        if scale != self.force_scale:
            self._cut()
            self.force_scale = scale

    def set_fault(self, fault: str) -> None:
        """Inject a flow-state fault (see :meth:`FairingFlow.set_fault`) now."""
        if self.linear:
            return
        self._cut()
        if self.flow.set_fault(fault, self.y) and self.record:
            self.toggles.append((self.t, self.flow.active, self.flow.describe()))

    def set_commands(self, angles: dict[int, float]) -> None:
        """Hold gimbal commands (engine index: rad, finite; clamped) from the current time."""
        changed = False
        for k, value in angles.items():
            changed = self.actuators[k].set_command(value) or changed
        if changed:
            # the actuators' state now, on the pieces of the old commands (the segment keeps
            # them: the held command in the state is the next piece's)
            self._cut()

    def gimbal_states(self) -> list[GimbalState]:
        """Each engine's actuator now (angle, rate, lateral thrust, saturation)."""
        if self._bank is None:
            return []
        seg = self._segment
        if not isinstance(seg, EngineSegment):
            return self._bank.states(None, None, 0.0)  # at rest, or as the last cut left them
        return self._bank.states(seg.piece, seg.amp, self.t - seg.t0)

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
            return self.flow.force * self.force_scale
        return seg.xi0 + seg.xi1 * (self.t - seg.t0)

    @property
    def buffet_force(self) -> float:
        """Buffet force b now (N)."""
        seg = self._segment
        if seg is None:
            return self.buffet.value_and_slope(self.t)[0] * self.force_scale if self.buffet \
                else 0.0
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
        if not self.t <= t < math.inf:   # NaN and inf too: they never reach the segments
            raise ValueError(f'cannot go back in time from {self.t} to {t}' if t < self.t
                             else f'cannot advance to t = {t!r}: not a finite time')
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
        if n and not (times.ndim == 1 and times[0] >= self.t and math.isfinite(times[-1])
                      and (n == 1 or (np.diff(times) >= 0.0).all())):
            raise ValueError('sample times must be finite and non-decreasing (one axis)')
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
                    phi = self.system.phi   # the segment's (a schedule update rebuilds it)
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
            if isinstance(seg, EngineSegment):
                self._bank.finish(seg.piece, seg.amp, self.t - seg.t0)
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
        scale = self.force_scale   # x 1.0 is exact: without a qbar input nothing changes
        bu0 = bu1 = 0.0
        if self.buffet is not None:
            bu0, bu1 = self.buffet.value_and_slope(self.t)
            bu0, bu1 = bu0 * scale, bu1 * scale
            horizon = min(horizon, self.buffet.next_time() - self.t)
        if self._clock is not None:
            horizon = min(horizon, self._clock.next_time - self.t)
        ramp = flow.time_to_ramp_end()
        xi0, xi1 = flow.force * scale, (slope_a + slope_b) * scale
        engine_events = ()
        if self.actuators:
            seg, horizon, limit, engine_events = self._build_engines(
                horizon, ramp, xi0, xi1, bu0, bu1)
        else:
            seg = Segment(self.system, self.t, self.q, self.qd, xi0, xi1, bu0, bu1,
                          self.linear_active)
            limit = min(horizon, ramp)
        seg.amplitude = self.amplitude
        quiet = self._quiet_time(seg, limit) if self.live else 0.0
        if quiet >= limit and quiet > 0.0:
            # none before the limit: the search's own answer, without the search
            self._search(seg, limit, ramp, horizon, engine_events, quiet=True)
        elif quiet > 0.0:
            # no peak or crossing can come before quiet: the search waits until the run gets
            # there (the same search, the same bits); a closed loop's next command usually
            # cuts the segment first
            seg.pending = ('search', limit, ramp, horizon, engine_events)
            self._set_end(seg, 'pending', quiet, ())
        else:
            self._search(seg, limit, ramp, horizon, engine_events)
        return seg

    def _build_engines(self, horizon, ramp, xi0, xi1, bu0, bu1):
        """
        Return the segment with the engines' forcing, its horizon and limit, the engines' events.

        A free actuator adds its damped oscillation to the modes, so the sub-steps must
        resolve its period too; an actuator's next event (entering or leaving the rate
        limit) ends the segment like a ramp end.
        """
        piece, amp, forcing, window = self._bank.start()
        if not forcing:
            # every engine at rest at zero: no forcing, the plain segment (and its cost)
            seg = Segment(self.system, self.t, self.q, self.qd, xi0, xi1, bu0, bu1,
                          self.linear_active)
            return seg, horizon, min(horizon, ramp), ()
        horizon = min(horizon, window)
        linear = self.linear_active
        modes = self._engine_modes.get(linear)
        if modes is None:  # once per configuration, not per segment
            modes = self._engine_modes[linear] = EngineModes(
                self.system, linear, self._engine_coeffs, [a.lam for a in self.actuators])
        seg = EngineSegment(self.system, self.t, self.q, self.qd, xi0, xi1, bu0, bu1, linear,
                            piece, amp, modes, self._mass)
        limit = min(horizon, ramp)
        first, events = self._bank.first_event(piece, amp, limit)
        if events:
            limit = max(first, 0.0)
        return seg, horizon, limit, events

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
        if isinstance(seg, EngineSegment):
            self._bank.finish(seg.piece, seg.amp, tau,
                              seg.toggles if seg.kind == 'actuator' else ())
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
        if self._clock is not None and self.t >= self._clock.next_time:
            self._reschedule()
