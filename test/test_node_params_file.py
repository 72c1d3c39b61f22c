# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The node reads its ``--params-file`` as the offline tool does (storage/config.read_yaml).

Real node processes: a key given twice (ROS's own parser lets the last win) is refused at
start-up with one line naming the file and the line, exit status 2; so are broken YAML and a
missing file. Text parameters given ``off`` unquoted (a boolean to YAML) are refused in one
line that says how to quote them, from a params file and from ``-p``, as ``simulate`` does;
quoted, they work.
"""

import subprocess
import sys

from lv_aeroelastic.ros.main import params_files
from lv_aeroelastic.storage.runfiles import read_changes
import pytest
from ros_helpers import run_cli

pytestmark = pytest.mark.ros
DUPLICATE = """aeroelastic_node:
  ros__parameters:
    frequency_hz: 2.0
    damping_ratio: 0.01
    frequency_hz: 3.0
"""


def node(*ros_args, timeout=60):
    """Run the node to its end (duration_s) or refusal; return (status, stdout, stderr)."""
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args',
                           '-p', 'duration_s:=0.2', '-p', 'rate_hz:=200.0', *ros_args],
                          capture_output=True, text=True, timeout=timeout)
    return proc.returncode, proc.stdout, proc.stderr


def refused(status, out, err):
    assert status == 2, (status, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out + err, err
    return lines[0]


def test_params_files_of_every_ros_section():
    argv = ['node', '--params-file', 'not_ros.yaml', '--ros-args', '--params-file', 'a.yaml',
            '-p', 'x:=1', '--', 'user', '--params-file', 'user.yaml', '--ros-args',
            '--params-file', 'b.yaml']
    assert params_files(argv) == ['a.yaml', 'b.yaml']


def test_a_duplicate_key_is_refused_with_file_and_line(tmp_path):
    path = tmp_path / 'dup.yaml'
    path.write_text(DUPLICATE)
    line = refused(*node('--params-file', str(path)))
    assert str(path) in line and 'line 5' in line and "duplicate key 'frequency_hz'" in line
    assert 'first at line 3' in line
    # the second of two files too, and the offline tool says the same
    good = tmp_path / 'good.yaml'
    good.write_text(DUPLICATE.replace('    frequency_hz: 3.0\n', ''))
    assert str(path) in refused(*node('--params-file', str(good), '--params-file', str(path)))
    cli = run_cli('simulate', '--params', str(path), '--duration', '0.1', check=False)
    assert cli.returncode == 2 and line.split(': ', 1)[1] in cli.stderr


@pytest.mark.parametrize('text, why', [('frequency_hz: [2.0\n', 'not valid YAML: line 4'),
                                       (None, 'No such file')])
def test_broken_or_missing_params_file(tmp_path, text, why):
    path = tmp_path / 'p.yaml'
    if text is not None:
        path.write_text('aeroelastic_node:\n  ros__parameters:\n    ' + text)
    line = refused(*node('--params-file', str(path)))
    assert str(path) in line and why in line, line


def test_unquoted_off_is_refused_with_the_fix_and_quoted_works(tmp_path):
    path = tmp_path / 'off.yaml'
    path.write_text('aeroelastic_node:\n  ros__parameters:\n    fault_flow_state: off\n')
    for args in (('--params-file', str(path)), ('-p', 'fault_flow_state:=off')):
        line = refused(*node(*args))
        assert line.startswith('aeroelastic_node: fault_flow_state: expected a string, got a '
                               'boolean'), line
        assert 'quote' in line and '"off"' in line, line
    cli = run_cli('simulate', '--params', str(path), '--duration', '0.1', check=False)
    assert cli.returncode == 2 and 'quote' in cli.stderr, cli.stderr
    # quoted: the text 'off', applied from the start (the recording's start-up faults)
    path.write_text('aeroelastic_node:\n  ros__parameters:\n    fault_flow_state: "off"\n')
    for args in (('--params-file', str(path)), ('-p', "fault_flow_state:='off'")):
        bag = tmp_path / f'bag{len(args[1])}'
        status, out, err = node(*args, '-p', f'record_path:={bag}')
        assert status == 0, out + err
        assert read_changes(bag)[0] == (0.0, {'fault_flow_state': 'off'})


@pytest.mark.parametrize('bad', [('-p',), ('-p', 'no_rule'), ('--params-file',)])
def test_malformed_ros_arguments_end_in_one_line(bad):
    status, out, err = node(*bad)
    assert status == 2 and 'Traceback' not in out + err, err
    # rcl logs its own "[ERROR] [rcl]: Failed to parse global arguments" first
    lines = [line for line in err.strip().splitlines() if '[rcl]' not in line]
    assert len(lines) == 1 and lines[0].startswith('aeroelastic_node: bad ROS arguments: '), err
    assert ', at /' not in lines[0]


def test_a_misspelt_parameter_is_warned_of_with_its_near_miss(tmp_path):
    """ROS ignores a parameter the node does not have; the node says so, naming the fix."""
    path = tmp_path / 'typo.yaml'
    path.write_text('aeroelastic_node:\n  ros__parameters:\n    dampng_ratio: 0.02\n')
    status, out, err = node('--params-file', str(path), '-p', 'lockstpe:=true',
                            '-p', 'colour:=red')
    assert status == 0, out + err
    said = out + err
    for typo, fix in (('lockstpe', "did you mean 'lockstep'?"),
                      ('dampng_ratio', "did you mean 'damping_ratio'?")):
        line = next((x for x in said.splitlines() if f"parameter '{typo}'" in x), '')
        assert 'is not a parameter of aeroelastic_node and is ignored; ' + fix in line, said
    # no near miss (another node's, say, from a /** section): all such in one line
    assert '1 given parameter(s) are not parameters of aeroelastic_node and are ignored: ' \
        'colour' in said, said
    assert said.count('is not a parameter of') == 2, said   # the node's own: no warning


def test_a_params_file_with_no_section_for_the_node_is_warned_of(tmp_path):
    """ROS skips a file whose section names another node (a misspelt name) in silence."""
    path = tmp_path / 'other.yaml'
    path.write_text('aeroelastic:\n  ros__parameters:\n    damping_ratio: 0.02\n')
    status, out, err = node('--params-file', str(path))
    assert status == 0, out + err
    assert f'parameters file {path} has no section for aeroelastic_node or /** and gives it ' \
        "nothing; did you mean 'aeroelastic_node'? its sections: aeroelastic" in out + err
    # a section of its own, or a wildcard one, is no warning
    for key in ('aeroelastic_node', '/**', '/ns/aeroelastic_node'):
        path.write_text(f'{key}:\n  ros__parameters:\n    damping_ratio: 0.02\n')
        status, out, err = node('--params-file', str(path))
        assert status == 0 and 'has no section' not in out + err, (key, out + err)
