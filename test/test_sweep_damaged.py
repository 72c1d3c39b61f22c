# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A sweep folder damaged after it was written (a copy cut short, a disk error).

A run's own parts are whole or absent (written, fsync'ed, renamed), but a part or
``cases.parquet`` cut short later made ``--resume`` run every missing chunk and then end in a
pyarrow traceback at the merge. Now ``--resume`` runs a damaged part's chunk again and ends
with the uninterrupted table; a damaged ``cases.parquet`` is one line. In-process and on the
scalar path (no kernel compile): a few seconds.
"""

import json

from lv_aeroelastic import cli
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep.engine import chunk_bounds
from lv_aeroelastic.sweep.results import read_table
from lv_aeroelastic.sweep.store import MARKER_FILE, SweepFolder
import pyarrow.compute as pc
import pytest

SPEC = f"""
cases: 8
seed: 5
chunk_size: 2
base: {{params: {config_dir() / 'paper_example.yaml'}}}
flight: {{mach_start: 0.84, mach_end: 0.97, acceleration_g: 3.0, aoa_deg: 0.5}}
after_exit_s: 0.2
dispersions:
  frequency_hz: {{uniform: [1.0, 2.0]}}
"""


def sweep(capsys, *args):
    status = cli.main(['sweep', *map(str, args), '--workers', '1', '--solver', 'scalar',
                       '--no-progress', '--no-plot'])
    return status, capsys.readouterr().err.strip().splitlines()


@pytest.fixture
def whole(tmp_path, capsys):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(SPEC)
    status, err = sweep(capsys, spec, '--out', tmp_path / 'whole')
    assert status == 0, err
    return spec, read_table(tmp_path / 'whole')


def interrupted_copy(whole, folder, capsys):
    """Return a sweep folder as a stopped run leaves it: its marker incomplete, some parts."""
    spec, table = whole
    status, err = sweep(capsys, spec, '--out', folder)
    assert status == 0, err
    store = SweepFolder(folder)
    marker = json.loads((folder / MARKER_FILE).read_text())
    (folder / MARKER_FILE).write_text(json.dumps({**marker, 'complete': False}))
    (folder / 'cases.parquet').unlink()
    store.parts_dir.mkdir()
    bounds = chunk_bounds(8, 2)
    for a, b in bounds[:3]:   # three of the four chunks finished
        rows = pc.and_(pc.greater_equal(table.column('case'), a),
                       pc.less(table.column('case'), b))
        store.write_part(a, b, table.filter(rows))
    return store


def test_resume_runs_a_damaged_part_again_and_gives_the_whole_table(whole, tmp_path, capsys):
    store = interrupted_copy(whole, tmp_path / 'stopped', capsys)
    part = sorted(store.parts_dir.iterdir())[1]
    part.write_bytes(part.read_bytes()[:100])   # cut short after the run
    status, err = sweep(capsys, whole[0], '--out', store.path, '--resume')
    assert status == 0, err
    assert read_table(store.path).equals(whole[1])


def test_rerun_reads_a_folder_with_a_damaged_part(whole, tmp_path, capsys):
    store = interrupted_copy(whole, tmp_path / 'stopped', capsys)
    part = sorted(store.parts_dir.iterdir())[0]
    part.write_bytes(b'not parquet')
    assert cli.main(['sweep', 'rerun', str(store.path), '0', '--out',
                     str(tmp_path / 'bag')]) == 0
    assert json.loads(capsys.readouterr().out)['matches_row'] is None   # its row is lost


def test_a_damaged_cases_file_is_one_line_and_left_as_it_is(whole, tmp_path, capsys):
    spec, _ = whole
    folder = tmp_path / 'done'
    status, err = sweep(capsys, spec, '--out', folder)
    assert status == 0, err
    cases = folder / 'cases.parquet'
    cases.write_bytes(cases.read_bytes()[:50])
    damaged = cases.read_bytes()
    status, err = sweep(capsys, spec, '--out', folder, '--resume')
    assert status == 2 and len(err) == 1 and 'cannot be read' in err[0], err
    assert '--overwrite' in err[0]
    assert cases.read_bytes() == damaged
