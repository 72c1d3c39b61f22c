# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The loads analyst's answers, as JSON-ready dicts (used by the CLI and ``make demo``).

:func:`analysis` gathers the multiple-scales results for a vehicle (docs/model.md section 5);
:func:`summarize` says how big the simulated response got in the regime against the limit
cycle it would reach given unlimited time, the paper's question; :class:`RunSummary` gives the
same answer block by block (the offline writers' streamed runs).
"""

from __future__ import annotations

import math

import numpy as np

from . import analytic


def _number(x):
    """Return x as a JSON number, or None for NaN and infinities (JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def analysis(params, times=()) -> dict:
    """
    Return the analytic answers for a vehicle (docs/model.md section 5) as a JSON-ready dict.

    The ``*_initial`` damping and stiffness are Eqs. (39), (40), (42) at the initial amplitude
    ``initial_damping_amplitude``. At exact rest with z_cr = 0 (the Hopf case, Fig. 10) they
    are singular at r = 0+; they are then the Eq. (46a) values at the amplitude the
    eigenvalues of Eq. (45) are quoted at (``dt``, see :func:`analytic.hopf_rest_amplitude`).
    ``fraction_of_limit_cycle`` is the envelope over the Eq. (30) limit cycle at ``times``.
    """
    f, zeta, dt = params.frequency_hz, params.damping_ratio, params.flow_lag_s
    z_cr = params.critical_deflection
    r_ic = math.hypot(params.initial_displacement,
                      params.initial_velocity / (2 * math.pi * f))
    r_lc = analytic.limit_cycle_amplitude(f, zeta, dt, z_cr)
    envelope = analytic.Envelope(r_ic, f, zeta, dt, z_cr)
    regime_time = analytic.time_in_regime(params.mach_max - params.mach_min)
    hopf = z_cr == 0.0
    r_damp = analytic.hopf_rest_amplitude(r_ic, dt) if hopf else r_ic
    zeta_e = (analytic.effective_damping_at_rest(f, zeta, dt, z_cr, r_damp) if hopf
              else analytic.effective_damping(r_ic, f, zeta, dt, z_cr))
    lam = analytic.eigenvalues_at_rest(f, zeta, dt, z_cr, r=r_damp if hopf else None)
    times = [float(t) for t in times]
    r_t = envelope(np.asarray(times, dtype=float))
    exists = not math.isnan(r_lc)
    return {
        'limit_cycle': _number(r_lc),
        'unstable_limit_cycle': _number(analytic.unstable_limit_cycle_amplitude(
            f, zeta, dt, z_cr)),
        'limit_cycle_exists': exists,
        'frequency_ratio': _number(analytic.frequency_ratio(r_lc, z_cr)) if exists else None,
        'frequency_ratio_zero_order': _number(analytic.frequency_ratio_zero_order(
            r_lc, z_cr)) if exists else None,
        'effective_damping_initial': _number(zeta_e),
        'aerodynamic_damping_initial': _number(analytic.aerodynamic_damping(
            r_damp, f, dt, z_cr)),
        'aerodynamic_stiffness_initial': _number(analytic.aerodynamic_stiffness(r_damp, z_cr)),
        'initial_damping_amplitude': r_damp,
        'critical_deflection_max': analytic.critical_deflection_max(f, zeta, dt),
        'growth_rate_bound': analytic.growth_rate_bound(f, dt),
        'initial_amplitude': r_ic,
        'time_in_regime_1g': regime_time,
        'envelope_at_regime_exit_1g': _number(envelope(regime_time)),
        'eigenvalues_at_rest': [[v.real, v.imag] for v in lam],
        'times': times,
        'envelope': [_number(x) for x in r_t],
        'fraction_of_limit_cycle': [_number(x / r_lc) if exists else None for x in r_t],
    }


def _answer(params, samples: int, duration: float, intervals: list, peak, peak_in,
            final_amplitude) -> dict:
    """Build :func:`summarize`'s dict; the limit cycle is Eq. (30)'s."""
    r_lc = analytic.limit_cycle_amplitude(params.frequency_hz, params.damping_ratio,
                                          params.flow_lag_s, params.critical_deflection)
    return {
        'duration_s': duration,
        'samples': int(samples),
        'regime_intervals_s': intervals,
        'time_in_regime_s': float(sum(b - a for a, b in intervals)),
        'peak_response_in_regime': peak_in,
        'peak_response': peak,
        'final_amplitude': final_amplitude,
        'limit_cycle': None if math.isnan(r_lc) else r_lc,
        'peak_over_limit_cycle': (peak_in / r_lc if peak_in is not None and
                                  not math.isnan(r_lc) else None),
    }


def after_exit_peak(output, values=None):
    """
    Return (time, |value|, exit time) of the largest response after the last regime exit.

    ``values`` defaults to the displacement z. The exit time is the first sample outside the
    regime. None when the run never left the regime or holds no sample after its exit.
    """
    values = np.abs(output.displacement if values is None else np.asarray(values))
    active = output.regime_active.astype(bool)
    if not active.any():
        return None
    last = int(np.flatnonzero(active)[-1])
    if last + 1 >= active.size:
        return None
    k = last + 1 + int(np.nanargmax(values[last + 1:]))
    return float(output.time_s[k]), float(values[k]), float(output.time_s[last + 1])


def after_exit(output, params) -> dict:
    """
    Return the response after the regime exit (docs/model.md section 3), JSON-ready.

    Outside the regime the flow force ramps out over dt_lag and the mode rings down freely
    about z = 0 (with buffet, still forced), so the largest |z| after the exit follows the
    amplitude of free vibration at exit, ``hypot(z, z' / w)``, not the peaks inside the regime:
    there the force +-F0 held the oscillation's centre off zero. Ref. 3 notes it can exceed
    the limit cycle.
    """
    found = after_exit_peak(output)
    if found is None:
        return {'peak_response_after_exit': None, 'peak_after_exit_time_s': None,
                'regime_exit_time_s': None, 'free_amplitude_at_exit': None}
    t_peak, peak, t_exit = found
    k = int(np.searchsorted(output.time_s, t_exit))
    w = 2.0 * math.pi * params.frequency_hz
    return {'peak_response_after_exit': peak, 'peak_after_exit_time_s': t_peak,
            'regime_exit_time_s': t_exit,
            'free_amplitude_at_exit': _number(math.hypot(output.displacement[k],
                                                         output.velocity[k] / w))}


#: the unit of the normalized displacement z (Eq. 1; a vehicle's: the fairing deflection over
#: its static deflection y_s, docs/model.md section 7)
Z_UNIT = 'z (static deflections)'
#: unit and meaning of each key of a run's summary (``make demo``'s summary.json)
FIELDS = {
    'duration_s': ('s', 'length of the recorded run'),
    'samples': ('', 'number of displacement samples'),
    'regime_intervals_s': ('s', '[entry, exit] times of each stretch in the flow-alternation '
                                'regime (docs/model.md section 3), from the run start'),
    'time_in_regime_s': ('s', 'total time in the regime'),
    'peak_response_in_regime': (Z_UNIT, 'largest |z| inside the regime: the headline'),
    'peak_response': (Z_UNIT, 'largest |z| over the whole run (often after the exit)'),
    'final_amplitude': (Z_UNIT, 'simulated amplitude (last peak |z|) at the end of the run'),
    'limit_cycle': (Z_UNIT, 'stable limit cycle amplitude r_lc, Eq. 30 (null: none exists)'),
    'peak_over_limit_cycle': ('1', 'peak_response_in_regime / limit_cycle'),
    'peak_response_after_exit': (Z_UNIT, 'largest |z| after the last regime exit (Ref. 3: '
                                         'can exceed the limit cycle)'),
    'peak_after_exit_time_s': ('s', 'time of peak_response_after_exit'),
    'regime_exit_time_s': ('s', 'first sample outside the regime after the last stretch'),
    'free_amplitude_at_exit': (Z_UNIT, "hypot(z, z'/w) at the exit: the amplitude of the "
                                       'free ring-down that follows'),
    'vehicle': ('', "vehicle file flown (null: the parameters file's single mode)"),
    'buffet': ('', 'buffet excitation (docs/model.md section 8): seed, rate_hz (samples/s), rms '
                   'and PSD in "unit" (F0: normalized, N: a vehicle), psd_frequency_hz (Hz), '
                   'psd (unit^2/Hz), the RMS scale against mach'),
    'bag': ('', "the run's bag folder"),
    'plot': ('', "the run's picture"),
    'eq48_time_in_regime_s': ('s', 'time in the regime at 1 g, Eq. 48'),
    'eq25_envelope_at_exit_from_z_ic': (Z_UNIT, 'multiple-scales envelope (Eq. 25) after '
                                                'time_in_regime_s, started from the initial '
                                                'condition (0: at rest)'),
    'effective_damping_at_entry': ('1', 'effective damping ratio at the initial amplitude, '
                                   'Eqs. 39-42'),
    'unstable_limit_cycle': (Z_UNIT, 'unstable limit cycle amplitude, Eq. 31: above it the '
                                     'flow alternations grow'),
}


def describe(summary: dict) -> dict:
    """Return ``{'units': ..., 'meaning': ...}`` for the keys of ``summary`` in :data:`FIELDS`."""
    keys = [k for k in summary if k in FIELDS]
    return {'units': {k: FIELDS[k][0] for k in keys},
            'meaning': {k: FIELDS[k][1] for k in keys}}


def summarize(output, params) -> dict:
    """Return the loads analyst's answer: peak response in the regime against the limit cycle."""
    active = output.regime_active.astype(bool)
    z = np.abs(output.displacement)
    return _answer(
        params, output.time_s.size,
        float(output.time_s[-1] - output.time_s[0]) if output.time_s.size else 0,
        output.regime_intervals(), float(z.max()) if z.size else None,
        float(z[active].max()) if active.any() else None,
        float(output.amplitude[-1]) if z.size else None)


class RunSummary:
    """
    :func:`summarize` computed block by block: the same keys and numbers, in bounded memory.

    Regime intervals run from the first active sample to the first inactive one after it
    (or the last sample); the peak response in the regime is set against the stable limit
    cycle of Eq. (30). ``simulate_to_files`` feeds it every block it writes.
    """

    def __init__(self):
        self.samples = 0
        self.first_time = None
        self.last_time = None
        self.final_amplitude = None
        self.peak = None
        self.peak_in = None
        self.intervals: list[tuple[float, float]] = []
        self._open: float | None = None
        self._active = False

    def add(self, block) -> None:
        """Take one block of the run (a :class:`~.core.simulation.Output`)."""
        t = block.time_s
        n = t.size
        if n == 0:
            return
        if self.first_time is None:
            self.first_time = float(t[0])
        self.last_time = float(t[-1])
        self.samples += n
        self.final_amplitude = float(block.amplitude[-1])
        z = np.abs(block.displacement)
        top = z.max()
        self.peak = top if self.peak is None else np.maximum(self.peak, top)
        active = block.regime_active.astype(bool)
        if active.any():
            top_in = z[active].max()
            self.peak_in = (top_in if self.peak_in is None
                            else np.maximum(self.peak_in, top_in))
        edges = np.flatnonzero(np.diff(np.concatenate(([self._active], active)).astype(int)))
        for k in edges.tolist():
            if active[k]:
                self._open = float(t[k])
            else:
                self.intervals.append((self._open, float(t[k])))
                self._open = None
        self._active = bool(active[-1])

    def result(self, params) -> dict:
        """Return the summary dict (:func:`summarize`'s keys)."""
        intervals = list(self.intervals)
        if self._open is not None:
            intervals.append((self._open, self.last_time))
        return _answer(
            params, self.samples,
            float(self.last_time - self.first_time) if self.samples else 0, intervals,
            float(self.peak) if self.samples else None,
            float(self.peak_in) if self.peak_in is not None else None, self.final_amplitude)


def compare_models(params, vehicle, flight, duration: float, rate_hz: float) -> dict:
    """
    Compare the nonlinear and the linearized model (Eqs. 39-40) on the same inputs and seed.

    The paper (Introduction): the linearization "is acceptable provided the aeroelastic
    coupling contribution to the total system response overwhelms that due to buffeting".
    Both runs see the same buffet force, so the difference of their peak and RMS response
    (whole run, and in the regime) is the linearization's error for this vehicle.
    """
    from .params import make_parameters
    from .simulation import Simulation
    out = {}
    for model in ('nonlinear', 'linearized'):
        sim = Simulation(make_parameters({'model': model}, base=params),
                         always_active=flight is None or flight.always_active,
                         vehicle=vehicle, record=False)
        n = n_in = 0
        sq = sq_in = peak = peak_in = 0.0
        for block in sim.blocks(duration, rate_hz, flight):
            z = block.displacement
            active = block.regime_active.astype(bool)
            n += z.size
            sq += float(z @ z)
            peak = max(peak, float(np.abs(z).max()) if z.size else 0.0)
            if active.any():
                zi = z[active]
                n_in += zi.size
                sq_in += float(zi @ zi)
                peak_in = max(peak_in, float(np.abs(zi).max()))
        out[model] = {'peak': peak, 'rms': math.sqrt(sq / n) if n else None,
                      'peak_in_regime': peak_in if n_in else None,
                      'rms_in_regime': math.sqrt(sq_in / n_in) if n_in else None}
    nl, lin = out['nonlinear'], out['linearized']
    out['linearized_over_nonlinear'] = {
        k: (lin[k] / nl[k] if nl[k] and lin[k] is not None else None)
        for k in ('peak', 'rms', 'peak_in_regime', 'rms_in_regime')}
    return out
