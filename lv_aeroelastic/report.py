# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The loads analyst's answers, as JSON-ready dicts (used by the CLI and ``make demo``).

:func:`analysis` gathers the multiple-scales results for a vehicle (MODEL.md section 5);
:func:`summarize` says how big the simulated response got in the regime against the limit
cycle it would reach given unlimited time, the paper's question.
"""

from __future__ import annotations

import math

import numpy as np

from .core import analytic


def analysis(params, times=()) -> dict:
    """Return the analytic answers for a vehicle (MODEL.md section 5) as a JSON-ready dict."""
    f, zeta, dt = params.frequency_hz, params.damping_ratio, params.flow_lag_s
    z_cr = params.critical_deflection
    r_ic = math.hypot(params.initial_displacement,
                      params.initial_velocity / (2 * math.pi * f))
    r_lc = analytic.limit_cycle_amplitude(f, zeta, dt, z_cr)
    envelope = analytic.Envelope(r_ic, f, zeta, dt, z_cr)
    regime_time = analytic.time_in_regime(params.mach_max - params.mach_min)
    lam = analytic.eigenvalues_at_rest(f, zeta, dt, z_cr, r=r_ic if z_cr == 0 else None)

    def number(x):
        x = float(x)
        return None if math.isnan(x) else x

    return {
        'limit_cycle': number(r_lc),
        'unstable_limit_cycle': number(analytic.unstable_limit_cycle_amplitude(
            f, zeta, dt, z_cr)),
        'limit_cycle_exists': not math.isnan(r_lc),
        'frequency_ratio': number(analytic.frequency_ratio(r_lc, z_cr)) if not math.isnan(
            r_lc) else None,
        'frequency_ratio_zero_order': number(analytic.frequency_ratio_zero_order(
            r_lc, z_cr)) if not math.isnan(r_lc) else None,
        'effective_damping_initial': number(analytic.effective_damping(r_ic, f, zeta, dt,
                                                                       z_cr)),
        'aerodynamic_damping_initial': number(analytic.aerodynamic_damping(r_ic, f, dt, z_cr)),
        'aerodynamic_stiffness_initial': number(analytic.aerodynamic_stiffness(r_ic, z_cr)),
        'critical_deflection_max': analytic.critical_deflection_max(f, zeta, dt),
        'growth_rate_bound': analytic.growth_rate_bound(f, dt),
        'initial_amplitude': r_ic,
        'time_in_regime_1g': regime_time,
        'envelope_at_regime_exit_1g': number(envelope(regime_time)),
        'eigenvalues_at_rest': [[v.real, v.imag] for v in lam],
        'times': list(times),
        'envelope': [number(x) for x in envelope(np.asarray(times, dtype=float))],
    }


def summarize(output, params) -> dict:
    """Return the loads analyst's answer: peak response in the regime against the limit cycle."""
    intervals = output.regime_intervals()
    active = output.regime_active.astype(bool)
    r_lc = analytic.limit_cycle_amplitude(params.frequency_hz, params.damping_ratio,
                                          params.flow_lag_s, params.critical_deflection)
    z = np.abs(output.displacement)
    peak_in = float(z[active].max()) if active.any() else None
    return {
        'duration_s': float(output.time_s[-1] - output.time_s[0]) if output.time_s.size else 0,
        'samples': int(output.time_s.size),
        'regime_intervals_s': intervals,
        'time_in_regime_s': float(sum(b - a for a, b in intervals)),
        'peak_response_in_regime': peak_in,
        'peak_response': float(z.max()) if z.size else None,
        'final_amplitude': float(output.amplitude[-1]) if z.size else None,
        'limit_cycle': None if math.isnan(r_lc) else r_lc,
        'peak_over_limit_cycle': (peak_in / r_lc if peak_in is not None and
                                  not math.isnan(r_lc) else None),
    }
