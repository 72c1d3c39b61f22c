# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Every parameter set inside the declared ranges runs; every one outside is refused by name.

A property-style test over :data:`lv_aeroelastic.core.params.SPECS`:
every numeric model parameter at its minimum and at its maximum, the others drawn at random,
plus fully random sets; each runs ``analyze`` and ``simulate --csv`` (some ``--flight
default``) through ``lv_aeroelastic.cli.main`` in this process. Which outcome a set must have
is decided before it runs, from the documented rules alone (:func:`expected_refusal`): a set
that breaks a combination rule (a Mach band that is no band, a buffet table with power above
its Nyquist frequency or none at all) must be refused naming that parameter; the linearized
model may refuse a set naming ``linearized`` (Eqs. 39-40 have no amplitude to linearize at, or
an effective damping outside (-1, 1)), at most a third of such sets; every other set must
exit 0 with strict JSON of finite numbers and a CSV of finite values with one row per sample.
Then every numeric parameter just below its minimum and just above its maximum, non-finite
values and unknown choices, each in an otherwise valid set: refused (exit 2, one line on
stderr naming the parameter, nothing on stdout, no CSV written). ``test_case_counts`` checks
that both kinds are many, so a validator that refused everything, or nothing, fails.

Draws come from a seeded numpy generator, so a case id names one reproducible parameter set
(the failure message prints it as ``--set`` arguments). Numbers with wide ranges are drawn
log-uniformly, so both ends of e.g. ``flow_lag_s`` in [1e-5, 1] s are exercised.
"""

import contextlib
import csv
import io
import json
import math
import os
import signal

from lv_aeroelastic.cli import main
from lv_aeroelastic.core.buffet import MAX_TAPS, TAPS_PER_LOWEST_PERIOD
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


def _table(x_spec, y_spec, rng, top=50.0):
    """Return a valid table: 2-4 strictly increasing abscissae below top, ordinates in range."""
    n = int(rng.integers(2, 5))
    top = min(x_spec.maximum, top) - n * 1e-3
    x = np.sort(rng.uniform(max(x_spec.minimum, 1e-3), top, n))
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
            # most PSD tables within the Nyquist frequency; one in ten may pass it (a refusal)
            top = 50.0 if rng.random() < 0.1 else values['buffet_rate_hz'] / 2
            values[x_name], values[y_name] = _table(BY_NAME[x_name], BY_NAME[y_name], rng,
                                                    top if x_name.endswith('_hz') else 50.0)
    kind, *rest = case.split('-')
    if kind == 'edge':
        spec = BY_NAME[rest[0]]
        values[spec.name] = spec.minimum if rest[1] == 'min' else spec.maximum
    elif kind == 'rest':  # the Hopf case from exact rest (Fig. 10), the rest at random
        values.update(critical_deflection=0.0, initial_displacement=0.0, initial_velocity=0.0)
    elif kind == 'nyquist':  # power past buffet_rate_hz / 2, whatever the draws above gave
        rate = values['buffet_rate_hz']
        values['buffet_psd_frequency_hz'] = [rate / 4, rate * (0.51 + 0.1 * int(rest[0]))]
        values['buffet_psd'] = [1.0, 1.0]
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
         + [f'rest-{k}' for k in range(10)] + [f'nyquist-{k}' for k in range(3)]
         + [f'random-{k}' for k in range(RANDOM_CASES)])


def expected_refusal(values: dict, command: str) -> str | None:
    """
    Return the parameter a documented combination rule makes ``command`` refuse, or None.

    core/params.py: mach_min below mach_max. docs/model.md section 8 (simulate builds
    the buffet): a PSD table with a positive value needs two adjacent positive values, no
    power above the Nyquist frequency buffet_rate_hz / 2, and a lowest frequency with power
    that a shaping filter of at most MAX_TAPS taps (32 per lowest period) resolves.
    """
    if values['mach_min'] >= values['mach_max']:
        return 'mach_min'
    freq, psd = values.get('buffet_psd_frequency_hz', []), values.get('buffet_psd', [])
    if command == 'simulate' and any(v > 0 for v in psd):
        live = [i for i in range(len(psd) - 1) if psd[i] > 0 and psd[i + 1] > 0]
        if not live:
            return 'buffet_psd'
        low, high = freq[live[0]], freq[live[-1] + 1]
        rate = values['buffet_rate_hz']
        if high > rate / 2 * (1 + 1e-12) or TAPS_PER_LOWEST_PERIOD * rate / low > MAX_TAPS:
            return 'buffet_psd_frequency_hz'
    return None


def _below(spec):
    if spec.value_type is int:
        return spec.minimum - 1
    return spec.minimum - max(abs(spec.minimum) * 1e-3, 1e-6)


def _above(spec):
    if spec.value_type is int:
        return spec.maximum + 1
    return spec.maximum + max(abs(spec.maximum) * 1e-3, 1e-6)


# outside the ranges: each in a valid set (the defaults), which must then be refused by name
OUT_OF_RANGE = {
    **{f'below-{s.name}': (s.name, _below(s)) for s in NUMERIC},
    **{f'above-{s.name}': (s.name, _above(s)) for s in NUMERIC},
    **{f'{word}-{s.name}': (s.name, word) for s in NUMERIC if s.value_type is float
       for word in ('nan', 'inf', '-inf')},
    **{f'choice-{s.name}': (s.name, 'bogus') for s in CHOICES},
    **{f'element-{s.name}': (s.name, [1.0, float(_above(s))]) for s in SPECS
       if s.group == 'model' and s.value_type is tuple},
}


def _strict(text: str):
    def refuse(name):
        raise ValueError(f'non-finite number {name} in the JSON output')
    return json.loads(text, parse_constant=refuse)


@contextlib.contextmanager
def _deadline(seconds: int, what: str):
    """Fail a run past ``seconds`` of this process's CPU time (not wall time: a loaded machine)."""
    def expire(signum, frame):
        raise TimeoutError(f'{what} did not finish within {seconds} s of CPU time')
    previous = signal.signal(signal.SIGPROF, expire)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)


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


def check_status(status, stdout, stderr, values, command, refusal=None, may_refuse=None):
    """
    Check one run against its expected outcome; return its JSON output, or None if refused.

    ``refusal``: the parameter the run must be refused naming. ``may_refuse``: a word a
    refusal may name instead of running (the linearized model's own limits). Otherwise the
    run must exit 0 with JSON on stdout.
    """
    where = f'{command} with {" ".join(set_args(values))}'
    assert status in (0, 2), f'{where}: exit status {status}, stderr {stderr!r}'
    if status == 2:
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('lv_aeroelastic: error: '), \
            f'{where}: refusal must be one line, got {stderr!r}'
        assert not stdout, where
        named = refusal or may_refuse
        assert named is not None, f'{where}: refused a valid set: {lines[0]}'
        assert named in lines[0], f'{where}: the refusal does not name {named}: {lines[0]}'
        return None
    assert refusal is None, f'{where}: ran although {refusal} breaks a rule'
    return _strict(stdout)


def _finite_numbers(data) -> bool:
    """Return whether every number of a JSON document is finite (None, text, flags aside)."""
    if isinstance(data, dict):
        return all(_finite_numbers(v) for v in data.values())
    if isinstance(data, list):
        return all(_finite_numbers(v) for v in data)
    if isinstance(data, float):
        return math.isfinite(data)
    return True


LINEARIZED_REFUSED = {}    # case -> refused?, over this run: at most a third may be


def _may_refuse(values, case, command):
    return 'linearized' if values['model'] == 'linearized' else None


@pytest.mark.parametrize('case', CASES)
def test_analyze_runs_every_valid_set(case):
    values = parameter_set(case)
    times = '0,0.5,4,100'
    status, stdout, stderr = run(['analyze', *set_args(values), '--times', times], values)
    data = check_status(status, stdout, stderr, values, 'analyze',
                        expected_refusal(values, 'analyze'),
                        _may_refuse(values, case, 'analyze'))
    if data is not None:
        assert len(data['envelope']) == len(data['fraction_of_limit_cycle']) == 4
        assert all(r is not None and r >= 0.0 for r in data['envelope']), data['envelope']
        assert _finite_numbers(data)


@pytest.mark.parametrize('case', CASES)
def test_simulate_runs_every_valid_set(case, tmp_path):
    values = parameter_set(case)
    target = tmp_path / 'run.csv'
    flight = sum(map(ord, case)) % 4 == 0  # about a quarter of the cases fly the default pass
    extra = ['--flight', 'default', '--duration', '3'] if flight else ['--duration', '0.5']
    status, stdout, stderr = run(['simulate', *set_args(values), *extra, '--rate', '200',
                                  '--csv', str(target)], values)
    refusal = expected_refusal(values, 'simulate')
    summary = check_status(status, stdout, stderr, values, 'simulate', refusal,
                           _may_refuse(values, case, 'simulate'))
    if values['model'] == 'linearized' and refusal is None:
        LINEARIZED_REFUSED[case] = summary is None
        refused = sum(LINEARIZED_REFUSED.values())
        assert refused <= 3 + len(LINEARIZED_REFUSED) // 3, \
            f'{refused} of {len(LINEARIZED_REFUSED)} linearized sets refused'
    if summary is None:
        assert not target.exists()
        return
    with open(target, newline='') as stream:
        rows = list(csv.reader(stream))[1:]
    assert len(rows) == summary['samples'] == (601 if flight else 101)
    data = np.array(rows, dtype=float)
    bad = ~np.isfinite(data)
    assert not bad.any(), f'non-finite values in rows {np.flatnonzero(bad.any(axis=1))[:5]}'
    assert _finite_numbers(summary)


def _outside(case):
    """Return the bad value alone: every other parameter at its default (a valid set)."""
    name, value = OUT_OF_RANGE[case]
    return name, {name: value}


@pytest.mark.parametrize('case', list(OUT_OF_RANGE))
def test_every_out_of_range_value_is_refused_by_name(case, tmp_path):
    name, values = _outside(case)
    status, stdout, stderr = run(['analyze', *set_args(values)], values)
    check_status(status, stdout, stderr, values, 'analyze', refusal=name)
    target = tmp_path / 'run.csv'
    status, stdout, stderr = run(['simulate', *set_args(values), '--duration', '0.5', '--rate',
                                  '200', '--csv', str(target)], values)
    check_status(status, stdout, stderr, values, 'simulate', refusal=name)
    assert not target.exists()


def test_case_counts():
    """
    Both kinds of case are many.

    So a validator that refused everything fails most of CASES, one that refused nothing all
    of OUT_OF_RANGE.

    Of the in-range sets, those a rule refuses are counted by the rules alone: the Mach edges
    (mach_min at its maximum, mach_max at its minimum) and the sets whose PSD table was drawn
    past the Nyquist frequency; at least 80 % must run. Every numeric parameter has both ends
    outside, the floats three non-finite values too.
    """
    expected = {command: [expected_refusal(parameter_set(c), command) for c in CASES]
                for command in ('analyze', 'simulate')}
    for command, refusals in expected.items():
        runs = sum(r is None for r in refusals)
        assert runs >= 0.8 * len(CASES), (command, runs, len(CASES))
        assert 'mach_min' in refusals
    assert 'buffet_psd_frequency_hz' in expected['simulate']
    floats = sum(s.value_type is float for s in NUMERIC)
    assert len(OUT_OF_RANGE) >= 2 * len(NUMERIC) + 3 * floats + len(CHOICES)
    assert len(NUMERIC) >= 15 and len(CHOICES) >= 2
