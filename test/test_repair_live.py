# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``repair`` never loses what a writer still writes, or a chunk it cannot read.

A bag whose writer is alive (another process, or this one, holding its :class:`BagWriter`)
is refused in one line and left byte for byte as it was; once the writer is SIGKILLed the
same bag is repaired. A file cut before its first whole chunk is left as it is (exit 2).
"""

import hashlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from lv_aeroelastic import cli
from lv_aeroelastic.storage import topics
from lv_aeroelastic.storage.bags import BagWriter, extent, read_bag
from lv_aeroelastic.storage.messages import float64
from ros_helpers import ROOT

WRITER = """
import sys, time
from lv_aeroelastic.storage import topics
from lv_aeroelastic.storage.bags import BagWriter
from lv_aeroelastic.storage.messages import float64
w = BagWriter(sys.argv[1], chunk_size=4096)
w.add_topic('/displacement', topics.FLOAT64, topics.OUTPUT_QOS)
for k in range(3000):
    w.write('/displacement', float64(k * 1e-3), 10 ** 9 + k * 10 ** 6)
w.flush()
print('flushed', flush=True)
k = 3000
while True:   # a node going on: a message now and then, flushed
    w.write('/displacement', float64(k * 1e-3), 10 ** 9 + k * 10 ** 6)
    k += 1
    if k % 50 == 0:
        w.flush()
    time.sleep(0.002)
"""


def digest(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def repair_line(capsys, target):
    status = cli.main(['repair', str(target)])
    out, err = capsys.readouterr()
    return status, out, err.strip().splitlines()


def test_a_bag_a_live_process_writes_is_refused_and_a_killed_ones_repaired(tmp_path, capsys):
    bag = tmp_path / 'live'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True,
                            env={**os.environ, 'PYTHONPATH': str(ROOT)})
    try:
        assert proc.stdout.readline().strip() == 'flushed'
        mcap = bag / 'live_0.mcap'
        for target in (bag, mcap):
            os.kill(proc.pid, signal.SIGSTOP)   # a still picture to compare with
            try:
                before = digest(bag)
                status, out, lines = repair_line(capsys, target)
                assert status == 2 and len(lines) == 1 and out == '', (status, out, lines)
                assert 'being written' in lines[0] and 'unchanged' in lines[0]
                assert digest(bag) == before
            finally:
                os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.3)   # it goes on writing into the same file
        assert extent(mcap).messages > 3000
        proc.kill()
        proc.wait(timeout=10)
        held = extent(mcap)
        status, out, lines = repair_line(capsys, bag)
        assert status == 0, lines
        report = json.loads(out)
        assert report['complete'] and report['messages'] == held.messages > 3000
    finally:
        proc.kill()
        proc.wait(timeout=10)


def test_this_process_s_own_open_writer_is_respected(tmp_path, capsys):
    writer = BagWriter(tmp_path / 'own', chunk_size=1024)
    writer.add_topic('/displacement', topics.FLOAT64, topics.OUTPUT_QOS)
    for k in range(500):
        writer.write('/displacement', float64(float(k)), 10 ** 9 + k)
    writer.flush()
    status, _, lines = repair_line(capsys, tmp_path / 'own')
    assert status == 2 and 'being written' in lines[0]
    writer.close()
    status, out, _ = repair_line(capsys, tmp_path / 'own')   # closed: complete, untouched
    assert status == 0 and json.loads(out)['rewritten'] is False
    assert len(read_bag(tmp_path / 'own').messages) == 500


def test_a_file_cut_inside_its_first_chunk_is_left_as_it_is(tmp_path, capsys):
    source = tmp_path / 'src'
    writer = BagWriter(source, chunk_size=1 << 16)
    writer.add_topic('/displacement', topics.FLOAT64, topics.OUTPUT_QOS)
    for k in range(5000):
        writer.write('/displacement', float64(float(k)), 10 ** 9 + k)
    writer.close()
    data = (source / 'src_0.mcap').read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    target = cut / 'cut_0.mcap'
    # the longest prefix with no readable message: it ends inside the first chunk
    low, high = 8, len(data)
    while high - low > 1:
        mid = (low + high) // 2
        target.write_bytes(data[:mid])
        low, high = (mid, high) if extent(target).messages == 0 else (low, mid)
    target.write_bytes(data[:low])
    assert low > 1000   # a partial chunk is in there
    before = digest(cut)
    status, _, lines = repair_line(capsys, cut)
    assert status == 2 and len(lines) == 1, lines
    assert 'no whole chunk' in lines[0] and 'as it is' in lines[0]
    assert digest(cut) == before
    target.write_bytes(data[:high + 200])   # one chunk whole: repaired
    status, out, lines = repair_line(capsys, cut)
    assert status == 0 and json.loads(out)['messages'] > 0, lines


def test_the_run_bag_writer_of_simulate_holds_the_same_lock(tmp_path, capsys):
    """``simulate --out`` writes through the node's BagWriter: a run in progress is refused."""
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.storage.run_bag import BagRunWriter
    writer = BagRunWriter(tmp_path / 'run', make_parameters({}))
    status, _, lines = repair_line(capsys, tmp_path / 'run')
    assert status == 2 and 'being written' in lines[0]
    writer.writer.abort()   # a writer that gave up (a write error) no longer holds it
    status, _, lines = repair_line(capsys, tmp_path / 'run')
    assert 'being written' not in ' '.join(lines)
