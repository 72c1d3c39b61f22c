# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make bench``: speed and timing, reported as ratios to baselines measured in the same run.

1. Solver: the 120 s paper example at 1 kHz output through the exact solver, against real
   time and against scipy ``solve_ivp`` (DOP853, event-located, rtol 1e-11) producing the same
   samples; the two agree to ~1e-8, which the report shows.
2. Node: CPU share of one core, tick intervals (p50/p99) and the share of ticks one listener
   receives, for aeroelastic_node at 1 kHz and for a bare rclpy node publishing the same five
   messages on a 1 kHz timer, with the default and the events executor, and with recording.
3. Latency: a Mach step published to the first output that reflects it (``flow_state``),
   against the one-way DDS latency between two bare processes.
4. Whole process: ``simulate`` of the 120 s paper example at 1 kHz to CSV
   (and to Parquet, where the option exists), wall time of the whole process, best of 3,
   against ``tools/marcher.py`` (a plain-Python exact marcher that writes nothing) run the
   same way in the same run: the ratios ``csv_over_marcher`` and ``parquet_over_marcher``
   (``_cpu``: the same in the processes' own CPU seconds).
5. Bag against Parquet: ``simulate`` of ten minutes of the two-mode
   vehicle at 1 kHz to a bag and to Parquet, whole processes, best of 3 each, in the same
   run: ``bag_over_parquet`` (target <= 2; ``_cpu``: the same in CPU seconds, steadier on
   shared cores) and the bag's messages per second.
5b. Vehicle sweep: 1000 cases of a three-mode, two-IMU vehicle with buffet as a
   whole process through the vehicle batch kernel, against the scalar path in the same run.
5c. Engine sweep (``sweep_engines``): 1000 cases of the two-mode, two-IMU vehicle
   with its engine commanded by the flight (``config/sweeps/vehicle_engine_1000.yaml``: 50 Hz
   gimbal commands hitting both actuator limits) the same way, against the scalar path.
5d. Scheduled sweep (``sweep_schedule``): cases of ``ascent_example.yaml`` (its schedule
   updating at 100 Hz) against the same cases without the schedule: the compiled kernel
   alone, a worker's whole batch call, and the whole ``sweep`` process (target: at most
   1.25), each interleaved with its baseline in the same run; and against the scalar path.
6. Memory: peak RSS and seconds of ``simulate --duration 3600 --rate 1000``
   to CSV and to a bag, the child's own ``ru_maxrss`` (``os.wait4``).
7. Engines: the offline solver with the example's engine at rest and with gimbal
   commands at 200 Hz, against the same vehicle without the engine and against that vehicle
   fed Mach samples at 200 Hz (the same number of input events, none of which cuts a segment).
8. Closing the loop (``tools/bench_lockstep.py``): lockstep frames per second with
   the example flight software against a bare ping-pong of the same two message types, and
   the free-running node's CPU with an engine against without.
9. Foxglove live view: CPU of the default-vehicle node with ``foxglove_port`` off,
   on with no client, and on with one client subscribed to every channel
   (test/foxglove_client), CPU per tick; target: one client <= 1.3x no client. And the CPU
   one served message costs in one process (serialize + the SDK's log and frame writing).
10. Figures the tests do not assert: the batch kernel in-process against the
   scalar path (``batch``), the buffet generator against numpy's own draws (``buffet``), the
   replay's /clock slope against wall time before and after a live rate change (``replay``),
   the node's ticks per second and writer backlog recording against not recording
   (``recording``).
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
import bench_page  # noqa: E402, I100 (tools/bench_page.py, beside this file)
if 'ROS_DOMAIN_ID' not in os.environ:   # a free domain, held by its lock file as the tests do
    from ros_domain import allocate_domain  # noqa: E402 (test/ros_domain.py)
    os.environ['ROS_DOMAIN_ID'] = str(allocate_domain())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [
    p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])
VEHICLE = str(ROOT / 'config' / 'default_vehicle.yaml')
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
SECTIONS = ('solver', 'modes', 'sweep', 'sweep_vehicle', 'sweep_engines', 'sweep_schedule',
            'process', 'bag', 'memory', 'engines', 'batch', 'buffet', 'node', 'vehicle',
            'latency', 'foxglove', 'replay', 'recording', 'lockstep', 'node_engine',
            'schedule')
ROS_SECTIONS = ('node', 'vehicle', 'latency', 'foxglove', 'replay', 'recording', 'schedule')


def bench_lockstep():
    """Return tools/bench_lockstep.py (imported when its sections run)."""
    sys.path.insert(0, str(ROOT / 'tools'))
    import bench_lockstep as module
    return module


def percentiles(values, qs=(50, 99)):
    """Return the percentiles of values in milliseconds."""
    if len(values) == 0:
        return {f'p{q}_ms': None for q in qs}
    return {f'p{q}_ms': round(float(np.percentile(values, q)) * 1e3, 3) for q in qs}


def bench_solver(repeats: int) -> dict:
    """Exact solver vs real time vs scipy solve_ivp on the 120 s paper example at 1 kHz."""
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from reference_solution import reference_trajectory
    params = make_parameters({})
    times = np.arange(120000) / 1000.0
    exact = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = Simulation(params).run(times=times)
        exact.append(time.perf_counter() - start)
    start = time.perf_counter()
    _, z_ref = reference_trajectory(2.0, 0.01, 0.01, 0.5, 1.0, t_end=119.999, times=times)
    scipy_s = time.perf_counter() - start
    best = min(exact)
    return {
        'exact_s': round(best, 4), 'scipy_solve_ivp_s': round(scipy_s, 3),
        'real_time_ratio': round(120.0 / best, 1),
        'speedup_vs_scipy': round(scipy_s / best, 1),
        'max_abs_difference': float(np.max(np.abs(out.displacement - z_ref))),
        'samples': int(times.size),
    }


def bench_modes(repeats: int) -> dict:
    """
    Offline speed with two modes against one (target: at most 1.5 times).

    Both fly 120 s at 1 kHz with the coupling active: config/vehicles/paper_mode.yaml (one
    mode) and config/vehicles/two_mode_example.yaml (two modes, two IMUs at 400 Hz), best of
    ``repeats`` each, alternating.
    """
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from lv_aeroelastic.storage.config import load_vehicle
    vehicles = {name: load_vehicle(ROOT / 'config' / 'vehicles' / f'{name}.yaml')
                for name in ('paper_mode', 'two_mode_example')}
    params = make_parameters()
    best = dict.fromkeys(vehicles, float('inf'))
    for _ in range(repeats):
        for name, vehicle in vehicles.items():
            start = time.perf_counter()
            for _block in Simulation(params, vehicle=vehicle).blocks(120.0, 1000.0):
                pass
            best[name] = min(best[name], time.perf_counter() - start)
    return {'one_mode_s': round(best['paper_mode'], 4),
            'two_modes_two_imus_s': round(best['two_mode_example'], 4),
            'two_over_one': round(best['two_mode_example'] / best['paper_mode'], 2)}


def bench_engines(repeats: int, duration: float = 30.0) -> dict:
    """
    Offline cost of an engine (docs/model.md section 10), best of ``repeats`` each.

    ``duration`` s at 1 kHz of config/vehicles/two_mode_example.yaml in the regime (Mach 0.9):
    without its engine; with the engine at rest (no command: the same bits as without); with
    a command every 5 ms (a 0.5 deg sinusoid at the first mode's frequency, a closed loop's
    kind of signal); and, as the baseline of the per-event cost, without the engine but with
    a Mach sample every 5 ms (inside the regime: no segment is cut).
    """
    import copy
    import math
    from lv_aeroelastic.core.flight import Flight
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from lv_aeroelastic.core.vehicle import vehicle_from_mapping
    from lv_aeroelastic.storage.config import load_vehicle_mapping
    data = load_vehicle_mapping(ROOT / 'config' / 'vehicles' / 'two_mode_example.yaml')
    bare = copy.deepcopy(data)
    del bare['engines']
    t = np.arange(0.0, duration, 0.005)
    one = np.array([0.0])
    angle = math.radians(0.5) * np.sin(2 * math.pi * 1.8 * t)
    runs = {
        'without_engine': (bare, Flight(one, [0.9], [0.0])),
        'engine_at_rest': (data, Flight(one, [0.9], [0.0])),
        'commands_200hz': (data, Flight(one, [0.9], [0.0], commands={'main': angle},
                                        command_time_s=t)),
        'mach_200hz_without_engine': (bare, Flight(t, 0.9 + 0.01 * np.sin(t), np.zeros(t.size))),
    }
    vehicles = {name: vehicle_from_mapping(mapping) for name, (mapping, _) in runs.items()}
    params = make_parameters()
    best = dict.fromkeys(runs, float('inf'))
    for _ in range(repeats):
        for name, (_, flight) in runs.items():
            start = time.process_time()
            for _block in Simulation(params, vehicle=vehicles[name]).blocks(
                    duration, 1000.0, flight=flight):
                pass
            best[name] = min(best[name], time.process_time() - start)
    out = {f'{name}_s': round(value, 4) for name, value in best.items()}
    base = best['without_engine']
    out.update(at_rest_over_without=round(best['engine_at_rest'] / base, 3),
               commands_over_without=round(best['commands_200hz'] / base, 2),
               commands_over_mach_samples=round(
                   best['commands_200hz'] / best['mach_200hz_without_engine'], 2),
               simulated_s=duration)
    return out


def bench_sweep() -> dict:
    """
    Time the paper-mode spec as a whole process, the bulk path, the scalar path.

    Wall time of ``lv_aeroelastic sweep config/sweeps/paper_20000.yaml`` (all cores, its numba
    cache warm from a first run) at 20000 and at 200000 cases (target: 12 s on
    2 cores), the projection of a million cases from the 200000-case rate; in this process,
    on one core, the same 20000 cases' chunks built as arrays (sweep/bulk.py) against the
    per-case build (``SweepSpec.case``, ``make_parameters``, row dicts) with the same kernel:
    ``bulk_over_per_case``; and the scalar event solver's rate on 400 of the cases (the
    baseline the batch path replaces).
    """
    from lv_aeroelastic.sweep.engine import case_rows, chunk_bounds, run_chunk
    from lv_aeroelastic.sweep.results import rows_table, schema
    from lv_aeroelastic.sweep.spec import SweepSpec
    spec = str(ROOT / 'config' / 'sweeps' / 'paper_20000.yaml')
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        warm = cli('sweep', spec, '--out', f'{tmp}/warm', '--cases', '200', '--no-progress')
        subprocess.run(warm, check=True, capture_output=True)
        for cases in (20000, 200000):
            start = time.perf_counter()
            subprocess.run(cli('sweep', spec, '--out', f'{tmp}/batch{cases}', '--cases',
                               str(cases), '--no-progress'), check=True, capture_output=True)
            walls[cases] = time.perf_counter() - start
        start = time.perf_counter()
        subprocess.run(cli('sweep', spec, '--out', f'{tmp}/scalar', '--cases', '400',
                           '--solver', 'scalar', '--no-progress'), check=True,
                       capture_output=True)
        scalar_s = time.perf_counter() - start
    sweep = SweepSpec.from_file(spec)
    data, bounds = sweep.resolved(), chunk_bounds(sweep.cases)
    import numba
    numba.set_num_threads(1)  # one core, as each sweep worker runs the kernel
    run_chunk(data, 0, 50)    # the kernel compiled (cached) in this process
    start = time.perf_counter()
    for a, b in bounds:
        run_chunk(data, a, b)
    bulk_s = time.perf_counter() - start
    start = time.perf_counter()
    for a, b in bounds:
        rows_table(case_rows(SweepSpec(data), range(a, b)), schema(sweep))
    per_case_s = time.perf_counter() - start
    rate = 200000 / walls[200000]
    return {'cases': 20000, 'wall_s': round(walls[20000], 2),
            'cases_per_s': round(20000 / walls[20000]),
            'wall_200000_s': round(walls[200000], 2), 'cases_per_s_200000': round(rate),
            'projected_1e6_s': round(1e6 / rate, 1),
            'one_core_bulk_s': round(bulk_s, 2), 'one_core_per_case_s': round(per_case_s, 2),
            'bulk_over_per_case': round(bulk_s / per_case_s, 3),
            'scalar_cases_per_s': round(400 / scalar_s, 1),
            'scalar_projected_20000_s': round(20000 * scalar_s / 400, 1),
            'speedup_vs_scalar': round((20000 / walls[20000]) / (400 / scalar_s), 1)}


def _whole_sweep(spec_file: str, cases: int, scalar_cases: int, repeats: int) -> dict:
    """
    Time a sweep spec as a whole process: batch (with, without sweep.png) against scalar.

    Wall time of ``lv_aeroelastic sweep SPEC --cases N`` (all cores, the batch kernels, their
    numba cache warm from a first run; the whole process: imports, cases, kernel, Parquet,
    summary and sweep.png), best of ``repeats``, with the processes' own CPU seconds
    (steadier on shared cores); the same with ``--no-plot`` (``no_plot_*``, interleaved); and
    the scalar event solver (``--solver scalar``) on the first cases in the same run.
    """
    import resource
    spec = str(ROOT / 'config' / 'sweeps' / spec_file)

    def child_cpu():
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        return usage.ru_utime + usage.ru_stime

    def run(out, *extra):
        cpu, start = child_cpu(), time.perf_counter()
        subprocess.run(cli('sweep', spec, '--out', out, '--no-progress', *extra), check=True,
                       capture_output=True)
        return time.perf_counter() - start, child_cpu() - cpu
    with tempfile.TemporaryDirectory() as tmp:
        run(f'{tmp}/warm', '--cases', '50')
        runs, quiet = [], []
        for k in range(repeats):
            runs.append(run(f'{tmp}/batch{k}', '--cases', str(cases)))
            quiet.append(run(f'{tmp}/quiet{k}', '--cases', str(cases), '--no-plot'))
        (batch_s, batch_cpu), (quiet_s, quiet_cpu) = min(runs), min(quiet)
        summary = json.loads(Path(f'{tmp}/batch0/summary.json').read_text())
        scalar_s, _ = run(f'{tmp}/scalar', '--cases', str(scalar_cases), '--solver', 'scalar')
    rate, scalar_rate = cases / batch_s, scalar_cases / scalar_s
    return {'cases': cases, 'wall_s': round(batch_s, 2), 'cpu_s': round(batch_cpu, 2),
            'cases_per_s': round(rate), 'target_cases_per_s': 500,
            'no_plot_wall_s': round(quiet_s, 2), 'no_plot_cpu_s': round(quiet_cpu, 2),
            'no_plot_cases_per_s': round(cases / quiet_s),
            'batch_cases': summary['solver']['batch'], 'failed': summary['failed'],
            'scalar_cases_per_s': round(scalar_rate, 2),
            'speedup_vs_scalar': round(rate / scalar_rate, 1),
            'projected_20000_s': round(20000 / rate, 1),
            'load_average_1min': round(os.getloadavg()[0], 2)}


def bench_sweep_vehicle(cases: int = 1000, scalar_cases: int = 40, repeats: int = 3) -> dict:
    """
    Time the vehicle sweep ``config/sweeps/vehicle_buffet_1000.yaml`` (3 modes, 2 IMUs, buffet).

    :func:`_whole_sweep` of it. Target: >= 500 cases/s (``cases_per_s``).
    """
    return _whole_sweep('vehicle_buffet_1000.yaml', cases, scalar_cases, repeats)


def bench_sweep_engines(cases: int = 1000, scalar_cases: int = 10, repeats: int = 3) -> dict:
    """
    Time the commanded-engine vehicle sweep ``config/sweeps/vehicle_engine_1000.yaml``.

    :func:`_whole_sweep` of it: two modes, two IMUs, the main engine with its rate- and
    position-limited actuator, 50 Hz gimbal commands in the flight, through the vehicle
    kernel's engine terms (core/engine_pairs.py). Target: >= 500 cases/s (``cases_per_s``).
    """
    return _whole_sweep('vehicle_engine_1000.yaml', cases, scalar_cases, repeats)


def bench_sweep_schedule(cases: int = 400, scalar_cases: int = 20, repeats: int = 5,
                         process_cases: int = 2000) -> dict:
    """
    Time scheduled vehicle cases against the same unscheduled: the kernel, a worker, a sweep.

    ``ascent_example.yaml`` through the transonic pass (0.84 to 0.97 at 3 g), the flight time
    offset drawn over 40-70 s and the first mode's frequency column scaled by N(1, 0.05),
    solved by ``batch.solve_batch`` in this process (all cores: what a sweep worker does with
    a chunk), and the same cases with the vehicle's ``schedule`` removed; ``repeats``
    interleaved pairs after a first call of each (numba's cache), best of each:
    ``worker_scheduled_over_unscheduled``, and of the time inside the compiled kernel alone
    (``event_kernel.march``) ``kernel_scheduled_over_unscheduled``. The scalar path
    (core.case.run_case) on the first scheduled cases in the same run gives the speedup. And
    the whole ``lv_aeroelastic sweep`` process (all cores, ``--no-plot``) of
    ``process_cases`` cases of each, three interleaved pairs, best of each: the sweep a user
    waits for, the measure of the target (``process_scheduled_over_unscheduled`` <= 1.25).
    """
    import yaml
    import dataclasses
    from lv_aeroelastic.core.case import run_case
    from lv_aeroelastic.sweep import batch, batch_vehicle
    from lv_aeroelastic.sweep.spec import SweepSpec
    data = {'cases': cases, 'seed': 11, 'after_exit_s': 0.2,
            'base': {'vehicle': str(ROOT / 'config' / 'vehicles' / 'ascent_example.yaml')},
            'flight': {'mach_start': 0.84, 'mach_end': 0.97, 'acceleration_g': 3.0,
                       'aoa_deg': 0.5},
            'dispersions': {
                'schedule.modes.bending_1.frequency_hz': {'scale': {'normal': [1.0, 0.05]}},
                'flight_time_offset_s': {'uniform': [40.0, 70.0]}}}
    scheduled = [c.solver_input() for c in SweepSpec(data).cases_between(0, cases)]
    plain = [dict(c, vehicle=dataclasses.replace(c['vehicle'], schedule=None))
             for c in scheduled]
    batch.solve_batch(scheduled[:2])
    batch.solve_batch(plain[:2])
    march, inside = batch_vehicle.march, []

    def timed_march(*args):
        start = time.perf_counter()
        out = march(*args)
        inside.append(time.perf_counter() - start)
        return out
    times = {'scheduled': [], 'unscheduled': []}
    kernel = {'scheduled': [], 'unscheduled': []}
    batch_vehicle.march = timed_march
    try:
        for _ in range(repeats):
            for name, group in (('scheduled', scheduled), ('unscheduled', plain)):
                inside.clear()
                start = time.perf_counter()
                batch.solve_batch(group)
                times[name].append(time.perf_counter() - start)
                kernel[name].append(sum(inside))
    finally:
        batch_vehicle.march = march
    start = time.perf_counter()
    for c in scheduled[:scalar_cases]:
        run_case(c)
    scalar_rate = scalar_cases / (time.perf_counter() - start)
    best = {name: min(values) for name, values in times.items()}
    best_kernel = {name: min(values) for name, values in kernel.items()}
    rate = cases / best['scheduled']
    with tempfile.TemporaryDirectory() as tmp:
        vehicle = yaml.safe_load(ASCENT_FILE.read_text())
        vehicle.pop('schedule')
        plain_file = Path(tmp) / 'ascent_unscheduled.yaml'
        plain_file.write_text(yaml.safe_dump(vehicle))
        specs = {}
        for name, path in (('scheduled', ASCENT_FILE), ('unscheduled', plain_file)):
            spec = dict(data, cases=process_cases, base={'vehicle': str(path)})
            if name == 'unscheduled':   # the scheduled column has no meaning here
                spec['dispersions'] = {'flight_time_offset_s': {'uniform': [40.0, 70.0]}}
            specs[name] = Path(tmp) / f'{name}.yaml'
            specs[name].write_text(yaml.safe_dump(spec))
        walls = {'scheduled': [], 'unscheduled': []}
        for k in range(3):
            for name, spec in specs.items():
                start = time.perf_counter()
                subprocess.run(cli('sweep', str(spec), '--out', f'{tmp}/{name}{k}', '--no-plot',
                                   '--no-progress'), check=True, capture_output=True)
                walls[name].append(time.perf_counter() - start)
    process = {name: min(values) for name, values in walls.items()}
    return {'cases': cases, 'worker_scheduled_s': round(best['scheduled'], 4),
            'worker_unscheduled_s': round(best['unscheduled'], 4),
            'scheduled_cases_per_s': round(rate),
            'worker_scheduled_over_unscheduled': round(best['scheduled'] / best['unscheduled'],
                                                       3),
            'kernel_scheduled_s': round(best_kernel['scheduled'], 4),
            'kernel_unscheduled_s': round(best_kernel['unscheduled'], 4),
            'kernel_scheduled_over_unscheduled': round(
                best_kernel['scheduled'] / best_kernel['unscheduled'], 3),
            'scalar_cases_per_s': round(scalar_rate, 1),
            'speedup_vs_scalar': round(rate / scalar_rate, 1),
            'process_cases': process_cases,
            'process_scheduled_s': round(process['scheduled'], 2),
            'process_unscheduled_s': round(process['unscheduled'], 2),
            'process_scheduled_over_unscheduled': round(
                process['scheduled'] / process['unscheduled'], 3),
            'target_ratio': 1.25}


def bench_batch() -> dict:
    """
    Time the batch kernel in-process against the scalar path.

    The first solve_batch of the process (JIT compile or numba's cache) apart; then 20000
    cases of test_batch.py's dispersions in one call, and the scalar event solver
    (core.case.run_case) on the first 40 of them in the same run: the ratio is the
    speedup (target: at least 20, and 1e6 cases within 10 minutes).
    """
    from lv_aeroelastic.sweep import batch
    from test_batch import case, issue_cases, scalar
    start = time.perf_counter()
    batch.solve_batch([case()])
    first_s = time.perf_counter() - start
    cases = issue_cases(20000, np.random.default_rng(1))
    start = time.perf_counter()
    batch.solve_batch(cases)
    batch_s = time.perf_counter() - start
    start = time.perf_counter()
    for c in cases[:40]:
        scalar(c)
    scalar_rate = 40 / (time.perf_counter() - start)
    rate = len(cases) / batch_s
    return {'first_call_s': round(first_s, 2), 'cases': len(cases),
            'batch_s': round(batch_s, 3), 'cases_per_s': round(rate),
            'projected_1e6_min': round(1e6 / rate / 60.0, 1),
            'scalar_cases_per_s': round(scalar_rate, 1),
            'batch_over_scalar': round(rate / scalar_rate, 1), 'target_ratio': 20}


def bench_buffet(repeats: int) -> dict:
    """
    Buffet generation against numpy's own normal draws.

    An hour at 200 Hz (720000 samples) from a fresh generator against drawing as many
    standard normals with ``default_rng``; 20000 live requests of 2 samples from a cached
    page against as many ``default_rng().standard_normal(2)`` draws from one generator.
    """
    from lv_aeroelastic.core.buffet import BuffetGenerator, BuffetSpec
    spec = BuffetSpec(seed=11, rate_hz=200.0, psd_frequency_hz=(1.0, 10.0, 100.0),
                      psd=(1e-3, 1e-3, 1e-5))
    best = {'hour_s': float('inf'), 'draws_s': float('inf'), 'live_s': float('inf'),
            'live_draws_s': float('inf')}
    for _ in range(repeats):
        gen = BuffetGenerator(spec)
        start = time.perf_counter()
        gen.unit_samples(0, 720_000)
        best['hour_s'] = min(best['hour_s'], time.perf_counter() - start)
        start = time.perf_counter()
        np.random.default_rng(11).standard_normal(720_000)
        best['draws_s'] = min(best['draws_s'], time.perf_counter() - start)
        gen.unit_samples(0, 4096)
        start = time.perf_counter()
        for k in range(20_000):
            gen.unit_samples(k % 4000, k % 4000 + 2)
        best['live_s'] = min(best['live_s'], time.perf_counter() - start)
        rng = np.random.default_rng(11)
        start = time.perf_counter()
        for _ in range(20_000):
            rng.standard_normal(2)
        best['live_draws_s'] = min(best['live_draws_s'], time.perf_counter() - start)
    return {'hour_200Hz_s': round(best['hour_s'], 4),
            'hour_over_normal_draws': round(best['hour_s'] / best['draws_s'], 1),
            'live_request_us': round(best['live_s'] / 20_000 * 1e6, 2),
            'live_over_normal_draw': round(best['live_s'] / best['live_draws_s'], 2)}


def cli(*args) -> list:
    """Return the command line of ``python -m lv_aeroelastic ARGS``."""
    return [sys.executable, '-m', 'lv_aeroelastic', *args]


# The child reports its own peak RSS (VmHWM) at exit: ru_maxrss from wait4 or RUSAGE_CHILDREN
# would include this process's RSS, which Linux carries over a fork and exec.
PEAK_RSS = """
import atexit, runpy, sys
def report():
    for line in open('/proc/self/status'):
        if line.startswith('VmHWM:'):
            sys.stderr.write('\\nvmhwm_kb=' + line.split()[1] + '\\n')
atexit.register(report)
kind, target = sys.argv[1], sys.argv[2]
sys.argv = [target] + sys.argv[3:]
if kind == 'm':
    runpy.run_module(target, run_name='__main__', alter_sys=True)
else:
    runpy.run_path(target, run_name='__main__')
"""


def run_child(cmd) -> dict:
    """
    Run cmd (python -m MODULE ... or python FILE ...) to its end: seconds, CPU seconds, RSS.

    The CPU seconds (user + system, the child's own from ``wait4``) move less than the wall
    time when other processes share the cores.
    """
    python, rest = cmd[0], cmd[1:]
    wrapped = [python, '-c', PEAK_RSS] + (['m', *rest[1:]] if rest[0] == '-m' else ['p', *rest])
    with tempfile.TemporaryFile() as errors:  # a file, not a pipe: no deadlock on a full pipe
        start = time.perf_counter()
        proc = subprocess.Popen(wrapped, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=errors)
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        errors.seek(0)
        stderr = errors.read().decode(errors='replace').strip().splitlines()
    hwm = [float(line.split('=')[1]) for line in stderr if line.startswith('vmhwm_kb=')]
    text = [line for line in stderr if line and not line.startswith('vmhwm_kb=')]
    return {'seconds': seconds, 'cpu_s': usage.ru_utime + usage.ru_stime,
            'peak_rss_mb': round(hwm[-1] / 1024.0, 1) if hwm else None,
            'returncode': proc.returncode, 'stderr': text[-1:] or ['']}


def best_of(cmd, repeats: int) -> dict:
    """Best wall time of ``repeats`` whole-process runs of cmd (all must succeed)."""
    runs = [run_child(cmd) for _ in range(repeats)]
    failed = [r for r in runs if r['returncode'] != 0]
    if failed:
        return {'error': f"exit {failed[0]['returncode']}: {failed[0]['stderr'][0]}"}
    return {'best_s': round(min(r['seconds'] for r in runs), 3),
            'runs_s': [round(r['seconds'], 3) for r in runs],
            'best_cpu_s': round(min(r['cpu_s'] for r in runs), 3),
            'peak_rss_mb': max(r['peak_rss_mb'] for r in runs)}


def has_option(command: str, option: str) -> bool:
    """Whether ``lv_aeroelastic COMMAND --help`` lists ``option``."""
    text = subprocess.run(cli(command, '--help'), cwd=ROOT, capture_output=True,
                          text=True).stdout
    return option in text.split()


def bench_whole_process(repeats: int) -> dict:
    """Time the 120 s paper example at 1 kHz as whole processes, and the plain-Python marcher."""
    paper = str(ROOT / 'config' / 'paper_example.yaml')
    run = ['simulate', '--params', paper, '--duration', '120', '--rate', '1000']
    result = {'marcher': best_of([sys.executable, str(ROOT / 'tools' / 'marcher.py')],
                                 repeats)}
    with tempfile.TemporaryDirectory() as tmp:
        result['simulate_csv'] = best_of(cli(*run, '--csv', f'{tmp}/x.csv'), repeats)
        if has_option('simulate', '--parquet'):
            result['simulate_parquet'] = best_of(cli(*run, '--parquet', f'{tmp}/x.parquet'),
                                                 repeats)
        else:
            result['simulate_parquet'] = {'skipped': 'simulate has no --parquet option'}
    base = result['marcher'].get('best_s')
    base_cpu = result['marcher'].get('best_cpu_s')
    for name, key in (('simulate_csv', 'csv_over_marcher'),
                      ('simulate_parquet', 'parquet_over_marcher')):
        best = result[name].get('best_s')
        result[key] = round(best / base, 2) if best and base else None
        cpu = result[name].get('best_cpu_s')
        result[key + '_cpu'] = round(cpu / base_cpu, 2) if cpu and base_cpu else None
    return result


def bench_bag(repeats: int, duration: float = 600.0) -> dict:
    """Time ``simulate`` of the two-mode vehicle at 1 kHz to a bag and to Parquet."""
    import yaml
    run = ['simulate', '--vehicle', str(ROOT / 'config' / 'vehicles' / 'two_mode_example.yaml'),
           '--duration', f'{duration:g}', '--rate', '1000']
    result = {'duration_s': duration, 'rate_hz': 1000.0, 'target_bag_over_parquet': 2.0}
    with tempfile.TemporaryDirectory() as tmp:
        result['parquet'] = best_of(cli(*run, '--parquet', f'{tmp}/x.parquet'), repeats)
        runs = [run_child(cli(*run, '--out', f'{tmp}/bag{k}')) for k in range(repeats)]
        failed = [r for r in runs if r['returncode'] != 0]
        if failed:
            first = failed[0]
            result['bag'] = {'error': f"exit {first['returncode']}: {first['stderr'][0]}"}
            return result
        best = min(r['seconds'] for r in runs)
        best_cpu = min(r['cpu_s'] for r in runs)
        info = yaml.safe_load((Path(tmp) / 'bag0' / 'metadata.yaml').read_text())
        count = info['rosbag2_bagfile_information']['message_count']
        size = sum(f.stat().st_size for f in (Path(tmp) / 'bag0').iterdir())
        result['bag'] = {'best_s': round(best, 3),
                         'runs_s': [round(r['seconds'], 3) for r in runs],
                         'best_cpu_s': round(best_cpu, 3),
                         'peak_rss_mb': max(r['peak_rss_mb'] for r in runs),
                         'messages': count, 'messages_per_s': round(count / best),
                         'mb': round(size / 1e6, 1)}
    parquet = result['parquet'].get('best_s')
    result['bag_over_parquet'] = round(best / parquet, 2) if parquet else None
    parquet_cpu = result['parquet'].get('best_cpu_s')
    result['bag_over_parquet_cpu'] = round(best_cpu / parquet_cpu, 2) if parquet_cpu else None
    return result


def bench_memory(duration: float) -> dict:
    """Peak RSS and seconds of a long ``simulate`` at 1 kHz, to CSV and to a bag."""
    run = ['simulate', '--params', str(ROOT / 'config' / 'paper_example.yaml'),
           '--duration', f'{duration:g}', '--rate', '1000']
    result = {'duration_s': duration, 'rate_hz': 1000.0, 'target_peak_rss_mb': 200}
    with tempfile.TemporaryDirectory() as tmp:
        for name, extra in (('csv', ['--csv', f'{tmp}/x.csv']), ('bag', ['--out', f'{tmp}/bag'])):
            child = run_child(cli(*run, *extra))
            entry = {'seconds': round(child['seconds'], 2), 'peak_rss_mb': child['peak_rss_mb']}
            if child['returncode'] != 0:
                entry['error'] = f"exit {child['returncode']}: {child['stderr'][0]}"
            result[name] = entry
    return result


def cpu_seconds(pid: int) -> float:
    """Return user + system CPU seconds of a process."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def measure(cmd, listener, seconds, env=None, topic='displacement') -> dict:
    """Start cmd, let it settle, then measure CPU and what the listener receives."""
    from ros_helpers import stop
    from std_msgs.msg import Float64
    listener.messages.pop(topic, None)
    sub = listener.listen(Float64, topic)
    proc = subprocess.Popen(cmd, env=env or os.environ.copy(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert listener.wait_for(topic, 100, timeout=30), 'no output'
        time.sleep(1.0)
        t0, c0, n0 = time.monotonic(), cpu_seconds(proc.pid), len(listener.got(topic))
        time.sleep(seconds)
        t1, c1 = time.monotonic(), cpu_seconds(proc.pid)
        got = [t for t, _ in listener.got(topic)[n0:] if t <= t1]
    finally:
        stop(proc)
        listener.node.destroy_subscription(sub)
    intervals = np.diff(got)
    return {'cpu_share_of_one_core': round((c1 - c0) / (t1 - t0), 3),
            'received_share': round(len(got) / ((t1 - t0) * 1000.0), 3),
            **{f'interval_{k}': v for k, v in percentiles(intervals).items()}}


def latency(listener, steps: int) -> dict:
    """Mach step -> first flow_state; and bare one-way DDS latency from a stamper process."""
    from ros_helpers import start, stop
    from std_msgs.msg import Float64, String

    from rclpy.qos import DurabilityPolicy, QoSProfile
    listener.listen(String, 'flow_state',
                    QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE)
    mach = listener.node.create_publisher(Float64, 'mach', 10)
    step = []
    try:
        while mach.get_subscription_count() == 0:
            time.sleep(0.05)
        assert listener.wait_for('flow_state', 1, timeout=30)
        time.sleep(0.5)
        for i in range(steps):
            before = len(listener.got('flow_state'))
            value = 0.90 if i % 2 == 0 else 0.80
            t_pub = time.monotonic()
            mach.publish(Float64(data=value))
            deadline = t_pub + 2.0
            while len(listener.got('flow_state')) == before and time.monotonic() < deadline:
                time.sleep(0.0001)
            if len(listener.got('flow_state')) > before:
                step.append(listener.got('flow_state')[before][0] - t_pub)
            time.sleep(0.05)
    finally:
        stop(node)
    listener.listen(Float64, 'stamp')
    stamper = subprocess.Popen(
        [sys.executable, str(ROOT / 'tools' / 'bare_node.py'), 'stamper'],
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        assert listener.wait_for('stamp', 50, timeout=30)
        time.sleep(3.0)
    finally:
        stop(stamper)
    one_way = [t - m.data for t, m in listener.got('stamp')[50:]]
    result = {'mach_step_to_output': {'n': len(step), **percentiles(step)},
              'bare_one_way_dds': {'n': len(one_way), **percentiles(one_way)}}
    bare_p99 = result['bare_one_way_dds']['p99_ms']
    result['target_p99_ms'] = round(1.0 + 2 * bare_p99, 3) if bare_p99 else None
    return result


def main() -> int:
    """Run the benchmarks and print one JSON report (also written to out/bench.json)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='per node measurement')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--steps', type=int, default=60)
    parser.add_argument('--recording-seconds', type=float, default=60.0,
                        help='the recording run: a minute at 1 kHz by default')
    parser.add_argument('--memory-duration', type=float, default=3600.0,
                        help='simulated seconds of the peak-RSS runs (an hour by default)')
    parser.add_argument('--sections', default=','.join(SECTIONS),
                        help=f'comma-separated subset of {",".join(SECTIONS)}')
    args = parser.parse_args()
    sections = [x.strip() for x in args.sections.split(',') if x.strip()]
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        parser.error(f'unknown sections {", ".join(unknown)}; known: {", ".join(SECTIONS)}')
    host = bench_page.machine()
    report = {'machine': host, 'runs': {}, 'labels': {}}
    offline = (  # section, what it prints, its key in the report, how it is measured
        ('solver', 'solver', 'solver_120s_paper_example_1kHz',
         lambda: bench_solver(args.repeats)),
        ('modes', 'offline: two modes against one', 'modes_120s_1kHz',
         lambda: bench_modes(args.repeats)),
        ('sweep', 'sweep: 20000 and 200000 cases', 'sweep_paper_20000', bench_sweep),
        ('sweep_vehicle', 'sweep: 1000 vehicle cases (3 modes, 2 IMUs, buffet)',
         'sweep_vehicle_buffet_1000', bench_sweep_vehicle),
        ('sweep_engines', 'sweep: 1000 vehicle cases with gimbal commands in the flight',
         'sweep_vehicle_engine_1000', bench_sweep_engines),
        ('sweep_schedule', 'sweep: scheduled vehicle cases against unscheduled',
         'sweep_schedule_ascent', bench_sweep_schedule),
        ('batch', 'batch kernel in-process: 20000 cases', 'batch_kernel_20000', bench_batch),
        ('buffet', 'buffet generator', 'buffet_generator_200Hz',
         lambda: bench_buffet(args.repeats)),
        ('process', 'whole process: marcher, simulate --csv, --parquet',
         'whole_process_120s_paper_example_1kHz', lambda: bench_whole_process(args.repeats)),
        ('bag', 'bag against Parquet: two-mode vehicle, 600 s at 1 kHz',
         'bag_vs_parquet_600s_two_mode_1kHz', lambda: bench_bag(args.repeats)),
        ('memory', f'peak RSS, {args.memory_duration:g} s at 1 kHz', 'memory_simulate_1kHz',
         lambda: bench_memory(args.memory_duration)),
        ('engines', 'offline: an engine, at rest and commanded at 200 Hz', 'engines_1kHz',
         lambda: bench_engines(args.repeats)),
        # closing the loop (tools/bench_lockstep.py): real nodes, each against its own baseline
        ('lockstep', 'lockstep frames/s against a bare ping-pong', 'lockstep_frames_per_s',
         lambda: bench_lockstep().lockstep_fps(4000)),
        ('node_engine', 'node CPU with an engine against without', 'node_engine_cpu',
         lambda: bench_lockstep().engine_cpu(args.seconds)),
    )
    for section, label, key, measure in offline:
        if section in sections:
            print(f'[bench] {label} ...', flush=True)
            with bench_page.LoadSampler() as load:
                try:
                    report[key] = measure()
                except Exception as err:  # noqa: B902 - reported; the other sections run
                    report[key] = {'failed': f'{type(err).__name__}: {err}'}
            report['runs'][key] = load.run_info(host)
            report['labels'][key] = label
            print(json.dumps(report[key]), flush=True)
    if set(ROS_SECTIONS) & set(sections):
        with bench_page.LoadSampler() as load:   # one sampler: they share the listener
            measured = bench_ros(args, sections)
        report.update(measured)
        for key in measured:
            report['runs'][key] = load.run_info(host)
            report['labels'][key] = dict(bench_page.SECTION_KEYS.values())[key]
    write_report(report, merge=set(sections) != set(SECTIONS))
    return 0


def write_report(report: dict, merge: bool = False, root: Path = ROOT) -> dict:
    """
    Print the report, write out/bench.json and docs/benchmarks.md; return what was written.

    A partial run (``merge``) updates its sections in the existing out/bench.json (or, in a
    fresh clone, the report docs/benchmarks.md embeds) and their ``runs`` and ``labels``
    entries, keeping the other sections' own.
    """
    print(json.dumps(report, indent=2))
    out = root / 'out'
    out.mkdir(exist_ok=True)
    target = out / 'bench.json'
    page = root / 'docs' / 'benchmarks.md'
    if merge:   # an unreadable old report is replaced
        report = bench_page.merge(bench_page.previous_report(target, page), report)
    target.write_text(json.dumps(report, indent=2) + '\n')
    bench_page.write_page(report, page)
    print(f'[bench] wrote {target} and {page}', flush=True)
    return report


def _own_listener(measure):
    """
    Run ``measure(listener)`` with a listener of its own, closed after.

    After the sections before it had shared one listener, flight_replay's parameter service
    was not found in 30 s although the same section alone finds it at once.
    """
    from ros_helpers import Listener
    own = Listener('bench_replay_listener')
    try:
        return measure(own)
    finally:
        own.close()


def bench_ros(args, sections) -> dict:
    """
    Run the node and latency sections (DDS between real processes).

    A section that fails is reported as failed, with its error, and the others still run:
    a benchmark reports what it measured.
    """
    from ros_helpers import Listener
    runs = (('node', 'node_1kHz', None, lambda: bench_node(args, listener)),
            ('vehicle', 'vehicle_node_1kHz', None, lambda: bench_vehicle_node(args, listener)),
            ('latency', 'latency', 'latency', lambda: latency(listener, args.steps)),
            ('replay', 'replay_rate_change', 'replay: live rate change',
             lambda: _own_listener(bench_replay)),
            ('recording', 'recording_1kHz', None, lambda: bench_recording(args, listener)),
            ('foxglove', 'foxglove_live_view_1kHz', None,
             lambda: bench_foxglove(args, listener)),
            ('schedule', 'schedule_node_1kHz', None, lambda: bench_schedule(args, listener)))
    report = {}
    listener = Listener('bench_listener')
    try:
        for section, key, label, run in runs:
            if section not in sections:
                continue
            if label:
                print(f'[bench] {label} ...', flush=True)
            try:
                report[key] = run()
            except Exception as err:  # noqa: B902 - any failure is this section's result
                report[key] = {'failed': f'{type(err).__name__}: {err}'}
            if label or 'failed' in report[key]:
                print(json.dumps(report[key]), flush=True)
    finally:
        listener.close()
    return report


def bench_node(args, listener) -> dict:
    """CPU share and tick intervals of the node and of a bare rclpy node, both executors."""
    node_cmd = [sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args', '--params-file',
                VEHICLE]
    bare_cmd = [sys.executable, str(ROOT / 'tools' / 'bare_node.py'), 'publisher']
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, cmd, executor in (
                ('bare_single', bare_cmd + ['single'], 'single'),
                ('node_single', node_cmd, 'single'),
                ('bare_events', bare_cmd + ['events'], 'events'),
                ('node_events', node_cmd, 'events'),
                ('node_events_recording', node_cmd + ['-p', f'record_path:={tmp}/rec'],
                 'events')):
            env = dict(os.environ, LV_AEROELASTIC_EXECUTOR=executor)
            seconds = args.recording_seconds if 'recording' in name else args.seconds
            print(f'[bench] {name} ({seconds:g} s) ...', flush=True)
            runs[name] = measure(cmd, listener, seconds, env)
            print(json.dumps(runs[name]), flush=True)
    for executor in ('single', 'events'):
        bare = runs[f'bare_{executor}']['cpu_share_of_one_core']
        node = runs[f'node_{executor}']['cpu_share_of_one_core']
        runs[f'physics_cpu_overhead_{executor}'] = round(node / bare - 1.0, 3)
    return runs


# --- the vehicle node and buffet (a section of its own) --------------------------------------
VEHICLE_FILE = ROOT / 'config' / 'vehicles' / 'two_mode_example.yaml'
BUFFET_FILE = ROOT / 'config' / 'buffet_example.yaml'
ASCENT_FILE = ROOT / 'config' / 'vehicles' / 'ascent_example.yaml'
BUFFET_KEYS = ('buffet_seed', 'buffet_rate_hz', 'buffet_psd_frequency_hz', 'buffet_psd',
               'buffet_mach', 'buffet_rms_scale')
# the buffet of config/buffet_example.yaml, for when that file is missing
BUFFET_ARGS = ('-p', 'buffet_seed:=2026', '-p', 'buffet_rate_hz:=200.0',
               '-p', 'buffet_psd_frequency_hz:=[1.0, 4.0, 10.0, 50.0]',
               '-p', 'buffet_psd:=[8.0e-4, 1.6e-3, 1.6e-3, 6.4e-5]')


def bare_vehicle_node(vehicle_file: str) -> int:
    """
    Run the baseline of :func:`bench_vehicle_node` until SIGINT: transport, no physics.

    The messages of aeroelastic_node with ``vehicle_file``, built as the node builds them:
    every 1 ms displacement, force, envelope, amplitude, fairing_deflection (Float64) and
    bending_mode (JointState, one joint per mode); per sensor the Imu readings due on its
    grid (400 Hz: every 2 or 3 ticks), frame and covariances set; /diagnostics once a second.
    Same executor and spin loop as ``ros/main.py``.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from lv_aeroelastic.storage.config import load_vehicle
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64
    vehicle = load_vehicle(vehicle_file)
    rclpy.init()
    node = rclpy.create_node('bare_vehicle')
    floats = [node.create_publisher(Float64, name, 10) for name in (
        'displacement', 'force', 'envelope', 'amplitude', 'fairing_deflection')]
    joint_pub = node.create_publisher(JointState, 'bending_mode', 10)
    diag_pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
    imus = []
    for sensor in vehicle.sensors:
        msg = Imu()
        msg.header.frame_id = sensor.frame_id
        msg.orientation_covariance[0] = -1.0
        for k in (0, 4, 8):
            msg.angular_velocity_covariance[k] = 1e-6
            msg.linear_acceleration_covariance[k] = 1e-3
        imus.append((node.create_publisher(Imu, f'imu/{sensor.name}', 10), msg,
                     sensor.rate_hz, [0]))
    names = list(vehicle.joint_names)
    state = {'t0': None, 'diag': 0}

    def tick():
        now = node.get_clock().now().nanoseconds
        if state['t0'] is None:
            state['t0'] = now
        t0 = state['t0']
        for pub in floats:
            pub.publish(Float64(data=1.0))
        joint = JointState()
        joint.header.stamp.sec, joint.header.stamp.nanosec = divmod(now, 1_000_000_000)
        joint.header.frame_id = 'bending_mode'
        joint.name = names
        joint.position = [1e-3] * len(names)
        joint.velocity = [0.0] * len(names)
        joint.effort = [0.0] * len(names)
        joint_pub.publish(joint)
        for pub, msg, rate, k in imus:
            while t0 + k[0] / rate * 1e9 <= now:
                t_ns = t0 + int(round(k[0] / rate * 1e9))
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
                msg.angular_velocity.x, msg.angular_velocity.y = 0.0, 1e-3
                msg.linear_acceleration.z = 0.1
                pub.publish(msg)
                k[0] += 1
        if now - state['diag'] >= 1_000_000_000:
            state['diag'] = now
            status = DiagnosticStatus(level=bytes([0]), name='bare', message='ok', values=[
                KeyValue(key=f'key_{i}', value='1.0') for i in range(30)])
            diag_pub.publish(DiagnosticArray(status=[status]))

    node.create_timer(0.001, tick)
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def without_buffet(params_file: Path, target: Path) -> Path:
    """Write ``params_file`` without its buffet_* keys (the same run, buffet off)."""
    import yaml
    document = yaml.safe_load(params_file.read_text())
    for section in document.values():
        for key in BUFFET_KEYS:
            section['ros__parameters'].pop(key, None)
    target.write_text(yaml.safe_dump(document))
    return target


def alternate(section: str, cases: dict, args, listener, env) -> dict:
    """Measure each case's command in turn, ``args.repeats`` rounds (the machine is shared)."""
    runs = {name: [] for name in cases}
    for repeat in range(args.repeats):
        for name, cmd in cases.items():
            print(f'[bench] {section} {name} ({args.seconds:g} s, {repeat + 1}/'
                  f'{args.repeats}) ...', flush=True)
            runs[name].append(measure(cmd, listener, args.seconds, env))
            print(json.dumps(runs[name][-1]), flush=True)
    return runs


def bench_vehicle_node(args, listener) -> dict:
    """
    CPU of the 1 kHz node with a vehicle, and what buffet costs it.

    ``two_mode_example.yaml`` (two modes, two IMUs at 400 Hz) against
    :func:`bare_vehicle_node` publishing the same messages at the same rates (target: at
    most 1.3 times); the normalized node with ``buffet_example.yaml`` against the same file
    without its buffet keys (target: at most 1.10 times). Runs alternate, ``args.repeats``
    of each, ``args.seconds`` each; the ratios are of the medians (the machine is shared).
    """
    node = [sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args']
    tools = str(ROOT / 'tools')
    bare = [sys.executable, '-c', f'import sys; sys.path.insert(0, {tools!r}); import bench; '
            'sys.exit(bench.bare_vehicle_node(sys.argv[1]))', str(VEHICLE_FILE)]
    env = dict(os.environ, LV_AEROELASTIC_EXECUTOR='events')
    with tempfile.TemporaryDirectory() as tmp:
        if BUFFET_FILE.exists():
            buffet_on = node + ['--params-file', str(BUFFET_FILE)]
            buffet_off = node + ['--params-file', str(without_buffet(
                BUFFET_FILE, Path(tmp) / 'no_buffet.yaml'))]
        else:
            buffet_off = node + ['--params-file', VEHICLE]
            buffet_on = buffet_off + list(BUFFET_ARGS)
        cases = {'bare_vehicle': bare,
                 'node_vehicle': node + ['-p', f'vehicle:={VEHICLE_FILE}'],
                 'node_buffet_off': buffet_off, 'node_buffet_on': buffet_on}
        runs = alternate('vehicle', cases, args, listener, env)
    result = {}
    for name, samples in runs.items():
        cpu = [s['cpu_share_of_one_core'] for s in samples]
        result[name] = {'cpu_share_of_one_core': round(float(np.median(cpu)), 3),
                        'cpu_runs': cpu,
                        'received_share': round(float(np.median(
                            [s['received_share'] for s in samples])), 3)}

    def ratio(a, b):
        return round(result[a]['cpu_share_of_one_core'] / result[b]['cpu_share_of_one_core'],
                     3)
    result['vehicle_over_bare'] = ratio('node_vehicle', 'bare_vehicle')
    result['vehicle_target'] = 1.3
    result['buffet_on_over_off'] = ratio('node_buffet_on', 'node_buffet_off')
    result['buffet_target'] = 1.10
    return result


def bench_schedule(args, listener) -> dict:
    """
    CPU of the 1 kHz node flying a scheduled vehicle against the same vehicle unscheduled.

    ``ascent_example.yaml`` (two modes, an engine, an IMU at 400 Hz; its schedule updates at
    100 Hz) against the same file without its ``schedule:`` section (target: at most 1.10
    times, docs/model.md 11). Runs alternate, ``args.repeats`` of each, ``args.seconds``
    each; the ratio is of the medians.
    """
    import yaml
    node = [sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args']
    env = dict(os.environ, LV_AEROELASTIC_EXECUTOR='events')
    with tempfile.TemporaryDirectory() as tmp:
        data = yaml.safe_load(ASCENT_FILE.read_text())
        data.pop('schedule')
        plain = Path(tmp) / 'ascent_unscheduled.yaml'
        plain.write_text(yaml.safe_dump(data))
        cases = {'scheduled': node + ['-p', f'vehicle:={ASCENT_FILE}'],
                 'unscheduled': node + ['-p', f'vehicle:={plain}']}
        runs = alternate('schedule', cases, args, listener, env)
    result = {name: {'cpu_share_of_one_core': round(float(np.median(
        [s['cpu_share_of_one_core'] for s in samples])), 3),
        'cpu_runs': [s['cpu_share_of_one_core'] for s in samples]}
        for name, samples in runs.items()}
    result['scheduled_over_unscheduled'] = round(
        result['scheduled']['cpu_share_of_one_core']
        / result['unscheduled']['cpu_share_of_one_core'], 3)
    result['target'] = 1.10
    return result


# --- the Foxglove live view (a section of its own) -------------------------------------------
FOXGLOVE_CLIENT = ROOT / 'test' / 'foxglove_client'


def bench_foxglove(args, listener) -> dict:
    """
    CPU of the default-vehicle node at 1 kHz: live view off, on with no client, on with one.

    With one client twice: at the default ``foxglove_rate_hz`` (100 per topic) and with every
    message served (0). The client is test/foxglove_client/client.mjs (Node.js; ``npm ci``
    there first), which subscribes to every channel and decodes every message. On a loaded
    machine late ticks coalesce (fewer ticks, less CPU), so the figure compared is CPU per
    tick (the node's ``ticks`` counter in /diagnostics), the configurations interleaved
    ``--repeats`` times, medians. Target: one client <= 1.3x no client.
    """
    import shutil
    import socket
    if shutil.which('node') is None or not (FOXGLOVE_CLIENT / 'node_modules').is_dir():
        return {'skipped': 'needs node and `npm ci` in test/foxglove_client'}

    def free_port() -> int:
        with socket.socket() as s:
            s.bind(('127.0.0.1', 0))
            return s.getsockname()[1]
    base = [sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args', '--params-file',
            VEHICLE]
    configs = (('off', (), False), ('served_no_client', (), False),
               ('served_one_client', (), True),
               ('served_one_client_every_message', ('-p', 'foxglove_rate_hz:=0.0'), True))
    samples = {name: [] for name, _, _ in configs}
    for repeat in range(args.repeats):
        for name, extra, client in configs:
            port = free_port()
            cmd = base + (['-p', f'foxglove_port:={port}', *extra] if name != 'off' else [])
            print(f'[bench] foxglove {name} ({args.seconds:g} s, {repeat + 1}/{args.repeats})'
                  ' ...', flush=True)
            samples[name].append(measure_served(cmd, listener, args.seconds,
                                                port if client else None))
            print(json.dumps(samples[name][-1]), flush=True)
    runs = {name: {key: float(np.median([run[key] for run in runs]))
                   for key in runs[0]} for name, runs in samples.items()}
    per_tick = {name: run['cpu_us_per_tick'] for name, run in runs.items()}
    runs['client_over_no_client'] = round(
        per_tick['served_one_client'] / per_tick['served_no_client'], 3)
    runs['client_over_off'] = round(per_tick['served_one_client'] / per_tick['off'], 3)
    runs['every_message_over_no_client'] = round(
        per_tick['served_one_client_every_message'] / per_tick['served_no_client'], 3)
    runs['target_client_over_no_client'] = 1.3
    runs['per_message_served'] = cost_per_message_served()
    return runs


def cost_per_message_served(messages: int = 30000) -> dict:
    """
    CPU per message of the live view in one process (serialize + log, the SDK's threads too).

    A JointState serialized and logged on a channel one client subscribes, against the same
    loop with nothing subscribed; the process's CPU (all threads), so the figure holds what
    the SDK's own threads spend writing the frames. Independent of the machine's load, where
    the node's CPU ratios above are not quite.
    """
    import foxglove
    from foxglove import Channel, Schema
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from lv_aeroelastic.storage import msgdefs
    context = foxglove.Context()
    server = foxglove.start_server(port=0, context=context)
    schema = Schema(name='sensor_msgs/msg/JointState', encoding='ros2msg',
                    data=msgdefs.definition('sensor_msgs/msg/JointState').encode())
    channel = Channel('/bending_mode', schema=schema, message_encoding='cdr',
                      context=context).base
    msg = JointState(name=['bending_mode'], position=[1.0], velocity=[0.0], effort=[0.0])

    def loop() -> float:
        c0 = time.process_time()
        for i in range(messages):
            channel.log(serialize_message(msg), i)
            if i % 20 == 0:
                time.sleep(0.001)  # paced, as a node's ticks are
        return (time.process_time() - c0) / messages * 1e6
    try:
        idle = loop()
        plan = {'url': f'ws://127.0.0.1:{server.port}', 'waitTopics': [],
                'timeoutMs': 120000, 'steps': [{'op': 'sleep', 'ms': 100000}]}
        client = subprocess.Popen(['node', str(FOXGLOVE_CLIENT / 'client.mjs'),
                                   json.dumps(plan)], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            deadline = time.monotonic() + 30
            while not channel.has_sinks() and time.monotonic() < deadline:
                time.sleep(0.05)
            served = loop()
        finally:
            client.kill()
            client.wait()
    finally:
        server.stop()
    return {'cpu_us_no_client': round(idle, 2), 'cpu_us_one_client': round(served, 2),
            'cpu_us_per_message_served': round(served - idle, 2)}


def measure_served(cmd, listener, seconds, port) -> dict:
    """
    CPU share and CPU per tick of ``cmd``, with a Foxglove client subscribed when ``port``.

    The window runs from one /diagnostics message to another (1 Hz), the CPU read as each
    arrives, so the node's own tick counter covers the same interval.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from ros_helpers import stop
    listener.messages.pop('/diagnostics', None)
    sub = listener.listen(DiagnosticArray, '/diagnostics')
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)
    client = None

    def next_diagnostics(timeout=30.0):
        count = len(listener.got('/diagnostics'))
        deadline = time.monotonic() + timeout
        while len(listener.got('/diagnostics')) == count:
            assert time.monotonic() < deadline, 'no /diagnostics'
            time.sleep(0.002)
        t, msg = listener.got('/diagnostics')[-1]
        ticks = int({kv.key: kv.value for kv in msg.status[0].values}['ticks'])
        return t, cpu_seconds(proc.pid), ticks, cpu_seconds(client.pid) if client else 0.0
    try:
        next_diagnostics()
        if port is not None:
            plan = {'url': f'ws://127.0.0.1:{port}', 'waitTopics': ['/displacement'],
                    'timeoutMs': int((seconds + 40) * 1000),
                    'steps': [{'op': 'sleep', 'ms': int((seconds + 20) * 1000)}]}
            client = subprocess.Popen(['node', str(FOXGLOVE_CLIENT / 'client.mjs'),
                                       json.dumps(plan)], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(2.0)
        t0, c0, k0, d0 = next_diagnostics()
        time.sleep(seconds - 0.5)
        t1, c1, k1, d1 = next_diagnostics()
        assert client is None or client.poll() is None, 'the client left early'
    finally:
        if client is not None:
            stop(client)
        stop(proc)
        listener.node.destroy_subscription(sub)
    out = {'cpu_share_of_one_core': round((c1 - c0) / (t1 - t0), 3),
           'ticks_per_s': round((k1 - k0) / (t1 - t0), 1),
           'cpu_us_per_tick': round((c1 - c0) / max(k1 - k0, 1) * 1e6, 2)}
    if client is not None:
        out['client_cpu_share'] = round((d1 - d0) / (t1 - t0), 3)
    return out


# --- timing that the tests check by rule, measured here -------------------------------------

def bench_replay(listener, rate: float = 4.0, clock_hz: float = 250.0) -> dict:
    """
    flight_replay's /clock against wall time, before and after ``rate`` := 2 ``rate`` live.

    An 8 s flight at 10 Hz with /clock at ``clock_hz``; the rate is doubled once /clock has
    run 2.5 s of flight. The slopes are fitted to /clock against its arrival times at this
    listener (0.5 s after the start, and from 20 ms after the change's answer); the baseline
    is the rate asked for, so the ratios are 1 when the replay keeps time. ``meet_s`` is how
    far apart (flight s) the two fitted lines are at the change (0: no jump).
    """
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from ros_helpers import start, stop
    from rosgraph_msgs.msg import Clock
    sub = listener.listen(Clock, '/clock', 1000)
    with tempfile.TemporaryDirectory() as tmp:
        flight = Path(tmp) / 'flight.csv'
        flight.write_text('time_s,mach,aoa_deg\n' + ''.join(
            f'{k / 10:.2f},{0.86 + 1e-3 * k:.3f},0.5\n' for k in range(81)))
        replay = start('lv_aeroelastic.ros.replay', '-p', f'flight:={flight}', '-p',
                       f'rate:={rate}', '-p', 'publish_clock:=true', '-p',
                       f'clock_rate_hz:={clock_hz}', '-p', 'wait_for_subscriber_s:=0.0')
        client = listener.node.create_client(SetParameters, 'flight_replay/set_parameters')
        try:
            assert client.wait_for_service(timeout_sec=30.0), 'no replay'
            assert listener.wait_for('/clock', 1, timeout=30), 'no /clock'

            def flight_s():
                heard = listener.got('/clock')
                c0, c1 = heard[0][1].clock, heard[-1][1].clock
                return (c1.sec - c0.sec) + (c1.nanosec - c0.nanosec) * 1e-9
            while flight_s() < 2.5:
                time.sleep(0.005)
            request = SetParameters.Request(parameters=[Parameter(
                name='rate', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                  double_value=2 * rate))])
            sent = time.monotonic()
            future = client.call_async(request)
            while not future.done():
                time.sleep(0.001)
            answered = time.monotonic()
            replay.wait(timeout=60)
        finally:
            stop(replay)
            listener.node.destroy_subscription(sub)
    heard = listener.got('/clock')
    wall = np.array([t for t, _ in heard])
    clock = np.array([m.clock.sec + m.clock.nanosec * 1e-9 for _, m in heard])
    clock -= clock[0]
    before = (wall > wall[0] + 0.5) & (wall < sent)
    after = wall > answered + 0.02
    slope_before, at_before = np.polyfit(wall[before] - sent, clock[before], 1)
    slope_after, at_after = np.polyfit(wall[after] - sent, clock[after], 1)
    return {'rate_before': rate, 'rate_after': 2 * rate,
            'slope_over_rate_before': round(float(slope_before) / rate, 4),
            'slope_over_rate_after': round(float(slope_after) / (2 * rate), 4),
            'after_over_before': round(float(slope_after / slope_before), 4),
            'meet_s': round(float(at_after - at_before), 4),
            'change_response_ms': round((answered - sent) * 1e3, 2)}


def bench_recording(args, listener) -> dict:
    """
    Measure the 1 kHz node's ticks per second and the bag writer's backlog, recording or not.

    ``args.seconds`` each, alternating, ``args.repeats`` times, counted from /diagnostics
    (ticks, tick_overruns, recording_backlog, recording_dropped) over the wall time between
    the first and the last one heard; the ratio is recording over not recording (1: the
    recording costs the loop nothing), and the backlog's largest value is in messages.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from ros_helpers import start, stop

    def one(extra) -> dict:
        listener.messages.pop('/diagnostics', None)
        sub = listener.listen(DiagnosticArray, '/diagnostics')
        node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, *extra)
        try:
            assert listener.wait_for('/diagnostics', 2, timeout=60), 'no diagnostics'
            time.sleep(args.seconds)
        finally:
            stop(node)
            listener.node.destroy_subscription(sub)
        heard = listener.got('/diagnostics')[1:]
        kv = [{v.key: v.value for v in m.status[0].values} for _, m in heard]
        span = heard[-1][0] - heard[0][0]
        ticks = int(kv[-1]['ticks']) - int(kv[0]['ticks'])
        return {'ticks_per_s': round(ticks / span, 1),
                'overruns': int(kv[-1]['tick_overruns']) - int(kv[0]['tick_overruns']),
                'max_backlog': max((int(k.get('recording_backlog', 0)) for k in kv),
                                   default=0),
                'dropped': int(kv[-1].get('recording_dropped', 0))}
    runs = {'plain': [], 'recording': []}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for name in runs:
                print(f'[bench] recording {name} ({args.seconds:g} s, {repeat + 1}/'
                      f'{args.repeats}) ...', flush=True)
                extra = ['-p', f'record_path:={tmp}/rec{repeat}'] if name == 'recording' \
                    else []
                runs[name].append(one(extra))
                print(json.dumps(runs[name][-1]), flush=True)
    result = {name: {'ticks_per_s': float(np.median([r['ticks_per_s'] for r in rs])),
                     'overruns': [r['overruns'] for r in rs],
                     'max_backlog': max(r['max_backlog'] for r in rs),
                     'dropped': sum(r['dropped'] for r in rs)} for name, rs in runs.items()}
    result['recording_over_plain_ticks'] = round(
        result['recording']['ticks_per_s'] / result['plain']['ticks_per_s'], 3)
    return result


if __name__ == '__main__':
    sys.exit(main())
