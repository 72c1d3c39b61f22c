# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Dispersion sweeps (docs/sweeps.md), as a user runs them.

Spec, seeds, engines (local processes, a real Dask cluster), Parquet results, summary, rerun
of one case, Ctrl-C, and the paper's Fig. 10.

The sweeps are small (tens of cases of a short 3 g pass) so the file runs in well under 90 s on
two shared cores; what they check does not depend on the number of cases.
"""

import contextlib
import io
import json
import math
import os
from pathlib import Path
import re
import signal
import socket
import subprocess
import sys
import threading
import time

from lv_aeroelastic.core import analytic
from lv_aeroelastic.core.case import ANSWERS, simulate_case
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep.engine import batch_module, run_sweep
from lv_aeroelastic.sweep.results import read_table
from lv_aeroelastic.sweep.spec import SweepSpec
import numpy as np
import pyarrow.parquet as pq
import pytest

CONFIG = config_dir()

# a short pass (3 g: about 1 s in the regime) with every kind of distribution; about 7 % of
# the draws of critical_deflection are negative (refused: failing cases), and |aoa| > 4 deg
# for about a fifth of the cases (the regime is never entered: null answers)
SMALL = f"""
cases: 60
seed: 7
base: {{params: {CONFIG / 'paper_example.yaml'}, set: {{rate_hz: 200.0}}}}
flight: {{mach_start: 0.84, mach_end: 0.97, acceleration_g: 3.0, speed_of_sound_mps: 304.8,
          aoa_deg: 0.5}}
after_exit_s: 0.3
dispersions:
  frequency_hz: {{uniform: [1.0, 2.0]}}
  damping_ratio: {{loguniform: [0.005, 0.03]}}
  critical_deflection: {{normal: [0.25, 0.2]}}
  initial_displacement: {{normal: [1.0, 0.2]}}
  flight.acceleration_g: {{truncnormal: [3.0, 0.5, 2.0, 4.0]}}
  flight.aoa_deg: {{normal: [0.5, 3.0]}}
  flow_lag_s: {{grid: [0.005, 0.01, 0.02]}}
levels: {{peak_in_regime: [0.8, 1.0]}}
"""


def _main_cli_has_sweep() -> bool:
    """Whether ``python -m lv_aeroelastic sweep`` exists yet (the lead wires it in cli.py)."""
    from lv_aeroelastic.cli import build_parser
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            build_parser().parse_args(['sweep', 'x', '--out', 'y'])
    except SystemExit:
        return False
    return True


SWEEP_CMD = ([sys.executable, '-m', 'lv_aeroelastic', 'sweep'] if _main_cli_has_sweep()
             else [sys.executable, '-m', 'lv_aeroelastic.sweep.cli'])


def sweep_cli(*args, check=True, timeout=120):
    proc = subprocess.run([*SWEEP_CMD, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def rows(folder):
    return read_table(folder).to_pylist()


@pytest.fixture(scope='module')
def small(tmp_path_factory):
    """Sweep the small spec with the scalar path locally on 1 and 2 workers (CLI)."""
    root = tmp_path_factory.mktemp('sweep')
    spec = root / 'small.yaml'
    spec.write_text(SMALL)
    out1, out2 = root / 'one', root / 'two'
    first = sweep_cli(spec, '--out', out1, '--workers', 1, '--solver', 'scalar')
    sweep_cli(spec, '--out', out2, '--workers', 2, '--solver', 'scalar')
    return {'spec': spec, 'one': out1, 'two': out2, 'stdout': json.loads(first.stdout),
            'stderr': first.stderr, 'root': root}


def test_one_and_two_workers_give_the_same_table(small):
    """Same rows whatever the workers; pandas and polars read the file; rows sorted by case."""
    import pandas
    import polars
    one, two = read_table(small['one']), read_table(small['two'])
    assert one.equals(two)
    assert one.column('case').to_pylist() == list(range(60))
    expected = ['case', 'sweep_seed', 'buffet_seed', 'frequency_hz', 'damping_ratio',
                'critical_deflection', 'initial_displacement', 'flight.acceleration_g',
                'flight.aoa_deg', 'flow_lag_s', *ANSWERS, 'status', 'solver', 'scalar_reason']
    assert one.column_names == expected
    frame = pandas.read_parquet(small['one'] / 'cases.parquet')
    assert list(frame.columns) == expected and frame['case'].tolist() == list(range(60))
    peaks = one.column('peak_in_regime').to_pylist()
    assert np.array_equal(frame['peak_in_regime'].to_numpy(float),
                          np.array(peaks, dtype=float), equal_nan=True)
    pl = polars.read_parquet(small['two'] / 'cases.parquet')
    assert pl.columns == expected and pl['peak_in_regime'].to_list() == peaks
    # one row group per finished chunk (written incrementally), 16 cases per chunk here
    assert pq.ParquetFile(small['one'] / 'cases.parquet').num_row_groups == 4
    assert small['stdout']['done'] == 60 and small['stdout']['workers'] == 1
    assert '60/60' in small['stderr']  # the tqdm bar


def test_a_case_is_the_same_whatever_the_number_of_cases(small, tmp_path):
    """Case k depends on (seed, k) only: a 30-case sweep on 2 workers is the 60-case one's head."""
    spec = SweepSpec.from_file(small['spec'], cases=30)
    run_sweep(spec, tmp_path, workers=2, solver='scalar', progress=False, plot=False)
    assert rows(tmp_path) == rows(small['one'])[:30]
    other = SweepSpec.from_file(small['spec'], seed=8)
    assert other.case(3).values != spec.case(3).values


def test_failing_cases_are_recorded_and_do_not_stop_the_sweep(small):
    """Refused draws give the error as status (with name, value and range); the rest run."""
    table = rows(small['one'])
    failed = [r for r in table if r['status'] != 'ok']
    assert 1 <= len(failed) <= 12
    for r in failed:
        assert r['critical_deflection'] < 0.0
        assert re.match(r'critical_deflection = -[\d.e-]+ is outside the allowed range \[0, 100\]',
                        r['status'])
        assert all(r[name] is None for name in ANSWERS) and r['solver'] is None
    ok = [r for r in table if r['status'] == 'ok']
    assert len(ok) + len(failed) == 60
    never = [r for r in ok if abs(r['flight.aoa_deg']) > 4.0]
    assert never, 'some cases should fly outside the angle-of-attack band'
    for r in never:
        assert r['time_in_regime_s'] == 0.0 and r['peak_in_regime'] is None
    entered = [r for r in ok if abs(r['flight.aoa_deg']) <= 4.0]
    for r in entered:
        assert 0.5 < r['time_in_regime_s'] < 2.0
        assert r['peak_in_regime'] >= r['amplitude_at_exit'] > 0.0
        if r['limit_cycle'] is None:  # z_cr > f dt / zeta: no limit cycle (Eq. 26)
            assert r['critical_deflection'] > r['frequency_hz'] * r['flow_lag_s'] / r[
                'damping_ratio'] and r['peak_over_limit_cycle'] is None
        else:
            assert r['peak_over_limit_cycle'] == pytest.approx(
                r['peak_in_regime'] / r['limit_cycle'])


def test_summary_json(small):
    """Counts, percentiles in order, exceedances equal to the table's own fractions."""
    summary = json.loads((small['one'] / 'summary.json').read_text())
    table = rows(small['one'])
    ok = [r for r in table if r['status'] == 'ok']
    assert summary['ok'] == len(ok) and summary['failed'] == 60 - len(ok)
    assert summary['done'] == 60 and summary['interrupted'] is False
    assert [f['case'] for f in summary['failed_cases']] == [
        r['case'] for r in table if r['status'] != 'ok']
    peak = summary['answers']['peak_in_regime']
    values = np.array([r['peak_in_regime'] for r in ok if r['peak_in_regime'] is not None])
    assert peak['count'] == values.size
    assert peak['p50'] <= peak['p90'] <= peak['p99'] <= peak['p99.87'] <= peak['max']
    assert peak['max'] == values.max() and peak['p50'] == pytest.approx(np.median(values))
    assert summary['exceedance']['peak_in_regime']['0.8'] == pytest.approx(
        (values > 0.8).mean())
    ratio = np.array([r['peak_over_limit_cycle'] for r in ok
                      if r['peak_over_limit_cycle'] is not None])
    assert summary['exceedance']['peak_over_limit_cycle']['0.5'] == pytest.approx(
        (ratio > 0.5).mean())  # the default levels stay
    assert (small['one'] / 'sweep.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    resolved = SweepSpec.from_file(small['one'] / 'spec.yaml')
    assert resolved.case(11).values == SweepSpec.from_file(small['spec']).case(11).values


def test_distributions_seeds_and_grids():
    """Draws within their bounds and of the right law; grids cycle through their product."""
    spec = SweepSpec({
        'cases': 4000, 'seed': 3,
        'dispersions': {
            'frequency_hz': {'uniform': [1.0, 3.0]},
            'damping_ratio': {'loguniform': [0.005, 0.03]},
            'initial_displacement': {'normal': [1.0, 0.2]},
            'flight.acceleration_g': {'truncnormal': [1.0, 0.2, 0.6, 1.6]},
            'flight.aoa_deg': {'truncnormal': [0.0, 1.0, 3.0, 3.5]},   # far in a tail
            'flow_lag_s': {'grid': [0.005, 0.01, 0.02]},
            'model': {'grid': ['nonlinear', 'linearized']},
        }})
    cases = [spec.case(k) for k in range(4000)]
    v = {name: np.array([c.values[name] for c in cases]) for name in cases[0].values}
    # 4000 draws: the sample mean of a uniform on [1, 3] has sd 0.577 / 63 = 0.009
    assert v['frequency_hz'].min() >= 1.0 and v['frequency_hz'].max() <= 3.0
    assert v['frequency_hz'].mean() == pytest.approx(2.0, abs=0.04)
    logs = np.log(v['damping_ratio'])
    assert logs.min() >= math.log(0.005) and logs.max() <= math.log(0.03)
    assert logs.mean() == pytest.approx(0.5 * (math.log(0.005) + math.log(0.03)), abs=0.04)
    assert v['initial_displacement'].std() == pytest.approx(0.2, rel=0.05)
    a = v['flight.acceleration_g']
    assert a.min() >= 0.6 and a.max() <= 1.6 and a.mean() == pytest.approx(1.0, abs=0.02)
    tail = v['flight.aoa_deg']
    assert tail.min() >= 3.0 and tail.max() <= 3.5 and tail.mean() < 3.3  # piles up near 3
    # grids: the first listed varies fastest, the product cycles every 6 cases
    assert [c.values['flow_lag_s'] for c in cases[:7]] == [0.005, 0.01, 0.02] * 2 + [0.005]
    assert [c.values['model'] for c in cases[:7]] == ['nonlinear'] * 3 + ['linearized'] * 3 + [
        'nonlinear']
    # a case is keyed by (seed, k): rebuilding it alone, or in another sweep size, is the same
    again = SweepSpec({**spec.resolved(), 'cases': 10})
    assert again.case(2500).values == cases[2500].values
    seeds = [c.buffet_seed for c in cases]
    assert len(set(seeds)) == 4000 and min(seeds) >= 0 and max(seeds) < 2 ** 53
    assert cases[5].params.buffet_seed == cases[5].buffet_seed


@pytest.mark.parametrize('dispersions,needle', [
    ({'no_such_value': {'uniform': [0, 1]}}, "'no_such_value' is not a parameter"),
    ({'flight.speed': {'uniform': [0, 1]}}, "unknown flight key 'speed'"),
    ({'modes.0.frequency_hz': {'uniform': [1, 2]}}, 'needs base: {vehicle: FILE}'),
    ({'frequency_hz': {'gaussian': [1, 2]}}, "unknown distribution 'gaussian'"),
    ({'frequency_hz': {'uniform': [3, 1]}}, 'low 3 must not exceed high 1'),
    ({'frequency_hz': {'truncnormal': [1, 0.1, 2]}}, 'expected a list of 4 numbers'),
    ({'model': {'uniform': [0, 1]}}, 'model takes str values'),
])
def test_bad_spec_names_the_key(dispersions, needle):
    with pytest.raises(ParameterError, match=re.escape(needle)):
        SweepSpec({'cases': 3, 'dispersions': dispersions})


def test_vehicle_paths_are_checked_against_the_vehicle():
    """Dotted paths resolve in the vehicle mapping; a key the vehicle file refuses is named."""
    base = {'vehicle': str(CONFIG / 'vehicles' / 'two_mode_example.yaml')}
    spec = SweepSpec({'cases': 2, 'base': base, 'dispersions': {
        'modes.0.frequency_hz': {'uniform': [1.5, 2.5]},
        'modes.bending_2.damping_ratio': {'uniform': [0.005, 0.02]},
        'flow.flow_lag_s': {'grid': [0.01, 0.02]}}})
    case = spec.case(1)
    assert case.error is None and case.vehicle.flow_lag_s == 0.02
    assert 1.5 <= case.vehicle.modes[0].frequency_hz <= 2.5
    with pytest.raises(ParameterError, match='modes.0.no_such'):
        SweepSpec({'cases': 2, 'base': base,
                   'dispersions': {'modes.0.no_such': {'uniform': [0, 1]}}})


def test_cli_error_is_one_line(tmp_path):
    spec = tmp_path / 'bad.yaml'
    spec.write_text('cases: 5\ndispersions: {damping: {uniform: [0, 1]}}\n')
    proc = sweep_cli(spec, '--out', tmp_path / 'out', check=False)
    assert proc.returncode == 2
    assert "'damping' is not a parameter" in proc.stderr and 'Traceback' not in proc.stderr


def test_no_plot_writes_the_table_and_summary_only(small, tmp_path):
    out = tmp_path / 'quiet'
    sweep_cli(small['spec'], '--out', out, '--workers', 1, '--solver', 'scalar', '--no-plot',
              '--no-progress')
    assert not (out / 'sweep.png').exists()
    assert rows(out) == rows(small['one'])
    assert json.loads((out / 'summary.json').read_text())['done'] == len(rows(out))


def test_rerun_reproduces_the_row(small, tmp_path):
    """``sweep rerun`` writes the case's bag and CSV; its answers equal the row exactly."""
    from lv_aeroelastic.storage.runfiles import read_run
    table = rows(small['one'])
    row = next(r for r in table if r['status'] == 'ok' and r['peak_in_regime'] is not None)
    proc = sweep_cli('rerun', small['one'], row['case'], '--out', tmp_path / 'bag',
                     '--csv', tmp_path / 'case.csv')
    result = json.loads(proc.stdout)
    for name in ANSWERS:
        assert result[name] == row[name], name  # the scalar path: bit for bit
    assert result['matches_row'] is True and result['status'] == 'ok'
    run = read_run(result['bag'])
    csv = read_run(tmp_path / 'case.csv')
    assert run.time_s.size == csv.time_s.size > 100
    active = run.regime_active.astype(bool)
    # samples (200 Hz) never exceed the exact peak, and come within the sampling of it
    peak_samples = np.abs(run.displacement[active]).max()
    assert peak_samples <= row['peak_in_regime'] + 1e-9
    assert peak_samples > 0.95 * row['peak_in_regime']
    proc = sweep_cli('rerun', small['one'], 60, '--out', tmp_path / 'x', check=False)
    assert proc.returncode == 2 and 'outside' in proc.stderr


@pytest.mark.skipif(batch_module() is None, reason='no batch kernel (lv_aeroelastic.sweep.batch)')
def test_batch_rows_agree_with_the_scalar_path(small, tmp_path):
    """
    The batch kernel's rows equal the scalar path's to 1e-9, and rerun says so.

    Same events, same closed form: only the root finding and summation order differ, so the
    answers agree to round-off, far inside 1e-9.
    """
    spec = SweepSpec.from_file(small['spec'])
    run_sweep(spec, tmp_path, workers=1, solver='auto', progress=False, plot=False)
    batch, scalar = rows(tmp_path), rows(small['one'])
    assert [r['solver'] for r in batch if r['status'] == 'ok'] == ['batch'] * sum(
        r['status'] == 'ok' for r in scalar)
    for b, s in zip(batch, scalar):
        assert b['status'] == s['status']
        for name in ANSWERS:
            if s[name] is None:
                assert b[name] is None, (b['case'], name)
            else:
                assert b[name] == pytest.approx(s[name], rel=1e-9, abs=1e-12), (b['case'], name)
    row = next(r for r in batch if r['solver'] == 'batch' and r['peak_in_regime'])
    result = json.loads(sweep_cli('rerun', tmp_path, row['case'], '--out',
                                  tmp_path / 'bag').stdout)
    assert result['matches_row'] is True


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _start(*cmd) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=os.environ.copy(), start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_dask_cluster_gives_the_local_table(small, tmp_path):
    """A real ``dask scheduler`` and ``dask worker`` (2 processes) on loopback, as a user runs."""
    from dask.distributed import Client
    dask = str(Path(sys.executable).parent / 'dask')
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    scheduler = _start(dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                       '--no-dashboard')
    workers = None
    try:
        workers = _start(dask, 'worker', address, '--nworkers', '2', '--nthreads', '1',
                         '--no-dashboard', '--host', '127.0.0.1',
                         '--local-directory', str(tmp_path / 'dask'))
        with Client(address, timeout='30s') as client:
            client.wait_for_workers(2, timeout=60)
        proc = sweep_cli(small['spec'], '--out', tmp_path / 'out', '--scheduler', address,
                         '--solver', 'scalar')
        assert json.loads(proc.stdout)['engine'] == 'dask'
        assert read_table(tmp_path / 'out').equals(read_table(small['one']))
    finally:
        if workers is not None:
            _stop(workers)
        _stop(scheduler)


def test_ctrl_c_keeps_the_finished_cases(tmp_path):
    """SIGINT mid-sweep: exit 130, a valid Parquet file of the finished chunks, still sorted."""
    spec = tmp_path / 'long.yaml'
    spec.write_text(SMALL.replace('cases: 60', 'cases: 3000'))
    proc = subprocess.Popen([*SWEEP_CMD, str(spec), '--out', str(tmp_path / 'out'),
                             '--workers', '2', '--solver', 'scalar'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []

    def read_progress():
        for chunk in iter(lambda: proc.stderr.read(1), ''):
            seen.append(chunk)
    reader = threading.Thread(target=read_progress, daemon=True)
    reader.start()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        done = [int(n) for n in re.findall(r'(\d+)/3000', ''.join(seen))]
        if done and max(done) >= 200:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    reader.join(timeout=5)
    assert proc.returncode == 130, ''.join(seen)[-2000:]
    assert json.loads(out)['interrupted'] is True
    cases = read_table(tmp_path / 'out').column('case').to_pylist()
    assert 200 <= len(cases) < 3000
    assert cases == sorted(set(cases)) and len(cases) % 94 == 0  # chunks of 94 cases
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['interrupted'] is True and summary['done'] == len(cases)


def test_fig10(tmp_path):
    """
    Fig. 10 from exact rest: f = 3 Hz, zeta = 3 % reaches about 90 % of the limit cycle in 4 s.

    Depends on the degenerate exact-rest rule of docs/model.md section 2 (z_cr = 0, z_ic = 0:
    the mode must leave rest), which the solver implements. Measured: the exact peak over
    [0, 4 s] is 0.973 of Eq. (30)'s limit cycle and 0.927 of the converged simulated one
    (2.099 = 1.05 r_lc, the harmonic approximation's error, cf. 4.15 against 3.97 for the
    paper's mode), Eq. (47) gives 0.896. Normalized by the simulated limit cycle only the
    transient's error of the multiple-scales envelope remains; docs/model.md section 6 reports
    exact peaks up to 5.7 % above it, so the check is |0.927 - 0.896| < 0.05. An independent
    integration (DOP853 with events, test/reference_solution.py) must give the same peak and the
    same converged limit cycle (the mean |z| peak over 30-40 s): sampling at 0.1 ms misses a
    peak by at most (w_e dt / 2)^2 / 2 < 1e-6 relative, and the converged value is taken from
    it, not from a figure written into the test.
    """
    from reference_solution import reference_trajectory
    spec = SweepSpec.from_file(CONFIG / 'sweeps' / 'fig10.yaml')
    run_sweep(spec, tmp_path, workers=1, progress=False)
    table = rows(tmp_path)
    assert [(r['frequency_hz'], r['damping_ratio']) for r in table] == [
        (f, z) for z in (0.01, 0.02, 0.03) for f in (1.0, 2.0, 3.0)]
    assert all(r['status'] == 'ok' and r['time_in_regime_s'] == 4.0 for r in table)
    row = table[-1]
    eq47 = float(analytic.initial_growth(4.0, 3.0, 0.03, 0.01)) / row['limit_cycle']
    assert eq47 == pytest.approx(0.896, abs=1e-3)
    params = make_parameters({'frequency_hz': 3.0, 'damping_ratio': 0.03, 'flow_lag_s': 0.01,
                              'critical_deflection': 0.0, 'initial_displacement': 0.0,
                              'initial_velocity': 0.0})
    long_run = simulate_case(params, {'mach_start': 0.9, 'acceleration_g': 0.0,
                                      'duration_s': 40.0, 'aoa_deg': 0.0}, 0.0)
    peaks = np.array(long_run.simulation.solver.peaks, dtype=float)
    converged = np.abs(peaks[peaks[:, 0] > 30.0, 1]).mean()
    # the converged value from the independent integration, its |z| peaks over 30-40 s
    late = np.arange(30.0, 40.0, 1e-4)
    _, z_late = reference_trajectory(3.0, 0.03, 0.01, 0.0, 0.0, t_end=40.0, times=late)
    a = np.abs(z_late)
    ref_peaks = a[1:-1][(a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])]
    assert ref_peaks.size > 50
    assert converged == pytest.approx(ref_peaks.mean(), rel=1e-5)
    assert abs(row['peak_in_regime'] / converged - eq47) < 0.05
    times = np.arange(0.0, 4.0 + 1e-12, 1e-4)
    _, z_ref = reference_trajectory(3.0, 0.03, 0.01, 0.0, 0.0, t_end=4.0, times=times)
    assert np.abs(z_ref).max() == pytest.approx(row['peak_in_regime'], rel=1e-5)
    assert (tmp_path / 'sweep.png').stat().st_size > 10000


def test_vehicle_sweep_reports_sensor_peaks_and_reruns(tmp_path):
    """A vehicle spec: dotted dispersions, a peak rate per sensor, rerun equal to its row."""
    import pandas as pd
    spec = tmp_path / 'vehicle.yaml'
    spec.write_text(
        'cases: 6\nseed: 5\n'
        f"base: {{vehicle: {config_dir() / 'vehicles' / 'two_mode_example.yaml'}}}\n"
        'flight: {mach_start: 0.8, mach_end: 1.0, acceleration_g: 1.5}\n'
        'after_exit_s: 0.5\n'
        'dispersions:\n'
        '  modes.bending_1.frequency_hz: {uniform: [1.6, 2.0]}\n'
        '  flow.flow_lag_s: {grid: [0.008, 0.012]}\n')
    out = tmp_path / 'out'
    subprocess.run([sys.executable, '-m', 'lv_aeroelastic', 'sweep', str(spec), '--out',
                    str(out), '--workers', '1', '--no-progress'], check=True,
                   capture_output=True, timeout=300)
    table = pd.read_parquet(out / 'cases.parquet')
    assert (table['status'] == 'ok').all()
    for name in ('imu_fwd', 'imu_aft'):
        assert (table[f'peak_{name}_rate_rad_s'] > 0.0).all()
    assert table['modes.bending_1.frequency_hz'].between(1.6, 2.0).all()
    rerun = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', 'sweep', 'rerun', str(out),
                            '2', '--out', str(tmp_path / 'bag')], capture_output=True,
                           text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert json.loads(rerun.stdout)['matches_row'] is True
