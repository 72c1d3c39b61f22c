# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The documentation says what the code does: generated pages current, examples that run."""

import importlib
import json
from pathlib import Path
import re
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
TOOLS = ROOT / 'tools'


def tool(name: str):
    """Import tools/<name>.py."""
    sys.path.insert(0, str(TOOLS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(TOOLS))


def test_generated_pages_are_current():
    proc = subprocess.run([sys.executable, str(TOOLS / 'docs.py'), '--check'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_check_names_a_stale_page(tmp_path, monkeypatch):
    docs = tool('docs')
    monkeypatch.setattr(docs, 'ROOT', tmp_path)
    (tmp_path / 'docs').mkdir()
    (tmp_path / 'docs' / 'parameters.md').write_text(docs.parameters_page().replace(
        '[0.0001, 0.99]', '(0, 1)'))
    assert docs.main(['--check']) == 1
    assert docs.main([]) == 0
    assert docs.main(['--check']) == 0


def test_parameter_ranges_are_the_checks():
    """Every range the page prints is the one the parameter table enforces, edges included."""
    from lv_aeroelastic.core.params import SPECS
    from lv_aeroelastic.errors import ParameterError
    page = (ROOT / 'docs' / 'parameters.md').read_text()
    checked = 0
    for spec in SPECS:
        if spec.minimum is None or spec.value_type is not float:
            continue
        row = next(line for line in page.splitlines() if line.startswith(f'| `{spec.name}` |'))
        low, high = (float(x) for x in re.search(r'\[([^,\]]+), ([^\]]+)\]', row).groups())
        spec.check(low)
        spec.check(high)
        for outside in (low - abs(low) * 1e-3 - 1e-9, high + abs(high) * 1e-3 + 1e-9):
            with pytest.raises(ParameterError):
                spec.check(outside)
        checked += 1
    assert checked > 20


def report_with(sections: dict, date: str) -> dict:
    bench_page = tool('bench_page')
    host = {'cores': 2, 'cpu': 'test CPU', 'memory_gb': 4.0, 'system': 'Linux'}
    runs = {key: {'date': date, 'machine': host, 'load_1min': {'min': 1, 'mean': 1.5, 'max': 2}}
            for key in sections}
    labels = dict(bench_page.SECTION_KEYS.values())
    return {'machine': host, 'runs': runs, 'labels': {k: labels[k] for k in sections},
            **sections}


def test_bench_page_partial_run_updates_only_its_rows(tmp_path):
    bench_page = tool('bench_page')
    page = tmp_path / 'benchmarks.md'
    full = report_with({'solver_120s_paper_example_1kHz': {'real_time_ratio': 577.0},
                        'buffet_generator_200Hz': {'hour_over_normal_draws': 5.1}},
                       '2026-01-01 10:00 UTC')
    bench_page.write_page(full, page)
    # a fresh clone: no out/bench.json, the page's own report is merged into
    old = bench_page.previous_report(tmp_path / 'missing.json', page)
    assert old == full
    partial = report_with({'buffet_generator_200Hz': {'hour_over_normal_draws': 4.0}},
                          '2026-02-02 11:00 UTC')
    bench_page.write_page(bench_page.merge(old, partial), page)
    rows = {line.split(' | ')[0]: line for line in page.read_text().splitlines()
            if line.startswith('| `')}
    assert '577' in rows['| `solver`'] and '2026-01-01 10:00 UTC' in rows['| `solver`']
    assert '`hour_over_normal_draws` 4' in rows['| `buffet`']
    assert '2026-02-02 11:00 UTC' in rows['| `buffet`']
    assert 'load 1.5 (max 2)' in rows['| `buffet`']


def test_bench_page_reads_a_report_without_run_records(tmp_path):
    """out/bench.json as tools/bench.py wrote it before it recorded dates and loads."""
    bench_page = tool('bench_page')
    old = tmp_path / 'bench.json'
    old.write_text(json.dumps({'machine': {'cores': 2},
                               'node_1kHz': {'node_events': {'cpu_share_of_one_core': 0.42},
                                             'physics_cpu_overhead_events': 0.22}}))
    merged = bench_page.merge(bench_page.previous_report(old, tmp_path / 'none.md'),
                              report_with({'latency': {'p99_ms': 2.6}}, '2026-03-03 12:00 UTC'))
    text = bench_page.page(merged)
    assert '| `node` | node CPU and ticks' in text and 'not recorded' in text
    assert '`physics_cpu_overhead_events` 0.22' in text
    assert '| `latency` |' in text


def fenced_blocks(text: str, language: str) -> list:
    """Return the contents of the ```language blocks of a markdown text, in order."""
    return re.findall(rf'^```{language}\n(.*?)^```$', text, flags=re.S | re.M)


def test_readme_python_example_prints_what_the_readme_says():
    section = (ROOT / 'README.md').read_text().split('## From Python', 1)[1].split('\n## ')[0]
    code, = fenced_blocks(section, 'python')
    expected, = fenced_blocks(section, 'text')
    proc = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == expected


def synopses(text: str) -> dict:
    """Subcommand -> the options its synopsis in docs/offline.md names."""
    found = {}
    command = None
    for line in text.split('## `simulate`')[0].splitlines():
        words = line.split()
        if words[:1] == ['lv_aeroelastic']:
            command = words[1]
            found[command] = set()
        elif not line.startswith('    '):
            command = None
        if command is not None:
            found[command] |= set(re.findall(r'--[a-z][a-z-]*', line))
    return found


def test_offline_synopses_name_the_options_of_help():
    documented = synopses((ROOT / 'docs' / 'offline.md').read_text())
    assert set(documented) == {'simulate', 'analyze', 'plot', 'info', 'export', 'repair',
                               'rerun', 'sweep', 'bode'}
    for command, options in documented.items():
        proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', command, '--help'],
                              cwd=ROOT, capture_output=True, text=True, timeout=60)
        usage = proc.stdout.split('\n\n')[0]
        assert options == set(re.findall(r'--[a-z][a-z-]*', usage)) - {'--help'}, command


def test_vehicle_file_example_is_a_valid_vehicle(tmp_path):
    from lv_aeroelastic.storage.config import load_vehicle
    text = (ROOT / 'docs' / 'vehicle_file.md').read_text()
    block = text.split('## Example, key by key')[1].split('\n## ')[0]
    yaml_text = '\n'.join(line[4:] for line in block.splitlines() if line.startswith('    '))
    (tmp_path / 'vehicle.yaml').write_text(yaml_text)
    vehicle = load_vehicle(str(tmp_path / 'vehicle.yaml'))
    assert [m.name for m in vehicle.modes] == ['bending_1']
    assert [s.name for s in vehicle.sensors] == ['imu_fwd']
    assert [e.name for e in vehicle.engines] == ['main'] and vehicle.buffet is not None


def test_python_page_examples_run():
    text = (ROOT / 'docs' / 'python.md').read_text()
    blocks = fenced_blocks(text, 'python')
    assert len(blocks) >= 4
    for code in blocks:
        proc = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
