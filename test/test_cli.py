# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The offline command line, run as a user runs it (a subprocess)."""

import csv
import json
import os
from pathlib import Path
import subprocess
import sys

from lv_aeroelastic.resources import config_dir
import pytest
from ros_helpers import ROOT, run_cli

CONFIG = config_dir()
REST = ['--set', 'critical_deflection=0', '--set', 'initial_displacement=0',
        '--set', 'initial_velocity=0']


def test_simulate_csv_and_summary(tmp_path):
    out = tmp_path / 'run.csv'
    proc = run_cli('simulate', '--params', str(CONFIG / 'paper_example.yaml'), '--duration', '10',
                   '--rate', '200', '--csv', str(out))
    summary = json.loads(proc.stdout)
    assert summary['samples'] == 2001
    with open(out) as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ['time_s', 'displacement', 'velocity', 'force', 'envelope', 'amplitude',
                       'regime_active']
    assert float(rows[1][1]) == 1.0 and rows[1][6] == '1'
    assert summary['peak_response_in_regime'] > 1.5  # grows toward the limit cycle


def test_simulate_default_flight_stays_below_the_limit_cycle():
    """The paper's point: a ~3 s transonic pass keeps the response well below r_lc."""
    summary = json.loads(run_cli('simulate', '--params', str(CONFIG / 'default_vehicle.yaml'),
                                 '--flight', 'default').stdout)
    assert summary['time_in_regime_s'] == pytest.approx(3.26, abs=0.05)
    assert summary['peak_over_limit_cycle'] < 0.5


def test_analyze_json():
    data = json.loads(run_cli('analyze', '--params', str(CONFIG / 'paper_example.yaml'),
                              '--times', '0,1,5').stdout)
    assert round(data['limit_cycle'], 2) == 3.97
    assert round(data['unstable_limit_cycle'], 2) == 0.50
    assert round(data['frequency_ratio'], 2) == 1.14
    assert round(data['effective_damping_initial'], 3) == -0.025
    assert data['critical_deflection_max'] == pytest.approx(2.0)
    assert data['growth_rate_bound'] == pytest.approx(0.5027, abs=1e-4)
    assert data['frequency_ratio_zero_order'] > data['frequency_ratio']
    assert data['envelope'][0] == pytest.approx(1.0) and len(data['envelope']) == 3


def test_plot_png(tmp_path):
    csv_path = tmp_path / 'r.csv'
    run_cli('simulate', '--duration', '3', '--rate', '500', '--csv', str(csv_path))
    png = tmp_path / 'r.png'
    run_cli('plot', str(csv_path), '--out', str(png))
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('args,needle', [
    (['simulate', '--set', 'damping_ratio=2'], 'damping_ratio'),
    (['simulate', '--set', 'no_such=1'], 'unknown parameter'),
    (['simulate', '--set', 'frequency_hz=abc'], 'frequency_hz'),
    (['simulate', '--params', '/no/such.yaml'], 'cannot read'),
    (['simulate', '--flight', '/no/such.csv'], 'cannot read flight'),
    (['simulate', '--duration', '-1'], 'duration'),
    (['analyze', '--times', '1,x'], '--times'),
    (['plot', '/no/such.csv'], 'such.csv'),
    (['info', '/no/such_bag'], 'does not exist'),
])
def test_bad_input_one_line_no_traceback(args, needle):
    proc = run_cli(*args, check=False)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr


@pytest.mark.parametrize('content,needle', [
    ('time_s,mach,aoa_deg\n0,0.9,0\n1,nan,0\n', 'sample 2'),
    ('time_s,mach,aoa_deg\n0,0.9,0\n1,0.9,abc\n', 'line 3'),
    ('t,m,a\n0,0.9,0\n', 'header'),
    ('time_s,mach,aoa_deg\n1,0.9,0\n0,0.9,0\n', 'backwards'),
    ('time_s,mach,aoa_deg\n0,-3,0\n', 'mach'),
])
def test_malformed_flights(tmp_path, content, needle):
    flight = tmp_path / 'f.csv'
    flight.write_text(content)
    proc = run_cli('simulate', '--flight', str(flight), check=False)
    assert proc.returncode == 2 and needle in proc.stderr and 'Traceback' not in proc.stderr


def test_fig10_from_rest_through_the_command():
    """
    Fig. 10's own case, z_cr = 0 from exact rest: 90 % of the limit cycle at 4 s (f 3 Hz, 3 %).

    The paper quotes two digits (90 %); Eq. 47 gives 0.8959, so the check is to those digits.
    At rest the damping is Eq. 46a at r = dt (documented in analytic.hopf_rest_amplitude).
    """
    proc = run_cli('analyze', *REST, '--set', 'frequency_hz=3', '--set', 'damping_ratio=0.03',
                   '--times', '4')
    assert 'Traceback' not in proc.stderr
    data = json.loads(proc.stdout)
    assert data['limit_cycle'] == pytest.approx(2.0)                   # 2 f dt / zeta
    assert data['times'] == [4.0] and round(data['fraction_of_limit_cycle'][0], 2) == 0.90
    assert data['envelope'][0] == pytest.approx(0.8959 * 2.0, abs=1e-4)
    assert data['initial_damping_amplitude'] == 0.01
    assert data['effective_damping_initial'] == pytest.approx(0.03 * (1 - 2.0 / 0.01))
    assert all(re > 0 for re, _ in data['eigenvalues_at_rest'])       # rest is unstable


def test_analyze_paper_rest_case_and_fraction_list():
    """``analyze`` of the paper mode at rest with z_cr = 0, and one fraction per time."""
    data = json.loads(run_cli('analyze', *REST, '--times', '0,1,200').stdout)
    assert data['fraction_of_limit_cycle'][0] == 0.0
    assert 0 < data['fraction_of_limit_cycle'][1] < data['fraction_of_limit_cycle'][2]
    assert data['fraction_of_limit_cycle'][2] == pytest.approx(1.0, abs=1e-6)
    assert data['effective_damping_initial'] < 0


def test_the_command_installed_by_make_venv(tmp_path):
    """``make venv`` installs the checkout as ``.venv/bin/lv_aeroelastic`` (no PYTHONPATH)."""
    command = Path(sys.prefix) / 'bin' / 'lv_aeroelastic'
    if Path(sys.prefix).resolve() != (ROOT / '.venv').resolve():
        pytest.skip("not running in the checkout's .venv (make venv)")
    assert os.access(command, os.X_OK), f'{command} missing: run make venv'
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}
    proc = subprocess.run([str(command), 'analyze'], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert round(json.loads(proc.stdout)['limit_cycle'], 2) == 3.97


HEAVY = ('scipy', 'matplotlib', 'mcap', 'rclpy', 'pandas', 'polars', 'dask', 'numba')
PROBE = """
import contextlib, io, json, sys
from lv_aeroelastic.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        status = main(sys.argv[1:])
    except SystemExit as end:
        status = end.code
top = sorted({m.split('.')[0] for m in sys.modules})
print(json.dumps({'status': status, 'modules': top,
                  'integrate': 'scipy.integrate' in sys.modules}))
"""


def _loaded(*args):
    proc = subprocess.run([sys.executable, '-c', PROBE, *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result['status'] == 0
    return result


def test_commands_import_only_what_they_use(tmp_path):
    """Imports are whole-process time: each command loads only its own."""
    assert 'numpy' not in _loaded('--help')['modules']
    analyze = _loaded('analyze', '--times', '1')
    assert not set(HEAVY) & set(analyze['modules']), analyze['modules']
    simulate = _loaded('simulate', '--duration', '1', '--csv', str(tmp_path / 'r.csv'))
    assert not {'matplotlib', 'rclpy', 'numba'} & set(simulate['modules'])  # no engine: no numba
    assert not simulate['integrate']  # scipy.integrate was 0.3 s of a 1.1 s run


def test_simulate_a_vehicle_to_parquet_read_by_pandas_and_polars(tmp_path):
    import pandas as pd
    import polars as pl
    target = tmp_path / 'v.parquet'
    summary = json.loads(run_cli('simulate', '--vehicle',
                                 str(CONFIG / 'vehicles' / 'two_mode_example.yaml'),
                                 '--duration', '4', '--parquet', str(target)).stdout)
    columns = ['time_s', 'displacement', 'velocity', 'force', 'envelope', 'amplitude',
               'regime_active', 'fairing_deflection_m', 'q_bending_1', 'qdot_bending_1',
               'q_bending_2', 'qdot_bending_2', 'imu_fwd_rate_rad_s', 'imu_fwd_accel_m_s2',
               'imu_aft_rate_rad_s', 'imu_aft_accel_m_s2', 'gimbal_main_rad',
               'gimbal_main_rate_rad_s']
    assert pl.read_parquet(target).columns == columns
    frame = pd.read_parquet(target)
    assert len(frame) == summary['samples'] == 4001
    # the limit cycle is the dominant mode's (Eq. 30 at z_cr = y_cr / y_s)
    assert summary['limit_cycle'] == pytest.approx(3.567, abs=1e-3)
    # displacement is the fairing deflection over its static value
    v = json.loads(run_cli('analyze', '--vehicle',
                           str(CONFIG / 'vehicles' / 'two_mode_example.yaml')).stdout)
    assert v['analytic_mode'] == 'bending_1' and v['limit_cycle'] == summary['limit_cycle']


def test_linearized_model_with_buffet_is_compared_with_the_nonlinear_run():
    """With buffet, simulate --model linearized also runs the nonlinear model and compares."""
    out = json.loads(run_cli('simulate', '--params', str(CONFIG / 'default_vehicle.yaml'),
                             '--flight', 'default', '--rate', '200', '--model',
                             'linearized').stdout)
    comparison = out['comparison']
    assert set(comparison) == {'nonlinear', 'linearized', 'linearized_over_nonlinear'}
    assert out['peak_response'] == pytest.approx(comparison['linearized']['peak'])
    assert comparison['linearized']['rms'] > 0.0
    assert comparison['nonlinear']['peak'] > comparison['linearized']['peak']
    assert comparison['linearized_over_nonlinear']['peak'] == pytest.approx(
        comparison['linearized']['peak'] / comparison['nonlinear']['peak'], rel=1e-6)


def test_linearized_model_at_the_limit_cycle_neither_grows_nor_decays(tmp_path):
    """
    Eqs. 39-40 at the limit cycle (Eq. 30) have zero net damping: the amplitude stays z_ic.

    The paper example without buffet, coupled throughout, 20 s at 1 kHz from z = 1 at rest:
    the linearized model is then an undamped oscillator (net damping zeta - zeta_a(r_lc) = 0,
    the aerodynamic stiffness only moves the frequency), so every peak of |z| is 1, short of
    it only by the sampling, (w_e 0.5 ms)^2 / 2 < 3e-5. A net damping ratio of 1e-6 would
    move the last peak by 2.5e-4 over the 40 cycles; the nonlinear model grows from 1 toward
    its limit cycle 3.99.
    """
    peaks = {}
    for model in ('linearized', 'nonlinear'):
        target = tmp_path / f'{model}.csv'
        run_cli('simulate', '--params', str(CONFIG / 'paper_example.yaml'), '--duration', '20',
                '--rate', '1000', '--model', model, '--csv', str(target))
        with open(target, newline='') as stream:
            rows = list(csv.DictReader(stream))
        z = [abs(float(r['displacement'])) for r in rows]
        peaks[model] = [b for a, b, c in zip(z, z[1:], z[2:]) if a < b >= c]
    linear = peaks['linearized']
    assert len(linear) >= 75                               # 2 Hz, two |z| peaks a cycle
    assert max(linear) <= 1.0 + 1e-9 and min(linear) > 1.0 - 3e-5
    assert max(peaks['nonlinear'][-10:]) > 3.0
