# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What the aeroelastic state means right now, as diagnostic key/values (pure, no ROS).

The node publishes these on ``/diagnostics`` and ``simulate --out`` records the same, so a
bag of either shows regime, side states, effective damping (Eq. 42) and frequency ratio
(Eq. 29) at the current amplitude, and the limit cycles (Eqs. 30-31).
"""

from __future__ import annotations

import math

from . import analytic

OK, WARN, ERROR = 0, 1, 2
NAME = 'lv_aeroelastic: bending mode'


def status(params, active: bool, amplitude: float, state: dict,
           extra: dict | None = None) -> tuple[int, str, dict[str, str]]:
    """
    (level, message, key/values) at one instant.

    ``state`` holds what the caller knows of the instant (mach, flow state, displacement,
    ...); ``extra`` adds transport counters. The analytic values come from the amplitude.
    The level is WARN while the response is above the stable limit cycle; the caller raises
    it for its own faults (stale input, recording errors).
    """
    f, zeta, dt = params.frequency_hz, params.damping_ratio, params.flow_lag_s
    z_cr = params.critical_deflection
    r_lc = analytic.limit_cycle_amplitude(f, zeta, dt, z_cr)
    values = {'regime': 'active' if active else 'inactive'}
    values.update({k: v if isinstance(v, str) else f'{v:.6g}' for k, v in state.items()})
    values.update({
        'amplitude': f'{amplitude:.6g}',
        'effective_damping':
            f'{float(analytic.effective_damping(amplitude, f, zeta, dt, z_cr)):.6g}',
        'frequency_ratio': f'{float(analytic.frequency_ratio(amplitude, z_cr)):.6g}',
        'limit_cycle': f'{r_lc:.6g}',
        'unstable_limit_cycle':
            f'{analytic.unstable_limit_cycle_amplitude(f, zeta, dt, z_cr):.6g}',
    })
    values.update({k: str(v) for k, v in (extra or {}).items()})
    if active and not math.isnan(r_lc) and amplitude > r_lc:
        return WARN, 'response above the stable limit cycle', values
    return OK, 'coupling active' if active else 'outside the coupling regime', values


def simulation_status(simulation, extra: dict | None = None):
    """:func:`status` of a running :class:`~lv_aeroelastic.simulation.Simulation`."""
    s = simulation.solver
    state = {'mach': simulation.mach, 'angle_of_attack_rad': simulation.aoa_rad,
             'flow_state': s.flow.describe(), 'displacement': s.z, 'force': s.force,
             'events': str(s.events)}
    return status(simulation.params, simulation.active, s.amplitude, state, extra)
