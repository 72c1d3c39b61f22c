# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Vehicle cases at batch speed: several modes, sensors, buffet and engines in the event kernel.

The cases with a vehicle (modes in physical units sharing the fairing flow state, IMUs,
engines) or buffet go here from :mod:`.batch`: their constants are
laid out as padded arrays, every case's buffet samples are generated at once by
:func:`~lv_aeroelastic.core.buffet_pages.first_pages_of_seeds` (the scalar path's
:class:`~lv_aeroelastic.core.buffet.BuffetGenerator` arithmetic for all the seeds of a
spectrum at once: the same u_k, bit for bit; a case longer than a page gets its own
generator), each interval's Mach scale is taken from
the flight as :class:`~lv_aeroelastic.core.buffet_force.BuffetForce` takes it (the Mach received
before the interval starts), and :mod:`lv_aeroelastic.core.event_kernel` runs them all. The
answers are core/case.py's (``_answers``, assembled by :func:`.batch.assemble`), from the
kernel's values at the regime changes and its peaks: equal to the scalar path's to about
1e-12 (the sub-step values come from a recurrence; a compiled exp/cos may differ in the last
bit).

:func:`reason` says why a case cannot go this way (then it goes the scalar way). A
vehicle's ``schedule:`` (modal data and thrust over flight time, docs/model.md 11) is one more
source of the kernel's events (:mod:`lv_aeroelastic.core.schedule_source`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from . import batch
from ..core.buffet import _shaping, BuffetGenerator, BuffetSpec
from ..core.buffet_pages import first_pages_of_seeds
from ..core.case import FLIGHT_RATE_HZ
from ..core.engine_pairs import engine_arrays
from ..core.event_kernel import march, OUT_FIXED
from ..core.schedule_source import schedule_arrays, start_modes
from ..core.sensors import station_matrices
from ..core.simulation import load_columns
from ..core.timegrid import grid_index
from ..core.vehicle import vehicle_from_parameters


def reason(case: dict) -> str | None:
    """Why the vehicle kernel does not run ``case`` (None: it does): what only scalar models."""
    p = case.get('params')
    if p is None:
        return 'no params'
    if case.get('vehicle') is None and p.vehicle != '':
        return 'the vehicle parameter (a file the case does not carry)'
    if p.model != 'nonlinear':
        return f'the {p.model} model'
    if p.fault_flow_state != 'none' or p.fault_frequency_scale != 1.0:
        return 'a fault'
    commands = (case.get('flight') or {}).get('commands')
    engines = case['vehicle'].engines if case.get('vehicle') is not None else ()
    if commands and set(commands) - {'time_s'} - {e.name for e in engines}:
        return 'a gimbal command for an engine the vehicle does not have'
    return None


@dataclasses.dataclass
class _Prepared:
    """One case as the kernel takes it, and what its answers need."""

    vehicle: Any
    spec: dict
    buffet: tuple | None      # (BuffetSpec, the case's seed, gain)
    sensors: list
    loads: list               # (answer name, coefficients per mode): moment, shear per station


def _prepare(case: dict, spec: dict) -> _Prepared:
    p = case['params']
    vehicle = case.get('vehicle')
    buffet = None
    if vehicle is None:
        vehicle = vehicle_from_parameters(p)
        bspec = BuffetSpec.from_parameters(p) if p.buffet_psd else None
        seed = None if bspec is None else bspec.seed
        gain = vehicle.force_unit_n            # normalized buffet is in units of F0
    else:
        bspec = vehicle.buffet                 # with the case's own seed (core.case.simulate_case)
        seed = p.buffet_seed
        gain = 1.0
    if bspec is not None and bspec.enabled:
        buffet = (bspec, seed, gain)
    sensors = [(s.name, s.rate_hz, station_matrices(vehicle, s)[0]) for s in vehicle.sensors]
    return _Prepared(vehicle, spec, buffet, sensors, load_channels(vehicle))


def load_channels(vehicle) -> list[tuple[str, np.ndarray]]:
    """(answer, coefficients) of each station's bending moment, then shear (core.case)."""
    if vehicle.normalized or not vehicle.load_stations:
        return []
    moment, shear = vehicle.load_matrices()
    out = []
    for k, station in enumerate(vehicle.load_stations):
        name_m, name_v = load_columns(station)
        out += [(f'peak_{name_m}', moment[k]), (f'peak_{name_v}', shear[k])]
    return out


def solve(cases: list[dict], specs: list[dict]) -> list[dict]:
    """Answers of vehicle or buffet cases (validated flights ``specs``), by the kernel."""
    prepared = [_prepare(c, s) for c, s in zip(cases, specs)]
    n = len(cases)
    width = max(len(x.vehicle.modes) for x in prepared)
    n_sens = max([len(x.sensors) for x in prepared] + [1])
    omega, zeta, gain, phi, q0, v0 = (np.zeros((n, width)) for _ in range(6))
    n_modes = np.empty(n, dtype=np.int64)
    s_rate = np.ones((n, n_sens))
    s_slope = np.zeros((n, n_sens, width))
    n_s = np.zeros(n, dtype=np.int64)
    n_lch = max([len(x.loads) for x in prepared] + [1])
    n_l = np.zeros(n, dtype=np.int64)
    l_rate = np.array([float(c['params'].rate_hz) for c in cases])
    l_coef = np.zeros((n, n_lch, width))
    flow = np.empty((n, 5))
    regime_cols = np.empty((8, n))
    for c, (case, x) in enumerate(zip(cases, prepared)):
        v, p = x.vehicle, case['params']
        m = len(v.modes)
        n_modes[c] = m
        omega[c, :m] = [mode.omega for mode in v.modes]
        zeta[c, :m] = [mode.damping_ratio for mode in v.modes]
        phi[c, :m] = v.fairing_shape
        gain[c, :m] = np.array(v.fairing_shape) / np.array(
            [mode.generalized_mass_kg for mode in v.modes])
        q0[c, :m] = [mode.initial_displacement for mode in v.modes]
        v0[c, :m] = [mode.initial_velocity for mode in v.modes]
        for k, (_, rate, slope) in enumerate(x.sensors):
            s_rate[c, k] = rate
            s_slope[c, k, :m] = slope
        n_s[c] = len(x.sensors)
        for k, (_, coef) in enumerate(x.loads):
            l_coef[c, k, :m] = coef
        n_l[c] = len(x.loads)
        count, mach_rate, aoa_deg = batch._flight_samples(x.spec)
        per_z = p.aoa_per_unit_z_deg / v.static_deflection_m
        flow[c] = (v.force_n, v.flow_lag_s, v.critical_deflection_m, v.hysteresis_m,
                   -aoa_deg / per_z if per_z > 0.0 else 0.0)        # FairingFlow.bias
        regime_cols[:, c] = (count, x.spec['mach_start'], mach_rate, p.mach_min, p.mach_max,
                             p.mach_hysteresis, abs(aoa_deg) <= p.aoa_max_deg,
                             abs(aoa_deg) <= p.aoa_max_deg + p.aoa_hysteresis_deg)
    after = np.array([float(c['after_exit_s']) for c in cases])
    regime, entered, left, times = batch.regime_times(
        regime_cols[0], regime_cols[1], regime_cols[2], regime_cols[3], regime_cols[4],
        regime_cols[5], regime_cols[6] > 0, regime_cols[7] > 0, after)
    cut0 = (flow[:, 4] != 0.0) & (times[:, 0] != 0.0)
    buffet = _buffet_samples(prepared, times[:, 2], regime_cols)
    vehicles, params = [x.vehicle for x in prepared], [c['params'] for c in cases]
    engines = engine_arrays(vehicles, specs, times[:, 2], width,
                            [p.thrust_scale for p in params])
    schedules = schedule_arrays(vehicles, params, width, n_sens, engines[1].shape[1])
    # the modes in force at 0 (ExactSolver.reset's), for the answers' start amplitude
    at_start = [a.copy() for a in (omega, zeta, gain, phi, s_slope, engines[2], engines[3])]
    start_modes(n_modes, *at_start, schedules)
    out = march(n_modes, omega, zeta, gain, phi, q0, v0, flow, cut0, times, left, buffet,
                (n_s, s_rate, s_slope), engines, (n_l, l_rate, l_coef), schedules)
    return _answers(cases, prepared, out, times, entered, regime[:, 2], n_sens,
                    at_start[0], at_start[3], q0, v0)


def _buffet_samples(prepared, t_end, regime_cols):
    """
    Each case's unit samples u_0 .. u_K+2 (K: the interval that holds t_end) and scales.

    Interval k's scale is the spec's at the Mach of the last flight sample received before
    t_k = k / rate (BuffetForce.step at the sample, before that time's input); interval 0
    has the scale of no Mach yet (1), as the solver locates it at the start.
    """
    n = len(prepared)
    b_rate, b_gain = np.zeros(n), np.ones(n)
    parts_u, parts_s, offsets = [], [], [0]
    ends = [grid_index(0.0, x.buffet[0].rate_hz, float(t_end[c])) + 3 if x.buffet else 0
            for c, x in enumerate(prepared)]
    # the first page of every case's generator at once, per spectrum (most cases need no
    # more); a longer case gets its own generator
    first, groups = {}, {}
    for c, x in enumerate(prepared):
        if x.buffet and ends[c] <= _shaping(x.buffet[0])[1]:
            spec = x.buffet[0]
            groups.setdefault((spec.rate_hz, spec.psd_frequency_hz, spec.psd), []).append(c)
    for index in groups.values():
        spec = prepared[index[0]].buffet[0]
        pages = first_pages_of_seeds(spec, [prepared[c].buffet[1] for c in index])
        first.update(zip(index, pages))
    for c, x in enumerate(prepared):
        if x.buffet is None:
            offsets.append(offsets[-1])
            continue
        spec, seed, gain = x.buffet
        rate = spec.rate_hz
        k_end = ends[c]
        if c in first:
            samples = first[c][:k_end]
        else:
            samples = BuffetGenerator(dataclasses.replace(spec, seed=seed)).unit_samples(0, k_end)
        mach_start, mach_rate = regime_cols[1, c], regime_cols[2, c]
        duration = x.spec['duration_s']          # the samples of core.case.make_flight
        if duration is None:
            duration = (x.spec['mach_end'] - mach_start) / mach_rate
        t_flight = np.arange(0.0, duration + 0.5 / FLIGHT_RATE_HZ, 1.0 / FLIGHT_RATE_HZ)
        t_flight = t_flight[t_flight <= t_end[c]]
        mach = mach_start + mach_rate * t_flight
        t_k = np.arange(k_end) / rate
        last = np.clip(np.searchsorted(t_flight, t_k, side='left') - 1, 0, None)
        scales = spec.scale(np.where(np.arange(k_end) == 0, np.nan, mach[last]))
        b_rate[c], b_gain[c] = rate, gain
        parts_u.append(samples)
        parts_s.append(np.asarray(scales, dtype=float))
        offsets.append(offsets[-1] + k_end)
    cat = np.concatenate
    u = cat(parts_u) if parts_u else np.zeros(0)
    scale = cat(parts_s) if parts_s else np.zeros(0)
    return b_rate, b_gain, u, np.array(offsets, dtype=np.int64), scale


def _answers(cases, prepared, out, times, entered, changes, n_sens, omega, phi, q0, v0
             ) -> list[dict]:
    """
    core.case._answers from the kernel's row of each case (batch.assemble's).

    ``omega``, ``phi``: each case's modes in force at 0 (its schedule's), ``q0``, ``v0``
    their initial state.
    """
    n = len(cases)
    dom = [x.vehicle.modes[x.vehicle.dominant_mode] for x in prepared]
    f = np.array([m.frequency_hz for m in dom])
    zeta = np.array([m.damping_ratio for m in dom])
    lag = np.array([x.vehicle.flow_lag_s for x in prepared])
    zcr = np.array([x.vehicle.critical_deflection for x in prepared])
    y_s = np.array([x.vehicle.static_deflection_m for x in prepared])
    r_start = np.empty(n)
    for c, x in enumerate(prepared):
        m = len(x.vehicle.modes)
        y_0 = float(phi[c, :m] @ q0[c, :m])
        v_0 = float(phi[c, :m] @ v0[c, :m])
        # the nominal vehicle's dominant mode, at its frequency in force
        r_start[c] = math.hypot(y_0, v_0 / omega[c, x.vehicle.dominant_mode]) / y_s[c]
    a = batch.assemble(out, times, entered, y_s, r_start, f, zeta, lag, zcr)
    columns = [[(f'peak_{name}_rate_rad_s', OUT_FIXED + k) for k, (name, _, _) in
                enumerate(x.sensors)] + [(name, OUT_FIXED + n_sens + k) for k, (name, _) in
                                         enumerate(x.loads)] for x in prepared]
    return batch.answer_dicts(cases, a, changes, columns)


__all__ = ['reason', 'solve']
