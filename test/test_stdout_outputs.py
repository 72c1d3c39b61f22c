# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A run's CSV on standard output (``--csv -``), and the ends of a pipe.

``--csv -`` writes the CSV itself to stdout (the summary to stderr), no file named ``-``;
a reader that leaves early (``--csv /dev/stdout | head``) ends the command quietly with the
status of a SIGPIPE death, as Unix tools do; and a pipe or FIFO the CSV was written to is
never removed or cut as if it were a file of the run's.
"""

import json
import os
from pathlib import Path
import subprocess
import sys
import threading

import pytest

ROOT = Path(__file__).resolve().parent.parent
COMMAND = [sys.executable, '-m', 'lv_aeroelastic.cli']


def _run(*args, cwd, **kwargs):
    return subprocess.run([*COMMAND, *map(str, args)], cwd=cwd, timeout=300, **kwargs)


def test_csv_dash_is_standard_output(tmp_path):
    proc = _run('simulate', '--duration', '2', '--csv', '-', cwd=tmp_path,
                capture_output=True)
    assert proc.returncode == 0, proc.stderr
    _run('simulate', '--duration', '2', '--csv', 'run.csv', cwd=tmp_path, check=True,
         capture_output=True)
    assert proc.stdout == (tmp_path / 'run.csv').read_bytes()
    assert json.loads(proc.stderr)['csv'] == '-'     # the summary, beside the data
    assert not (tmp_path / '-').exists()


def test_export_csv_dash_is_standard_output(tmp_path):
    _run('simulate', '--duration', '1', '--out', 'bag', '--csv', 'run.csv', cwd=tmp_path,
         check=True, capture_output=True)
    proc = _run('export', 'bag', '--csv', '-', cwd=tmp_path, capture_output=True)
    assert proc.returncode == 0, proc.stderr
    _run('export', 'bag', '--csv', 'again.csv', cwd=tmp_path, check=True,
         capture_output=True)
    assert proc.stdout == (tmp_path / 'again.csv').read_bytes()
    assert not (tmp_path / '-').exists()


def test_parquet_dash_is_refused(tmp_path):
    proc = _run('simulate', '--duration', '1', '--parquet', '-', cwd=tmp_path,
                capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1
    assert '--parquet -' in proc.stderr and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('target', ['-', '/proc/self/fd/1'])
def test_reader_leaving_early_ends_quietly(tmp_path, target):
    """``simulate --csv /dev/stdout | head -3``: the lines, then silence and status 141."""
    proc = subprocess.Popen([*COMMAND, 'simulate', '--duration', '60', '--csv', target],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    lines = [proc.stdout.readline() for _ in range(3)]
    proc.stdout.close()
    stderr = proc.stderr.read()
    assert proc.wait(timeout=300) == 141, stderr
    assert lines[0].startswith(b'time_s,displacement') and lines[2].count(b',') == 6
    assert stderr == b''


def test_fifo_whose_reader_left_is_kept(tmp_path):
    """A FIFO is not the run's file: a broken pipe says so in one line and leaves it there."""
    fifo = tmp_path / 'fifo'
    os.mkfifo(fifo)
    got = []

    def read_a_little():
        with open(fifo, 'rb') as stream:
            got.append(stream.read(100))

    reader = threading.Thread(target=read_a_little)
    reader.start()
    proc = _run('simulate', '--duration', '60', '--csv', fifo, cwd=tmp_path,
                capture_output=True, text=True)
    reader.join(timeout=60)
    assert got and got[0].startswith(b'time_s,')
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1, proc.stderr
    assert 'Broken pipe' in proc.stderr and str(fifo) in proc.stderr
    assert fifo.exists() and fifo.is_fifo()
