# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Property tests of time arithmetic: no case, run or tick fails on a float time.

Random vehicles (1-4 modes, 0-2 IMUs at their own rates, buffet on and off), random flights
and dispersions (seeded numpy generators, so a failure names its seed), run as cases, as
offline runs, as a live node steps (ticks at nanosecond clock times) and as sweep chunks:
none raises, every case's status is ``ok``, and every run ends exactly where it was asked to.
The grid rule itself (core.timegrid) is checked against exact rational arithmetic.
"""

from fractions import Fraction
import math

from lv_aeroelastic.core.case import simulate_case
from lv_aeroelastic.core.flight import constant_acceleration_pass
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.timegrid import grid_count, grid_index, grid_time, grid_times
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.sweep.engine import run_chunk
from lv_aeroelastic.sweep.spec import SweepSpec
import numpy as np
import pytest
from random_cases import random_after_exit, random_flight, random_vehicle

PARAMS = make_parameters({})


def exact_grid_time(t0: float, k: int, rate: float) -> float:
    """Return the grid rule's float t0 + k / rate, each operation rounded once (rationals)."""
    return float(Fraction(t0) + Fraction(float(Fraction(k) / Fraction(rate))))


def test_grid_count_agrees_with_exact_comparisons():
    """
    grid_count(t) counts exactly the grid times <= t, also one ulp either side of them.

    Against rational arithmetic: each grid time is the correctly rounded t0 + k / rate, the
    comparisons are between exact rationals, and the count is the rational grid's
    floor((t - t0) rate) + 1 except where t is within a few ulps of a grid time (there the
    floats' rounding decides, and one side of the count is that float).
    """
    rng = np.random.default_rng(151)
    near = 0
    for _ in range(3000):
        rate = float(rng.choice([3.0, 7.0, 100.0, 300.0, 333.0, 400.0, 1000.0, 1e4]))
        t0 = float(rng.choice([0.0, 0.1, 1.7, 123.456]))
        k = int(rng.integers(0, 200000))
        t = grid_time(t0, k, rate)
        assert t == exact_grid_time(t0, k, rate)
        for probe in (t, math.nextafter(t, -math.inf), math.nextafter(t, math.inf),
                      t0 + float(rng.uniform(0.0, 300.0))):
            n = grid_count(t0, rate, probe)
            exact = Fraction(probe)
            assert n == 0 or Fraction(exact_grid_time(t0, n - 1, rate)) <= exact
            assert Fraction(exact_grid_time(t0, n, rate)) > exact
            assert grid_index(t0, rate, probe) == max(0, n - 1)
            rational = math.floor((exact - Fraction(t0)) * Fraction(rate)) + 1
            if n != rational:
                edge = Fraction(t0) + Fraction(max(n, rational) - 1) / Fraction(rate)
                assert abs(n - rational) == 1
                assert abs(edge - exact) <= 4 * Fraction(math.ulp(max(probe, t0)))
                near += 1
    assert near > 0   # the ulp probes do meet the floats' rounding
    times = grid_times(0.3, 5, 4000, 300.0)
    assert times.tolist() == [exact_grid_time(0.3, k, 300.0) for k in range(5, 4000)]
    # the float estimate alone is off here: 8.879999999999999 * 400 rounds up to 3552
    assert grid_count(0.0, 400.0, 7.88 + 1.0) == 3552
    assert Fraction(grid_time(0.0, 3551, 400.0)) <= Fraction(7.88 + 1.0) < \
        Fraction(grid_time(0.0, 3552, 400.0))


ISSUE_BUFFET = {'seed': 3, 'rate_hz': 200, 'psd_frequency_hz': [1.0, 10.0, 50.0],
                'psd': [3000.0, 3000.0, 120.0], 'mach': [0.7, 0.85, 0.9, 0.95, 1.1],
                'rms_scale': [0.2, 0.8, 1.0, 0.8, 0.3]}
ISSUE_DISPERSIONS = {
    'modes.0.frequency_hz': {'uniform': [1.5, 2.2]},
    'modes.0.damping_ratio': {'loguniform': [0.005, 0.03]},
    'flow.critical_deflection_m': {'uniform': [0.0005, 0.004]},
    'flight.acceleration_g': {'truncnormal': [1.0, 0.2, 0.6, 1.6]}}


def issue_spec(cases: int = 200) -> SweepSpec:
    """Return the reference sweep: two_mode_example.yaml with buffet, four dispersed values."""
    data = load_vehicle_mapping(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    return SweepSpec({'cases': cases, 'seed': 1,
                      'base': {'vehicle_data': {**data, 'buffet': ISSUE_BUFFET}},
                      'flight': {'mach_start': 0.78, 'mach_end': 1.04, 'acceleration_g': 1.0},
                      'after_exit_s': 1.0, 'dispersions': ISSUE_DISPERSIONS})


def test_the_issue_cases_run():
    """
    Cases 14 and 120 of the reference sweep run.

    The 400 Hz reading at 8.88 s is not due by t_end = 7.88 + 1.0 = 8.879999999999999.
    """
    spec = issue_spec()
    for k in (14, 120):
        case = spec.case(k)
        run = simulate_case(case.params, case.flight, case.after_exit_s, vehicle=case.vehicle)
        assert run.answers['status'] == 'ok'
        assert run.t_end == 7.88 + 1.0 and run.simulation.solver.t == run.t_end
        readings = run.simulation.imus['imu_fwd']
        assert run.simulation._imu_next['imu_fwd'] == 3552   # 0 .. 8.8775 s, not 8.88
        assert readings.rate == 400.0


def same_answers(a: dict, b: dict, rel: float) -> bool:
    """Tell whether two answers have the same keys and equal values (floats to ``rel``)."""
    return a.keys() == b.keys() and all(
        math.isclose(a[k], b[k], rel_tol=rel) if isinstance(a[k], float) and
        isinstance(b[k], float) else a[k] == b[k] for k in a)


@pytest.mark.parametrize('block', range(4))
def test_random_cases_never_fail(block):
    """Random vehicles and flights as sweep cases (and reruns with output samples): all ok."""
    rng = np.random.default_rng([15, block])
    for _ in range(40):
        vehicle = vehicle_from_mapping(random_vehicle(rng))
        params = make_parameters({'buffet_seed': int(rng.integers(0, 2 ** 31))})
        flight = random_flight(rng)
        after = random_after_exit(rng)
        run = simulate_case(params, flight, after, vehicle=vehicle)
        assert run.answers['status'] == 'ok'
        assert run.simulation.solver.t == run.t_end
        if rng.uniform() < 0.2:
            rate = float(rng.choice([100.0, 300.0, 1000.0]))
            again = simulate_case(params, flight, after, rate_hz=rate, vehicle=vehicle)
            # the same events; readings sampled in blocks differ in the last bit (vectorized)
            assert same_answers(again.answers, run.answers, 1e-12)


def test_random_offline_and_live_runs_end_where_asked():
    """Offline runs of random durations and rates, and live ticks at ns clock times."""
    rng = np.random.default_rng(1515)
    readings = 0
    for _ in range(30):
        vehicle = vehicle_from_mapping(random_vehicle(rng))
        duration = round(float(rng.uniform(0.5, 4.0)), 2)
        rate = float(rng.choice([50.0, 300.0, 333.0, 1000.0]))
        flight = constant_acceleration_pass(0.84, 0.97, float(rng.uniform(2.0, 6.0)) * 9.80665)
        sim = Simulation(PARAMS, always_active=False, vehicle=vehicle)
        out = sim.run(duration=duration, rate_hz=rate, flight=flight)
        assert out.time_s[-1] == sim.solver.t
        assert np.all(np.isfinite(out.displacement))
        for name, samples in out.imu.items():
            assert samples.time_s.size == 0 or samples.time_s[-1] <= sim.solver.t
        readings += live_run(rng, vehicle, flight)
    assert readings > 1000   # the live runs' sensors were read


def live_run(rng, vehicle, flight) -> int:
    """
    Step a live simulation as the node does, for 3 s of a clock in ns since the epoch.

    Return the number of IMU readings checked.

    The node (ros/node.py, ros/node_inputs.py) reads its clock as integer nanoseconds, takes
    t = 0 at its first tick and converts a clock reading to simulation time once, as
    ``(now_ns - t0_ns) * 1e-9``; an input applies at its arrival on that clock, never behind
    the state. Ticks and arrivals come at random nanoseconds: the solver ends each step
    exactly at the time asked, and the readings are every sensor's grid ``k / rate``.
    """
    live = Simulation(PARAMS, always_active=False, vehicle=vehicle)
    live.go_live()
    t0_ns = 1_700_000_000 * 10 ** 9 + int(rng.integers(0, 10 ** 15))   # the first tick
    arrivals = iter(sorted(
        (t0_ns + int(round(t * 1e9)) + int(rng.integers(0, 3_000_000)), mach, aoa)
        for t, mach, aoa in zip(flight.time_s.tolist(), flight.mach.tolist(),
                                flight.aoa_rad.tolist())))
    pending = next(arrivals)
    last_ns = now_ns = t0_ns
    readings = {name: [] for name in live.imus}
    while now_ns < t0_ns + 3 * 10 ** 9:
        now_ns += int(rng.integers(1, 12_000_000))
        while pending is not None and pending[0] <= now_ns:
            last_ns = max(pending[0], last_ns)
            t = (last_ns - t0_ns) * 1e-9
            live.apply_inputs(t, pending[1], pending[2])
            assert live.solver.t == t
            pending = next(arrivals, None)
        last_ns = max(now_ns, last_ns)
        t = (last_ns - t0_ns) * 1e-9
        for name, samples in live.take_imu(t).items():
            readings[name].extend(samples.time_s.tolist())
        assert live.solver.t == t
    for name, times in readings.items():
        rate = live.imus[name].rate
        assert times == [grid_time(0.0, k, rate) for k in range(grid_count(0.0, rate, t))]
    return sum(map(len, readings.values()))


def test_random_vehicle_sweeps_have_no_failing_case():
    """Sweep chunks of random vehicle specs with the reference's dispersions: every case ok."""
    rng = np.random.default_rng(1516)
    for _ in range(3):
        data = random_vehicle(rng, buffet=True, sensors=2)
        spec = SweepSpec({
            'cases': 24, 'seed': int(rng.integers(0, 1000)),
            'base': {'vehicle_data': data},
            'flight': {'mach_start': 0.78, 'mach_end': 1.04, 'acceleration_g': 1.0},
            'after_exit_s': float(random_after_exit(rng)),
            'dispersions': {
                'modes.0.frequency_hz': {'uniform': [1.2, 2.4]},
                'modes.0.damping_ratio': {'loguniform': [0.005, 0.03]},
                'flow.critical_deflection_m': {'uniform': [0.0, 0.004]},
                'flight.acceleration_g': {'truncnormal': [2.0, 0.4, 1.2, 3.2]}}})
        _, _, table = run_chunk(spec.resolved(), 0, spec.cases)
        assert table.column('status').to_pylist() == ['ok'] * spec.cases
