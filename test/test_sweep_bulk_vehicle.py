# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A vehicle sweep's cases built in bulk (sweep/bulk_vehicle.py) equal ``SweepSpec.case``'s.

The reference is ``SweepSpec.case`` (a deep copy of the vehicle mapping per dispersed path, the
whole mapping validated per case); the bulk cases must be equal objects: number, seeds, drawn
values, parameters, flight, vehicle (every mode, shape and slope table, the buffet), and the
very error text of a refused case. Whole chunks then give the same rows.
"""

from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.sweep import bulk_vehicle
from lv_aeroelastic.sweep.engine import batch_module, run_chunk
from lv_aeroelastic.sweep.results import rows_table, schema
from lv_aeroelastic.sweep.spec import SweepSpec
import pytest

CONFIG = config_dir()
SPEC = CONFIG / 'sweeps' / 'vehicle_buffet_1000.yaml'


def assert_same_cases(spec, start, stop):
    got = bulk_vehicle.vehicle_cases(spec, start, stop)
    assert got is not None
    for case in got:
        want = spec.case(case.case)
        assert case == want, case.case
        assert [type(v) for v in case.values.values()] == [type(v) for v in want.values.values()]
    return got


def test_the_issue_vehicle_spec_gives_the_per_case_cases():
    spec = SweepSpec.from_file(SPEC, cases=5000)
    assert bulk_vehicle.eligible(spec)
    cases = assert_same_cases(spec, 0, 40) + assert_same_cases(spec, 4000, 4030)
    assert all(c.error is None for c in cases)
    assert len({c.buffet_seed for c in cases}) == len(cases)


def test_refused_values_keep_the_per_case_error_text():
    """Draws out of their ranges, shapes and slopes, flight and parameter values, grids."""
    spec = SweepSpec({
        'cases': 200, 'seed': 4,
        'base': {'vehicle_data': load_vehicle_mapping(CONFIG / 'vehicles' /
                                                      'three_mode_buffet.yaml'),
                 'parameters': {'aoa_per_unit_z_deg': 0.3}},
        'flight': {'mach_start': 0.8, 'mach_end': 1.0},
        'dispersions': {
            'modes.0.damping_ratio': {'normal': [0.01, 0.01]},        # some < 1e-4: refused
            'modes.bending_2.shape.fairing': {'normal': [0.0, 1e6]},  # some beyond 1e6
            'modes.2.slope.imu_aft': {'uniform': [-1.0, 1.0]},
            'modes.1.initial_velocity': {'grid': [0.0, 0.01]},      # a default-valued key
            'flow.hysteresis_m': {'grid': [0.0, 0.0002, -1.0]},      # -1: refused
            'flow.force_n': {'loguniform': [1000.0, 8000.0]},
            'flight.mach_start': {'uniform': [0.7, 1.1]},            # some past mach_end
            'mach_max': {'uniform': [0.8, 1.1]},                     # some below mach_min
        }})
    cases = assert_same_cases(spec, 0, 200)
    refused = [c for c in cases if c.error is not None]
    assert 20 < len(refused) < 180


def test_a_fairing_no_mode_moves_is_refused_as_per_case():
    data = load_vehicle_mapping(CONFIG / 'vehicles' / 'three_mode_buffet.yaml')
    for mode in data['modes'][1:]:
        mode['shape']['fairing'] = 0.0
    spec = SweepSpec({'cases': 20, 'base': {'vehicle_data': data},
                      'dispersions': {'modes.0.shape.fairing': {'grid': [0.0, 1.0]}}})
    cases = assert_same_cases(spec, 0, 20)
    assert sum(c.error is not None for c in cases) == 10


@pytest.mark.parametrize('dispersion', [
    {'buffet_seed': {'grid': [1, 2]}},                           # not a regime parameter
    {'flight.duration_s': {'uniform': [1.0, 2.0]}},
    {'modes.0.name': {'grid': ['a', 'b']}},
])
def test_other_vehicle_specs_go_the_per_case_way(dispersion):
    data = load_vehicle_mapping(CONFIG / 'vehicles' / 'three_mode_buffet.yaml')
    spec = SweepSpec({'cases': 4, 'base': {'vehicle_data': data}, 'dispersions': dispersion})
    assert not bulk_vehicle.eligible(spec)
    assert bulk_vehicle.vehicle_cases(spec, 0, 4) is None


@pytest.mark.skipif(batch_module() is None, reason='no batch kernel')
def test_a_chunk_gives_the_per_case_rows():
    spec = SweepSpec.from_file(SPEC, cases=1000)
    _, _, table = run_chunk(spec.resolved(), 100, 140)
    want = rows_table(_reference_rows(spec, range(100, 140)), schema(spec))
    assert table.equals(want)


def _reference_rows(spec, numbers):
    """engine.case_rows with SweepSpec.case's cases (the bulk builder bypassed)."""
    from lv_aeroelastic.sweep import engine
    from unittest import mock
    with mock.patch.object(bulk_vehicle, 'vehicle_cases', lambda *a: None):
        return engine.case_rows(spec, numbers, 'auto')


def test_seed_states_are_numpys():
    import numpy as np
    from lv_aeroelastic.core.buffet_pages import seed_states
    seeds = [0, 1, 5, 2 ** 32 - 1, 2 ** 32, 2 ** 53 - 1, 2 ** 63 + 12345, 2 ** 64 - 1]
    for key in (0, 1, 4, 2 ** 31 + 5, 2 ** 32 - 1):
        got = seed_states(np.array(seeds, dtype=np.uint64), key)
        for s, row in zip(seeds, got):
            want = np.random.SeedSequence(s, spawn_key=(key,)).generate_state(4, np.uint64)
            assert np.array_equal(row, want), (s, key)


def test_pages_of_many_seeds_are_bitwise_the_generators():
    """first_pages_of_seeds: every seed's page 0 equals its own generator's, 1 to 19 rows."""
    import dataclasses
    import numpy as np
    from lv_aeroelastic.core.buffet import BuffetGenerator
    from lv_aeroelastic.core.buffet_pages import first_pages_of_seeds
    from lv_aeroelastic.core.vehicle import vehicle_from_mapping
    spec = vehicle_from_mapping(load_vehicle_mapping(CONFIG / 'vehicles' /
                                                     'three_mode_buffet.yaml')).buffet
    other = dataclasses.replace(spec, rate_hz=100.0, psd_frequency_hz=(2.0, 20.0),
                                psd=(10.0, 1.0))
    for s, seeds in ((spec, list(range(19)) + [2 ** 53 - 1, 2 ** 63 - 1]), (other, [7])):
        pages = first_pages_of_seeds(s, seeds)
        for seed, page in zip(seeds, pages):
            alone = BuffetGenerator(dataclasses.replace(s, seed=seed))
            assert np.array_equal(page, alone.unit_samples(0, alone.page_size)), seed


def test_seed_sequence_states_are_numpys_for_any_seed_and_key():
    """core.seed_sequence: multi-word seeds, two spawn-key words, no spawn key."""
    import numpy as np
    from lv_aeroelastic.core import seed_sequence
    rng = np.random.default_rng(3)
    cases = rng.integers(0, 2 ** 32, 40)
    for seed in (0, 7, 2 ** 32 - 1, 2 ** 32, 2 ** 64 - 1, 2 ** 130 + 17):
        for child, words in ((0, 4), (1, 1)):
            got = seed_sequence.states(seed_sequence.int_words(seed), [cases, child], words)
            want = [np.random.SeedSequence(seed, spawn_key=(int(k), child)).generate_state(
                words, np.uint64) for k in cases]
            np.testing.assert_array_equal(got, want)
        alone = seed_sequence.states(seed_sequence.int_words(seed), [], 4)[0]
        np.testing.assert_array_equal(alone, np.random.SeedSequence(seed).generate_state(
            4, np.uint64))
