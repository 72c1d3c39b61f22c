# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The pictures draw the run's own data: every panel's lines are the file's columns.

The runs plotted here are files of random numbers (no simulation could produce them), so a
panel that re-simulated instead of reading the run would not match; the vehicle bag is checked
against the CSV of the same offline run (the bending contribution derived from the recorded
modal coordinates equals the CSV's column).
"""

from pathlib import Path
import subprocess
import sys

from lv_aeroelastic.core.simulation import OUTPUT_COLUMNS
from lv_aeroelastic.plotting import decimate, run_figure
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = ROOT / 'config' / 'vehicles' / 'two_mode_example.yaml'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def _write_csv(path: Path, columns: dict) -> None:
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    np.savetxt(path, rows, delimiter=',', header=','.join(names), comments='', fmt='%.17g')


def _random_run(n: int, extra_names=(), seed: int = 5) -> dict:
    rng = np.random.default_rng(seed)
    columns = {'time_s': np.arange(n) * 1e-3}
    for name in OUTPUT_COLUMNS[1:]:
        columns[name] = rng.standard_normal(n)
    columns['regime_active'] = (np.arange(n) % 400 < 200).astype(float)
    for name in extra_names:
        columns[name] = rng.standard_normal(n)
    return columns


def _lines(axis) -> dict:
    return {line.get_label(): (line.get_xdata(), line.get_ydata()) for line in axis.get_lines()}


def test_decimate_keeps_samples_and_extremes():
    t = np.linspace(0.0, 3600.0, 3_600_001)
    rng = np.random.default_rng(1)
    y = np.sin(2 * np.pi * 1.8 * t) + 0.01 * rng.standard_normal(t.size)
    y[1_234_567] = 7.5    # a lone spike, the kind a stride would drop
    y[2_000_001] = -9.25
    td, yd = decimate(t, y, buckets=1000)
    assert td.size <= 2000
    assert np.all(np.diff(td) >= 0)
    index = np.round(td * 1000).astype(int)
    np.testing.assert_array_equal(t[index], td)
    np.testing.assert_array_equal(y[index], yd)
    assert yd.max() == 7.5 and yd.min() == -9.25
    small = np.arange(50.0)
    assert decimate(small, small ** 2, buckets=1000)[1] is not None
    np.testing.assert_array_equal(decimate(small, small ** 2, buckets=1000)[1], small ** 2)


def test_paper_run_panels_are_the_files_columns(tmp_path):
    from lv_aeroelastic.storage.runfiles import read_run
    columns = _random_run(3000)
    path = tmp_path / 'paper.csv'
    _write_csv(path, columns)
    fig, panels = run_figure(read_run(path), 'paper')
    assert set(panels) == {'displacement', 'force'}
    top = _lines(panels['displacement'])
    np.testing.assert_array_equal(top['displacement z'][1], columns['displacement'])
    np.testing.assert_array_equal(top['displacement z'][0], columns['time_s'])
    np.testing.assert_array_equal(top['simulated amplitude (peaks)'][1], columns['amplitude'])
    np.testing.assert_array_equal(top['multiple-scales envelope r(t), Eq. 25'][1],
                                  columns['envelope'])
    (force,) = _lines(panels['force']).values()
    np.testing.assert_array_equal(force[1], columns['force'])
    # the regime is shaded where the file says it is active: 3000 / 400 -> 8 stretches
    assert len(panels['force'].patches) == len(read_run(path).regime_intervals()) == 8


def test_vehicle_run_panels_are_the_files_columns(tmp_path):
    from lv_aeroelastic.storage.runfiles import read_run
    names = ('fairing_deflection_m', 'q_bending_1', 'qdot_bending_1', 'q_bending_2',
             'qdot_bending_2', 'imu_fwd_rate_rad_s', 'imu_fwd_accel_m_s2',
             'gimbal_main_rad', 'gimbal_main_rate_rad_s', 'buffet_force')
    columns = _random_run(2500, names, seed=9)
    path = tmp_path / 'vehicle.csv'
    _write_csv(path, columns)
    fig, panels = run_figure(read_run(path), 'vehicle')
    assert list(panels) == ['fairing_deflection', 'modes', 'imu_fwd_rate', 'imu_fwd_accel',
                            'forces', 'gimbal']
    assert 'displacement' not in panels       # the normalized z panel is for paper runs
    np.testing.assert_array_equal(
        _lines(panels['fairing_deflection'])['fairing deflection y_f'][1],
        1e3 * columns['fairing_deflection_m'])
    modes = _lines(panels['modes'])
    for mode in ('bending_1', 'bending_2'):
        np.testing.assert_array_equal(modes[mode][1], 1e3 * columns[f'q_{mode}'])
    np.testing.assert_array_equal(_lines(panels['imu_fwd_rate'])['bending contribution'][1],
                                  columns['imu_fwd_rate_rad_s'])
    np.testing.assert_array_equal(_lines(panels['imu_fwd_accel'])['bending contribution'][1],
                                  columns['imu_fwd_accel_m_s2'])
    np.testing.assert_array_equal(_lines(panels['forces'])['buffet b'][1],
                                  columns['buffet_force'])
    np.testing.assert_array_equal(_lines(panels['gimbal'])['main'][1],
                                  np.degrees(columns['gimbal_main_rad']))
    # without the vehicle the flow-state force is drawn in units of F0 on its own axis
    twin = [a for a in fig.axes if a not in panels.values()]
    (xi,) = [line for a in twin for line in a.get_lines()]
    np.testing.assert_array_equal(xi.get_ydata(), columns['force'])


def test_a_scheduled_run_shows_its_frequencies_and_qbar(tmp_path):
    """A run with frequency_<mode>_hz and dynamic_pressure_pa columns gets their panel."""
    from lv_aeroelastic.storage.runfiles import read_run
    names = ('fairing_deflection_m', 'q_bending_1', 'qdot_bending_1', 'q_bending_2',
             'qdot_bending_2', 'frequency_bending_1_hz', 'frequency_bending_2_hz',
             'dynamic_pressure_pa')
    columns = _random_run(2500, names, seed=11)
    path = tmp_path / 'ascent.csv'
    _write_csv(path, columns)
    fig, panels = run_figure(read_run(path), 'ascent')
    assert 'ascent' in panels
    lines = _lines(panels['ascent'])
    for mode in ('bending_1', 'bending_2'):
        np.testing.assert_array_equal(lines[mode][1], columns[f'frequency_{mode}_hz'])
    twin = [a for a in fig.axes if a not in panels.values() and a.get_ylabel() == 'qbar (kPa)']
    (qbar,) = twin[0].get_lines()
    np.testing.assert_array_equal(qbar.get_ydata(), columns['dynamic_pressure_pa'] / 1e3)


@pytest.fixture(scope='module')
def vehicle_run(tmp_path_factory):
    """Run the two-mode vehicle offline for 6 s, to a CSV and a bag (the same samples)."""
    folder = tmp_path_factory.mktemp('vehicle_run')
    subprocess.run([sys.executable, '-m', 'lv_aeroelastic.cli', 'simulate', '--vehicle',
                    str(VEHICLE), '--duration', '6', '--rate', '500', '--csv',
                    str(folder / 'run.csv'), '--out', str(folder / 'bag')],
                   check=True, capture_output=True, cwd=ROOT)
    return folder


def test_vehicle_bag_panels_are_the_bags_data(vehicle_run):
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.runfiles import read_run
    bag = read_run(vehicle_run / 'bag')
    csv = read_run(vehicle_run / 'run.csv')
    vehicle = load_vehicle(VEHICLE)
    fig, panels = run_figure(bag, 'bag', vehicle=vehicle)
    for sensor in ('imu_fwd', 'imu_aft'):
        rate = _lines(panels[f'{sensor}_rate'])
        samples = bag.imu[sensor]
        published = rate['published reading (y, with noise)']
        np.testing.assert_array_equal(published[0], samples.time_s)
        np.testing.assert_array_equal(published[1], samples.angular_velocity[:, 1])
        # derived from the bag's modal coordinates and efforts, equal to the run's own column
        derived = rate['bending contribution (from the recorded modes)'][1]
        np.testing.assert_allclose(derived, csv.extra[f'{sensor}_rate_rad_s'], rtol=0,
                                   atol=1e-12 * np.abs(derived).max())
        accel = _lines(panels[f'{sensor}_accel'])
        derived = accel['bending contribution (from the recorded modes)'][1]
        np.testing.assert_allclose(derived, csv.extra[f'{sensor}_accel_m_s2'], rtol=0,
                                   atol=1e-12 * np.abs(derived).max())
    forces = _lines(panels['forces'])
    np.testing.assert_array_equal(forces['flow state F0 xi'][1], vehicle.force_n * bag.force)
    thresholds = sorted(line.get_ydata()[0] for line in panels['fairing_deflection'].get_lines()
                        if line.get_linestyle() == ':' and len(line.get_ydata()))
    assert thresholds == pytest.approx([-1e3 * vehicle.critical_deflection_m,
                                        1e3 * vehicle.critical_deflection_m])


@pytest.mark.parametrize('kind', ['run.csv', 'bag'])
def test_plot_command_writes_a_png(vehicle_run, tmp_path, kind):
    out = tmp_path / 'picture.png'
    result = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.cli', 'plot',
                             str(vehicle_run / kind), '--vehicle', str(VEHICLE), '--out',
                             str(out)], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == PNG_MAGIC
    # the picture is the run's figure at 110 dpi, and every panel has a trace drawn across it
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.vehicle import dominant_parameters
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.runfiles import read_inputs, read_run
    from matplotlib import image
    pixels = image.imread(out)[:, :, :3]
    vehicle = load_vehicle(VEHICLE)
    inputs = read_inputs(vehicle_run / kind) if kind == 'bag' else None
    fig, panels = run_figure(read_run(vehicle_run / kind), kind, vehicle=vehicle,
                             params=dominant_parameters(make_parameters(), vehicle),
                             inputs=inputs)
    assert pixels.shape[1::-1] == tuple(np.round(fig.get_size_inches() * 110).astype(int))
    # the engine is never commanded: no gimbal panel; a bag adds the flight it recorded
    assert list(panels) == ['fairing_deflection', 'modes', 'imu_fwd_rate', 'imu_fwd_accel',
                            'imu_aft_rate', 'imu_aft_accel', 'forces'] + (
                                ['flight'] if inputs else [])
    for name, axis in panels.items():
        assert drawn_across(pixels, axis) > 0.8, name   # a panel without its lines: 0.02


def drawn_across(pixels: np.ndarray, axis) -> float:
    """
    Return the fraction of a panel's pixel columns that hold a coloured pixel (a data line).

    Inside the axes' frame; coloured means saturated (the frame, grid, text and the pale
    regime shading are grey or faint); the legend alone covers a few per cent.
    """
    height, width = pixels.shape[:2]
    box = axis.get_position()
    x0, x1 = int(box.x0 * width) + 3, int(box.x1 * width) - 3
    y0, y1 = int((1.0 - box.y1) * height) + 3, int((1.0 - box.y0) * height) - 3
    inside = pixels[y0:y1, x0:x1]
    coloured = inside.max(axis=2) - inside.min(axis=2) > 0.3
    return float(coloured.any(axis=0).mean())


def test_spearman():
    from lv_aeroelastic.sweep.plot import spearman
    x = np.linspace(0.0, 1.0, 50)
    assert spearman(x, np.exp(5 * x)) == pytest.approx(1.0)
    assert spearman(x, -x ** 3) == pytest.approx(-1.0)
    assert np.isnan(spearman(x, np.ones_like(x)))


def test_vehicle_sweep_picture_shows_sensor_peaks_and_drivers(tmp_path):
    import matplotlib.pyplot as plt
    from lv_aeroelastic.sweep.engine import run_sweep
    from lv_aeroelastic.sweep.plot import _histograms
    from lv_aeroelastic.sweep.results import numbers, read_table
    from lv_aeroelastic.sweep.spec import SweepSpec
    spec = SweepSpec({
        'cases': 6, 'seed': 4, 'base': {'vehicle': str(VEHICLE)},
        'flight': {'mach_start': 0.83, 'mach_end': 0.97, 'acceleration_g': 4.0},
        'after_exit_s': 0.2,
        'dispersions': {'modes.bending_1.frequency_hz': {'uniform': [1.6, 2.0]},
                        'flow.critical_deflection_m': {'uniform': [0.001, 0.003]}}},
        source='test')
    run_sweep(spec, tmp_path / 'sweep', workers=1, progress=False)
    table = read_table(tmp_path / 'sweep')
    ok = np.array([s == 'ok' for s in table.column('status').to_pylist()])
    assert ok.sum() == 6
    fig = _histograms(plt, table, spec, ok)
    by_title = {a.get_title(): a for a in fig.axes}
    for sensor in ('imu_fwd', 'imu_aft'):
        name = f'peak_{sensor}_rate_rad_s'
        axis = by_title[name]
        (p9987,) = [line.get_xdata()[0] for line in axis.get_lines()]
        assert p9987 == np.percentile(numbers(table, name), 99.87)
        (outline,) = axis.patches  # the stepfilled histogram: heights on its odd vertices
        assert outline.get_xy()[1:-1:2, 1].sum() == 6
    drivers = [a for a in fig.axes if a.get_title().startswith('rank correlation')]
    assert [a.get_xlabel() for a in drivers] == ['modes.bending_1.frequency_hz (Hz)',
                                                 'flow.critical_deflection_m (m)']
    for axis in drivers:
        x = np.concatenate([line.get_xdata() for line in axis.get_lines()])
        name = axis.get_xlabel().rsplit(' (', 1)[0]
        np.testing.assert_array_equal(np.sort(x), np.sort(numbers(table, name)))
    # the f zeta t panel takes the dominant mode's dispersed frequency, not the base value
    from lv_aeroelastic.storage.config import load_vehicle
    vehicle = load_vehicle(VEHICLE)
    assert vehicle.dominant_mode == 0
    (scatter,) = [a for a in fig.axes if a.get_xlabel().startswith('f zeta t_regime')]
    x = scatter.get_lines()[0].get_xdata()
    np.testing.assert_allclose(x, numbers(table, 'modes.bending_1.frequency_hz')
                               * vehicle.modes[0].damping_ratio
                               * numbers(table, 'time_in_regime_s'), rtol=1e-12)
    plt.close(fig)
