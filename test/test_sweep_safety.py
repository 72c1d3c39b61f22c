# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Sweeps that survive SIGTERM and SIGKILL, resume, and never write where they must not.

Real sweep processes are stopped by real signals; the resumed table is compared with an
uninterrupted run's (pyarrow ``Table.equals``: same columns, types and values, bit for bit).
A real ``dask scheduler`` / ``dask worker`` pair is started and its workers killed.
"""

import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import time

from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep.results import read_table
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

CONFIG = config_dir()
CLI = [sys.executable, '-m', 'lv_aeroelastic', 'sweep']

# a short 3 g pass with random dispersions; 480 cases in chunks of 24 (20 parts), the scalar
# path so that a run lasts long enough (several seconds) to be stopped in the middle
SPEC = f"""
cases: 480
seed: 11
chunk_size: 24
base: {{params: {CONFIG / 'paper_example.yaml'}}}
flight: {{mach_start: 0.84, mach_end: 0.97, acceleration_g: 3.0, aoa_deg: 0.5}}
after_exit_s: 0.3
dispersions:
  frequency_hz: {{uniform: [1.0, 2.0]}}
  damping_ratio: {{loguniform: [0.005, 0.03]}}
  critical_deflection: {{normal: [0.25, 0.2]}}
  flight.acceleration_g: {{truncnormal: [3.0, 0.5, 2.0, 4.0]}}
  flow_lag_s: {{grid: [0.005, 0.01, 0.02]}}
"""


def sweep(*args, check=True, timeout=180):
    proc = subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope='module')
def uninterrupted(tmp_path_factory):
    root = tmp_path_factory.mktemp('safety')
    spec = root / 'spec.yaml'
    spec.write_text(SPEC)
    sweep(spec, '--out', root / 'whole', '--workers', '2', '--solver', 'scalar',
          '--no-progress')
    return {'spec': spec, 'table': read_table(root / 'whole'), 'folder': root / 'whole'}


def _start(spec, out, *extra):
    return subprocess.Popen([*CLI, str(spec), '--out', str(out), '--workers', '2',
                             '--solver', 'scalar', '--no-progress', *map(str, extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _wait_for_parts(proc, out: Path, count: int, timeout: float = 120.0) -> int:
    """Wait until ``count`` parts are written; return how many there are."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        parts = list((out / 'parts').glob('part-*.parquet')) if (out / 'parts').is_dir() else []
        if len(parts) >= count:
            return len(parts)
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        time.sleep(0.02)
    raise AssertionError(f'no {count} parts in {timeout} s')


def test_sigkill_keeps_the_parts_and_resume_gives_the_uninterrupted_table(uninterrupted,
                                                                          tmp_path):
    out = tmp_path / 'out'
    proc = _start(uninterrupted['spec'], out)
    _wait_for_parts(proc, out, 3)
    os.killpg(proc.pid, signal.SIGKILL)   # the parent and its workers, no chance to clean up
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    kept = read_table(out)                # the parts of the killed run
    cases = kept.column('case').to_pylist()
    assert 72 <= len(cases) < 480 and len(cases) % 24 == 0 and cases == sorted(cases)
    assert not (out / 'cases.parquet').exists()
    whole = uninterrupted['table']
    assert kept.equals(whole.filter(pc.is_in(whole['case'], kept['case'])))
    refused = sweep(uninterrupted['spec'], '--out', out, check=False)
    assert refused.returncode == 2 and '--resume' in refused.stderr
    resumed = sweep(uninterrupted['spec'], '--out', out, '--resume', '--workers', '2',
                    '--solver', 'scalar', '--no-progress')
    report = json.loads(resumed.stdout)
    assert report['resumed'] is True and report['complete'] is True and report['done'] == 480
    assert read_table(out).equals(whole)
    assert pq.read_table(out / 'cases.parquet').equals(whole)
    assert not (out / 'parts').exists()   # merged: the parts are gone
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['done'] == 480 and summary['interrupted'] is False


def test_sigterm_stops_cleanly_like_sigint(uninterrupted, tmp_path):
    """SIGTERM to the sweep process alone (as ``timeout`` sends it): a valid file, exit 143."""
    out = tmp_path / 'out'
    proc = _start(uninterrupted['spec'], out)
    _wait_for_parts(proc, out, 2)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, stderr[-2000:]
    report = json.loads(stdout)
    assert report['interrupted'] is True and report['stopped_by'] == 'SIGTERM'
    assert report['complete'] is False and 'Traceback' not in stderr
    table = pq.read_table(out / 'cases.parquet')      # the finished chunks, a complete file
    assert 48 <= table.num_rows < 480 and table.num_rows == report['done']
    assert table.equals(read_table(out))
    case = next(r['case'] for r in table.to_pylist() if r['status'] == 'ok')
    rerun = subprocess.run([*CLI, 'rerun', str(out), str(case), '--out', str(tmp_path / 'bag')],
                           capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert json.loads(rerun.stdout)['matches_row'] is True
    sweep(uninterrupted['spec'], '--out', out, '--resume', '--workers', '1', '--solver',
          'scalar', '--no-progress')
    assert read_table(out).equals(uninterrupted['table'])


def test_rerun_reads_a_killed_folder(uninterrupted, tmp_path):
    out = tmp_path / 'out'
    proc = _start(uninterrupted['spec'], out)
    _wait_for_parts(proc, out, 1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    case = next(r['case'] for r in read_table(out).to_pylist() if r['status'] == 'ok')
    rerun = sweep('rerun', out, case, '--out', tmp_path / 'bag')
    assert json.loads(rerun.stdout)['matches_row'] is True


def test_out_is_guarded(uninterrupted, tmp_path):
    """An existing sweep, a foreign folder, '' and a file are refused; nothing is changed."""
    spec = uninterrupted['spec']
    done = tmp_path / 'done'
    sweep(spec, '--out', done, '--cases', '48', '--no-progress', '--workers', '1')
    before = {p.name: p.read_bytes() for p in done.iterdir()}
    for args, needle in (([], 'already holds a sweep'),
                         (['--resume', '--cases', '24'], 'differs from the one'),
                         (['--resume', '--seed', '3', '--cases', '48'], 'differs from the one'),
                         (['--resume', '--overwrite'], 'exclude each other')):
        proc = sweep(spec, '--out', done, '--no-progress', *args, check=False)
        assert proc.returncode == 2, proc.stderr
        assert needle in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert {p.name: p.read_bytes() for p in done.iterdir()} == before
    foreign = tmp_path / 'foreign'
    foreign.mkdir()
    (foreign / 'notes.txt').write_text('mine')
    (foreign / 'cases.parquet').write_text('not a sweep of ours')
    for extra in ([], ['--overwrite'], ['--resume']):
        proc = sweep(spec, '--out', foreign, *extra, check=False)
        assert proc.returncode == 2 and 'holds other files' in proc.stderr
    assert sorted(p.name for p in foreign.iterdir()) == ['cases.parquet', 'notes.txt']
    proc = sweep(spec, '--out', '', check=False)
    assert proc.returncode == 2 and "--out ''" in proc.stderr
    (tmp_path / 'file').write_text('x')
    proc = sweep(spec, '--out', tmp_path / 'file', check=False)
    assert proc.returncode == 2 and 'not a folder' in proc.stderr
    # resuming a finished sweep runs nothing and keeps its table
    again = json.loads(sweep(spec, '--out', done, '--resume', '--cases', '48',
                             '--no-progress').stdout)
    assert again['done'] == 48 and again['complete'] is True
    assert (done / 'cases.parquet').read_bytes() == before['cases.parquet']


def test_overwrite_removes_only_sweep_files(uninterrupted, tmp_path):
    spec = uninterrupted['spec']
    out = tmp_path / 'out'
    sweep(spec, '--out', out, '--cases', '48', '--no-progress', '--workers', '1')
    (out / 'notes.txt').write_text('keep me')
    (out / 'parts').mkdir()
    (out / 'parts' / 'mine.txt').write_text('keep me too')
    report = json.loads(sweep(spec, '--out', out, '--cases', '24', '--overwrite',
                              '--no-progress').stdout)
    assert report['done'] == 24 and pq.read_table(out / 'cases.parquet').num_rows == 24
    assert (out / 'notes.txt').read_text() == 'keep me'
    assert (out / 'parts' / 'mine.txt').read_text() == 'keep me too'


def test_scheduler_address_refused_at_once(uninterrupted, tmp_path):
    """A malformed address is refused before any connection is tried (Dask's waits 20 s)."""
    with socket.socket() as server:   # where a wrong-scheme address points: nobody calls
        server.bind(('127.0.0.1', 0))
        server.listen()
        server.setblocking(False)
        port = server.getsockname()[1]
        for address in ('nonsense::::', f'http://127.0.0.1:{port}', 'tcp://host', 'tcp://h:0'):
            proc = sweep(uninterrupted['spec'], '--out', tmp_path / 'out', '--scheduler',
                         address, check=False, timeout=60)
            assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, \
                proc.stderr
            assert '--scheduler' in proc.stderr and 'Traceback' not in proc.stderr
            assert 'connecting to the Dask scheduler' not in proc.stderr
            assert not (tmp_path / 'out').exists()
        with pytest.raises(BlockingIOError):
            server.accept()   # no connection came in


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


# Nobody listens at the address, so Dask retries until the connect timeout whatever its
# length: 2 s (not the default 20) only shortens the wait, and it is long enough to be told
# from failing at the first refusal.
CONNECT_TIMEOUT_S = 2.0


def test_unreachable_scheduler_says_connecting_then_one_line(uninterrupted, tmp_path):
    address = f'tcp://127.0.0.1:{_free_port()}'   # nobody listens there
    proc = subprocess.Popen([*CLI, str(uninterrupted['spec']), '--out', str(tmp_path / 'out'),
                             '--scheduler', address, '--no-progress',
                             '--connect-timeout', str(CONNECT_TIMEOUT_S)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()
    started = time.monotonic()
    assert f'connecting to the Dask scheduler at {address} (up to 2 s)' in first, first
    _, rest = proc.communicate(timeout=90)
    waited = time.monotonic() - started
    assert proc.returncode == 2
    lines = rest.strip().splitlines()
    assert len(lines) == 1 and 'cannot connect in 2 s' in lines[0], rest
    assert waited > CONNECT_TIMEOUT_S / 2   # it retried (the line came before the attempt)


def test_dask_timeouts_are_checked(uninterrupted, tmp_path):
    """A timeout that is not a positive number, or without --scheduler (or rerun): one line."""
    for args, needle in ((['--connect-timeout', '0'], 'must be a positive number'),
                         (['--stall-timeout', 'nan'], 'must be a positive number'),
                         (['--connect-timeout', '5', '--workers', '1'], 'applies to a Dask'),
                         (['--scheduler', 'tcp://127.0.0.1:1', '--connect-timeout', '-1'],
                          'must be a positive number')):
        proc = sweep(uninterrupted['spec'], '--out', tmp_path / 'out', *args, check=False)
        assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert not (tmp_path / 'out').exists()
    proc = sweep('rerun', tmp_path, '0', '--out', tmp_path / 'bag', '--connect-timeout', '5',
                 check=False)
    assert proc.returncode == 2 and '--connect-timeout does not apply' in proc.stderr, \
        proc.stderr


def _dask(*args) -> subprocess.Popen:
    return subprocess.Popen([str(Path(sys.executable).parent / 'dask'), *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)


# The stall clock restarts at every finished chunk, so until the workers are killed it must
# outlast the longest wait for one: the first (the workers import the sweep code and load the
# kernels) came 1.1 s after "connecting", 1.9 s with four busy processes beside the two
# workers on two cores; the next ones 0.3 s (0.5 s) apart. 6 s is three times the worst of
# those; a stall before the workers are killed fails the test (no 2 parts), it cannot pass.
STALL_TIMEOUT_S = 6.0


def test_dask_workers_dying_time_out_and_keep_the_finished_cases(uninterrupted, tmp_path):
    """Every worker killed mid-sweep: one line after the stall timeout, the parts kept."""
    from dask.distributed import Client
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    scheduler = _dask('scheduler', '--host', '127.0.0.1', '--port', str(port),
                      '--no-dashboard')
    workers = None
    try:
        workers = _dask('worker', address, '--nworkers', '2', '--nthreads', '1',
                        '--no-dashboard', '--host', '127.0.0.1',
                        '--local-directory', str(tmp_path / 'dask'))
        with Client(address, timeout='30s') as client:
            client.wait_for_workers(2, timeout=60)
        out = tmp_path / 'out'
        proc = subprocess.Popen([*CLI, str(uninterrupted['spec']), '--out', str(out),
                                 '--scheduler', address, '--solver', 'scalar', '--no-progress',
                                 '--stall-timeout', str(STALL_TIMEOUT_S)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        _wait_for_parts(proc, out, 2)
        _stop(workers)                     # every worker dies at once (SIGKILL)
        try:
            stdout, stderr = proc.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            raise AssertionError(f'no stall timeout: {proc.communicate()[1][-3000:]}') from None
        assert proc.returncode == 2, stderr
        lines = stderr.strip().splitlines()
        assert 'the Dask cluster has no workers; waiting up to 6 s' in stderr, stderr
        assert '(no workers) finished no chunk in 6 s' in lines[-1], stderr
        assert 'finished cases are kept' in lines[-1], stderr
        assert 'Traceback' not in stderr
        kept = pq.read_table(out / 'cases.parquet')
        assert kept.num_rows >= 48 and kept.equals(read_table(out))
        whole = uninterrupted['table']
        assert kept.equals(whole.filter(pc.is_in(whole['case'], kept['case'])))
        # the cluster is back: --resume finishes the sweep, equal to the local run
        workers = _dask('worker', address, '--nworkers', '2', '--nthreads', '1',
                        '--no-dashboard', '--host', '127.0.0.1',
                        '--local-directory', str(tmp_path / 'dask2'))
        sweep(uninterrupted['spec'], '--out', out, '--resume', '--scheduler', address,
              '--solver', 'scalar', '--no-progress')
        assert read_table(out).equals(whole)
    finally:
        if workers is not None:
            _stop(workers)
        _stop(scheduler)


def test_spec_hash_covers_what_defines_the_cases(uninterrupted):
    from lv_aeroelastic.sweep.spec import SweepSpec
    from lv_aeroelastic.sweep.store import spec_hash
    spec = SweepSpec.from_file(uninterrupted['spec'])
    data = spec.resolved()
    same = {**data, 'levels': {'peak_in_regime': [2.0]}, 'plot': 'fig10'}
    assert spec_hash(same) == spec_hash(data)
    assert spec_hash(SweepSpec.from_file(uninterrupted['spec'], seed=12).resolved()) != \
        spec_hash(data)
    changed = SweepSpec({**data, 'after_exit_s': 0.5}).resolved()
    assert spec_hash(changed) != spec_hash(data)
