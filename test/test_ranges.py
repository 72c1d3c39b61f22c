# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
No parameter set inside the declared ranges gives a traceback (issue 7 item 2).

A property-style test over :data:`lv_aeroelastic.core.params.SPECS`: every numeric model
parameter at its minimum and at its maximum, the others drawn at random, plus fully random
sets; each runs ``analyze`` and ``simulate --csv`` (some ``--flight default``) through
``lv_aeroelastic.cli.main`` in this process. The command must return 0 (strict JSON, finite
numbers, a CSV of finite values with one row per sample) or 2 (a refused combination: one line
on stderr), and must not raise. Draws come from a seeded numpy generator, so a case id names
one reproducible parameter set (the failure message prints it as ``--set`` arguments).
Numbers with wide ranges are drawn log-uniformly, so both ends of e.g. ``flow_lag_s`` in
[1e-5, 1] s are exercised, not just the upper decade.
"""

import contextlib
import csv
import io
import json
import math
import os
import signal

from lv_aeroelastic.cli import main
from lv_aeroelastic.core.params import SPECS
import numpy as np
import pytest

SEED = 20260707
# more with LV_RANGE_CASES=N (a deeper search; the default keeps the test within seconds)
RANDOM_CASES = int(os.environ.get('LV_RANGE_CASES', '100'))
SECONDS_PER_RUN = 20  # a hang is a failure too (e.g. an event loop that no longer advances)
NUMERIC = [s for s in SPECS if s.group == 'model' and s.value_type in (float, int)]
CHOICES = [s for s in SPECS if s.group == 'model' and s.choices]
TABLES = (('buffet_psd_frequency_hz', 'buffet_psd'), ('buffet_mach', 'buffet_rms_scale'))
BY_NAME = {s.name: s for s in SPECS}


def _draw(spec, rng):
    """One value in [minimum, maximum]: an end, the default, or log-uniform / uniform inside."""
    lo, hi = spec.minimum, spec.maximum
    pick = rng.random()
    if pick < 0.1:
        value = lo
    elif pick < 0.2:
        value = hi
    elif pick < 0.3:
        value = spec.default
    elif lo > 0 and hi / lo > 100:
        value = math.exp(rng.uniform(math.log(lo), math.log(hi)))
    elif lo < 0 < hi:  # zero is special here (rest: z_ic = z'_ic = 0)
        value = 0.0 if rng.random() < 0.15 else rng.choice([-1, 1]) * math.exp(
            rng.uniform(math.log(hi * 1e-7), math.log(hi)))
    elif lo == 0 and hi > 100:
        value = 0.0 if rng.random() < 0.2 else math.exp(rng.uniform(math.log(1e-6), math.log(hi)))
    else:
        value = rng.uniform(lo, hi)
    if spec.value_type is int:
        return int(min(max(round(value), lo), min(hi, 2 ** 62)))
    return float(min(max(value, lo), hi))


def _table(x_spec, y_spec, rng):
    """Return a valid table: 2-4 strictly increasing abscissae, ordinates within range."""
    n = int(rng.integers(2, 5))
    x = np.sort(rng.uniform(max(x_spec.minimum, 1e-3), min(x_spec.maximum, 50.0), n))
    x = x + np.arange(n) * 1e-3  # strictly increasing even if two draws coincide
    y = rng.uniform(y_spec.minimum, min(y_spec.maximum, 10.0), n)
    return [float(v) for v in x], [float(v) for v in y]


def parameter_set(case: str) -> dict:
    """Return the parameter set a case id names: ``edge-NAME-min|max`` or ``random-K``."""
    rng = np.random.default_rng([SEED, sum(map(ord, case)), len(case)])
    values = {s.name: _draw(s, rng) for s in NUMERIC}
    if values['mach_min'] > values['mach_max']:  # a band in most cases; refusals from edges
        values['mach_min'], values['mach_max'] = values['mach_max'], values['mach_min']
    for spec in CHOICES:
        values[spec.name] = str(rng.choice(spec.choices))
    for x_name, y_name in TABLES:
        if rng.random() < 0.3:
            values[x_name], values[y_name] = _table(BY_NAME[x_name], BY_NAME[y_name], rng)
    kind, *rest = case.split('-')
    if kind == 'edge':
        spec = BY_NAME[rest[0]]
        values[spec.name] = spec.minimum if rest[1] == 'min' else spec.maximum
    elif kind == 'rest':  # the Hopf case from exact rest (Fig. 10), the rest at random
        values.update(critical_deflection=0.0, initial_displacement=0.0, initial_velocity=0.0)
    return values


def _text(value) -> str:
    if isinstance(value, list):
        return '[' + ', '.join(repr(v) for v in value) + ']'
    return repr(value) if not isinstance(value, str) else value


def set_args(values: dict) -> list:
    """Return ``--set KEY=VALUE`` arguments for a parameter set."""
    args = []
    for name, value in values.items():
        args += ['--set', f'{name}={_text(value)}']
    return args


CASES = ([f'edge-{s.name}-{end}' for s in NUMERIC for end in ('min', 'max')]
         + [f'rest-{k}' for k in range(10)] + [f'random-{k}' for k in range(RANDOM_CASES)])


def _strict(text: str):
    def refuse(name):
        raise ValueError(f'non-finite number {name} in the JSON output')
    return json.loads(text, parse_constant=refuse)


@contextlib.contextmanager
def _deadline(seconds: int, what: str):
    def expire(signum, frame):
        raise TimeoutError(f'{what} did not finish within {seconds} s')
    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run(argv: list, values: dict):
    """Run main(argv) in-process; return (status, stdout, stderr), failing on an exception."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            with _deadline(SECONDS_PER_RUN, argv[0]):
                status = main(argv)
        except Exception as error:  # noqa: B902 - any escape is the failure: say the case
            error.add_note(f'{argv[0]} with {" ".join(set_args(values))}')
            raise
    return status, out.getvalue(), err.getvalue()


def check_status(status, stdout, stderr, values, command):
    """0 with output, or 2 with exactly one error line and nothing on stdout."""
    where = f'{command} with {" ".join(set_args(values))}'
    assert status in (0, 2), f'{where}: exit status {status}, stderr {stderr!r}'
    if status == 2:
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('lv_aeroelastic: error: '), \
            f'{where}: refusal must be one line, got {stderr!r}'
        assert not stdout, where
        return None
    return _strict(stdout)


@pytest.mark.parametrize('case', CASES)
def test_analyze_never_raises(case):
    values = parameter_set(case)
    times = '0,0.5,4,100'
    status, stdout, stderr = run(['analyze', *set_args(values), '--times', times], values)
    data = check_status(status, stdout, stderr, values, 'analyze')
    if data is not None:
        assert len(data['envelope']) == len(data['fraction_of_limit_cycle']) == 4
        assert all(r is not None and r >= 0.0 for r in data['envelope']), data['envelope']


@pytest.mark.parametrize('case', CASES)
def test_simulate_never_raises(case, tmp_path):
    values = parameter_set(case)
    target = tmp_path / 'run.csv'
    flight = sum(map(ord, case)) % 4 == 0  # about a quarter of the cases fly the default pass
    extra = ['--flight', 'default', '--duration', '3'] if flight else ['--duration', '0.5']
    status, stdout, stderr = run(['simulate', *set_args(values), *extra, '--rate', '200',
                                  '--csv', str(target)], values)
    summary = check_status(status, stdout, stderr, values, 'simulate')
    if summary is None:
        return
    with open(target, newline='') as stream:
        rows = list(csv.reader(stream))[1:]
    assert len(rows) == summary['samples'] == (601 if flight else 101)
    data = np.array(rows, dtype=float)
    bad = ~np.isfinite(data)
    assert not bad.any(), f'non-finite values in rows {np.flatnonzero(bad.any(axis=1))[:5]}'
