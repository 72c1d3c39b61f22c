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
           extra: dict | None = None, vehicle=None) -> tuple[int, str, dict[str, str]]:
    """
    (level, message, key/values) at one instant.

    ``state`` holds what the caller knows of the instant (mach, flow state, displacement,
    ...); ``extra`` adds transport counters. The analytic values come from the amplitude:
    Eq. (42) damping, Eq. (29) frequency ratio, Eqs. (30)-(31) limit cycles, for the
    parameters' mode or, with a ``vehicle`` of several modes, for its dominant mode (docs/model.md
    section 7: a single-mode approximation, said in ``analytic_note``). At zero amplitude with
    z_cr = 0 the damping is the rest state's eigenvalue's (Eq. 46a). The level is WARN while
    the response is above the stable limit cycle; the caller raises it for its own faults
    (stale input, recording errors).
    """
    if vehicle is not None:
        mode = vehicle.modes[vehicle.dominant_mode]
        f, zeta = mode.frequency_hz, mode.damping_ratio
        dt, z_cr = vehicle.flow_lag_s, vehicle.critical_deflection
    else:
        f, zeta, dt = params.frequency_hz, params.damping_ratio, params.flow_lag_s
        z_cr = params.critical_deflection
    r_lc = analytic.limit_cycle_amplitude(f, zeta, dt, z_cr)
    damping = (analytic.effective_damping_at_rest(f, zeta, dt, z_cr) if amplitude == 0.0
               else float(analytic.effective_damping(amplitude, f, zeta, dt, z_cr)))
    values = {'regime': 'active' if active else 'inactive'}
    values.update({k: v if isinstance(v, str) else f'{v:.6g}' for k, v in state.items()})
    values.update({
        'amplitude': f'{amplitude:.6g}',
        'effective_damping': f'{damping:.6g}',
        'frequency_ratio': f'{float(analytic.frequency_ratio(amplitude, z_cr)):.6g}',
        'limit_cycle': f'{r_lc:.6g}',
        'unstable_limit_cycle':
            f'{analytic.unstable_limit_cycle_amplitude(f, zeta, dt, z_cr):.6g}',
        'model': params.model,
        'fault_flow_state': params.fault_flow_state,
        'fault_frequency_scale': f'{params.fault_frequency_scale:g}',
    })
    if vehicle is not None and len(vehicle.modes) > 1:
        values.update(analytic_mode=vehicle.modes[vehicle.dominant_mode].name,
                      analytic_note='single-mode approximation (dominant mode)')
    values.update({k: str(v) for k, v in (extra or {}).items()})
    if active and not math.isnan(r_lc) and amplitude > r_lc:
        return WARN, 'response above the stable limit cycle', values
    return OK, 'coupling active' if active else 'outside the coupling regime', values


def simulation_status(simulation, extra: dict | None = None):
    """:func:`status` of a running :class:`~lv_aeroelastic.core.simulation.Simulation`."""
    s = simulation.solver
    vehicle = simulation.vehicle
    state = {'mach': simulation.mach, 'angle_of_attack_rad': simulation.aoa_rad,
             'flow_state': s.flow.describe(), 'displacement': s.z, 'force': s.force,
             'events': str(s.events)}
    if not vehicle.normalized:
        state['fairing_deflection_m'] = s.y
        # each mode's amplitude sqrt(q^2 + (q'/w)^2), the solver tracks only the fairing's
        for mode, q, qd, w in zip(vehicle.modes, s.q, s.qd, s.system.omega):
            state[f'amplitude_{mode.name}'] = math.hypot(q, qd / w)
    # docs/model.md 11: flight time, qbar and the force scale (1, and why, before any input)
    dp = simulation.dynamic_pressure
    state['flight_time_s'] = simulation.flight_time
    state['dynamic_pressure_pa'] = dp.qbar_pa
    state['force_scale'] = dp.force_scale
    state['dynamic_pressure'] = dp.describe()
    if vehicle.schedule is not None:   # the frequencies in force (fault scale included)
        for mode, w in zip(vehicle.modes, s.system.omega):
            state[f'frequency_{mode.name}_hz'] = w / (2.0 * math.pi)
    for name, fault in simulation.sensor_faults.items():
        state[f'fault_{name}'] = fault.kind + (f':{fault.value:g}' if fault.kind in (
            'bias', 'noise') else '')
    return status(simulation.params, simulation.active, s.amplitude, state, extra,
                  None if vehicle.normalized else vehicle)
