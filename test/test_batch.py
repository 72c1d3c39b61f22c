# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The batch kernel (sweep/batch.py) against the scalar reference path (core/case.py run_case).

Every answer of docs/sweeps.md is compared with ``|batch - scalar| <= 1e-9 * max(1, |scalar|)``:
absolute 1e-9 for values up to 1, relative 1e-9 above. The answers are amplitudes in units of
the static deflection (up to ~50 here: limit cycles 2 f dt / zeta) and times in seconds (a
few). Both paths run the same event algorithm (same sub-step grid, same tie rules, the same
Newton iteration for the roots), so what may differ is round-off: ~1e-16 per operation over
some hundred events, grown at most by the limit-cycle growth, i.e. ~1e-12. (Measured on 400
varied cases: 186 agree to the last bit, the worst to 7e-13; the kernel's sub-step grid comes
from a rotation recurrence, so a peak that falls on a grid point may be bracketed one sub-step
over and its root found to within ROOT_XTOL of the scalar's.)
A wrong event order (a missed grazing crossing, a tie resolved the other way, a ramp cut at
the wrong time) changes an amplitude by far more than 1e-6. Absolute below 1 because a
decayed amplitude (1e-3) carries the absolute round-off of the trajectory it decayed from,
not a relative one; relative above because an amplitude of 40 carries 40 times the
round-off of one of 1.
"""

import math

from lv_aeroelastic.core import analytic
from lv_aeroelastic.core.case import make_flight, run_case
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.sweep import batch
import numpy as np
import pytest

TOL = 1e-9
FLIGHT = {'mach_start': 0.78, 'mach_end': 1.04, 'acceleration_g': 1.0,
          'speed_of_sound_mps': 304.8, 'aoa_deg': 0.5}
PAPER = {'frequency_hz': 2.0, 'damping_ratio': 0.01, 'flow_lag_s': 0.01,
         'critical_deflection': 0.5, 'initial_displacement': 1.0}


def case(params=None, flight=None, after=1.0):
    """Make a case dict of solve_batch: the paper's mode and the embedded 1 g pass by default."""
    return {'params': make_parameters({**PAPER, **(params or {})}),
            'flight': {**FLIGHT, **(flight or {})}, 'after_exit_s': after}


def scalar(c):
    """Answer a case by the reference: core.case.run_case, the definition docs/sweeps.md gives."""
    return run_case(c['params'], c['flight'], c['after_exit_s'])


def difference(got: dict, ref: dict) -> float:
    """Largest scaled difference of two answer dicts; the same nulls and status required."""
    assert set(got) == set(batch.ANSWER_KEYS)
    assert got['status'] == ref['status']
    worst = 0.0
    for key in batch.ANSWER_KEYS[:-1]:
        a, b = got[key], ref[key]
        assert (a is None) == (b is None), (key, a, b)
        if b is not None:
            worst = max(worst, abs(a - b) / max(1.0, abs(b)))
    return worst


def issue_cases(n, rng, variety=False):
    """
    Draw cases over the dispersions of config/sweeps/paper_20000.yaml.

    f 1-3 Hz, zeta 0.5-3 % log-uniform, z_cr 0-0.5, z_ic normal(1, 0.2), acceleration
    truncated normal(1, 0.2) g in [0.6, 1.6], lag 5-20 ms (the sweep's grid spans it).

    ``variety`` adds what that spec holds fixed: hysteresis, the angle-of-attack bias,
    an initial velocity, either sign of z_ic, a flight that starts inside the regime or ends
    before its exit, other angles of attack and times after the exit.
    """
    out = []
    for _ in range(n):
        acc = rng.normal(1.0, 0.2)
        while not 0.6 <= acc <= 1.6:
            acc = rng.normal(1.0, 0.2)
        p = {'frequency_hz': rng.uniform(1.0, 3.0),
             'damping_ratio': math.exp(rng.uniform(math.log(0.005), math.log(0.03))),
             'critical_deflection': rng.uniform(0.0, 0.5),
             'initial_displacement': rng.normal(1.0, 0.2),
             'flow_lag_s': rng.uniform(0.005, 0.02)}
        fl = {'acceleration_g': acc}
        after = 1.0
        if variety:
            p.update(hysteresis=rng.choice([0.0, rng.uniform(0.0, 0.2)]),
                     aoa_per_unit_z_deg=rng.choice([0.0, 0.3, 2.0]),
                     initial_velocity=rng.normal(0.0, 3.0),
                     initial_displacement=p['initial_displacement'] * rng.choice([-1, 1]))
            fl.update(mach_start=rng.choice([0.78, 0.86, 0.9]), mach_end=rng.choice([1.04, 0.93]),
                      aoa_deg=rng.uniform(-1.0, 1.0))
            after = rng.choice([0.0, 0.5, 2.0])
        out.append(case(p, fl, after))
    return out


@pytest.fixture(scope='module')
def first_call_s():
    """Make the first solve_batch of the process (JIT compile, or loading numba's cache)."""
    batch.solve_batch([case()])


def test_random_issue_cases_match_the_scalar_path(first_call_s):
    cases = issue_cases(250, np.random.default_rng(10))
    got = batch.solve_batch(cases)
    worst = max(difference(g, scalar(c)) for g, c in zip(got, cases))
    assert worst <= TOL
    assert all(g['status'] == 'ok' and g['time_in_regime_s'] > 1.5 for g in got)  # all enter


def test_random_varied_cases_match_the_scalar_path(first_call_s):
    cases = issue_cases(80, np.random.default_rng(11), variety=True)
    got = batch.solve_batch(cases)
    worst = max(difference(g, scalar(c)) for g, c in zip(got, cases))
    assert worst <= TOL


EDGES = {
    'z_cr = 0 (Hopf case)': ({'critical_deflection': 0.0}, {}, 1.0),
    'exact rest, z_cr = 0 (degenerate rule at entry)':
        ({'critical_deflection': 0.0, 'initial_displacement': 0.0}, {}, 1.0),
    'exact rest, z_cr = 0, regime from t = 0 (Fig. 10)':
        ({'critical_deflection': 0.0, 'initial_displacement': 0.0, 'frequency_hz': 3.0,
          'damping_ratio': 0.03}, {'mach_start': 0.9, 'acceleration_g': 0.0, 'duration_s': 4.0,
                                   'aoa_deg': 0.0}, 0.0),
    'exact rest, z_cr = 0, hysteresis':
        ({'critical_deflection': 0.0, 'initial_displacement': 0.0, 'hysteresis': 0.05}, {}, 1.0),
    'exact rest, z_cr = 0, aoa bias (rest off the levels)':
        ({'critical_deflection': 0.0, 'initial_displacement': 0.0, 'aoa_per_unit_z_deg': 1.0},
         {}, 1.0),
    'exact rest, z_cr > 0 (stays at rest)':
        ({'critical_deflection': 0.3, 'initial_displacement': 0.0}, {}, 1.0),
    'z_ic below the unstable limit cycle (decays)':
        ({'initial_displacement': 0.502}, {'mach_start': 0.85}, 1.0),
    'on the threshold at an entry at t = 0 (tie)':
        ({'initial_displacement': 0.5}, {'mach_start': 0.9}, 1.0),
    'never enters (angle of attack)': ({}, {'aoa_deg': 5.0}, 1.0),
    'never enters (Mach)': ({}, {'mach_end': 0.84}, 1.0),
    'regime lasts to the flight end': ({}, {'mach_end': 0.93}, 1.0),
    'regime from t = 0': ({}, {'mach_start': 0.9}, 1.0),
    'hysteresis': ({'critical_deflection': 0.3, 'hysteresis': 0.1}, {}, 1.0),
    'aoa bias, two-sided': ({'critical_deflection': 0.3, 'aoa_per_unit_z_deg': 1.0}, {}, 1.0),
    'aoa bias, one-sided': ({'critical_deflection': 0.3, 'aoa_per_unit_z_deg': 0.1,
                             'initial_displacement': 1.5}, {}, 1.0),
    'initial velocity, z_ic < 0': ({'initial_displacement': -0.7, 'initial_velocity': 2.0,
                                    'critical_deflection': 0.2}, {}, 1.0),
    'no limit cycle (z_cr > f dt / zeta)': ({'frequency_hz': 1.0, 'flow_lag_s': 0.005,
                                             'damping_ratio': 0.03,
                                             'critical_deflection': 0.4}, {}, 1.0),
    'after_exit_s = 0': ({}, {}, 0.0),
}


@pytest.mark.parametrize('name', list(EDGES))
def test_edge_cases_match_the_scalar_path(name, first_call_s):
    c = case(*EDGES[name])
    got, ref = batch.solve_batch([c])[0], scalar(c)
    assert difference(got, ref) <= TOL
    if name.startswith('never enters'):
        assert got['time_in_regime_s'] == 0.0 and got['peak_in_regime'] is None
    if name.startswith('no limit cycle'):
        assert got['limit_cycle'] is None and got['peak_over_limit_cycle'] is None
    if name.startswith('z_ic below'):
        assert got['amplitude_at_exit'] < 0.502  # r_u = 0.504: no growth, a ring-down
    if name.startswith('exact rest, z_cr > 0'):
        assert got['peak_in_regime'] == 0.0 and got['peak_after_exit'] == 0.0


def test_a_peak_on_a_sub_step_grid_point_is_found_there(first_call_s):
    """
    Find a free ring-down's peaks where they are, though each lies on a sub-step grid point.

    Before the regime each segment starts at a peak and spans one damped period, so the next
    peak falls exactly on sub-step 16, where y' is zero but for round-off and the sub-step
    recurrence may say otherwise than the exact closed form. The amplitude at entry (the
    latest peak's, in envelope_at_exit) is that peak's, as the scalar path has it, not the
    value one sub-step later.
    """
    c = case({'frequency_hz': 2.6834954486245577, 'damping_ratio': 0.01071717599650505,
              'flow_lag_s': 0.01007322968707364, 'critical_deflection': 0.4784630017266831,
              'initial_displacement': 0.8490135436352497},
             {'acceleration_g': 1.1686085141608675})
    got, ref = batch.solve_batch([c])[0], scalar(c)
    assert difference(got, ref) <= TOL
    assert got['envelope_at_exit'] == pytest.approx(ref['envelope_at_exit'], rel=1e-12)


def test_exact_rest_with_z_cr_zero_leaves_rest_and_grows():
    """
    The exact-rest rule of docs/model.md section 2: the response grows toward the limit cycle.

    Held 12 s in the regime (f = 2 Hz, zeta = 1 %, dt = 10 ms) Eq. 47 gives
    4 (1 - exp(-2 pi f zeta t)) = 3.1; a force locked at -1 (the rule's failure) would leave
    an amplitude below 2 (a step response).
    """
    c = case({'critical_deflection': 0.0, 'initial_displacement': 0.0},
             {'mach_start': 0.9, 'acceleration_g': 0.0, 'duration_s': 12.0, 'aoa_deg': 0.0}, 0.0)
    got = batch.solve_batch([c])[0]
    assert difference(got, scalar(c)) <= TOL
    assert got['amplitude_at_exit'] > 2.5


def test_buffet_cases_go_to_the_vehicle_kernel():
    """The paper's mode with buffet (units of F0) runs in the vehicle kernel, as scalar."""
    c = case({'buffet_psd_frequency_hz': [1.0, 10.0], 'buffet_psd': [1e-3, 1e-3]},
             {'mach_start': 0.9, 'acceleration_g': 0.0, 'duration_s': 2.0}, 0.5)
    assert batch.supports(c)
    assert difference(batch.solve_batch([c])[0], scalar(c)) <= TOL


@pytest.mark.parametrize('overrides', [
    {'model': 'linearized'}, {'fault_flow_state': 'frozen'}, {'fault_frequency_scale': 1.1}])
def test_unsupported_cases_go_to_the_scalar_path(overrides):
    c = case(overrides, {'mach_start': 0.9, 'acceleration_g': 0.0, 'duration_s': 2.0}, 0.5)
    assert not batch.supports(c)
    assert batch.solve_batch([c]) == [{**dict.fromkeys(batch.ANSWER_KEYS), **scalar(c)}]


def test_vehicle_files_not_carried_and_refused_flights_are_not_the_kernels():
    assert not batch.supports(case({'vehicle': 'config/vehicles/paper_mode.yaml'}))
    bad = case(flight={'mach_end': 0.7})
    assert not batch.supports(bad)
    answer = batch.solve_batch([case(), bad])[1]
    assert 'mach_end' in answer['status'] and answer['peak_in_regime'] is None


_SHARED = {}  # what fork()ed children inherit (Parameters do not pickle)


def _solve_shared(_):
    return batch.solve_batch(_SHARED['cases'])


def test_forked_workers_and_threads_after_the_kernel_ran(first_call_s):
    """
    The local engine forks its workers and Dask runs cases in threads: both after a kernel ran.

    numba's default GNU OpenMP layer aborts a fork()ed child of a process that used it; the
    module selects the workqueue layer, which runs one parallel kernel at a time (a lock).
    """
    import concurrent.futures
    import multiprocessing
    _SHARED['cases'] = issue_cases(30, np.random.default_rng(14), variety=True)
    ref = batch.solve_batch(_SHARED['cases'])
    with multiprocessing.get_context('fork').Pool(2) as pool:
        assert pool.map_async(_solve_shared, range(2)).get(timeout=60) == [ref, ref]
    with concurrent.futures.ThreadPoolExecutor(3) as threads:
        assert list(threads.map(_solve_shared, range(3), timeout=60)) == [ref] * 3


def test_flight_samples_are_those_of_make_flight():
    """The kernel's sample count and Mach formula replicate numpy.arange's flight exactly."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        spec = {'mach_start': rng.uniform(0.5, 0.9), 'mach_end': 1.04,
                'acceleration_g': rng.uniform(0.6, 1.6), 'speed_of_sound_mps': 304.8,
                'aoa_deg': rng.uniform(-5, 5), 'duration_s': None}
        if rng.random() < 0.3:
            spec['duration_s'] = round(rng.uniform(0.1, 8.0), int(rng.integers(0, 3)))
        flight = make_flight(spec)
        count, rate, aoa_deg = batch._flight_samples(spec)
        assert count == flight.time_s.size
        t = np.arange(count) * 0.02
        assert np.array_equal(t, flight.time_s)
        assert np.array_equal(spec['mach_start'] + rate * t, flight.mach)
        assert aoa_deg == math.degrees(float(flight.aoa_rad[0]))


def test_vectorized_envelope_matches_analytic_envelope():
    """
    envelope_many (Eq. 25 solved per case) against analytic.Envelope at one time per case.

    Envelope inverts Eq. 25 by table interpolation plus two Newton steps; envelope_many by
    Newton/bisection to round-off. Every branch is drawn: z_cr = 0 (Eq. 32), r_ic <= z_cr
    (free decay), growth to the stable limit cycle, decay to it from above, decay below r_u
    to z_cr and then free, and z_cr > f dt / zeta (no limit cycle, arctangent form).
    """
    rng = np.random.default_rng(13)
    rows = []
    for _ in range(300):
        f, zeta = rng.uniform(1.0, 3.0), math.exp(rng.uniform(math.log(0.005), math.log(0.03)))
        dt = rng.uniform(0.005, 0.02)
        big_f = f * dt / zeta
        z_cr = 0.0 if rng.random() < 0.15 else rng.uniform(0.0, 1.3) * min(big_f, 2.0)
        r_lc = analytic.limit_cycle_amplitude(f, zeta, dt, z_cr)
        r_u = analytic.unstable_limit_cycle_amplitude(f, zeta, dt, z_cr)
        r_ic = rng.choice([rng.uniform(0.0, 2.0 * max(z_cr, 1.0)), rng.uniform(1.0, 1.5) * r_lc
                           if r_lc == r_lc else 1.0, rng.uniform(z_cr, r_u) if r_u == r_u
                           else 2.0 * z_cr, r_lc if r_lc == r_lc else 0.5])
        rows.append((r_ic, f, zeta, dt, z_cr, rng.uniform(0.0, 12.0)))
    r_ic, f, zeta, dt, z_cr, t = (np.array(col) for col in zip(*rows))
    got = batch.envelope_many(r_ic, f, zeta, dt, z_cr, t)
    ref = np.array([float(analytic.Envelope(*row[:5])(row[5])) for row in rows])
    assert np.all(np.abs(got - ref) <= TOL * np.maximum(1.0, np.abs(ref)))
    no_cycle = z_cr > f * dt / zeta
    assert no_cycle.sum() > 10 and (z_cr == 0.0).sum() > 10 and (r_ic <= z_cr).sum() > 10
    lc = batch.limit_cycle_many(f, zeta, dt, z_cr)
    ref_lc = [analytic.limit_cycle_amplitude(*row[1:5]) for row in rows]
    np.testing.assert_array_equal(lc, ref_lc)


def test_the_issue_10_spec_runs_whole(first_call_s):
    """
    The 20000-case spec (paper mode, no buffet) in one call: every case answered, ok.

    Its speed (cases/s, the million-case projection, the ratio to the scalar path) is
    ``tools/bench.py --sections batch``, not asserted here; the first cases must agree with
    the scalar path as everywhere above.
    """
    cases = issue_cases(20000, np.random.default_rng(1))
    got = batch.solve_batch(cases)
    assert len(got) == len(cases)
    assert all(g['status'] == 'ok' and g['time_in_regime_s'] > 1.5 for g in got)
    ref = [scalar(c) for c in cases[:40]]
    assert max(difference(g, r) for g, r in zip(got, ref)) <= TOL
