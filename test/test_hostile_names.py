# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Careless inputs that ran and gave something else: refused, or warned, on every path.

Names whose run columns collide (a sensor ``gimbal_main`` beside an engine ``main``, a mode
``a_shear_n`` beside a load station ``q_a``); a sweep whose commands name an engine the vehicle
lacks (refused up front, as simulate refuses it); booleans and texts in inline command tables;
command columns in degrees (a warning); and ``--flight none`` on the command line, as
``flight: none`` in a params file.
"""

from pathlib import Path

from lv_aeroelastic import cli
from lv_aeroelastic.core.case import check_commands
from lv_aeroelastic.core.vehicle import run_column_sources
from lv_aeroelastic.errors import LvAeroelasticError
from lv_aeroelastic.storage.config import load_vehicle
import pytest
from ros_helpers import CONFIG
import yaml

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'


def run(capsys, *args):
    status = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err.strip().splitlines()


def refused(capsys, *args, needle=''):
    status, _, lines = run(capsys, *args)
    assert status == 2 and len(lines) == 1, (status, lines)
    assert needle in lines[0], lines[0]
    return lines[0]


def renamed(tmp_path: Path, old: str, new: str, source: Path = HIL) -> Path:
    path = tmp_path / f'{new}.yaml'
    path.write_text(source.read_text().replace(old, new))
    return path


@pytest.mark.parametrize('old, new, names', [
    ('imu_fwd', 'gimbal_main', ("engine 'main'", "sensor 'gimbal_main'")),
    ('bending_2', 'imu_aft_rate_rad_s', None),   # q_<mode> cannot meet <sensor>_rate_rad_s
    ('imu_fwd', 'q_bending_1', None),
])
def test_colliding_column_names_are_refused_naming_both(tmp_path, capsys, old, new, names):
    path = renamed(tmp_path, old, new)
    if names is None:   # these do not collide: the vehicle loads, every column is its own
        sources = run_column_sources(load_vehicle(path))
        assert len(sources) == len(set(sources))
        return
    line = refused(capsys, 'simulate', '--vehicle', path, '--duration', '0.1', '--csv',
                   tmp_path / 'r.csv', needle='gimbal_main_rate_rad_s')
    assert all(n in line for n in names), line
    assert not (tmp_path / 'r.csv').exists()
    with pytest.raises(LvAeroelasticError, match='gimbal_main_rate_rad_s'):   # the node's path
        load_vehicle(path)
    spec = tmp_path / 'spec.yaml'
    spec.write_text(f'cases: 2\nbase: {{vehicle: {path}}}\n')
    refused(capsys, 'sweep', spec, '--out', tmp_path / 'sweep', needle='gimbal_main')
    assert not (tmp_path / 'sweep').exists()


def test_a_mode_and_a_sensor_that_make_one_column(tmp_path, capsys):
    # sensor q_a makes q_a_rate_rad_s, and so does mode a_rate_rad_s (q_<mode>)
    text = HIL.read_text().replace('imu_fwd', 'q_a').replace('bending_2', 'a_rate_rad_s')
    path = tmp_path / 'v.yaml'
    path.write_text(text)
    refused(capsys, 'simulate', '--vehicle', path, '--duration', '0.1',
            needle="mode 'a_rate_rad_s'")


def test_a_mode_and_a_load_station_that_make_one_column(tmp_path, capsys):
    # load station q_a makes q_a_bending_moment_nm, and so does mode a_bending_moment_nm
    text = (CONFIG / 'vehicles' / 'loads_example.yaml').read_text().replace(
        'interstage', 'q_a').replace('bending_2', 'a_bending_moment_nm')
    path = tmp_path / 'v.yaml'
    path.write_text(text)
    line = refused(capsys, 'simulate', '--vehicle', path, '--duration', '0.1',
                   needle='q_a_bending_moment_nm')
    assert "load station 'q_a'" in line and "mode 'a_bending_moment_nm'" in line, line


def test_every_column_a_run_writes_is_in_the_table(tmp_path, capsys):
    status, _, _ = run(capsys, 'simulate', '--vehicle', HIL, '--duration', '0.05', '--csv',
                       tmp_path / 'r.csv')
    assert status == 0
    header = (tmp_path / 'r.csv').read_text().splitlines()[0].split(',')
    assert set(header) <= set(run_column_sources(load_vehicle(HIL)))
    assert 'gimbal_main_rate_rad_s' in header and 'imu_fwd_rate_rad_s' in header


def engine_spec(tmp_path, commands: str, cases: int = 2) -> Path:
    spec = tmp_path / 'spec.yaml'
    spec.write_text(f'cases: {cases}\nbase: {{vehicle: {HIL}}}\n'
                    f'flight: {{mach_start: 0.78, mach_end: 1.04, commands: {commands}}}\n')
    return spec


def test_a_sweep_with_an_unknown_engine_is_refused_as_simulate_refuses_it(tmp_path, capsys):
    flight = tmp_path / 'f.csv'
    flight.write_text('time_s,mach,aoa_deg,gimbal_aux_rad\n0,0.8,0,0\n1,0.9,0,5.0\n')
    line = refused(capsys, 'simulate', '--vehicle', HIL, '--flight', flight, '--csv',
                   tmp_path / 'r.csv', needle="unknown engine 'aux'")
    spec = engine_spec(tmp_path, '{time_s: [0, 1], aux: [0.0, 0.01]}')
    swept = refused(capsys, 'sweep', spec, '--out', tmp_path / 'sweep', '--workers', '1',
                    needle="unknown engine 'aux'")
    assert swept.partition('flight.commands: ')[2] == line.partition('f.csv: ')[2]  # same words
    assert not (tmp_path / 'sweep').exists()


@pytest.mark.parametrize('table, needle', [
    ({'time_s': [0.0, 1.0], 'main': [0.0, True]}, 'main[1] = True'),
    ({'time_s': [0.0, 1.0], 'main': ['0.01', 0.0]}, "main[0] = '0.01'"),
    ({'time_s': [0.0, False], 'main': [0.0, 0.01]}, 'time_s[1] = False'),
    ({'time_s': [0.0, 1.0], 'main': [0.0, None]}, 'main[1] = None'),
])
def test_booleans_and_texts_in_command_tables_are_refused_with_row_and_key(
        tmp_path, capsys, table, needle):
    with pytest.raises(LvAeroelasticError) as err:
        check_commands(table)
    assert needle in str(err.value)
    spec = engine_spec(tmp_path, yaml.safe_dump(table, default_flow_style=True).strip())
    refused(capsys, 'sweep', spec, '--out', tmp_path / 'sweep', needle=needle)
    assert check_commands({'time_s': [0, 1], 'main': [0, 0.01]})['main'] == [0.0, 0.01]


def test_commands_in_degrees_warn_once_naming_the_column(tmp_path, capsys):
    flight = tmp_path / 'f.csv'
    rows = ['time_s,mach,aoa_deg,gimbal_main_rad'] + [f'{t / 10},0.8,0,{3.0 * (t % 2)}'
                                                      for t in range(10)]
    flight.write_text('\n'.join(rows) + '\n')
    status, _, lines = run(capsys, 'simulate', '--vehicle', HIL, '--flight', flight,
                           '--csv', tmp_path / 'r.csv')
    assert status == 0 and len(lines) == 1, lines
    assert 'warning' in lines[0] and 'main' in lines[0] and 'radians' in lines[0]
    flight.write_text(flight.read_text().replace(',3.0\n', ',0.1\n'))   # beyond 5 deg: no word
    status, _, lines = run(capsys, 'simulate', '--vehicle', HIL, '--flight', flight,
                           '--csv', tmp_path / 'r.csv')
    assert status == 0 and lines == []


def test_commands_in_degrees_warn_at_sweep(tmp_path):
    from lv_aeroelastic.sweep.spec import SweepSpec
    spec = SweepSpec.from_file(engine_spec(tmp_path, '{time_s: [0, 1], main: [0.0, 4.0]}'))
    assert len(spec.warnings) == 1 and 'radians' in spec.warnings[0]
    spec = SweepSpec.from_file(engine_spec(tmp_path, '{time_s: [0, 1], main: [0.0, 0.1]}'))
    assert spec.warnings == []


def test_flight_none_on_the_command_line_as_in_a_params_file(tmp_path, capsys):
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters:\n    flight: none\n')
    status, _, _ = run(capsys, 'simulate', '--params', params, '--duration', '0.5',
                       '--csv', tmp_path / 'a.csv')
    assert status == 0
    status, _, lines = run(capsys, 'simulate', '--flight', 'none', '--duration', '0.5',
                           '--csv', tmp_path / 'b.csv')
    assert status == 0, lines
    assert (tmp_path / 'a.csv').read_bytes() == (tmp_path / 'b.csv').read_bytes()
    # --flight none also overrides a params file's flight
    params.write_text('/**:\n  ros__parameters:\n    flight: default\n')
    status, _, _ = run(capsys, 'simulate', '--params', params, '--flight', 'none',
                       '--duration', '0.5', '--csv', tmp_path / 'c.csv')
    assert status == 0
    assert (tmp_path / 'c.csv').read_bytes() == (tmp_path / 'b.csv').read_bytes()
    refused(capsys, 'simulate', '--flight', '', '--duration', '0.5', needle='names no file')
