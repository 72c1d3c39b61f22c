# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The vehicle batch kernel against the scalar path, and its buffet samples.

The reference is core.case.run_case (the scalar event solver driven by Simulation): the
kernel must give its answers, sensor peaks included, to 1e-9 (in practice to a few ulps:
a compiled exp/cos and the sub-step recurrence may differ in the last bits) on a few hundred
random vehicles (1-4 modes, 0-2 IMUs at their own rates, buffet on and off, angle-of-attack
bias) and random flights, and the buffet samples must be bitwise the scalar generator's.
"""

import dataclasses
import json
import math

from lv_aeroelastic.core import buffet as buffet_module
from lv_aeroelastic.core.buffet import BuffetGenerator, first_pages, WHITE_PAGE
from lv_aeroelastic.core.case import run_case
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.sweep import batch
from lv_aeroelastic.sweep.engine import run_sweep
from lv_aeroelastic.sweep.spec import SweepSpec
import numpy as np
import pytest
from random_cases import random_after_exit, random_flight, random_vehicle

TOL = 1e-9
THREE_MODES = config_dir() / 'vehicles' / 'three_mode_buffet.yaml'


def random_case(rng: np.random.Generator) -> dict:
    """Return a solve_batch case: a random vehicle (buffet mostly on) or the paper's mode."""
    params = {'buffet_seed': int(rng.integers(0, 2 ** 40)),
              'aoa_per_unit_z_deg': float(rng.choice([0.0, 0.0, 0.0, 0.5]))}
    vehicle = None
    if rng.uniform() < 0.1:   # the paper's mode with buffet in units of F0
        params.update(critical_deflection=float(rng.uniform(0.0, 0.6)), buffet_psd=[1e-3, 1e-3],
                      buffet_psd_frequency_hz=[1.0, 20.0], buffet_rate_hz=100.0)
    else:
        vehicle = vehicle_from_mapping(random_vehicle(rng, buffet=bool(rng.uniform() < 0.85)))
    return {'params': make_parameters(params), 'flight': random_flight(rng),
            'after_exit_s': random_after_exit(rng), 'vehicle': vehicle}


def difference(got: dict, ref: dict) -> float:
    """Largest relative difference of two answer dicts; the same keys, nulls and status."""
    assert set(got) == set(ref) | set(batch.ANSWER_KEYS)
    assert got['status'] == ref['status'] == 'ok'
    worst = 0.0
    for key, b in ref.items():
        a = got[key]
        if key == 'status':
            continue
        assert (a is None) == (b is None), key
        if b is not None:
            worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
    return worst


@pytest.mark.parametrize('block', range(3))
def test_the_kernel_gives_the_scalar_answers(block):
    """100 random cases a block, buffet on for most: every answer to 1e-9 of the scalar's."""
    rng = np.random.default_rng([152, block])
    cases = [random_case(rng) for _ in range(100)]
    assert all(batch.supports(c) for c in cases)
    got = batch.solve_batch(cases)
    worst, exact = 0.0, 0
    for c, answer in zip(cases, got):
        d = difference(answer, run_case(c))
        worst = max(worst, d)
        exact += d == 0.0
    assert worst <= TOL
    assert exact >= 20       # most answers are the scalar's bits (a vacuous pass is not)


def test_the_issue_vehicle_sweep_equals_the_scalar_path():
    """The three-mode, two-IMU buffet sweep: 20 cases through the kernel and the scalar way."""
    spec = SweepSpec.from_file(config_dir() / 'sweeps' / 'vehicle_buffet_1000.yaml', cases=20)
    cases = [c.solver_input() for c in spec.cases_between(0, 20)]
    got = batch.solve_batch(cases)
    assert max(difference(a, run_case(c)) for a, c in zip(got, cases)) <= TOL
    assert all(a['peak_imu_fwd_rate_rad_s'] > 0.0 for a in got)
    assert sum(a['peak_in_regime'] is not None for a in got) == 20


def test_first_pages_are_bitwise_the_generators():
    """Pages convolved together in 2-D FFT calls equal each generator's own page."""
    spec = vehicle_from_mapping(load_vehicle_mapping(THREE_MODES)).buffet
    together = [BuffetGenerator(dataclasses.replace(spec, seed=s)) for s in range(19)]
    pages = first_pages(together)
    for seed, page in enumerate(pages):
        alone = BuffetGenerator(dataclasses.replace(spec, seed=seed))
        assert np.array_equal(page, alone.unit_samples(0, alone.page_size))
        assert np.array_equal(page[:700], together[seed].unit_samples(0, 700))
    # and a page is the documented filter, u_k = sum_j h_j w_{k-j}, summed directly over the
    # white noise of the documented seeding (white page q: SeedSequence(seed) child zigzag(q))
    for seed in (0, 3):
        taps = together[seed].taps
        history = taps.size - 1
        first_page = -(-history // WHITE_PAGE)
        white = np.concatenate([np.random.default_rng(np.random.SeedSequence(
            seed, spawn_key=(2 * q if q >= 0 else -2 * q - 1,))).standard_normal(WHITE_PAGE)
            for q in range(-first_page, 1 + (pages[seed].size - 1) // WHITE_PAGE)])
        start = first_page * WHITE_PAGE - history
        direct = np.convolve(white[start:first_page * WHITE_PAGE + pages[seed].size], taps,
                             mode='valid')
        assert direct.size == pages[seed].size
        scale = float(np.sqrt(np.dot(taps, taps)))   # the samples' rms
        assert np.max(np.abs(pages[seed] - direct)) <= 1e-12 * scale


def test_one_shaping_filter_per_spectrum_gives_the_same_samples():
    """A design from the cache and a fresh design give bitwise the same samples."""
    spec = vehicle_from_mapping(load_vehicle_mapping(THREE_MODES)).buffet
    cached = BuffetGenerator(dataclasses.replace(spec, seed=11)).unit_samples(-50, 9000)
    buffet_module._SHAPING.clear()
    fresh = BuffetGenerator(dataclasses.replace(spec, seed=11))
    assert np.array_equal(fresh.unit_samples(-50, 9000), cached)
    other = BuffetGenerator(dataclasses.replace(spec, seed=12))
    assert other.taps.tobytes() == fresh.taps.tobytes()
    assert not np.array_equal(other.unit_samples(0, 100), cached[50:150])


def test_summary_says_which_cases_went_the_scalar_way(tmp_path):
    """summary.json: the solver counts and, per reason, how many scalar cases and which."""
    data = load_vehicle_mapping(THREE_MODES)
    spec = SweepSpec({'cases': 6, 'seed': 3, 'base': {'vehicle_data': data},
                      'flight': {'mach_start': 0.83, 'mach_end': 0.98, 'acceleration_g': 3.0},
                      'after_exit_s': 0.2,
                      'dispersions': {'model': {'grid': ['nonlinear', 'linearized']}}})
    summary = run_sweep(spec, tmp_path, workers=1, progress=False, plot=False)
    assert summary['solver'] == {'scalar': 3, 'batch': 3} and summary['ok'] == 6
    assert summary['scalar_cases'] == {'the linearized model': {'cases': 3, 'first': [1, 3, 5]}}
    assert json.loads((tmp_path / 'summary.json').read_text())['scalar_cases'] == \
        summary['scalar_cases']


def test_a_case_that_only_the_scalar_path_runs_keeps_its_reason():
    """A fault is the scalar path's: supports() says no, the answer is run_case's."""
    rng = np.random.default_rng(7)
    c = random_case(rng)
    c['params'] = make_parameters({'fault_flow_state': 'frozen'}, base=c['params'])
    assert batch.unsupported_reason(c) == 'a fault'
    answer = batch.solve_batch([c])[0]
    ref = run_case(c)
    assert all(answer[k] == ref[k] or (isinstance(ref[k], float) and math.isnan(ref[k]))
               for k in ref)


def test_remembered_buffet_validation_still_refuses_and_names():
    """Accepted buffet sections are remembered; refused ones are refused each time, by name."""
    from lv_aeroelastic.core.buffet import BuffetSpec
    from lv_aeroelastic.errors import ParameterError
    good = {'seed': 1, 'rate_hz': 200.0, 'psd_frequency_hz': [1.0, 10.0], 'psd': [1.0, 1.0]}
    assert BuffetSpec.from_mapping(good) == BuffetSpec.from_mapping(dict(good))
    for bad, words in (({**good, 'seed': True}, 'buffet.seed'),
                       ({**good, 'rate_hz': 10.0}, 'Nyquist'), ({**good, 'seed': -1}, '-1')):
        for _ in range(2):
            with pytest.raises(ParameterError, match=words):
                BuffetSpec.from_mapping(bad, 'v.yaml')
    with pytest.raises(ParameterError, match='w.yaml: buffet.seed'):
        BuffetSpec.from_mapping({**good, 'seed': True}, 'w.yaml')
