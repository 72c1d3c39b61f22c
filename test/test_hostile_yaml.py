# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
YAML alias bombs and unbounded values in error messages.

A "billion laughs" document (a few KB whose aliases expand to 10^9 values) must be refused by
the one YAML reader, at once and in one line, on every path that reads YAML: params files
(``simulate --params`` and the node's ``--params-file`` check), vehicle files, sweep specs and
the QoS text of a bag's channels. Small aliases and merge keys stay accepted; duplicate keys
stay refused. No error line grows with the value it talks about.
"""

from pathlib import Path
import subprocess
import sys

from lv_aeroelastic import cli
from lv_aeroelastic.errors import brief, MAX_MESSAGE, ParameterError
from lv_aeroelastic.storage.config import load_params_file, MAX_ALIAS_NODES, parse_yaml, \
    read_yaml
import pytest
from ros_helpers import CONFIG, ROOT


def bomb(levels: int, width: int = 9, indent: str = '  ') -> list[str]:
    """Return the lines of a list whose last item expands to width**levels strings."""
    lines = [f'{indent}- &a0 [' + ','.join(['"lol"'] * width) + ']']
    for i in range(1, levels):
        lines.append(f'{indent}- &a{i} [' + ','.join([f'*a{i - 1}'] * width) + ']')
    return lines


def params_bomb(key: str, levels: int = 9) -> str:
    return '\n'.join(['/**:', '  ros__parameters:', f'    {key}:']
                     + bomb(levels, indent='      ')) + '\n'


def one_line(capsys, args) -> str:
    status = cli.main([str(a) for a in args])
    _, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1, (status, err[:2000])
    return lines[0]


def test_the_reader_refuses_an_alias_bomb_with_its_line(tmp_path):
    # 9**7 = 4.8 million values: quick to build without the bound, so this fails (not hangs)
    # where the reader accepts it
    path = tmp_path / 'p.yaml'
    path.write_text(params_bomb('flight', levels=7))
    assert len(path.read_bytes()) < 1000
    with pytest.raises(ParameterError, match=r'line \d+.*aliases expand the document'):
        read_yaml(path, 'parameters file')
    with pytest.raises(ParameterError, match='alias'):   # the node's params-file path
        load_params_file(path)


def test_the_bound_lies_between_real_aliases_and_a_bomb():
    assert parse_yaml('a: &x [1, 2]\nb: *x\nc: {<<: {k: 1}, j: 2}\n', 't') == \
        {'a': [1, 2], 'b': [1, 2], 'c': {'k': 1, 'j': 2}}
    width = int(MAX_ALIAS_NODES ** 0.5) - 2      # aliases adding just under the bound
    text = 'a: &r [' + ','.join(['1'] * width) + ']\nb: [' + ','.join(['*r'] * width) + ']\n'
    assert len(parse_yaml(text, 't')['b']) == width
    text = 'a: &r [' + ','.join(['1'] * (width + 4)) + ']\nb: [' + \
        ','.join(['*r'] * (width + 4)) + ']\n'
    with pytest.raises(ParameterError, match='alias'):
        parse_yaml(text, 't')


def test_a_recursive_alias_is_refused():
    with pytest.raises(ParameterError, match='recursive'):
        parse_yaml('a: &x [1, *x]\n', 't')
    with pytest.raises(ParameterError, match='recursive'):
        parse_yaml('a: &x {b: *x}\n', 't')


def test_duplicate_keys_stay_refused():
    with pytest.raises(ParameterError, match="duplicate key 'a'"):
        parse_yaml('a: 1\nb: &x 2\na: *x\n', 't')


@pytest.mark.parametrize('command', ['simulate_params', 'simulate_vehicle', 'sweep'])
def test_a_billion_laughs_is_one_line_at_once(tmp_path, command):
    """A subprocess each, since without the bound the command never ends."""
    path = tmp_path / 'bomb.yaml'
    if command == 'simulate_params':
        path.write_text(params_bomb('frame_id'))
        args = ['simulate', '--params', path, '--out', tmp_path / 'bag']
    elif command == 'simulate_vehicle':
        path.write_text('fairing_station: x\nmodes:\n' + '\n'.join(bomb(9)) + '\n')
        args = ['simulate', '--vehicle', path, '--out', tmp_path / 'bag']
    else:
        path.write_text('cases: 2\nbase:\n  set:\n    frame_id:\n'
                        + '\n'.join(bomb(9, indent='      ')) + '\n')
        args = ['sweep', path, '--out', tmp_path / 'sweep', '--workers', '1']
    try:
        done = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', *map(str, args)],
                              capture_output=True, text=True, timeout=60, cwd=ROOT)
    except subprocess.TimeoutExpired:
        pytest.fail(f'{command}: an alias bomb ran for 60 s')
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr[:2000]
    assert 'alias' in lines[0] and len(lines[0]) < 400
    assert not (tmp_path / 'bag').exists() and not (tmp_path / 'sweep').exists()


def test_error_lines_are_bounded_whatever_the_value(tmp_path, capsys):
    long_text = 'x' * 200_000
    path = tmp_path / 'p.yaml'
    path.write_text(f'/**:\n  ros__parameters:\n    model: "{long_text}"\n')
    line = one_line(capsys, ['simulate', '--params', path, '--out', tmp_path / 'bag'])
    assert 'model' in line and len(line) < 600
    path.write_text('/**:\n  ros__parameters:\n    frequency_hz: [' +
                    ','.join(['1'] * 100_000) + ']\n')
    line = one_line(capsys, ['simulate', '--params', path, '--out', tmp_path / 'bag'])
    assert 'frequency_hz' in line and len(line) < 600
    vehicle = (CONFIG / 'vehicles' / 'two_mode_example.yaml').read_text()
    path = tmp_path / 'v.yaml'
    path.write_text(vehicle.replace('fairing_station: ', f'fairing_station: {long_text} #', 1))
    line = one_line(capsys, ['simulate', '--vehicle', path, '--out', tmp_path / 'bag'])
    assert len(line) < 600
    assert len(str(ParameterError('y' * 10 ** 6))) <= MAX_MESSAGE + 20
    assert len(brief(list(range(10 ** 6)))) < 300
    assert brief('abc') == repr('abc') and brief(1.5) == '1.5'


def test_a_bomb_in_a_bag_channel_qos_is_not_expanded():
    from lv_aeroelastic.storage.bags import _qos

    class Channel:
        metadata = {'offered_qos_profiles': '\n'.join(['- x'] + bomb(9, indent=''))}
    assert _qos(Channel()) == []
    Channel.metadata = {'offered_qos_profiles': '- {depth: 10}\n'}
    assert _qos(Channel()) == [{'depth': 10}]


def test_files_in_the_repo_still_read():
    for path in sorted(Path(CONFIG).rglob('*.yaml')):
        read_yaml(path, 'file')


def test_control_characters_are_one_error_on_every_yaml_path():
    with pytest.raises(ParameterError, match='not valid YAML'):
        parse_yaml('a: "\x06"\n', 't')
    from lv_aeroelastic.storage.bags import _qos

    class Channel:
        metadata = {'offered_qos_profiles': '- \x06\n'}
    assert _qos(Channel()) == []
