# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``docs/benchmarks.md`` from ``out/bench.json``: the benchmark table ``make bench`` writes.

Each section of the report is one row: what it measures, its headline figures (the ratios to
the baselines measured in the same run, and the targets), and when and under what load it ran.
Below the table every section's figures are listed in full. A partial run
(``tools/bench.py --sections a,b``) merges into ``out/bench.json``, so the page keeps the other
sections' rows from their own runs, each with its own date, machine and load.

Also: :class:`LoadSampler`, the 1-minute load average sampled while a section runs, and
:func:`machine`, what the run ran on.
"""

import datetime
import json
import os
from pathlib import Path
import platform
import threading

# section (tools/bench.py --sections) -> its key in the report and what it measures, in the
# table's order (a report's own ``labels`` win: they are the run's)
SECTION_KEYS = {
    'solver': ('solver_120s_paper_example_1kHz', 'exact solver against real time and scipy'),
    'modes': ('modes_120s_1kHz', 'offline: two modes against one'),
    'process': ('whole_process_120s_paper_example_1kHz',
                'whole process: simulate --csv, --parquet against a plain-Python marcher'),
    'bag': ('bag_vs_parquet_600s_two_mode_1kHz',
            'bag against Parquet: two-mode vehicle, 600 s at 1 kHz'),
    'memory': ('memory_simulate_1kHz', 'peak RSS of simulate, an hour at 1 kHz'),
    'engines': ('engines_1kHz', 'offline: an engine, at rest and commanded at 200 Hz'),
    'sweep': ('sweep_paper_20000', 'sweep: 20000 and 200000 cases'),
    'sweep_vehicle': ('sweep_vehicle_buffet_1000',
                      'sweep: 1000 vehicle cases (3 modes, 2 IMUs, buffet)'),
    'sweep_engines': ('sweep_vehicle_engine_1000',
                      'sweep: 1000 vehicle cases with gimbal commands in the flight'),
    'sweep_schedule': ('sweep_schedule_ascent',
                       'sweep: scheduled vehicle cases against unscheduled'),
    'batch': ('batch_kernel_20000', 'batch kernel in-process: 20000 cases'),
    'buffet': ('buffet_generator_200Hz', 'buffet generator'),
    'node': ('node_1kHz', 'node CPU and ticks at 1 kHz against a bare rclpy node'),
    'vehicle': ('vehicle_node_1kHz', 'vehicle node against a bare node; buffet on against off'),
    'latency': ('latency', 'Mach step to the first output against one-way DDS'),
    'recording': ('recording_1kHz', 'node ticks and writer backlog, recording against not'),
    'replay': ('replay_rate_change', 'flight_replay /clock before and after a live rate change'),
    'foxglove': ('foxglove_live_view_1kHz', 'node CPU per tick with the Foxglove live view'),
    'lockstep': ('lockstep_frames_per_s', 'lockstep frames/s against a bare ping-pong'),
    'node_engine': ('node_engine_cpu', 'node CPU with an engine against without'),
    'schedule': ('schedule_node_1kHz', 'node CPU with a scheduled vehicle against unscheduled'),
}
# words that mark a figure as a headline: ratios to a baseline, rates, targets
HEADLINE_WORDS = ('_over_', 'ratio', 'speedup', 'per_s', 'target', 'overhead', 'p99',
                  'peak_rss', 'cases_s', 'fps', 'frames')
HEADLINES = 6


def machine() -> dict:
    """Describe this machine: cores, CPU model, memory, OS (as /proc tells; '' if unknown)."""
    model = ''
    memory_gb = None
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
        for line in Path('/proc/meminfo').read_text().splitlines():
            if line.startswith('MemTotal:'):
                memory_gb = round(int(line.split()[1]) / 1024 ** 2, 1)
                break
    except OSError:
        pass
    return {'cores': os.cpu_count(), 'cpu': model or platform.processor(),
            'memory_gb': memory_gb, 'system': f'{platform.system()} {platform.release()}'}


class LoadSampler:
    """The 1-minute load average every ``period`` s while in the ``with`` block."""

    def __init__(self, period: float = 2.0):
        self.period = period
        self.samples = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while True:
            self.samples.append(os.getloadavg()[0])
            if self._stop.wait(self.period):
                return

    def __enter__(self):
        self.started = datetime.datetime.now(datetime.timezone.utc)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.samples.append(os.getloadavg()[0])

    def run_info(self, host: dict) -> dict:
        """Return the ``runs`` entry of a section measured in this block."""
        s = self.samples
        return {'date': self.started.strftime('%Y-%m-%d %H:%M UTC'), 'machine': host,
                'load_1min': {'min': round(min(s), 2), 'mean': round(sum(s) / len(s), 2),
                              'max': round(max(s), 2)}}


def flatten(value, prefix='') -> list:
    """(dotted key, scalar) pairs of a nested report section, in its order."""
    if isinstance(value, dict):
        pairs = []
        for key, item in value.items():
            pairs += flatten(item, f'{prefix}.{key}' if prefix else str(key))
        return pairs
    return [(prefix, value)]


def value_text(value) -> str:
    """Return a figure as the report holds it; lists inline."""
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(value_text(v) for v in value) + ']'
    return str(value)


def headlines(section) -> str:
    """Return the headline figures: ratios, rates, targets (else the first figures)."""
    pairs = [(k, v) for k, v in flatten(section) if not isinstance(v, (list, dict))]
    chosen = [(k, v) for k, v in pairs if any(w in k for w in HEADLINE_WORDS)]
    chosen = (chosen or pairs)[:HEADLINES]
    return '<br>'.join(f'`{k}` {value_text(v)}' for k, v in chosen)


def run_text(info, host) -> str:
    """When a row was measured and under what load (and on what, if not the page's machine)."""
    if not info:
        return 'not recorded'
    load = info.get('load_1min', {})
    text = f"{info.get('date', '?')}, load {load.get('mean', '?')} (max {load.get('max', '?')})"
    if info.get('machine') and info['machine'] != host:
        text += f", on {machine_text(info['machine'])}"
    return text


def machine_text(host: dict) -> str:
    """One line: cores, CPU model, memory."""
    memory = f", {host['memory_gb']} GB" if host.get('memory_gb') else ''
    return f"{host.get('cores', '?')} cores, {host.get('cpu') or 'CPU unknown'}{memory}"


def page(report: dict) -> str:
    """Return the markdown of docs/benchmarks.md for a (merged) report."""
    runs = report.get('runs', {})
    host = report.get('machine', {})
    dates = sorted(info['date'] for info in runs.values() if 'date' in info)
    labels = report.get('labels', {})
    lines = [
        '<!-- Generated by tools/bench.py (`make bench`) from out/bench.json: run it, do not '
        'edit this page. -->', '',
        '# Benchmarks', '',
        '`make bench` (`tools/bench.py`) measures each figure against a baseline measured in '
        'the same run, writes `out/bench.json` and this page. Nothing here is asserted by the '
        'tests: the figures move with the machine and its load, which each row states. '
        '`tools/bench.py --sections a,b` runs some sections; their rows are replaced and the '
        'others kept from their own runs.', '',
        f'Machine (latest run): {machine_text(host)}' + (
            f", {host['system']}" if host.get('system') else '') + '.  ',
        f'Runs: {dates[0]} to {dates[-1]}.' if dates else 'Runs: dates not recorded.', '',
        '| section | what | headline figures | measured |', '|---|---|---|---|']
    present = [(s, k, labels.get(k, label)) for s, (k, label) in SECTION_KEYS.items()
               if k in report]
    for section, key, label in present:
        lines.append(f'| `{section}` | {label} | {headlines(report[key])} | '
                     f'{run_text(runs.get(key), host)} |')
    missing = [s for s, (k, _) in SECTION_KEYS.items() if k not in report]
    if missing:
        lines += ['', 'Not measured yet: ' + ', '.join(f'`{s}`' for s in missing) + '.']
    lines += ['', '## Every figure', '']
    for section, key, label in present:
        lines += [f'### `{section}`: {label}', '', '| figure | value |',
                  '|---|---|']
        lines += [f'| `{k}` | {value_text(v)} |' for k, v in flatten(report[key])]
        lines.append('')
    # the report itself, so that a partial run in a fresh clone (no out/bench.json) keeps
    # the committed rows: see :func:`previous_report`
    lines += ['', EMBED, json.dumps(report, indent=1), '-->']
    return '\n'.join(lines).rstrip() + '\n'


EMBED = '<!-- bench.json (the report this page was made from; tools/bench.py merges into it)'


def previous_report(out_json: Path, page_file: Path):
    """Return what a partial run merges into: out/bench.json, else the page's report."""
    for path, embedded in ((out_json, False), (page_file, True)):
        try:
            text = path.read_text()
            if embedded:
                start = text.index(EMBED) + len(EMBED)
                text = text[start:text.rindex('-->')]
            return json.loads(text)
        except (OSError, ValueError):
            continue
    return {}


def merge(old, new: dict) -> dict:
    """
    Return ``new`` over ``old`` (out/bench.json before a partial run): new sections win.

    ``runs`` and ``labels`` are merged per section, so the kept sections keep their own date,
    machine and load; an old report that is no mapping (unreadable) is dropped.
    """
    if not isinstance(old, dict):
        return new
    nested = {key: {**(old.get(key) or {}), **(new.get(key) or {})}
              for key in ('runs', 'labels')}
    return {**old, **new, **nested}


def write_page(report: dict, target: Path) -> Path:
    """Write docs/benchmarks.md for ``report`` (the merged out/bench.json)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(page(report))
    return target
