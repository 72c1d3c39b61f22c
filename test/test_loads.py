# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Loads at stations by the mode-displacement method (docs/model.md section 7).

Each mode's ``moment`` and ``shear`` coefficients (N m and N per unit q) give a station's
bending moment ``sum_i m_i q_i`` and shear ``sum_i v_i q_i``: run columns (checked against the
recorded q and the file's numbers), ``loads/<station>`` WrenchStamped messages on the bending
plane's axes (decoded by mcap's own decoder), the same in CSV, Parquet and bag; sweep answers
(batch kernel equal to the scalar path, and to the peak over a sampled run); bad input refused
in one line with nothing written; the live node in lockstep equal to the offline replay.
"""

from lv_aeroelastic.core.case import flight_spec, run_case, simulate_case
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.bags import Decoder, read_bag
from lv_aeroelastic.storage.config import load_vehicle, load_vehicle_mapping
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import run_cli
import yaml

LOADS = config_dir() / 'vehicles' / 'loads_example.yaml'
STATIONS = ('interstage', 'aft_skirt')


def mapping():
    return load_vehicle_mapping(LOADS)


def coefficients(data, key, station):
    return np.array([m[key][station] for m in data['modes']])


def simulate(tmp_path, vehicle_file, *extra):
    csv, bag = tmp_path / 'run.csv', tmp_path / 'bag'
    run_cli('simulate', '--vehicle', str(vehicle_file), '--duration', '1.5', '--rate', '200',
            '--csv', str(csv), '--out', str(bag), *extra)
    return csv, bag


def test_columns_are_the_modal_sums_in_every_format(tmp_path):
    data = mapping()
    csv, bag = simulate(tmp_path, LOADS, '--parquet', str(tmp_path / 'run.parquet'))
    run = read_run(csv)
    q = np.column_stack([run.extra[f'q_{m["name"]}'] for m in data['modes']])
    for station in STATIONS:
        for key, column in (('moment', f'{station}_bending_moment_nm'),
                            ('shear', f'{station}_shear_n')):
            want = q @ coefficients(data, key, station)
            got = run.extra[column]
            assert np.abs(got).max() > 100.0   # the modes move: loads of kN m
            # the CSV's 17 significant digits of q and of the load: round-off only
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    for other in (read_run(tmp_path / 'run.parquet'), read_run(bag)):
        for station in STATIONS:
            for column in (f'{station}_bending_moment_nm', f'{station}_shear_n'):
                np.testing.assert_array_equal(other.extra[column], run.extra[column])


def wrenches(bag, station):
    contents = read_bag(bag)
    decode = Decoder(contents)
    topic = f'/loads/{station}'
    assert contents.types[topic] == 'geometry_msgs/msg/WrenchStamped'
    msgs = [decode(topic, data) for t, _, _, data in contents.messages if t == topic]
    return np.array([(m.wrench.force.x, m.wrench.force.y, m.wrench.force.z, m.wrench.torque.x,
                      m.wrench.torque.y, m.wrench.torque.z) for m in msgs]), msgs


@pytest.mark.parametrize('plane, moment_at, shear_at', [('pitch', 4, 2), ('yaw', 5, 1)])
def test_topic_is_a_wrench_on_the_planes_axes(tmp_path, plane, moment_at, shear_at):
    data = mapping()
    for sensor in data['sensors']:
        sensor['plane'] = plane
    vehicle = tmp_path / 'v.yaml'
    vehicle.write_text(yaml.safe_dump(data))
    csv, bag = simulate(tmp_path, vehicle)
    run = read_run(csv)
    for station in STATIONS:
        six, msgs = wrenches(bag, station)
        assert len(msgs) == run.time_s.size     # at rate_hz, one per output sample
        assert msgs[0].header.frame_id == station
        np.testing.assert_array_equal(six[:, moment_at],
                                      run.extra[f'{station}_bending_moment_nm'])
        np.testing.assert_array_equal(six[:, shear_at], run.extra[f'{station}_shear_n'])
        others = [k for k in range(6) if k not in (moment_at, shear_at)]
        assert not six[:, others].any()
    assert read_run(bag).extra.keys() >= {f'{s}_shear_n' for s in STATIONS}


def test_without_coefficients_nothing_changes(tmp_path):
    data = mapping()
    for mode in data['modes']:
        del mode['moment'], mode['shear']
    vehicle = tmp_path / 'v.yaml'
    vehicle.write_text(yaml.safe_dump(data))
    csv, bag = simulate(tmp_path, vehicle)
    assert not [c for c in read_run(csv).extra if c.endswith(('_shear_n', '_moment_nm'))]
    assert not [t for t in read_bag(bag).types if t.startswith('/loads/')]


def _bad(change):
    data = mapping()
    change(data)
    return data


@pytest.mark.parametrize('change, message', [
    (lambda d: d['modes'][0]['moment'].update(nose_cone=1.0), "unknown station 'nose_cone'"),
    (lambda d: d['modes'][1]['shear'].update(interstage=float('nan')), 'must be finite'),
    (lambda d: d['modes'][0]['moment'].update(interstage=float('inf')), 'must be finite'),
    (lambda d: d['modes'][1]['moment'].pop('aft_skirt'), "no value at load station 'aft_skirt'"),
    (lambda d: d['modes'][0].pop('shear'), 'modes[0].shear has no value at load station'),
    (lambda d: d['modes'][0].update(moment={}), 'expected a mapping of station'),
])
def test_bad_coefficients_are_one_line_exit_2_nothing_written(tmp_path, change, message):
    vehicle = tmp_path / 'bad.yaml'
    vehicle.write_text(yaml.safe_dump(_bad(change)))
    csv = tmp_path / 'out.csv'
    csv.write_text('kept\n')
    proc = run_cli('simulate', '--vehicle', str(vehicle), '--duration', '0.5', '--csv', str(csv),
                   '--out', str(tmp_path / 'bag'), check=False)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert csv.read_text() == 'kept\n' and not (tmp_path / 'bag').exists()


def test_a_load_coefficient_is_a_modal_value_a_dispersion_can_set():
    from lv_aeroelastic.core.vehicle import set_dotted
    data = set_dotted(mapping(), 'modes.bending_1.moment.interstage', 2.0e6)
    assert vehicle_from_mapping(data).load_matrices()[0][0, 0] == 2.0e6


FLIGHTS = [({'acceleration_g': 1.0}, 200.0), ({'acceleration_g': 2.5, 'aoa_deg': 1.0}, 400.0)]


@pytest.fixture(scope='module')
def sweep_cases():
    vehicle = load_vehicle(LOADS)
    cases = [{'params': make_parameters({'rate_hz': rate}), 'flight': flight,
              'after_exit_s': 1.0, 'vehicle': vehicle} for flight, rate in FLIGHTS]
    return cases, [flight_spec(c['flight']) for c in cases]


def test_sweep_peaks_batch_equal_scalar_and_the_sampled_run(sweep_cases):
    from lv_aeroelastic.sweep import batch_vehicle
    cases, specs = sweep_cases
    batch = batch_vehicle.solve(cases, specs)
    names = [f'peak_{s}_{k}' for s in STATIONS for k in ('bending_moment_nm', 'shear_n')]
    for case, row in zip(cases, batch):
        scalar = run_case(case)
        for name in names:
            # the same closed forms at the same grid times k / rate_hz, evaluated on the same
            # segments: round-off (observed <= 2e-16 relative)
            assert row[name] == pytest.approx(scalar[name], rel=1e-12, abs=0), name
            assert scalar[name] > 100.0
        # and the peak over a run sampled at rate_hz (its samples are the same grid)
        run = simulate_case(case['params'], case['flight'], case['after_exit_s'],
                            rate_hz=case['params'].rate_hz, vehicle=case['vehicle'])
        out = run.output
        for name in names:
            column = out.extra[name[len('peak_'):]]
            assert float(np.abs(column).max()) >= scalar[name] * (1 - 1e-12)
            assert run.answers[name] == pytest.approx(scalar[name], rel=1e-12)


def test_sweep_summary_and_table_carry_the_loads(tmp_path):
    import json
    import subprocess
    import sys
    import pandas as pd
    spec = tmp_path / 'spec.yaml'
    spec.write_text(
        f'cases: 4\nseed: 3\nbase: {{vehicle: {LOADS}, set: {{rate_hz: 200.0}}}}\n'
        'flight: {mach_start: 0.8, mach_end: 1.0, acceleration_g: 2.0}\n'
        'after_exit_s: 0.5\n'
        'dispersions:\n  modes.bending_1.moment.interstage: {uniform: [6.0e6, 1.0e7]}\n')
    out = tmp_path / 'out'
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', 'sweep', str(spec), '--out',
                           str(out), '--workers', '1', '--no-progress'], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_parquet(out / 'cases.parquet')
    summary = json.loads((out / 'summary.json').read_text())
    for station in STATIONS:
        for kind in ('bending_moment_nm', 'shear_n'):
            name = f'peak_{station}_{kind}'
            assert (table[name] > 0.0).all()
            assert summary['answers'][name]['p99.87'] <= table[name].max()
            assert summary['answers'][name]['count'] == 4
    assert (out / 'sweep.png').stat().st_size > 10000
    rerun = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', 'sweep', 'rerun', str(out),
                            '1', '--out', str(tmp_path / 'bag')], capture_output=True,
                           text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert json.loads(rerun.stdout)['matches_row'] is True


def test_plot_draws_the_loads_in_n_m(tmp_path):
    from lv_aeroelastic.plotting import run_figure
    csv, _ = simulate(tmp_path, LOADS)
    run = read_run(csv)
    fig, panels = run_figure(run)
    assert panels['bending_moment'].get_ylabel() == 'bending moment (N m)'
    assert panels['shear'].get_ylabel() == 'shear (N)'
    lines = panels['bending_moment'].get_lines()
    assert [line.get_label() for line in lines if not line.get_label().startswith('_')] == \
        list(STATIONS)
    png = tmp_path / 'run.png'
    run_cli('plot', str(csv), '--out', str(png))
    assert png.stat().st_size > 10000


@pytest.mark.ros
def test_the_live_node_publishes_and_records_the_loads_as_offline(tmp_path):
    """aeroelastic_node in lockstep with the example flight software: loads = offline replay."""
    import sys
    from ros_helpers import ROOT
    sys.path.insert(0, str(ROOT / 'tools'))
    import hil  # noqa: I100 (tools/hil.py: the bench's own functions)
    bag, duration = tmp_path / 'live', 1.5
    hil.run_lockstep(bag, hil.node_args(LOADS, hil.FLIGHT, duration, bag),
                     hil.fsw_args(hil.GAIN, None), timeout=300)
    live = read_run(bag)
    assert read_bag(bag).types['/loads/interstage'] == 'geometry_msgs/msg/WrenchStamped'
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(LOADS), '--flight', str(bag), '--duration',
            str(duration), '--rate', str(hil.FRAME_HZ), '--csv', str(csv))
    offline = read_run(csv)
    assert offline.time_s.size == live.time_s.size
    data = mapping()
    q = np.column_stack([live.extra[f'q_{m["name"]}'] for m in data['modes']])
    for station in STATIONS:
        for key, column in (('moment', f'{station}_bending_moment_nm'),
                            ('shear', f'{station}_shear_n')):
            scale = float(np.abs(live.extra[column]).max())
            assert scale > 100.0
            # the node's sum of the same products (math.fsum) against numpy's: round-off;
            # the replay evaluates the same closed forms (test_lockstep.py's 1e-9)
            np.testing.assert_allclose(live.extra[column], q @ coefficients(data, key, station),
                                       rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(offline.extra[column], live.extra[column], rtol=0,
                                       atol=1e-9 * scale)
