# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The paper-mode sweep at scale: a chunk's cases built as arrays, straight into the kernel (15.3).

Building a case one at a time (a validated ``Parameters`` per case, its flight spec, a row
dict) costs about 150 us, more than the batch kernel's ~55 us. For a spec the kernel runs
whole (the paper's normalized mode, no vehicle, no buffet, the nonlinear model, no fault, a
constant-acceleration flight) and whose dispersions are all numbers of the parameters and
flight keys the kernel reads, :func:`bulk_table` builds the kernel's columns
(``batch.COLUMNS``) for the whole chunk with numpy and returns the chunk's Parquet table
directly:

* draws: each case still has its own generator, ``SeedSequence(seed, spawn_key=(k, 0))``,
  and draws its variates in spec order through the very ``Dispersion.raw`` of the per-case
  path; ``Dispersion.finish`` (the truncated normal's inverse CDF) then runs on the arrays;
  the buffet seed comes from ``(k, 1)`` as in ``SweepSpec.case``;
* validation: every value against its parameter's or flight key's range, and the
  combinations ``make_parameters`` and ``flight_spec`` check, on arrays. A case that fails
  any check, or that the kernel would give to the scalar path, is built and solved by the
  per-case path instead (``reference``), so its row (its error text) is that path's;
* the kernel's columns by the same arithmetic as ``batch._kernel_answers`` (the operations
  whose numpy form might round otherwise, ``w ** 2`` and ``hypot``, stay Python floats), and
  the answers as columns (NaN as null).

The rows equal the per-case path's bit for bit (``test/test_sweep_bulk.py`` compares whole
tables); a spec outside these limits gets None and goes the per-case way.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..core import seed_sequence
from ..core.case import ANSWERS, FLIGHT_KEYS, FLIGHT_RATE_HZ, G0
from ..core.params import SPEC_BY_NAME

# the parameters the kernel reads; dispersing any other number goes the per-case way
KERNEL_PARAMS = ('frequency_hz', 'damping_ratio', 'flow_lag_s', 'critical_deflection',
                 'hysteresis', 'initial_displacement', 'initial_velocity', 'mach_min',
                 'mach_max', 'mach_hysteresis', 'aoa_max_deg', 'aoa_hysteresis_deg',
                 'aoa_per_unit_z_deg')
FLIGHT = ('mach_start', 'mach_end', 'acceleration_g', 'speed_of_sound_mps', 'aoa_deg')


def eligible(spec) -> bool:
    """Whether every case of ``spec`` is a kernel case up to its drawn values."""
    p = spec.params
    if spec.vehicle_data is not None or p.vehicle != '' or len(p.buffet_psd) > 0:
        return False
    if p.model != 'nonlinear' or p.fault_flow_state != 'none' or p.fault_frequency_scale != 1.0:
        return False
    if spec.flight.get('duration_s') is not None:
        return False
    for d in spec.dispersions:
        if d.target == 'param' and d.key not in KERNEL_PARAMS:
            return False
        if d.target == 'flight' and d.key not in FLIGHT:
            return False
        if d.target == 'vehicle':
            return False
        if not d.random and d.column_kind != 'float':
            return False
    return True


def seed_states(seed: int, cases: np.ndarray, child: int, words: int) -> np.ndarray:
    """
    ``SeedSequence(seed, spawn_key=(k, child)).generate_state(words, uint64)`` for every k.

    :func:`~lv_aeroelastic.core.seed_sequence.states` of the cases (k < 2^32): shape (cases,
    words), equal to numpy's (tested), at a tenth of the cost of one SeedSequence per case.
    """
    return seed_sequence.states(seed_sequence.int_words(seed), [cases, child], words)


def draw(spec, start: int, stop: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """
    Every case's dispersed values as arrays, and the buffet seeds, exactly as case k draws.

    One generator per case (``SeedSequence(seed, spawn_key=(k, 0))``, its state computed for
    all cases at once), the variates in spec order through ``Dispersion.raw``; grids by the
    mixed radix of ``SweepSpec.grid_values``; buffet seeds the top 53 bits of ``(k, 1)``.
    """
    n = stop - start
    numbers = np.arange(start, stop)
    randoms = [d for d in spec.dispersions if d.random]
    raw = np.empty((len(randoms), n))
    if randoms:
        states = seed_states(spec.seed, numbers, 0, 4)
        for i in range(n):
            rng = np.random.Generator(np.random.PCG64(seed_sequence.State(states[i])))
            for j, d in enumerate(randoms):
                raw[j, i] = d.raw(rng)
    seeds = (seed_states(spec.seed, numbers, 1, 1)[:, 0] >> np.uint64(11)).astype(np.int64)
    values = {d.name: d.finish(raw[j]) for j, d in enumerate(randoms)}
    rest = numbers
    for d in spec.grids:
        size = len(d.args)
        values[d.name] = np.array(d.args, dtype=float)[rest % size]
        rest = rest // size
    return {d.name: values[d.name] for d in spec.dispersions}, seeds


def _inputs(spec, values: dict[str, np.ndarray], n: int):
    """(parameter arrays, flight arrays, mask of the cases every check accepts)."""
    base = spec.params
    params = {name: np.full(n, float(getattr(base, name))) for name in KERNEL_PARAMS}
    flight = {name: np.full(n, float(spec.flight[name])) for name in FLIGHT}
    ok = np.ones(n, dtype=bool)
    for d in spec.dispersions:
        target = params if d.target == 'param' else flight
        target[d.key] = values[d.name]
        if d.target == 'param':
            low, high = SPEC_BY_NAME[d.key].minimum, SPEC_BY_NAME[d.key].maximum
        else:
            _, low, high, _ = FLIGHT_KEYS[d.key]
        v = values[d.name]
        ok &= np.isfinite(v) & (v >= low) & (v <= high)
    ok &= params['mach_min'] < params['mach_max']                   # check_combination
    ok &= (flight['acceleration_g'] > 0.0) & (flight['mach_end'] > flight['mach_start'])
    return params, flight, ok


def _columns(spec, params, flight, count, rate, aoa_deg) -> np.ndarray:
    """batch.COLUMNS of the cases, by batch._kernel_answers' arithmetic."""
    p = params
    w = 2.0 * math.pi * p['frequency_hz']
    # y_s = w * w * (1 / w^2) as vehicle_from_parameters gives it (Python's w ** 2)
    y_s = np.array([x * x * (1.0 ** 2 / (1.0 * x ** 2)) for x in w.tolist()])
    k = p['aoa_per_unit_z_deg'] / y_s
    aoa_flags = (np.abs(aoa_deg) <= p['aoa_max_deg']) + 2 * (
        np.abs(aoa_deg) <= p['aoa_max_deg'] + p['aoa_hysteresis_deg'])
    with np.errstate(divide='ignore', invalid='ignore'):
        bias = np.where(k > 0.0, -aoa_deg / k, 0.0)
    r_start = np.array([math.hypot(z, v / x) for z, v, x in zip(
        p['initial_displacement'].tolist(), p['initial_velocity'].tolist(), w.tolist())])
    return np.array([p['frequency_hz'], p['damping_ratio'], p['flow_lag_s'],
                     p['critical_deflection'], p['hysteresis'], p['initial_displacement'],
                     p['initial_velocity'], bias, flight['mach_start'], rate, count,
                     np.full(w.size, float(spec.after_exit_s)), p['mach_min'], p['mach_max'],
                     p['mach_hysteresis'], aoa_flags, y_s, r_start, w], dtype=float)


def _flight_samples(flight) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """batch._flight_samples on arrays: (count, Mach rate, aoa deg, last Mach)."""
    rate = flight['acceleration_g'] * G0 / flight['speed_of_sound_mps']
    duration = (flight['mach_end'] - flight['mach_start']) / rate
    count = np.maximum(np.ceil((duration + 0.5 / FLIGHT_RATE_HZ) / (1.0 / FLIGHT_RATE_HZ)), 0.0)
    aoa_deg = np.degrees(np.radians(flight['aoa_deg']))
    last_mach = flight['mach_start'] + rate * ((count - 1) * (1.0 / FLIGHT_RATE_HZ))
    return count, rate, aoa_deg, last_mach


def bulk_table(spec, start: int, stop: int, reference: Callable[[list[int]], list[dict]]):
    """
    Return the chunk's table (results.schema) built in bulk; None if ``spec`` is not eligible.

    ``reference(numbers)`` gives the per-case path's rows of the cases the bulk path leaves
    to it (refused values, flights leaving the Mach range, a regime entered twice).
    """
    if not eligible(spec) or stop > 2 ** 32:
        return None
    import pyarrow as pa
    from . import batch
    from ..core.flow_state import MACH_LIMITS
    from .results import arrow_array, numpy_array, rows_table, schema
    n = stop - start
    values, seeds = draw(spec, start, stop)
    params, flight, ok = _inputs(spec, values, n)
    with np.errstate(all='ignore'):
        count, rate, aoa_deg, last_mach = _flight_samples(flight)
        ok &= (count >= 1) & (last_mach >= MACH_LIMITS[0]) & (last_mach <= MACH_LIMITS[1])
    fast = np.flatnonzero(ok)
    a = batch.solve_columns(_columns(spec, {k: v[fast] for k, v in params.items()},
                                     {k: v[fast] for k, v in flight.items()}, count[fast],
                                     rate[fast], aoa_deg[fast]))
    twice = a['regime'][:, 2] > 2         # the scalar path says what happened
    slow = sorted(set(range(n)) - set(fast.tolist()) | set(fast[twice].tolist()))
    keep = ~twice
    fast = fast[keep]
    table_schema = schema(spec)
    columns = {'case': np.arange(start, stop)[fast], 'sweep_seed': np.full(fast.size, spec.seed)}
    if 'buffet_seed' in table_schema.names and 'buffet_seed' not in values:
        buffet = seeds if spec.derive_buffet_seed else np.full(n, spec.params.buffet_seed)
        columns['buffet_seed'] = buffet[fast]
    for name, v in values.items():
        columns[name] = v[fast]
    entered = a['entered'][keep]
    failed = a['out'][keep, 8] != 0.0
    for name in ANSWERS:   # batch._kernel_answers' rules, as columns
        v = np.array(a[name][keep], dtype=float)
        if name == 'time_in_regime_s':
            v[~entered | failed] = 0.0
        elif name != 'limit_cycle':
            v[~entered | failed] = np.nan
        columns[name] = v
    status = np.where(failed, f'batch kernel: more than {batch.MAX_EVENTS} events', 'ok')
    arrays = [numpy_array(columns[f.name], f.type) if f.name in columns else None
              for f in table_schema]
    arrays[table_schema.get_field_index('status')] = arrow_array(status.tolist(), pa.string())
    arrays[table_schema.get_field_index('solver')] = arrow_array(['batch'] * fast.size,
                                                                 pa.string())
    arrays[table_schema.get_field_index('scalar_reason')] = pa.nulls(fast.size, pa.string())
    table = pa.Table.from_arrays(arrays, schema=table_schema)
    if slow:
        extra = rows_table(reference([start + i for i in slow]), table_schema)
        table = pa.concat_tables([table, extra]).sort_by('case')
    return table
