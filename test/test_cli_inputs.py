# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Flights a careless user gives ``simulate``: each runs, or is one line with exit status 2.

A CSV flight named ``*.CSV`` was read as a CSV and then opened as a bag for its recorded
changes ("is not an MCAP file"). A bag of another tool whose ``faults`` topic is not the
node's JSON changes (text, another object, a NaN or negative time) ended in a traceback, or a
NaN time was taken silently.
"""

import json
import shutil

from lv_aeroelastic import cli
from lv_aeroelastic.storage import messages
from lv_aeroelastic.storage.bags import BagWriter
import pytest
from ros_helpers import CONFIG

FLIGHT = CONFIG / 'flights' / 'transonic_1g.csv'


def run(capsys, *args):
    status = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err.strip().splitlines()


def test_a_flight_csv_in_capitals_flies_as_the_same_csv(tmp_path, capsys):
    upper = tmp_path / 'PASS.CSV'
    shutil.copy(FLIGHT, upper)
    results = []
    for flight in (FLIGHT, upper):
        status, out, err = run(capsys, 'simulate', '--flight', flight, '--rate', '100',
                               '--duration', '2')
        assert status == 0, err
        results.append(json.loads(out)['peak_response'])
    assert results[0] == results[1]


def faults_bag(folder, text: str):
    """Write a bag with a 1 s Mach ramp and one ``faults`` message holding ``text``."""
    writer = BagWriter(folder)
    writer.set_origin(0)
    for name, kind in (('/mach', 'std_msgs/msg/Float64'),
                       ('/angle_of_attack', 'std_msgs/msg/Float64'),
                       ('/faults', 'std_msgs/msg/String')):
        writer.add_topic(name, kind, {})
    for k in range(11):
        writer.write('/mach', messages.float64(0.8 + 0.02 * k), k * 100_000_000)
        writer.write('/angle_of_attack', messages.float64(0.0), k * 100_000_000)
    writer.write('/faults', messages.string(text), 0)
    writer.close()
    return folder


@pytest.mark.parametrize('text, needle', [
    ('hello', 'is not JSON'),
    ('[1, 2]', '"t" must be'),
    ('{"x": 1}', '"t" must be'),
    ('{"t": "abc", "changed": {}}', '"t" must be'),
    ('{"t": NaN, "changed": {}}', '"t" must be'),
    ('{"t": -5, "changed": {"frequency_hz": 3}}', '"t" must be'),
    ('{"t": 0.5, "changed": [1]}', '"changed" must'),
])
def test_a_faults_topic_that_is_not_the_nodes_is_one_line(tmp_path, capsys, text, needle):
    bag = faults_bag(tmp_path / 'other_tool', text)
    status, _, err = run(capsys, 'simulate', '--flight', bag, '--rate', '100')
    assert status == 2 and len(err) == 1 and needle in err[0], (status, err)
    assert '/faults message 1' in err[0]


def test_the_nodes_own_changes_still_replay(tmp_path, capsys):
    bag = faults_bag(tmp_path / 'node', '{"t": 0.5, "changed": {"fault_frequency_scale": 1.1}}')
    status, out, err = run(capsys, 'simulate', '--flight', bag, '--rate', '100')
    assert status == 0, err
    base = faults_bag(tmp_path / 'unchanged', '{"t": 0.5, "changed": {}}')
    status, unchanged, err = run(capsys, 'simulate', '--flight', base, '--rate', '100')
    assert status == 0, err
    assert json.loads(out)['peak_response'] != json.loads(unchanged)['peak_response']


def test_numbers_with_an_exponent_and_no_dot_are_numbers_in_every_yaml_file(tmp_path, capsys):
    """
    ``1e-2`` is a number (YAML 1.2, ROS's parser), not the string PyYAML's YAML 1.1 makes.

    A params file and a vehicle file converted such strings, but a sweep spec refused
    ``grid: [5e-3, 1e-2]``, ``levels: [1e0]`` and ``cases: 1e1`` as "expected finite numbers,
    got ['1e0']"; quoted, a value stays a string (and is refused for a number).
    """
    params = tmp_path / 'params.yaml'
    params.write_text((CONFIG / 'paper_example.yaml').read_text().replace(
        'damping_ratio: 0.01', 'damping_ratio: 1e-2'))
    results = []
    for source in (CONFIG / 'paper_example.yaml', params):
        status, out, err = run(capsys, 'simulate', '--params', source, '--duration', '1')
        assert status == 0, err
        results.append(json.loads(out))
    assert results[0] == results[1]
    spec = tmp_path / 'spec.yaml'
    text = f"""
cases: 1e1
seed: 1
base: {{params: {CONFIG / 'paper_example.yaml'}}}
flight: {{mach_start: 0.84, mach_end: 0.97, acceleration_g: 3.0, aoa_deg: 0.5}}
after_exit_s: 2e-1
levels: {{peak_in_regime: [1e0]}}
dispersions:
  flow_lag_s: {{grid: [5e-3, 1e-2]}}
"""
    spec.write_text(text)
    args = ('--solver', 'scalar', '--workers', '1', '--no-progress', '--no-plot')
    status, out, err = run(capsys, 'sweep', spec, '--out', tmp_path / 'sweep', *args)
    assert status == 0, err
    assert json.loads(out)['ok'] == 10
    spec.write_text(text.replace('[5e-3, 1e-2]', '["5e-3", "1e-2"]'))
    status, _, err = run(capsys, 'sweep', spec, '--out', tmp_path / 'quoted', *args)
    assert status == 2 and 'takes numbers' in err[0], err


@pytest.mark.parametrize('option, source, needle', [
    ('--params', CONFIG / 'vehicles' / 'two_mode_example.yaml', 'it is a vehicle file'),
    ('--vehicle', CONFIG / 'paper_example.yaml', 'is a ROS parameters file'),
])
def test_a_vehicle_file_and_a_params_file_mixed_up_say_so(capsys, option, source, needle):
    status, _, err = run(capsys, 'simulate', option, source, '--duration', '0.1')
    assert status == 2 and len(err) == 1 and needle in err[0], err


@pytest.mark.parametrize('text, needle', [
    ('aeroelastic_nod:\n  ros__parameters: {frequency_hz: 2.0}\n',
     "did you mean 'aeroelastic_node'?"),
    ('frequency_hz: 2.0\n', 'must sit under "/**: ros__parameters:"'),
])
def test_a_params_file_without_the_node_section_says_what_it_holds(
        tmp_path, capsys, text, needle):
    params = tmp_path / 'params.yaml'
    params.write_text(text)
    status, _, err = run(capsys, 'simulate', '--params', params, '--duration', '0.1')
    assert status == 2 and len(err) == 1 and needle in err[0], err


@pytest.mark.parametrize('args', [
    ('simulate', '--duration', '0.1', '--flight', ''),
    ('simulate', '--duration', '0.1', '--vehicle', ' '),
    ('analyze', '--params', ''),
    ('info', ''),
])
def test_an_empty_input_name_is_refused_not_taken_as_absent(capsys, args):
    """``--flight "$F"`` with F unset ran without a flight (in the regime throughout), exit 0."""
    status, _, err = run(capsys, *args)
    assert status == 2 and len(err) == 1 and 'names no file' in err[0], (status, err)


def test_a_node_params_file_brings_its_flight_and_duration(tmp_path, capsys):
    """``flight`` and ``duration_s`` of the node's params file were ignored by ``simulate``."""
    params = tmp_path / 'node.yaml'
    params.write_text('aeroelastic_node:\n  ros__parameters:\n'
                      f'    flight: {FLIGHT}\n    duration_s: 3.5\n    rate_hz: 100.0\n')
    status, out, err = run(capsys, 'simulate', '--params', params)
    assert status == 0, err
    from_file = json.loads(out)
    status, out, err = run(capsys, 'simulate', '--flight', FLIGHT, '--duration', '3.5',
                           '--rate', '100')
    assert status == 0, err
    assert from_file == json.loads(out) and from_file['duration_s'] == 3.5
    # the flags win; the node's none (and '') run in the regime throughout, as no flight does
    status, out, _ = run(capsys, 'simulate', '--params', params, '--duration', '1.5')
    assert json.loads(out)['duration_s'] == 1.5
    params.write_text('aeroelastic_node:\n  ros__parameters:\n    flight: none\n'
                      '    duration_s: 2.0\n')
    status, out, _ = run(capsys, 'simulate', '--params', params)
    assert status == 0 and json.loads(out)['time_in_regime_s'] == 2.0
