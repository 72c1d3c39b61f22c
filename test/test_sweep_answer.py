# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A sweep says its answer: p99.87 and maximum with its case, failures, files; its picture."""

import json
from pathlib import Path
import subprocess
import sys

from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep.plot import HISTOGRAMS, STRIP_HALF_WIDTH, sweep_figure
from lv_aeroelastic.sweep.results import numbers, read_table
from lv_aeroelastic.sweep.spec import SweepSpec
import numpy as np
import pytest

# a short pass; critical_deflection's draws below 0 are refused (failed cases)
SPEC = f"""
cases: 16
seed: 11
base: {{params: {config_dir() / 'paper_example.yaml'}, set: {{rate_hz: 200.0}}}}
flight: {{mach_start: 0.84, mach_end: 0.97, acceleration_g: 3.0, aoa_deg: 0.5}}
after_exit_s: 0.3
dispersions:
  frequency_hz: {{uniform: [1.0, 2.0]}}
  critical_deflection: {{normal: [0.2, 0.2]}}
  flow_lag_s: {{grid: [0.005, 0.01, 0.02]}}
"""


@pytest.fixture(scope='module')
def swept(tmp_path_factory):
    root = tmp_path_factory.mktemp('answer')
    spec = root / 'answer.yaml'
    spec.write_text(SPEC)
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', 'sweep', str(spec), '--out',
                           str(root / 'out'), '--workers', '1', '--no-progress'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return spec, root / 'out', json.loads(proc.stdout)


def test_the_printed_answer_is_the_tables(swept):
    _, out, printed = swept
    table = read_table(out)
    rows = {r['case']: r for r in table.to_pylist()}
    ok = np.array([r['status'] == 'ok' for r in rows.values()])
    assert set(printed['answers']) == {'peak_in_regime', 'peak_after_exit'}
    for name, answer in printed['answers'].items():
        values = numbers(table, name)[ok]
        values = values[np.isfinite(values)]
        assert answer['count'] == values.size > 0
        assert answer['p99.87'] == np.percentile(values, 99.87)
        assert answer['max'] == values.max() == rows[answer['max_case']][name]
    failed = [{'case': c, 'status': r['status']} for c, r in rows.items() if r['status'] != 'ok']
    assert failed and printed['failed_cases'] == failed and printed['failed'] == len(failed)
    assert printed['files'] == {'cases': str(out / 'cases.parquet'),
                                'summary': str(out / 'summary.json'),
                                'plot': str(out / 'sweep.png')}
    assert all(Path(p).is_file() for p in printed['files'].values())
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['answers']['peak_in_regime']['max_case'] == \
        printed['answers']['peak_in_regime']['max_case']


def test_the_seed_columns_say_whose_seed(swept):
    _, out, _ = swept
    table = read_table(out)
    assert 'seed' not in table.column_names
    assert set(table.column('sweep_seed').to_pylist()) == {11}
    # the case's own seed: its buffet seed, from SeedSequence(sweep seed, spawn_key=(k, 1))
    expected = [int(np.random.SeedSequence(11, spawn_key=(k, 1)).generate_state(
        1, np.uint64)[0] >> np.uint64(11)) for k in range(16)]
    assert table.column('buffet_seed').to_pylist() == expected


def test_the_picture_has_a_title_units_a_strip_and_no_histogram_twice(swept):
    spec_file, out, _ = swept
    spec = SweepSpec.from_file(spec_file)
    table = read_table(out)
    fig = sweep_figure(spec, table)
    heading = fig._suptitle.get_text()
    assert str(spec_file) in heading and '16 of 16 cases' in heading and 'seed 11' in heading
    shown = [a for a in fig.axes if a.axison]
    for ax in shown:
        assert ax.get_xlabel().count('(') >= 1 and ax.get_ylabel().endswith(')'), \
            (ax.get_title(), ax.get_xlabel(), ax.get_ylabel())
    histograms = [a.get_title() for a in shown if a.get_ylabel() == 'cases (count)']
    assert sorted(histograms) == sorted(HISTOGRAMS) and 'amplitude_at_exit' not in histograms
    (strip,) = [a for a in shown if a.get_xlabel().startswith('flow_lag_s')]
    assert [t.get_text() for t in strip.get_xticklabels()] == ['0.005', '0.01', '0.02']
    x = np.concatenate([line.get_xdata() for line in strip.get_lines()])
    ok = np.array([s == 'ok' for s in table.column('status').to_pylist()])
    lag = numbers(table, 'flow_lag_s')[ok]
    column = np.round(x).astype(int)
    # each case in its value's column
    assert np.all(np.abs(x - column) <= STRIP_HALF_WIDTH + 1e-12)
    assert sorted(np.array([0.005, 0.01, 0.02])[column]) == sorted(lag)
