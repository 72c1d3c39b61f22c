# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Malformed and random files thrown at every command.

Vehicle files, params files, sweep specs, flight CSVs and bags, each binary, UTF-16, cut
short, with a key twice, replaced by random YAML, or with one value swapped for a random
one, go to simulate, analyze, sweep, plot, info, export and repair (in-process, through
``cli.main``, so a traceback fails the test where it happens). The only outcomes allowed:
exit 0, or exit 2 with exactly one line on stderr; and a refused command changes no file that
existed before it (the inputs' folder is hashed before and after). Seeded: the same files
every run.
"""

import copy
import hashlib
import json
import math
import os
from pathlib import Path
import random
import shutil

from lv_aeroelastic import cli
import numpy as np
import pytest
from ros_helpers import CONFIG
import yaml

SEED = int(os.environ.get('LV_FUZZ_SEED', '13'))   # another seed explores further
VEHICLE = CONFIG / 'vehicles' / 'two_mode_example.yaml'
PARAMS = CONFIG / 'paper_example.yaml'
SPEC = CONFIG / 'sweeps' / 'fig10.yaml'
FLIGHT = CONFIG / 'flights' / 'transonic_1g.csv'
VARIANTS_PER_KIND = 11

RANDOM_VALUES = [None, '', 'x', 'nan', '-inf', -1, 0, 1e308, -1e-320, 2 ** 70, True, [],
                 [1, 'a'], {}, {'a': 1}, math.nan, math.inf, -5.5, '1e999', 'bending_1',
                 '\u00fc\u00f1\u00ef', 'a b/c']
KEYS = ['fairing_station', 'flow', 'modes', 'sensors', 'buffet', 'name', 'shape', 'slope',
        'frequency_hz', 'damping_ratio', 'cases', 'seed', 'base', 'dispersions', 'grid',
        'uniform', 'flight', 'ros__parameters', '/**', 'aeroelastic_node', 'levels']


def random_tree(rng: random.Random, depth: int = 0):
    roll = rng.random()
    if depth > 3 or roll < 0.4:
        return rng.choice(RANDOM_VALUES)
    if roll < 0.7:
        return {rng.choice(KEYS): random_tree(rng, depth + 1) for _ in range(rng.randint(0, 4))}
    return [random_tree(rng, depth + 1) for _ in range(rng.randint(0, 3))]


def mutate(rng: random.Random, data):
    """Replace one value somewhere in a parsed document by a random one."""
    data = copy.deepcopy(data)
    node, path = data, []
    while isinstance(node, (dict, list)) and node:
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        key = rng.choice(keys)
        path.append((node, key))
        if rng.random() < 0.35:
            break
        node = node[key]
    if path:
        parent, key = path[-1]
        parent[key] = rng.choice(RANDOM_VALUES) if rng.random() < 0.8 else random_tree(rng)
    return data


def dump(data) -> bytes:
    return yaml.safe_dump(data, allow_unicode=True, sort_keys=False).encode()


def yaml_variants(rng: random.Random, source: Path) -> list[bytes]:
    text = source.read_bytes()
    data = yaml.safe_load(text)
    lines = text.decode().splitlines(keepends=True)
    first = next(i for i, line in enumerate(lines) if line.strip() and line[0] not in '#')
    out = [
        b'',
        bytes(rng.randrange(256) for _ in range(600)),
        text.decode().encode('utf-16'),
        text[:rng.randrange(1, len(text))],
        ''.join(lines[:first + 1] + lines[first:]).encode(),   # the first key twice
        dump(random_tree(rng)),
        b'[[[[[[[[[[' * 200,
        b'\xef\xbb\xbf' + text,
    ]
    while len(out) < VARIANTS_PER_KIND:
        out.append(dump(mutate(rng, data)))
    return out


def flight_variants(rng: random.Random) -> list[bytes]:
    text = FLIGHT.read_bytes()
    rows = text.decode().splitlines()
    out = [b'', bytes(rng.randrange(256) for _ in range(600)), text.decode().encode('utf-16'),
           text[:rng.randrange(1, len(text))], b'\xef\xbb\xbf' + text,
           ('\n'.join(rows[:1] + rows[5:] + rows[1:5]) + '\n').encode()]
    while len(out) < VARIANTS_PER_KIND:
        cells = [r.split(',') for r in rows]
        i, j = rng.randrange(1, len(cells)), rng.randrange(3)
        cells[i][j] = str(rng.choice(RANDOM_VALUES))
        if rng.random() < 0.3:
            cells[i].append('1')
        out.append(('\n'.join(','.join(c) for c in cells) + '\n').encode())
    return out


def bag_variants(rng: random.Random, bag: Path) -> list[tuple[str, bytes]]:
    """Return (what, bytes): the MCAP file cut, flipped or replaced; metadata.yaml damaged."""
    data = next(bag.glob('*.mcap')).read_bytes()
    out = [('empty', b''), ('noise', bytes(rng.randrange(256) for _ in range(4000))),
           ('magic', data[:8]), ('header', data[:40])]
    for _ in range(4):
        out.append(('cut', data[:rng.randrange(8, len(data))]))
    for _ in range(3):
        flipped = bytearray(data)
        for _ in range(8):
            flipped[rng.randrange(8, len(flipped))] = rng.randrange(256)
        out.append(('flipped', bytes(flipped)))
    meta = (bag / 'metadata.yaml').read_bytes()
    out += [('metadata.yaml', meta[:rng.randrange(len(meta))]),
            ('metadata.yaml', dump(random_tree(rng))), ('metadata.yaml', meta.decode().encode(
                'utf-16')), ('metadata.yaml', dump(mutate(rng, yaml.safe_load(meta))))]
    return out


@pytest.fixture(scope='module')
def source_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp('fuzz_source') / 'run'
    assert cli.main(['simulate', '--duration', '1', '--rate', '100', '--flight', 'default',
                     '--out', str(folder)]) == 0
    return folder


def tree_hash(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob('*')) if p.is_file()}


def option(args: list, name: str):
    """Return the value after ``name`` in a command line, or None."""
    return Path(args[args.index(name) + 1]) if name in args else None


def check_run_csv(path: Path) -> None:
    """Check a run CSV: the header of every run, rows of numbers, increasing finite times."""
    rows = path.read_text().splitlines()
    assert rows[0].startswith('time_s,displacement,velocity,force,'), rows[0]
    cells = [row.split(',') for row in rows[1:]]
    assert cells and all(len(c) == len(rows[0].split(',')) for c in cells), path
    times = [float(c[0]) for c in cells]
    assert all(math.isfinite(t) for t in times) and times == sorted(set(times)), path
    for c in cells:
        [float(v) for v in c]   # every cell a number


def check_png(path: Path) -> None:
    """Check a plot: a PNG of a figure's size, with something drawn (not one colour)."""
    from matplotlib import image
    pixels = image.imread(path)
    assert pixels.ndim == 3 and min(pixels.shape[:2]) >= 200, pixels.shape
    assert len(np.unique(pixels.reshape(-1, pixels.shape[2]), axis=0)) > 10, path


def check_output(args: list, stdout: str) -> None:
    """Assert that a command that exited 0 made what it says: its report and its files."""
    command = args[0]
    if command in ('plot', 'export'):   # they print the file written
        written = option(args, '--out' if command == 'plot' else '--csv')
        assert stdout.strip() == str(written), (args, stdout)
    else:                               # the others print a JSON report
        report = json.loads(stdout)
        assert isinstance(report, dict) and report, (args, stdout)
        if command == 'simulate':
            assert report['samples'] >= 1 and report['duration_s'] >= 0.0, report
        if command == 'sweep':
            assert report['cases'] == int(option(args, '--cases').name), report
    if option(args, '--csv') is not None:
        check_run_csv(option(args, '--csv'))
    out = option(args, '--out')
    if command == 'plot':
        check_png(out)
    elif command == 'simulate' and out is not None:
        assert next(out.glob('*.mcap')).stat().st_size > 0 and (out / 'metadata.yaml').is_file()
    elif command == 'sweep':
        summary = json.loads((out / 'summary.json').read_text())
        assert summary['ok'] + summary.get('failed', 0) == summary['cases'], summary


def check(capsys, inputs: Path, out: Path, args: list) -> int:
    """
    Run one command; assert exit 0, or exit 2 with one line and the inputs unchanged.

    A run that exits 0 must have made sensible output (:func:`check_output`).
    """
    before = tree_hash(inputs)
    args = [str(a) for a in args]
    status = cli.main(args)
    stdout, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status in (0, 2), (args, status, err)
    if status == 2:
        assert len(lines) == 1, (args, err)
        assert tree_hash(inputs) == before, args
    else:
        check_output(args, stdout)
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    return status


SHORT = ['--duration', '0.2', '--rate', '100']


def test_random_yaml_files_at_every_command(tmp_path, capsys):
    rng = random.Random(SEED)
    inputs, out = tmp_path / 'in', tmp_path / 'out'
    inputs.mkdir()
    out.mkdir()
    outcomes = {0: 0, 2: 0}
    for kind, source in (('vehicle', VEHICLE), ('params', PARAMS), ('spec', SPEC)):
        for k, content in enumerate(yaml_variants(rng, source)):
            target = inputs / f'{kind}_{k}.yaml'
            target.write_bytes(content)
            if kind == 'vehicle':
                runs = [['simulate', '--vehicle', target, *SHORT, '--csv', out / 'r.csv'],
                        ['analyze', '--vehicle', target]]
            elif kind == 'params':
                runs = [['simulate', '--params', target, *SHORT, '--out', out / 'bag'],
                        ['analyze', '--params', target]]
            else:
                runs = [['sweep', target, '--out', out / 'sweep', '--cases', '2',
                         '--workers', '1', '--solver', 'scalar', '--no-progress']]
            for args in runs:
                outcomes[check(capsys, inputs, out, args)] += 1
    assert outcomes[2] > outcomes[0] > 0   # most are refused; the BOM files and some mutants run


def test_random_flights_and_run_csvs_at_simulate_and_plot(tmp_path, capsys):
    rng = random.Random(SEED + 1)
    inputs, out = tmp_path / 'in', tmp_path / 'out'
    inputs.mkdir()
    out.mkdir()
    refusals = 0
    for k, content in enumerate(flight_variants(rng)):
        target = inputs / f'flight_{k}.csv'
        target.write_bytes(content)
        refusals += check(capsys, inputs, out, ['simulate', '--flight', target, '--rate', '50',
                                                '--csv', out / 'r.csv', '--out', out / 'bag']
                          ) == 2
        refusals += check(capsys, inputs, out, ['plot', target, '--out', out / 'p.png']) == 2
    assert refusals > VARIANTS_PER_KIND
    run = inputs / 'run.csv'
    assert cli.main(['simulate', '--duration', '0.5', '--rate', '100', '--csv', str(run)]) == 0
    capsys.readouterr()
    rows = run.read_text().splitlines()
    seen = set()
    for k in range(8):   # run CSVs with one cell damaged, or UTF-16, at plot
        cells = [r.split(',') for r in rows]
        i, j, value = rng.randrange(len(cells)), rng.randrange(7), str(rng.choice(RANDOM_VALUES))
        cells[i][j] = value
        text = '\n'.join(','.join(c) for c in cells) + '\n'
        target = inputs / f'run_{k}.csv'
        target.write_bytes(text.encode('utf-16' if k == 0 else 'utf-8'))
        status = check(capsys, inputs, out, ['plot', target, '--out', out / 'p.png'])
        seen.add(status)
        read = number(value)
        if k == 0 or (i > 0 and value and read is None):
            assert status == 2, (k, i, j, value)   # not a run CSV: refused
        elif i > 0 and j > 0 and read is not None and math.isfinite(read):
            assert status == 0, (k, i, j, value)   # a different number: plotted
    assert seen == {0, 2}


def number(text: str):
    """Return text as a float, or None where it is none."""
    try:
        return float(text)
    except ValueError:
        return None


def test_damaged_bags_at_every_bag_command(tmp_path, capsys, source_bag):
    rng = random.Random(SEED + 2)
    out = tmp_path / 'out'
    out.mkdir()
    for k, (what, content) in enumerate(bag_variants(rng, source_bag)):
        inputs = tmp_path / f'in_{k}'
        bag = inputs / 'bag'
        shutil.copytree(source_bag, bag)
        mcap = next(bag.glob('*.mcap'))
        (bag / what if what == 'metadata.yaml' else mcap).write_bytes(content)
        for args in (['info', bag], ['info', mcap], ['export', bag, '--csv', out / 'r.csv'],
                     ['plot', bag, '--out', out / 'p.png'],
                     ['simulate', '--flight', bag, '--rate', '50', '--csv', out / 'r.csv'],
                     ['repair', mcap], ['info', bag]):
            check(capsys, inputs, out, args)
        shutil.rmtree(inputs)


def alias_bomb(levels: int, indent: str) -> str:
    lines = [f'{indent}- &a0 [' + ','.join(['"lol"'] * 9) + ']']
    lines += [f'{indent}- &a{i} [' + ','.join([f'*a{i - 1}'] * 9) + ']'
              for i in range(1, levels)]
    return '\n'.join(lines) + '\n'


def hostile_variants(rng: random.Random) -> list[tuple[str, bytes]]:
    """(kind, bytes): alias bombs, colliding names and bad command tables in every kind."""
    vehicle = VEHICLE.read_text()
    hil = (CONFIG / 'vehicles' / 'hil_example.yaml').read_text()
    out = [('params', ('/**:\n  ros__parameters:\n    frame_id:\n'
                       + alias_bomb(rng.randint(7, 9), '      ')).encode()),
           ('vehicle', ('fairing_station: x\nmodes:\n' + alias_bomb(8, '  ')).encode()),
           ('spec', ('cases: 2\nbase:\n  set:\n    frame_id:\n'
                     + alias_bomb(8, '      ')).encode()),
           ('params', b'/**:\n  ros__parameters:\n    flight: &x [*x]\n'),
           ('vehicle', hil.replace('imu_fwd', 'gimbal_main').encode()),
           ('vehicle', hil.replace('imu_fwd', 'q_a').replace('bending_2', 'a_rate_rad_s')
            .encode()),
           ('vehicle', vehicle.replace('fairing_station: ', 'fairing_station: '
                                       + 'x' * 100_000 + ' #', 1).encode())]
    bad_cells = [True, 'x', '0.1', None, [1], {'a': 1}, float('nan'), 1e308]
    for k in range(6):
        cells = [0.0, 0.01]
        cells[rng.randrange(2)] = rng.choice(bad_cells)
        engine = rng.choice(['main', 'main', 'aux', 'gimbal_main'])
        table = {'time_s': [0.0, 1.0], engine: cells}
        if k == 5:
            table = {'time_s': [0.0, 1.0], 'main': [0.0, rng.choice([3.0, -90.0])]}  # degrees
        out.append(('spec', yaml.safe_dump({
            'cases': 2, 'base': {'vehicle': str(CONFIG / 'vehicles' / 'hil_example.yaml')},
            'flight': {'mach_start': 0.78, 'mach_end': 0.8, 'commands': table}}).encode()))
    return out


def test_hostile_yaml_at_every_command(tmp_path, capsys):
    """Alias bombs, colliding names, bad command tables: exit 0 or one line, at once."""
    rng = random.Random(SEED + 3)
    inputs, out = tmp_path / 'in', tmp_path / 'out'
    inputs.mkdir()
    out.mkdir()
    refusals = 0
    for k, (kind, content) in enumerate(hostile_variants(rng)):
        target = inputs / f'{kind}_{k}.yaml'
        target.write_bytes(content)
        if kind == 'vehicle':
            runs = [['simulate', '--vehicle', target, *SHORT, '--csv', out / 'r.csv']]
        elif kind == 'params':
            runs = [['simulate', '--params', target, *SHORT, '--out', out / 'bag'],
                    ['analyze', '--params', target]]
        else:
            runs = [['sweep', target, '--out', out / 'sweep', '--cases', '1', '--workers',
                     '1', '--solver', 'scalar', '--no-progress', '--no-plot']]
        for args in runs:
            before = tree_hash(inputs)
            status = cli.main([str(a) for a in args])
            _, err = capsys.readouterr()
            lines = err.strip().splitlines()
            assert status in (0, 2), (args, status, err[:500])
            assert all(len(line) < 1200 for line in lines), args
            if status == 2:
                refusals += 1
                assert len(lines) == 1, (args, err[:2000])
                assert tree_hash(inputs) == before
            else:   # a run that went ahead says at most one warning per column
                assert all('warning' in line for line in lines), (args, lines)
            shutil.rmtree(out, ignore_errors=True)
            out.mkdir()
    assert refusals >= 12
