# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A vehicle sweep's cases built in bulk: the same ``Case`` objects, without copies.

``SweepSpec.case`` builds a vehicle case by deep-copying the vehicle mapping once per
dispersed path (``set_dotted``) and validating the whole mapping again
(``vehicle_from_mapping``): about 1 ms a case, as much as the vehicle kernel. For a spec whose
dispersions are numbers of the flow, of the modes (frequency, damping, generalized mass,
initial state, shape and slope at a station), of the flight, or of the parameters the vehicle
kernel reads, :func:`vehicle_cases` builds the chunk's cases from the base vehicle validated
once (by the spec):

* draws and buffet seeds as ``bulk.draw`` makes them (each case its own generator, the very
  variates of ``SweepSpec.case``);
* every dispersed value checked against its key's range on arrays (the range
  ``check_section`` and ``make_parameters`` apply), and the combinations the per-case path
  checks (``mach_min < mach_max``, the flight's, a fairing the modes move);
* each accepted case's ``Vehicle`` from the base one by ``dataclasses.replace`` with the
  dispersed values (floats, as the checks return them), so it equals the one
  ``vehicle_from_mapping`` returns; its parameters and flight likewise.

A case any check refuses is built by ``SweepSpec.case`` itself, so its error text is that
path's. ``test/test_sweep_bulk_vehicle.py`` compares the cases with ``SweepSpec.case``'s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .bulk import draw
from ..core.case import FLIGHT_KEYS
from ..core.params import SPEC_BY_NAME

STATION_RANGE = (-1e6, 1e6)            # core.vehicle._stations
# parameters the vehicle path reads (core.case, batch_vehicle) that a number may disperse
REGIME_PARAMS = ('mach_min', 'mach_max', 'mach_hysteresis', 'aoa_max_deg',
                 'aoa_hysteresis_deg', 'aoa_per_unit_z_deg')


def _slot(vehicle_data, path: str):
    """
    Return what a vehicle path sets: (section, mode index, key, station), or None (per case).

    Modes are found as ``set_dotted`` finds them: a digit is an index, else a name.
    """
    from ..core.vehicle import FLOW_KEYS, MODE_KEYS
    parts = path.split('.')
    if parts[0] == 'flow' and len(parts) == 2 and parts[1] in FLOW_KEYS:
        return 'flow', None, parts[1], None
    if parts[0] != 'modes' or len(parts) not in (3, 4):
        return None
    modes = vehicle_data.get('modes') or []
    part = parts[1]
    if part.isdigit() and int(part) < len(modes):
        index = int(part)
    else:
        names = [i for i, m in enumerate(modes) if isinstance(m, dict) and m.get('name') == part]
        if not names:
            return None
        index = names[0]
    key = parts[2]
    if len(parts) == 4:
        return ('modes', index, key, parts[3]) if key in ('shape', 'slope') else None
    spec = MODE_KEYS.get(key)
    if spec is None or spec.value_type is not float:
        return None
    return 'modes', index, key, None


def eligible(spec) -> bool:
    """Whether every case of ``spec`` can be built in bulk (engines are carried as they are)."""
    data = spec.vehicle_data
    if data is None:
        return False
    for d in spec.dispersions:
        if not d.random and d.column_kind != 'float':
            return False
        if d.target == 'vehicle' and _slot(data, d.key) is None:
            return False
        if d.target == 'param' and d.key not in REGIME_PARAMS:
            return False
        if d.target == 'flight' and d.key == 'duration_s':
            return False
    return True


def _range(spec, d) -> tuple[float, float]:
    from ..core.vehicle import FLOW_KEYS, MODE_KEYS
    if d.target == 'param':
        s = SPEC_BY_NAME[d.key]
        return s.minimum, s.maximum
    if d.target == 'flight':
        return FLIGHT_KEYS[d.key][1], FLIGHT_KEYS[d.key][2]
    section, _, key, station = _slot(spec.vehicle_data, d.key)
    if station is not None:
        return STATION_RANGE
    s = (FLOW_KEYS if section == 'flow' else MODE_KEYS)[key]
    return s.minimum, s.maximum


def _accepted(spec, values: dict[str, np.ndarray], n: int) -> np.ndarray:
    """Mask of the cases whose every value and combination the per-case checks accept."""
    ok = np.ones(n, dtype=bool)
    for d in spec.dispersions:
        low, high = _range(spec, d)
        v = values[d.name]
        with np.errstate(invalid='ignore'):
            ok &= np.isfinite(v) & (v >= low) & (v <= high)

    def value(target, key, base):
        for d in spec.dispersions:
            if d.target == target and d.key == key:
                return values[d.name]
        return np.full(n, float(base))
    p = spec.params
    ok &= value('param', 'mach_min', p.mach_min) < value('param', 'mach_max', p.mach_max)
    f = spec.flight
    if f['duration_s'] is None:
        ok &= value('flight', 'acceleration_g', f['acceleration_g']) > 0.0
        end = value('flight', 'mach_end', f['mach_end'])
        ok &= end > value('flight', 'mach_start', f['mach_start'])
    return ok


def vehicle_cases(spec, start: int, stop: int) -> list | None:
    """Cases start .. stop - 1, equal to ``SweepSpec.case``'s; None if ``spec`` is not eligible."""
    if not eligible(spec) or stop > 2 ** 32:
        return None
    from .spec import Case
    from ..core.vehicle import vehicle_from_mapping
    n = stop - start
    values, seeds = draw(spec, start, stop)
    ok = _accepted(spec, values, n)
    base = vehicle_from_mapping(spec.vehicle_data, 'vehicle')
    slots = [(d, _slot(spec.vehicle_data, d.key)) for d in spec.dispersions
             if d.target == 'vehicle']
    params = [d for d in spec.dispersions if d.target == 'param']
    flights = [d for d in spec.dispersions if d.target == 'flight']
    randoms = [d for d in spec.dispersions if d.random]
    columns = {d.name: values[d.name].tolist() for d in randoms}
    out = []
    for i in range(n):
        k = start + i
        if not ok[i]:
            out.append(spec.case(k))
            continue
        grid = spec.grid_values(k)
        drawn = {d.name: columns[d.name][i] if d.random else grid[d.name]
                 for d in spec.dispersions}
        seed = int(seeds[i])
        changes = {d.key: float(drawn[d.name]) for d in params}
        if spec.derive_buffet_seed:
            changes['buffet_seed'] = seed
        p = dataclasses.replace(spec.params, **changes) if changes else spec.params
        flight = dict(spec.flight)
        for d in flights:
            flight[d.key] = float(drawn[d.name])
        vehicle = _vehicle(base, slots, drawn, f'case {k} vehicle')
        if vehicle.static_deflection_m <= 0.0:
            out.append(spec.case(k))    # its error text
            continue
        out.append(Case(k, spec.seed, seed if spec.derive_buffet_seed else p.buffet_seed,
                        drawn, p, flight, spec.after_exit_s, vehicle))
    return out


def _vehicle(base, slots, drawn: dict, source: str):
    """Return the base vehicle with the dispersed values set (vehicle_from_mapping's)."""
    flow: dict = {}
    modes: dict[int, dict] = {}
    for d, (section, index, key, station) in slots:
        value = float(drawn[d.name])
        if section == 'flow':
            flow[key] = value
            continue
        changes = modes.setdefault(index, {})
        if station is None:
            changes[key] = value
        else:
            table = changes.get(key)
            if table is None:
                table = changes[key] = dict(getattr(base.modes[index], key))
            table[station] = value
    new_modes = base.modes
    if modes:
        new_modes = tuple(dataclasses.replace(m, **modes[i]) if i in modes else m
                          for i, m in enumerate(base.modes))
    return dataclasses.replace(base, modes=new_modes, source=source, **flow)
