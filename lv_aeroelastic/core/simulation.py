# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Drive the exact solver and the flow state from inputs and produce the output stream.

Inputs (Mach, angle of attack) -> :class:`~lv_aeroelastic.flow_state.Regime` -> flow state
-> :class:`~lv_aeroelastic.solver.ExactSolver` -> outputs (displacement, velocity, force, the
multiple-scales envelope and the simulated amplitude). The offline command line runs it over
a whole flight at once (:meth:`Simulation.run`); the ROS node steps it in real time
(:meth:`Simulation.apply_inputs` and :meth:`Simulation.advance`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import analytic
from .flight import Flight
from .flow_state import check_inputs, Regime
from .solver import ExactSolver

OUTPUT_COLUMNS = ('time_s', 'displacement', 'velocity', 'force', 'envelope', 'amplitude',
                  'regime_active')


@dataclasses.dataclass
class Output:
    """Sampled outputs, one array per column of :data:`OUTPUT_COLUMNS`."""

    time_s: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    envelope: np.ndarray
    amplitude: np.ndarray
    regime_active: np.ndarray
    flow_changes: list = dataclasses.field(default_factory=list)

    def columns(self):
        """Return the arrays in CSV column order."""
        return [getattr(self, name) for name in OUTPUT_COLUMNS]

    def regime_intervals(self) -> list[tuple[float, float]]:
        """(start, end) times of the sampled regime-active stretches."""
        active = self.regime_active.astype(bool)
        edges = np.flatnonzero(np.diff(np.concatenate(([0], active.astype(int), [0]))))
        t = self.time_s
        pairs = zip(edges[::2], edges[1::2])
        return [(float(t[a]), float(t[min(b, t.size - 1)])) for a, b in pairs]


class Simulation:
    """
    One vehicle's bending mode coupled with the fairing flow, from a start time.

    Without inputs the coupling is active throughout (the paper's setting); once
    :meth:`apply_inputs` has been called the Mach / angle-of-attack regime decides.
    """

    def __init__(self, params, always_active: bool = True, t0: float = 0.0,
                 record: bool = True):
        self.params = params
        self.regime = Regime.from_parameters(params, active=always_active)
        self.solver = ExactSolver(params, active=always_active, t0=t0,
                                  record=record)
        self.t0 = t0
        self.mach = math.nan
        self.aoa_rad = 0.0
        self._restart_envelope()

    # envelope -----------------------------------------------------------------------------
    def _restart_envelope(self) -> None:
        """Restart the analytic envelope from the simulated amplitude now."""
        p, s = self.params, self.solver
        self._env_t0 = s.t
        self._env_r0 = s.amplitude if s.amplitude > 0 else math.hypot(s.z, s.v / s.omega)
        self._envelope = (analytic.Envelope(self._env_r0, p.frequency_hz, p.damping_ratio,
                                            p.flow_lag_s, p.critical_deflection)
                          if self.regime.active else None)

    def _switch_envelope(self, t: float) -> None:
        """Restart Eq. (25) at a regime entry at t; at an exit, decay freely from r(t)."""
        if self.regime.active:
            self._restart_envelope()
        else:
            self._env_r0, self._env_t0 = float(self.envelope(t)), t
            self._envelope = None

    def envelope(self, t):
        """Multiple-scales r(t): Eq. (25) in the regime, free decay outside it."""
        if isinstance(t, float):
            if self._envelope is not None:
                return self._envelope.at(t - self._env_t0)
            return self._env_r0 * math.exp(-self.solver.zeta * self.solver.omega
                                           * (t - self._env_t0))
        dt = np.asarray(t, dtype=float) - self._env_t0
        if self._envelope is not None:
            return self._envelope(dt)
        return self._env_r0 * np.exp(-self.solver.zeta * self.solver.omega * dt)

    # stepping -----------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        """Whether the coupling regime is active."""
        return self.regime.active

    def advance(self, t: float) -> None:
        """Move to time t."""
        self.solver.advance(t)

    def apply_inputs(self, t: float, mach: float, aoa_rad: float) -> bool:
        """
        Advance to t and apply one validated input sample; report a regime change.

        Raises :class:`~lv_aeroelastic.flow_state.InputError` (and changes nothing) for
        non-finite or unphysical inputs.
        """
        check_inputs(mach, aoa_rad)
        self.solver.advance(t)
        was = self.regime.active
        active = self.regime.update(mach, aoa_rad)
        self.mach, self.aoa_rad = mach, aoa_rad
        self.solver.set_inputs(active, math.degrees(aoa_rad))
        if active != was:
            self._switch_envelope(t)
        return active != was

    def leave_regime(self, t: float) -> None:
        """Leave the regime at t (stale input): the force ramps out, the mode rings down."""
        self.solver.advance(t)
        if self.regime.active:
            self.regime.active = False
            self._switch_envelope(t)
            self.solver.set_inputs(False, math.degrees(self.aoa_rad))

    def reconfigure(self, params) -> None:
        """Apply new parameters now without a jump in the state."""
        self.params = params
        self.regime = Regime.from_parameters(params, active=self.regime.active)
        self.solver.reconfigure(params)
        self._restart_envelope()

    def reset(self, t: float) -> None:
        """Return the mode to its initial condition at time t."""
        self.solver.reset(t, active=self.regime.active)
        self._restart_envelope()

    def state(self) -> dict:
        """Return current outputs as scalars."""
        s = self.solver
        return {'time_s': s.t, 'displacement': s.z, 'velocity': s.v, 'force': s.force,
                'envelope': float(self.envelope(s.t)), 'amplitude': s.amplitude,
                'regime_active': self.regime.active}

    # offline ------------------------------------------------------------------------------
    def run(self, duration: float = 0.0, rate_hz: float = 1000.0, flight: Flight | None = None,
            progress=None, times: np.ndarray | None = None) -> Output:
        """
        Sample the response at ``rate_hz`` for ``duration`` seconds from t0 (or at ``times``).

        Flight samples are applied at their times; the trajectory does not depend on the
        sampling rate, only on the inputs.
        """
        if times is None:
            n = int(math.floor(duration * rate_hz + 1e-9)) + 1
            times = self.t0 + np.arange(n) / rate_hz
        if flight is not None:
            keep = flight.time_s + self.t0 <= times[-1]
            changes = list(zip(flight.time_s[keep] + self.t0, flight.mach[keep],
                               flight.aoa_rad[keep]))
        else:
            changes = []
        parts = {k: [] for k in OUTPUT_COLUMNS}
        i = 0
        for k in range(len(changes) + 1):
            t_next = changes[k][0] if k < len(changes) else math.inf
            j = int(np.searchsorted(times, t_next, side='left'))
            if j > i:
                chunk = times[i:j]
                out = self.solver.sample(chunk)
                parts['time_s'].append(chunk)
                for name in ('displacement', 'velocity', 'force', 'amplitude'):
                    parts[name].append(out[name])
                parts['envelope'].append(self.envelope(chunk))
                parts['regime_active'].append(np.full(chunk.size, self.regime.active))
                i = j
                if progress is not None:
                    progress(float(chunk[-1] - self.t0))
            if k < len(changes):
                self.apply_inputs(*changes[k])
        arrays = {k: np.concatenate(v) if v else np.empty(0) for k, v in parts.items()}
        return Output(flow_changes=list(self.solver.toggles), **arrays)
