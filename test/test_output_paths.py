# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Output paths a careless user gives: nothing that existed before a refused command changes.

An output naming one of the command's inputs (the flight, the params or vehicle file, the
bag's own MCAP file or metadata) or another output is refused in one line; an existing output
file survives a run refused after the outputs were named (a flight commanding an engine the
vehicle lacks, a second output in a missing folder); ``plot --out`` needs a picture type
and a run with samples.
"""

import hashlib
from pathlib import Path
import shutil

from lv_aeroelastic import cli
import pytest
from ros_helpers import CONFIG

FLIGHT = CONFIG / 'flights' / 'transonic_1g.csv'
GIMBAL_FLIGHT = CONFIG / 'flights' / 'transonic_1g_gimbal.csv'
PARAMS = CONFIG / 'paper_example.yaml'
VEHICLE = CONFIG / 'vehicles' / 'two_mode_example.yaml'
PRECIOUS = b'an earlier result the user keeps\n'


def tree_hash(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob('*')) if p.is_file()}


def refused(capsys, *args, needle=''):
    """Assert exit 2 with exactly one line on stderr holding ``needle``."""
    status = cli.main([str(a) for a in args])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1, (status, lines)
    assert needle in lines[0], lines[0]


@pytest.fixture
def inputs(tmp_path):
    """Copy a flight, a params file and a vehicle file to a folder of their own."""
    folder = tmp_path / 'inputs'
    folder.mkdir()
    for source in (FLIGHT, PARAMS, VEHICLE):
        shutil.copy(source, folder / source.name)
    return folder


@pytest.mark.parametrize('option', ['--csv', '--parquet'])
@pytest.mark.parametrize('victim', [FLIGHT.name, PARAMS.name, VEHICLE.name])
def test_an_output_naming_an_input_is_refused_and_the_input_kept(
        inputs, capsys, option, victim):
    before = tree_hash(inputs)
    refused(capsys, 'simulate', '--flight', inputs / FLIGHT.name, '--params',
            inputs / PARAMS.name, '--vehicle', inputs / VEHICLE.name, '--duration', '0.5',
            option, inputs / victim, needle='is an input of this command')
    assert tree_hash(inputs) == before


def test_an_output_through_a_symlink_to_an_input_is_refused(inputs, capsys):
    link = inputs / 'link.csv'
    link.symlink_to(inputs / FLIGHT.name)
    before = tree_hash(inputs)
    refused(capsys, 'simulate', '--flight', inputs / FLIGHT.name, '--csv', link,
            needle='is an input')
    assert tree_hash(inputs) == before


def test_two_outputs_naming_one_file_are_refused(tmp_path, capsys):
    target = tmp_path / 'run.out'
    refused(capsys, 'simulate', '--duration', '0.1', '--csv', target, '--parquet', target,
            needle='--csv and --parquet name the same file')
    assert not target.exists()


def test_export_and_plot_never_write_over_the_bag_they_read(tmp_path, capsys):
    bag = tmp_path / 'run'
    assert cli.main(['simulate', '--duration', '0.2', '--rate', '100', '--out', str(bag)]) == 0
    mcap = next(bag.glob('*.mcap'))
    before = tree_hash(tmp_path)
    for source, target in ((bag, mcap), (mcap, bag / 'metadata.yaml'),
                           (bag, bag / 'metadata.yaml')):
        refused(capsys, 'export', source, '--csv', target, needle='is an input')
    refused(capsys, 'plot', bag, '--out', mcap, needle='is an input')
    assert tree_hash(tmp_path) == before


@pytest.mark.parametrize('name', ['run.mcap', 'picture'])
def test_plot_to_a_file_type_matplotlib_cannot_write_is_one_line(tmp_path, capsys, name):
    csv = tmp_path / 'run.csv'
    assert cli.main(['simulate', '--duration', '0.2', '--rate', '100', '--csv', str(csv)]) == 0
    refused(capsys, 'plot', csv, '--out', tmp_path / name, needle='file type')
    assert not (tmp_path / name).exists()


def test_plot_of_a_run_without_samples_is_one_line_not_an_empty_picture(tmp_path, capsys):
    csv = tmp_path / 'run.csv'
    assert cli.main(['simulate', '--duration', '0.2', '--rate', '100', '--csv', str(csv)]) == 0
    header = tmp_path / 'header.csv'
    header.write_text(csv.read_text().splitlines()[0] + '\n')
    picture = tmp_path / 'header.png'
    picture.write_bytes(PRECIOUS)
    refused(capsys, 'plot', header, '--out', picture, needle='holds no samples')
    assert picture.read_bytes() == PRECIOUS


def test_an_existing_output_survives_a_flight_the_vehicle_refuses(tmp_path, capsys):
    """The paper mode has no engine, the flight commands one: refused, earlier files kept."""
    csv, parquet = tmp_path / 'run.csv', tmp_path / 'run.parquet'
    csv.write_bytes(PRECIOUS)
    parquet.write_bytes(PRECIOUS)
    refused(capsys, 'simulate', '--flight', GIMBAL_FLIGHT, '--duration', '1', '--csv', csv,
            '--parquet', parquet, '--out', tmp_path / 'bag', needle="unknown engine 'main'")
    assert csv.read_bytes() == PRECIOUS and parquet.read_bytes() == PRECIOUS
    assert not (tmp_path / 'bag').exists()


def test_an_existing_output_survives_a_second_output_in_a_missing_folder(tmp_path, capsys):
    csv = tmp_path / 'run.csv'
    csv.write_bytes(PRECIOUS)
    refused(capsys, 'simulate', '--duration', '0.1', '--csv', csv, '--parquet',
            tmp_path / 'missing' / 'run.parquet', needle='does not exist')
    assert csv.read_bytes() == PRECIOUS
    assert not (tmp_path / 'missing').exists()


def test_sweep_rerun_never_writes_over_the_sweep_it_reads(tmp_path, capsys):
    """``--csv`` naming the sweep's own table or spec is refused (scalar path: no compile)."""
    spec = tmp_path / 'spec.yaml'
    spec.write_text((CONFIG / 'sweeps' / 'fig10.yaml').read_text().replace(
        'config/paper_example.yaml', str(PARAMS)))
    out = tmp_path / 'sweep'
    assert cli.main(['sweep', str(spec), '--out', str(out), '--cases', '2', '--workers', '1',
                     '--solver', 'scalar', '--no-progress', '--no-plot']) == 0
    capsys.readouterr()
    before = tree_hash(out)
    for name in ('cases.parquet', 'spec.yaml', 'summary.json'):
        refused(capsys, 'sweep', 'rerun', out, '0', '--out', tmp_path / 'bag', '--csv',
                out / name, needle='is an input')
    assert tree_hash(out) == before


@pytest.mark.parametrize('args', [
    ('simulate', '--duration', '0.1', '--csv', ''),
    ('simulate', '--duration', '0.1', '--parquet', ' '),
    ('simulate', '--duration', '0.1', '--out', ''),
    ('export', CONFIG / 'no_bag_needed', '--csv', ''),
])
def test_an_empty_output_name_is_refused_not_ignored(tmp_path, capsys, monkeypatch, args):
    """``--csv "$OUT"`` with OUT unset ran to exit 0 and wrote nothing (or named the cwd)."""
    monkeypatch.chdir(tmp_path)
    if args[0] == 'export':
        bag = tmp_path / 'run'
        assert cli.main(['simulate', '--duration', '0.1', '--rate', '100', '--out',
                         str(bag)]) == 0
        capsys.readouterr()
        args = ('export', bag, *args[2:])
    before = tree_hash(tmp_path)
    refused(capsys, *args, needle='names no file')
    assert tree_hash(tmp_path) == before
