# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Data safety: what is refused, with one line, and what is never changed.

Repair never rewrites what it did not write; YAML and text refusals; flights; names;
truncated bags; file size limits; a closed stdout.

Commands run in-process through ``cli.main`` where the outcome is a return code and a line
(fast), as subprocesses where the process itself matters (a file size limit, a closed pipe).
"""

import hashlib
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

from lv_aeroelastic import cli
from lv_aeroelastic.core.vehicle import check_name, check_sensor_name
from lv_aeroelastic.errors import LvAeroelasticError, ParameterError
from lv_aeroelastic.storage.bags import extent, read_bag, repair
from lv_aeroelastic.storage.config import load_params_file, load_vehicle, read_yaml
from lv_aeroelastic.storage.flights import read_csv_table, read_flight, read_flight_table
import pytest
from ros_helpers import CONFIG, ROOT

VEHICLE = CONFIG / 'vehicles' / 'two_mode_example.yaml'


def main(capsys, *args):
    """Run the command line in-process: (status, stdout, stderr lines)."""
    status = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err.strip().splitlines()


def refused(capsys, *args, needle=''):
    """Assert exit 2 with exactly one line on stderr holding ``needle``; return the line."""
    status, _, lines = main(capsys, *args)
    assert status == 2 and len(lines) == 1, (status, lines)
    assert needle in lines[0], lines[0]
    return lines[0]


def tree_hash(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob('*')) if p.is_file()}


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    """Return a finished 2 s bag of the paper's mode through the embedded flight."""
    folder = tmp_path_factory.mktemp('bags') / 'run'
    assert cli.main(['simulate', '--duration', '2', '--rate', '200', '--flight', 'default',
                     '--out', str(folder)]) == 0
    return folder


# --- YAML: one reader, duplicate keys, encodings ---
def test_duplicate_keys_refused_with_key_and_line_in_every_kind_of_file(tmp_path, capsys):
    vehicle = VEHICLE.read_text().replace('fairing_station: fairing\n',
                                          'fairing_station: fairing\nfairing_station: imu_fwd\n',
                                          1)
    assert vehicle != VEHICLE.read_text()
    (tmp_path / 'v.yaml').write_text(vehicle)
    line = refused(capsys, 'analyze', '--vehicle', tmp_path / 'v.yaml',
                   needle="duplicate key 'fairing_station'")
    assert 'line ' in line
    (tmp_path / 'p.yaml').write_text('/**:\n  ros__parameters:\n    frequency_hz: 2.0\n'
                                     '    damping_ratio: 0.01\n    frequency_hz: 3.0\n')
    line = refused(capsys, 'analyze', '--params', tmp_path / 'p.yaml',
                   needle="duplicate key 'frequency_hz'")
    assert 'line 5' in line and 'first at line 3' in line
    spec = (CONFIG / 'sweeps' / 'fig10.yaml').read_text() + 'cases: 3\n'
    (tmp_path / 's.yaml').write_text(spec)
    before = tree_hash(tmp_path)
    refused(capsys, 'sweep', tmp_path / 's.yaml', '--out', tmp_path / 'out', '--cases', '2',
            needle="duplicate key 'cases'")
    assert tree_hash(tmp_path) == before and not (tmp_path / 'out').exists()


def test_the_sweep_spec_loads_through_the_shared_reader(monkeypatch, tmp_path):
    """The sweep spec has no YAML reader of its own: storage.config.read_yaml is the one."""
    from lv_aeroelastic.storage import config
    from lv_aeroelastic.sweep.spec import SweepSpec
    calls = []
    real = config.read_yaml

    def spy(path, what):
        calls.append(what)
        return real(path, what)
    monkeypatch.setattr(config, 'read_yaml', spy)
    SweepSpec.from_file(CONFIG / 'sweeps' / 'fig10.yaml')
    assert calls[0] == 'sweep spec' and 'parameters file' in calls


def test_merge_keys_and_nested_maps_are_not_duplicates(tmp_path):
    (tmp_path / 'a.yaml').write_text('base: &b {x: 1, y: 2}\nother:\n  <<: *b\n  x: 3\n'
                                     'm: {x: 1}\nn: {x: 2}\n')
    assert read_yaml(tmp_path / 'a.yaml', 'file') == {
        'base': {'x': 1, 'y': 2}, 'other': {'x': 3, 'y': 2}, 'm': {'x': 1}, 'n': {'x': 2}}


def test_utf8_bom_is_accepted(tmp_path):
    (tmp_path / 'p.yaml').write_bytes(b'\xef\xbb\xbf/**:\n  ros__parameters:\n'
                                      b'    frequency_hz: 3.0\n')
    assert load_params_file(tmp_path / 'p.yaml') == {'frequency_hz': 3.0}
    (tmp_path / 'v.yaml').write_bytes(b'\xef\xbb\xbf' + VEHICLE.read_bytes())
    assert load_vehicle(tmp_path / 'v.yaml') == load_vehicle(VEHICLE).__class__(
        **{**load_vehicle(VEHICLE).__dict__, 'source': str(tmp_path / 'v.yaml')})
    (tmp_path / 'f.csv').write_bytes(b'\xef\xbb\xbftime_s,mach,aoa_deg\n0,0.8,0.5\n1,0.9,0.5\n')
    assert list(read_flight(tmp_path / 'f.csv').mach) == [0.8, 0.9]


def test_an_endless_file_is_not_read_to_the_end(capsys):
    for option in ('--params', '--vehicle'):
        refused(capsys, 'analyze', option, '/dev/zero', needle='larger than 16 MB')


ENCODINGS = {
    'utf16': lambda text: text.encode('utf-16'),
    'utf16_no_bom': lambda text: text.encode('utf-16-le'),
    'latin1': lambda text: (text + '# d\xe9j\xe0\n').encode('latin-1'),
    'binary': lambda text: bytes(range(256)) * 8,
}


@pytest.mark.parametrize('encoding', sorted(ENCODINGS))
@pytest.mark.parametrize('kind', ['vehicle', 'params', 'spec', 'flight'])
def test_non_utf8_files_get_one_line(tmp_path, capsys, kind, encoding):
    source = {'vehicle': VEHICLE, 'params': CONFIG / 'paper_example.yaml',
              'spec': CONFIG / 'sweeps' / 'fig10.yaml',
              'flight': CONFIG / 'flights' / 'transonic_1g.csv'}[kind]
    target = tmp_path / f'input{source.suffix}'
    target.write_bytes(ENCODINGS[encoding](source.read_text()))
    args = {'vehicle': ['analyze', '--vehicle', target],
            'params': ['analyze', '--params', target],
            'spec': ['sweep', target, '--out', tmp_path / 'out', '--cases', '2'],
            'flight': ['simulate', '--flight', target, '--csv', tmp_path / 'out.csv']}[kind]
    line = refused(capsys, *args, needle=str(target))
    assert 'UTF' in line or 'binary' in line
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]


# --- flights ---
@pytest.mark.parametrize('rows,needle', [
    ('-1,0.8,0.5\n0,0.85,0.5\n2,0.9,0.5\n', 'sample 1: time_s = -1'),
    ('0,0.8,0.5\n1,0.85,0.5\n1,0.9,0.5\n', 'sample 3: time repeats'),
    ('0,0.8,0.5\n2,0.85,0.5\n1,0.9,0.5\n', 'goes backwards'),
    ('0,0.8,0.5\n1,0.8,abc\n', 'line 3: not a number'),
    ('0,0.8,0.5\n1,0.8\n', 'line 3: expected 3 values, got 2'),
    ('0,0.8,0.5\n1,inf,0.5\n', 'sample 2'),
])
@pytest.mark.parametrize('output', ['--csv', '--parquet', '--out'])
def test_bad_flight_times_one_line_and_no_output_left(tmp_path, capsys, rows, needle, output):
    flight = tmp_path / 'f.csv'
    flight.write_text('time_s,mach,aoa_deg\n' + rows)
    refused(capsys, 'simulate', '--flight', flight, output, tmp_path / 'out',
            needle=needle)
    assert [p.name for p in tmp_path.iterdir()] == ['f.csv']   # no 0-byte CSV, no partial bag


def test_one_sample_flight_says_so(tmp_path, capsys):
    flight = tmp_path / 'one.csv'
    flight.write_text('time_s,mach,aoa_deg\n0,0.9,0.5\n')
    line = refused(capsys, 'simulate', '--flight', flight, needle='1 sample')
    assert '--duration must be positive' not in line and 'give --duration' in line
    status, out, _ = main(capsys, 'simulate', '--flight', flight, '--duration', '1',
                          '--rate', '100')
    assert status == 0 and json.loads(out)['samples'] == 101


def test_absurd_durations_are_refused_not_overflowed(tmp_path, capsys):
    refused(capsys, 'simulate', '--duration', '1e308', '--rate', '10', needle='inf samples')
    flight = tmp_path / 'long.csv'
    flight.write_text('time_s,mach,aoa_deg\n0,0.8,0.5\n1e300,0.9,0.5\n')
    refused(capsys, 'simulate', '--flight', flight, '--csv', tmp_path / 'r.csv',
            needle='samples')
    assert [p.name for p in tmp_path.iterdir()] == ['long.csv']


def test_extra_numeric_columns_are_kept_in_any_order(tmp_path):
    flight = tmp_path / 'g.csv'
    flight.write_text('gimbal_pitch_rad,time_s,aoa_deg,mach\n0.01,0,0.5,0.8\n-0.02,0.5,1.0,0.9\n')
    parsed, extra = read_csv_table(flight)
    assert list(parsed.time_s) == [0.0, 0.5] and list(parsed.mach) == [0.8, 0.9]
    assert parsed.aoa_rad[1] == pytest.approx(0.017453292519943295)
    assert list(extra) == ['gimbal_pitch_rad'] and list(extra['gimbal_pitch_rad']) == [0.01, -0.02]
    assert list(read_flight_table(flight)[1]) == ['gimbal_pitch_rad']
    assert read_flight_table(None)[1] == {}
    flight.write_text('time_s,mach,aoa_deg,note\n0,0.8,0.5,hello\n')
    with pytest.raises(LvAeroelasticError, match='note|not a number'):
        read_csv_table(flight)


def test_large_flight_csv_memory_is_a_few_times_its_numbers(tmp_path):
    """
    A 1.2 M-sample flight (33 MB of text): the read costs a few times its 29 MB of numbers.

    The reader it replaced held every row as Python lists: 17 times the file (1.24 GB for
    73 MB, measured); this one measured 3.5 times (Arrow's table and buffers, the numpy
    copy, the radians). Bound: 5 x (file size) of peak RSS growth over the peak after the
    imports (the file is written by the test, so nothing else raised that peak).
    """
    path = tmp_path / 'big.csv'
    with open(path, 'w') as stream:
        stream.write('time_s,mach,aoa_deg\n')
        for lo in range(0, 1_200_000, 100_000):
            stream.write(''.join(f'{k * 1e-3:.3f},{0.78 + k * 1e-7:.9f},0.5\n'
                                 for k in range(lo, lo + 100_000)))
    # VmHWM, the peak of this process image: ru_maxrss would carry the parent's over exec
    script = (
        'import sys\n'
        'import numpy, pyarrow, pyarrow.csv\n'
        'from lv_aeroelastic.storage.flights import read_flight\n'
        'def peak():\n'
        '    for line in open("/proc/self/status"):\n'
        '        if line.startswith("VmHWM:"):\n'
        '            return int(line.split()[1]) * 1024\n'
        'before = peak()\n'
        'flight = read_flight(sys.argv[1])\n'
        'print(flight.time_s.size, peak() - before)\n')
    proc = subprocess.run([sys.executable, '-c', script, str(path)], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    samples, grown = (int(x) for x in proc.stdout.split())
    assert samples == 1_200_000
    assert 0 < grown < 5 * path.stat().st_size, (grown, path.stat().st_size)


def test_a_named_topic_missing_from_the_bag_lists_its_topics(small_bag, capsys, tmp_path):
    for option in ('--aoa-topic', '--mach-topic'):
        line = refused(capsys, 'simulate', '--flight', small_bag, option, '/nope',
                       '--csv', tmp_path / 'x.csv', needle="'/nope'")
        assert '/displacement' in line and '/mach' in line
    assert not (tmp_path / 'x.csv').exists()


# --- names ---
GOOD_NAMES = ['imu_fwd', 'a', 'IMU2', 'bending_1', 'x1_y2_z3']
BAD_NAMES = ['', 'imu/fwd x', 'imu fwd', '2imu', '_imu', 'imu_', 'imu__fwd', 'ünï', 'imu-fwd',
             'imu.fwd', 'imu/fwd', '~imu', None, 3]


@pytest.mark.parametrize('name', GOOD_NAMES)
def test_accepted_names_are_valid_ros_names(name):
    """Independent reference: rclpy's own validators accept the topic and parameter."""
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_topic_name import validate_topic_name
    assert check_sensor_name(name) == name and check_name(name, 'mode name') == name
    assert validate_full_topic_name(f'/imu/{name}') and validate_topic_name(f'imu/{name}/rigid')


@pytest.mark.parametrize('name', BAD_NAMES)
@pytest.mark.parametrize('where', ['sensors', 'modes'])
def test_invalid_sensor_and_mode_names_refused_in_the_file(tmp_path, capsys, name, where):
    import yaml
    data = yaml.safe_load(VEHICLE.read_text())
    if where == 'sensors':
        old = data['sensors'][0]['name']
        data['sensors'][0]['name'] = name
        for mode in data['modes']:   # keep the station, so the name is all that is wrong
            mode['shape'][name if isinstance(name, str) else old] = mode['shape'][old]
            mode['slope'][name if isinstance(name, str) else old] = mode['slope'][old]
    else:
        data['modes'][0]['name'] = name
    path = tmp_path / 'v.yaml'
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    line = refused(capsys, 'simulate', '--vehicle', path, '--duration', '0.1',
                   '--out', tmp_path / 'bag', needle=f'{where}[0].name')
    assert 'name' in line
    assert not (tmp_path / 'bag').exists()


def test_the_python_api_applies_the_same_rule():
    from lv_aeroelastic.core.vehicle import Mode, Sensor
    with pytest.raises(ParameterError, match='mode name'):
        Mode('', 1.0, 0.01)
    with pytest.raises(ParameterError, match='sensor name'):
        Sensor('imu fwd')
    with pytest.raises(ParameterError, match='fault_flow_state'):
        Sensor('flow_state')
    assert Sensor('imu_fwd').name == 'imu_fwd'


# --- bags: truncation, repair ---
def test_truncated_bags_never_report_complete(small_bag, tmp_path, capsys):
    data = next(small_bag.glob('*.mcap')).read_bytes()
    cut = tmp_path / 'cut.mcap'
    for size in list(range(0, 5001, 97)) + [len(data) - 1, len(data) - 8]:
        cut.write_bytes(data[:size])
        status, out, lines = main(capsys, 'info', cut)
        if status == 0:
            assert json.loads(out)['complete'] is False, size
        else:
            assert status == 2 and len(lines) == 1, (size, lines)
    cut.write_bytes(data)
    status, out, _ = main(capsys, 'info', cut)
    assert status == 0 and json.loads(out)['complete'] is True and json.loads(out)['messages']


def test_a_damaged_schema_is_one_line(tmp_path, capsys):
    """A schema whose text does not parse (fuzz seed 8): one line, not the parser's two."""
    from mcap.writer import Writer
    with open(tmp_path / 'bad.mcap', 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='lv_aeroelastic')
        schema = writer.register_schema('std_msgs/msg/Float64', 'ros2msg',
                                        b'float64 data\nbyte levelde A description\n')
        channel = writer.register_channel('/displacement', 'cdr', schema)
        writer.add_message(channel, 1, b'\x00\x01\x00\x00' + bytes(8), 1)
        writer.finish()
    refused(capsys, 'info', tmp_path / 'bad.mcap', needle='does not parse')


def test_repair_refuses_what_is_not_its_bag_and_changes_nothing(small_bag, tmp_path, capsys):
    bag = tmp_path / 'bag'
    shutil.copytree(small_bag, bag)
    (bag / 'notes.csv').write_text('time_s,note\n0,launch\n')
    (tmp_path / 'flight.csv').write_text('time_s,mach,aoa_deg\n0,0.8,0.5\n')
    (tmp_path / 'notabag.mcap').write_text('not a bag\n')
    (tmp_path / 'empty').mkdir()
    other = tmp_path / 'other.mcap'   # a real MCAP file that another library wrote
    with open(other, 'wb') as stream:
        from mcap.writer import Writer
        writer = Writer(stream)
        writer.start(profile='', library='someone-else')
        writer.finish()
    before = tree_hash(tmp_path)
    for target, needle in ((tmp_path / 'flight.csv', 'not an MCAP file'),
                           (bag / 'notes.csv', 'not an MCAP file'),
                           (tmp_path / 'notabag.mcap', 'not an MCAP file'),
                           (tmp_path / 'empty', 'not a bag folder'),
                           (other, "'someone-else'"),
                           (tmp_path / 'missing', 'does not exist')):
        refused(capsys, 'repair', target, needle=needle)
        assert tree_hash(tmp_path) == before, target
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ['bag', 'flight.csv', 'notabag.mcap', 'empty', 'other.mcap'])


def test_repair_finishes_a_cut_bag_and_leaves_a_finished_one_alone(small_bag, tmp_path):
    bag = tmp_path / 'bag'
    shutil.copytree(small_bag, bag)
    mcap = next(bag.glob('*.mcap'))
    done = repair(bag)
    assert not done.rewritten and done.extent.complete   # finished already: not rewritten
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])
    (bag / 'metadata.yaml').unlink()
    cut = read_bag(bag)
    assert not cut.complete and cut.messages
    done = repair(bag)
    assert done.rewritten and done.metadata and done.extent.messages == len(cut.messages)
    assert read_bag(bag).complete and (bag / 'metadata.yaml').is_file()
    assert [p.name for p in bag.iterdir() if p.suffix == '.repair'] == []


def test_repair_never_writes_metadata_beside_strangers(small_bag, tmp_path, capsys):
    data = next(small_bag.glob('*.mcap')).read_bytes()
    (tmp_path / 'metadata.yaml').write_text('mine: true\n')
    (tmp_path / 'run.mcap').write_bytes(data[:len(data) // 2])
    done = repair(tmp_path / 'run.mcap')
    assert done.rewritten and not done.metadata
    assert (tmp_path / 'metadata.yaml').read_text() == 'mine: true\n'
    assert read_bag(tmp_path / 'run.mcap').complete
    refused(capsys, 'repair', tmp_path, needle='not a rosbag2 metadata.yaml')
    # a folder of other files: the MCAP file in it is repaired, no metadata.yaml appears
    (tmp_path / 'metadata.yaml').unlink()
    (tmp_path / 'notes.csv').write_text('a,b\n')
    (tmp_path / 'run.mcap').write_bytes(data[:len(data) // 2])
    done = repair(tmp_path)
    assert done.rewritten and not done.metadata and not (tmp_path / 'metadata.yaml').exists()
    (tmp_path / 'second.mcap').write_bytes(data)
    before = tree_hash(tmp_path)
    refused(capsys, 'repair', tmp_path, needle='2 .mcap files')
    assert tree_hash(tmp_path) == before


# --- file size limit ---
def limited(*args, limit):
    def preexec():
        import resource
        import signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # EFBIG, as Python's own default
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run([sys.executable, '-m', 'lv_aeroelastic.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT,
                          preexec_fn=preexec)


def test_file_size_limit_run_and_repair_say_what_was_kept(tmp_path):
    bag = tmp_path / 'bag'
    proc = limited('simulate', '--duration', '60', '--out', bag, limit=1_000_000)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert 'no complete block' not in lines[0] and 'File too large' in lines[0]
    mcap = next(bag.glob('*.mcap'))
    held = extent(mcap)
    assert held.messages > 1000 and not held.complete
    assert f'{held.describe(0)} kept in {mcap}' in lines[0]
    before = tree_hash(tmp_path)
    # far below what the kept messages take, whichever writer compresses better
    proc = limited('repair', bag, limit=50_000)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert 'None' not in lines[0] and 'File too large' in lines[0]
    assert 'unchanged' in lines[0] and f'{held.messages} messages' in lines[0]
    assert tree_hash(tmp_path) == before            # no .repair file, the bag as it was
    proc = limited('repair', bag, limit=10_000_000)
    assert proc.returncode == 0 and json.loads(proc.stdout)['messages'] == held.messages


def test_file_size_limit_with_nothing_kept_leaves_nothing(tmp_path):
    proc = limited('simulate', '--duration', '60', '--out', tmp_path / 'bag', '--parquet',
                   tmp_path / 'run.parquet', limit=2000)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert list(tmp_path.iterdir()) == []


# --- a closed stdout ---
def test_closed_stdout_ends_quietly():
    """``analyze | head`` with head gone: no message, a SIGPIPE death's status."""
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.cli', 'analyze'],
                              stdout=write, stderr=subprocess.PIPE, timeout=120, cwd=ROOT)
    finally:
        os.close(write)
    assert proc.stderr == b'' and proc.returncode == 141
