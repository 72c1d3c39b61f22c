# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Scheduled vehicles in the batch kernel (core/schedule_source.py) against the scalar path.

The reference is core.case.run_case: the scalar solver with its ScheduleClock (the values of
each update interval at its midpoint in flight time, docs/model.md 11). The kernel must give
its answers, the sensors' peak rates included, to 1e-9 (the bound of test_batch_vehicle and
test_batch_engines: the sub-step values come from recurrences), on random vehicles with
random schedules: rows inside, before and after the flight (the held ends), update rates
whose grid is not exact in floating point, every kind of column (frequency, damping, mass,
the fairing's and the sensors' shapes and slopes, the engines' shape and thrust), offsets,
engines commanded through their limits. A schedule that moved nothing would pass that, so
the answers must also differ from those of the same vehicles unscheduled.
"""

import dataclasses

from lv_aeroelastic.core.case import run_case
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.sweep import batch
import numpy as np
import pytest
from random_cases import random_after_exit
from test_batch_engines import random_engine_data
from test_batch_vehicle import difference

UPDATE_RATES = (7.0, 30.0, 100.0, 333.0, 1000.0)


def random_schedule(rng, data: dict) -> dict:
    """Return a schedule over some of data's modes and engines: 1-5 rows, factors 0.6-1.5."""
    rows = int(rng.integers(1, 6))
    start = float(rng.uniform(-3.0, 4.0))
    times = np.round(start + np.cumsum(rng.uniform(0.3, 4.0, rows)), 3).tolist()
    modes = {}
    for mode in data['modes']:
        entry = {}
        for key in ('frequency_hz', 'damping_ratio', 'generalized_mass_kg'):
            if rng.uniform() < 0.5:
                entry[key] = (mode[key] * rng.uniform(0.6, 1.5, rows)).tolist()
        for table in ('shape', 'slope'):
            stations = [s for s in mode[table] if rng.uniform() < 0.5]
            if stations:
                entry[table] = {s: (mode[table][s] * rng.uniform(0.6, 1.5, rows)).tolist()
                                for s in stations}
        if entry:
            modes[mode['name']] = entry
    engines = {e['name']: {'thrust_n': (e['thrust_n'] * rng.uniform(0.6, 1.5, rows)).tolist()}
               for e in data.get('engines', []) if rng.uniform() < 0.6}
    out = {'time_s': times, 'update_rate_hz': float(rng.choice(UPDATE_RATES))}
    if modes:
        out['modes'] = modes
    if engines:
        out['engines'] = engines
    return out


def random_scheduled_case(rng) -> dict:
    """Return a random engine case (test_batch_engines) with a schedule and an offset."""
    data, flight = random_engine_data(rng)
    if rng.uniform() < 0.3:
        data.pop('engines')
        for mode in data['modes']:
            del mode['shape']['gimbal'], mode['slope']['gimbal']
        flight.pop('commands')
    data['schedule'] = random_schedule(rng, data)
    params = make_parameters({'buffet_seed': int(rng.integers(0, 2 ** 40)),
                              'aoa_per_unit_z_deg': float(rng.choice([0.0, 0.0, 0.5])),
                              'flight_time_offset_s': float(rng.choice([0.0, 1.37, 2.5])),
                              'thrust_scale': float(rng.choice([1.0, 0.85]))})
    return {'params': params, 'flight': flight, 'after_exit_s': random_after_exit(rng),
            'vehicle': vehicle_from_mapping(data)}


@pytest.mark.parametrize('block', range(2))
def test_scheduled_cases_give_the_scalar_answers(block):
    """Random scheduled vehicles (engines in most): the kernel's answers are the scalar path's."""
    rng = np.random.default_rng([154, block])
    cases = [random_scheduled_case(rng) for _ in range(30)]
    assert all(batch.unsupported_reason(c) is None for c in cases)
    got = batch.solve_batch(cases)
    worst = max(difference(a, run_case(c)) for a, c in zip(got, cases))
    assert worst <= 1e-9
    assert sum(a['peak_in_regime'] is not None for a in got) >= 10     # not vacuous
    # the schedules reach the answers: the same vehicles without them answer otherwise
    plain = [dict(c, vehicle=dataclasses.replace(c['vehicle'], schedule=None)) for c in cases]
    moved = sum(difference(a, b) > 1e-6 for a, b in zip(got, batch.solve_batch(plain)))
    assert moved >= 20


def test_the_ascent_example_runs_in_the_kernel_as_the_scalar_path():
    """The shipped ascent vehicle through max-q, its schedule's columns scaled."""
    from lv_aeroelastic.resources import config_dir
    from lv_aeroelastic.sweep.spec import SweepSpec
    data = {'cases': 6, 'seed': 3, 'after_exit_s': 0.2,
            'base': {'vehicle': str(config_dir() / 'vehicles' / 'ascent_example.yaml')},
            'flight': {'mach_start': 0.84, 'mach_end': 0.97, 'acceleration_g': 3.0,
                       'aoa_deg': 0.5},
            'dispersions': {
                'schedule.modes.bending_1.frequency_hz': {'scale': {'normal': [1.0, 0.05]}},
                'schedule.engines.main.thrust_n': {'scale': {'uniform': [0.9, 1.1]}},
                'flight_time_offset_s': {'uniform': [40.0, 70.0]}}}
    cases = [c.solver_input() for c in SweepSpec(data).cases_between(0, 6)]
    got = batch.solve_batch(cases)
    assert max(difference(a, run_case(c)) for a, c in zip(got, cases)) <= 1e-9
    assert all(a['peak_imu_rate_rad_s'] > 0.0 for a in got)
