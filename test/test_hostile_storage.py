# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What a sweep may overwrite, what its spec holds, and how big a vehicle may be.

``--overwrite`` acts on a folder a sweep made (its marker says so), never on a user's folder
that only happens to hold files of the same names, and never on the sweep's own inputs; a
spec with a large commands table is rerun from its own folder bit for bit; a vehicle beyond
its documented limits is refused in one line before it is read in full.
"""

import hashlib
import json
from pathlib import Path

from lv_aeroelastic import cli
from lv_aeroelastic.core import vehicle as vehicle_module
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.sweep.results import COMMANDS_FILE, INLINE_ROWS, write_spec
from lv_aeroelastic.sweep.spec import SweepSpec
from lv_aeroelastic.sweep.store import spec_hash
import numpy as np
import pytest
from ros_helpers import CONFIG

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'
QUICK = ['--workers', '1', '--no-progress', '--no-plot', '--solver', 'scalar']


def run(capsys, *args):
    status = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err.strip().splitlines()


def refused(capsys, *args, needle=''):
    status, _, lines = run(capsys, *args)
    assert status == 2 and len(lines) == 1, (status, lines)
    assert needle in lines[0], lines[0]
    return lines[0]


def tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob('*')) if p.is_file()}


def test_overwrite_leaves_a_users_folder_of_the_same_names_alone(tmp_path, capsys):
    spec = tmp_path / 'spec_in.yaml'
    spec.write_text('cases: 2\n')
    mine = tmp_path / 'mine'
    mine.mkdir()
    (mine / 'sweep.json').write_text('{"my": "settings", "format": 1}\n')
    (mine / 'spec.yaml').write_text('my: own spec\n')
    (mine / 'summary.json').write_text('{"mine": true}\n')
    (mine / 'cases.parquet').write_text('not a table')
    before = tree(mine)
    for extra in (['--overwrite'], ['--resume'], []):
        refused(capsys, 'sweep', spec, '--out', mine, *extra, *QUICK,
                needle='holds other files and no sweep')
    assert tree(mine) == before


def test_a_sweep_folder_is_known_by_its_marker(tmp_path, capsys):
    spec = tmp_path / 'spec_in.yaml'
    spec.write_text('cases: 2\n')
    out = tmp_path / 'out'
    status, _, _ = run(capsys, 'sweep', spec, '--out', out, *QUICK)
    assert status == 0
    marker = json.loads((out / 'sweep.json').read_text())
    assert marker['kind'] == 'lv_aeroelastic sweep'
    status, _, _ = run(capsys, 'sweep', spec, '--out', out, '--overwrite', *QUICK)
    assert status == 0
    # a marker of an earlier version (no kind) is still a sweep's
    (out / 'sweep.json').write_text(json.dumps({k: v for k, v in marker.items()
                                                if k != 'kind'}))
    status, _, _ = run(capsys, 'sweep', spec, '--out', out, '--overwrite', *QUICK)
    assert status == 0


@pytest.mark.parametrize('inside', ['spec.yaml', 'summary.json', 'parts/vehicle.yaml'])
def test_overwrite_refuses_to_remove_its_own_inputs(tmp_path, capsys, inside):
    spec = tmp_path / 'spec_in.yaml'
    spec.write_text('cases: 2\n')
    out = tmp_path / 'out'
    assert run(capsys, 'sweep', spec, '--out', out, *QUICK)[0] == 0
    if inside == 'spec.yaml':
        target = out / 'spec.yaml'   # the folder's own resolved spec as the input
    else:
        vehicle = out / inside
        vehicle.parent.mkdir(exist_ok=True)
        vehicle.write_text(HIL.read_text())
        target = tmp_path / 'spec2.yaml'
        target.write_text(f'cases: 2\nbase: {{vehicle: {vehicle}}}\n')
    before = tree(out)
    refused(capsys, 'sweep', target, '--out', out, '--overwrite', *QUICK,
            needle='is an input of this sweep')
    assert tree(out) == before


def test_resume_from_the_folders_own_spec_keeps_it(tmp_path, capsys):
    spec = tmp_path / 'spec_in.yaml'
    spec.write_text('cases: 2\n')
    out = tmp_path / 'out'
    assert run(capsys, 'sweep', spec, '--out', out, *QUICK)[0] == 0
    before = (out / 'spec.yaml').read_bytes()
    assert run(capsys, 'sweep', out / 'spec.yaml', '--out', out, '--resume', *QUICK)[0] == 0
    assert (out / 'spec.yaml').read_bytes() == before


def big_commands(tmp_path, rows: int) -> Path:
    t = np.arange(rows) * 1e-4
    values = 0.01 * np.sin(np.arange(rows) * 0.37) + 1e-17 * np.arange(rows)  # every bit counts
    csv = tmp_path / 'commands.csv'
    with open(csv, 'w') as stream:
        stream.write('time_s,mach,aoa_deg,gimbal_main_rad\n')
        for a, b in zip(t.tolist(), values.tolist()):
            stream.write(f'{a!r},0.8,0.0,{b!r}\n')
    spec = tmp_path / 'spec.yaml'
    spec.write_text(f'cases: 1\nbase: {{vehicle: {HIL}}}\n'
                    f'flight: {{mach_start: 0.78, mach_end: 0.8, commands: {csv}}}\n')
    return spec


def test_a_large_commands_table_is_stored_beside_the_spec_bit_for_bit(tmp_path):
    spec = SweepSpec.from_file(big_commands(tmp_path, INLINE_ROWS + 5000))
    folder = tmp_path / 'sweep'
    folder.mkdir()
    write_spec(folder, spec)
    assert (folder / COMMANDS_FILE).is_file()
    assert (folder / 'spec.yaml').stat().st_size < 100_000
    again = SweepSpec.from_file(folder / 'spec.yaml')
    for name, column in spec.flight['commands'].items():
        a, b = np.asarray(column), np.asarray(again.flight['commands'][name])
        assert a.tobytes() == b.tobytes(), name
    assert spec_hash(again.resolved()) == spec_hash(spec.resolved())
    small = SweepSpec.from_file(big_commands(tmp_path, 100))
    write_spec(folder, small)   # a small table stays inline (and the earlier file goes)
    assert not (folder / COMMANDS_FILE).exists()
    assert SweepSpec.from_file(folder / 'spec.yaml').flight['commands'] == \
        small.flight['commands']


def test_sweep_rerun_reads_its_own_large_spec(tmp_path, capsys):
    spec = big_commands(tmp_path, INLINE_ROWS + 100)
    out = tmp_path / 'out'
    status, _, lines = run(capsys, 'sweep', spec, '--out', out, *QUICK)
    assert status == 0, lines
    status, stdout, lines = run(capsys, 'sweep', 'rerun', out, '0', '--out', tmp_path / 'bag')
    assert status == 0, lines
    assert json.loads(stdout)['matches_row'] is True


def vehicle_text(modes=1, stations=3, sensors=0, engines=0) -> str:
    names = ['fairing'] + [f's{k}' for k in range(1, stations)]
    table = '{' + ', '.join(f'{n}: {0.5 + k * 1e-4}' for k, n in enumerate(names)) + '}'
    lines = ['fairing_station: fairing', 'flow: {force_n: 4000.0, critical_deflection_m: 0.002, '
             'flow_lag_s: 0.01, hysteresis_m: 0.0}', 'modes:']
    for k in range(modes):
        lines += [f'  - name: m{k}', f'    frequency_hz: {1 + k * 0.01}',
                  '    damping_ratio: 0.01', f'    shape: {table}', f'    slope: {table}']
    if sensors:
        lines.append('sensors:')
        lines += [f'  - {{name: s{k + 1}, plane: pitch}}' for k in range(sensors)]
    if engines:
        lines.append('engines:')
        lines += [f'  - {{name: e{k}, station: fairing, thrust_n: 1000.0, mass_kg: 10.0, '
                  'cg_offset_m: 0.1, inertia_kg_m2: 1.0, actuator: {frequency_hz: 10.0, '
                  'damping_ratio: 0.7, rate_limit_deg_s: 10.0, position_limit_deg: 5.0}}'
                  for k in range(engines)]
    return '\n'.join(lines) + '\n'


@pytest.mark.parametrize('sizes, needle', [
    ({'stations': vehicle_module.MAX_STATIONS + 1}, 'stations'),
    ({'modes': vehicle_module.MAX_MODES + 1}, 'modes'),
    ({'sensors': vehicle_module.MAX_SENSORS + 1,
      'stations': vehicle_module.MAX_SENSORS + 2}, 'sensors'),
    ({'engines': vehicle_module.MAX_ENGINES + 1}, 'engines'),
    ({'modes': 60, 'stations': 900}, 'shape and slope values'),
])
def test_a_vehicle_beyond_its_limits_is_one_line(tmp_path, capsys, sizes, needle):
    path = tmp_path / 'v.yaml'
    path.write_text(vehicle_text(**sizes))
    line = refused(capsys, 'simulate', '--vehicle', path, '--duration', '0.1', needle=needle)
    assert 'at most' in line


def test_the_limits_themselves_are_accepted(tmp_path):
    path = tmp_path / 'v.yaml'
    path.write_text(vehicle_text(stations=vehicle_module.MAX_STATIONS, modes=2, sensors=3,
                                 engines=2))
    vehicle = load_vehicle(path)
    assert len(vehicle.modes[0].shape) == vehicle_module.MAX_STATIONS


def test_a_huge_vehicle_file_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / 'v.yaml'
    path.write_text(vehicle_text(stations=300_000))   # about 10 MB
    assert path.stat().st_size > 8e6
    # refused where the parser reaches the bound, not after building 600k values
    with pytest.raises(ParameterError, match=f'more than {vehicle_module.MAX_VEHICLE_NODES} '
                       'values: a vehicle has at most'):
        load_vehicle(path)
    # the same bound for a vehicle file's bytes carried in a recording (rerun, info)
    with pytest.raises(ParameterError, match=f'vehicle file carried: line 7: more than '
                       f'{vehicle_module.MAX_VEHICLE_NODES} values'):
        load_vehicle('carried', path.read_bytes())
