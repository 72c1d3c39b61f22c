# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The suite's own set-up: a DDS domain per pytest-xdist worker, each test's layer marker."""

import fcntl
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest
from ros_helpers import ROOT
from suite_layers import file_layer, LAYERS

HERE = Path(__file__).resolve().parent
PROBE = os.environ.get('LV_DOMAIN_PROBE')


@pytest.mark.skipif(not PROBE, reason='run by test_each_worker_holds_a_domain_of_its_own')
@pytest.mark.parametrize('k', range(6))
def test_domain_probe(k):
    """Write this worker's ROS_DOMAIN_ID and whether this process holds its lock."""
    domain = int(os.environ['ROS_DOMAIN_ID'])
    with open(f'/tmp/lv_aeroelastic_ros_domain_{domain}.lock', 'a') as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            held = False
        except OSError:
            held = True   # by conftest's open file: a second open of it cannot lock it
    line = {'worker': os.environ.get('PYTEST_XDIST_WORKER'), 'pid': os.getpid(),
            'domain': domain, 'held': held}
    with open(PROBE, 'a') as out:
        out.write(json.dumps(line) + '\n')


@pytest.mark.parametrize('explicit', [None, '7'])
def test_each_worker_holds_a_domain_of_its_own(tmp_path, explicit):
    """Under ``-n 2`` each worker allocates its own domain, also past an explicit one."""
    probe = tmp_path / 'probe.jsonl'
    env = {k: v for k, v in os.environ.items() if k not in ('ROS_DOMAIN_ID',)}
    env['LV_DOMAIN_PROBE'] = str(probe)
    if explicit:
        env['ROS_DOMAIN_ID'] = explicit
    proc = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                           '-n', '2', '--dist', 'load', f'{HERE.name}/{Path(__file__).name}',
                           '-k', 'test_domain_probe'], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = [json.loads(line) for line in probe.read_text().splitlines()]
    assert len(lines) == 6 and all(line['held'] for line in lines), lines
    workers = {line['worker']: (line['pid'], line['domain']) for line in lines}
    assert set(workers) == {'gw0', 'gw1'}, lines   # both ran probes
    (pid_a, domain_a), (pid_b, domain_b) = workers.values()
    assert pid_a != pid_b and domain_a != domain_b, lines
    assert int(os.environ['ROS_DOMAIN_ID']) not in (domain_a, domain_b)   # not this run's
    assert explicit is None or int(explicit) not in (domain_a, domain_b)


def test_every_test_module_has_one_layer():
    """The layer of a module is the highest it uses; the rules on modules known to be so."""
    layers = {path.stem: file_layer(path) for path in HERE.glob('test_*.py')}
    assert set(layers.values()) <= set(LAYERS)
    expected = {'test_solver': 'core', 'test_analytic': 'core', 'test_buffet': 'storage',
                'test_batch': 'sweep', 'test_plotting': 'cli', 'test_fuzz_inputs': 'cli',
                'test_live_view': 'ros', 'test_node': 'ros', 'test_lockstep': 'ros'}
    assert {name: layers[name] for name in expected} == expected


def test_every_collected_test_has_one_layer_marker(request):
    """Each test of this session carries exactly one layer's marker (``-m core`` ... lint)."""
    for item in request.session.items:
        names = {mark.name for mark in item.iter_markers()} & {*LAYERS, 'lint'}
        assert len(names) == 1, (item.nodeid, names)
