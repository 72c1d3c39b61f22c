# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Recordings carry what made them: rerun without the original files, info, other readers."""

import hashlib
import json
import os
import shutil

from lv_aeroelastic.storage import provenance
from lv_aeroelastic.storage.bags import BagWriter, repair
from mcap.reader import make_reader
import pytest
from ros_helpers import CONFIG, run_cli
from rosbags.rosbag2 import Reader as RosbagsReader

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'
GIMBAL_FLIGHT = CONFIG / 'flights' / 'transonic_1g_gimbal.csv'
TWO_MODE = CONFIG / 'vehicles' / 'two_mode_example.yaml'


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record an offline run of copies of a vehicle, flight and params file; delete them."""
    root = tmp_path_factory.mktemp('carried')
    vehicle = root / 'vehicle.yaml'
    flight = root / 'flight.csv'
    params = root / 'params.yaml'
    shutil.copy(HIL, vehicle)
    shutil.copy(GIMBAL_FLIGHT, flight)
    params.write_text('/**:\n  ros__parameters:\n    thrust_scale: 0.9\n    rate_hz: 500.0\n')
    run_cli('simulate', '--params', str(params), '--vehicle', str(vehicle), '--flight',
            str(flight), '--duration', '3', '--set', 'fault_frequency_scale=1.05',
            '--csv', str(root / 'original.csv'), '--out', str(root / 'bag'))
    for name in (vehicle, flight, params):
        name.unlink()
    return root


def test_rerun_reproduces_an_offline_recording_bit_for_bit(recorded, tmp_path):
    again = run_cli('rerun', str(recorded / 'bag'), '--csv', str(tmp_path / 'again.csv'),
                    '--out', str(tmp_path / 'again'))
    assert json.loads(again.stdout)['samples'] == 1501   # 3 s at the carried 500 Hz
    assert (tmp_path / 'again.csv').read_bytes() == (recorded / 'original.csv').read_bytes()
    # the new bag carries the same again: a rerun of the rerun is the same run
    run_cli('rerun', str(tmp_path / 'again'), '--csv', str(tmp_path / 'third.csv'))
    assert (tmp_path / 'third.csv').read_bytes() == (recorded / 'original.csv').read_bytes()


def test_info_shows_vehicle_non_default_parameters_and_flight(recorded):
    info = json.loads(run_cli('info', str(recorded / 'bag')).stdout)['carries']
    assert info['kind'] == 'offline'
    vehicle = info['vehicle']
    assert [m['name'] for m in vehicle['modes']] == ['bending_1', 'bending_2']
    assert [s['name'] for s in vehicle['sensors']] == ['imu_fwd', 'imu_aft']
    assert [e['name'] for e in vehicle['engines']] == ['main']
    assert vehicle['source'].endswith('vehicle.yaml')
    assert info['parameters_not_default'] == {'rate_hz': 500.0, 'thrust_scale': 0.9,
                                              'fault_frequency_scale': 1.05}
    assert info['flight']['source'].endswith('flight.csv')
    assert info['flight']['engines_commanded'] == ['main']
    assert info['duration_s'] == 3.0 and info['rate_hz'] == 500.0


def test_the_mcap_library_and_rosbags_see_the_bag_and_what_it_carries(recorded):
    folder = recorded / 'bag'
    mcap_file = next(folder.glob('*.mcap'))
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
        summary = reader.get_summary()
        assert sum(1 for _ in reader.iter_messages()) > 0
    assert metadata[provenance.RUN]['kind'] == 'offline'
    assert json.loads(metadata[provenance.PARAMETERS]['thrust_scale']) == 0.9
    assert attachments['vehicle.yaml'].data == HIL.read_bytes()
    assert attachments['vehicle.yaml'].media_type == 'application/yaml'
    assert set(attachments) == {'vehicle.yaml', 'flight.npz'}
    assert summary.statistics.attachment_count == 2
    assert len(summary.attachment_indexes) == 2 and len(summary.metadata_indexes) == 3
    with RosbagsReader(folder) as bag:
        assert sum(1 for _ in bag.messages()) == summary.statistics.message_count
    with RosbagsReader(mcap_file) as bag:   # rosbags' own MCAP reader: the summary's counts
        stats = bag.storage.statistics
        assert (stats.attachement_count, stats.metadata_count) == (2, 3)


def test_a_recording_cut_short_and_repaired_still_carries_it(recorded, tmp_path):
    mcap_file = next((recorded / 'bag').glob('*.mcap'))
    data = mcap_file.read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])   # as a SIGKILL leaves it
    assert provenance.read(cut).params.thrust_scale == 0.9
    assert repair(cut).rewritten
    carried = provenance.read(cut)
    assert carried.vehicle_data == HIL.read_bytes() and carried.duration_s == 3.0


def test_a_bag_that_carries_nothing_is_refused_in_one_line(tmp_path):
    writer = BagWriter(tmp_path / 'older')
    writer.set_origin(0)
    writer.close()
    before = sorted(os.listdir(tmp_path))
    proc = run_cli('rerun', str(tmp_path / 'older'), '--csv', str(tmp_path / 'x.csv'),
                   '--out', str(tmp_path / 'new'), check=False)
    assert proc.returncode == 2 and proc.stdout == ''
    assert len(proc.stderr.strip().splitlines()) == 1 and 'carries no parameters' in proc.stderr
    assert sorted(os.listdir(tmp_path)) == before
    assert json.loads(run_cli('info', str(tmp_path / 'older')).stdout)['carries'] is None


def _tampered(recorded, tmp_path, old: bytes, new: bytes, fix_hash: bool):
    folder = tmp_path / 'tampered'
    shutil.copytree(recorded / 'bag', folder)
    mcap_file = next(folder.glob('*.mcap'))
    data = mcap_file.read_bytes()
    vehicle = HIL.read_bytes()
    edited = vehicle.replace(old, new, 1)
    assert len(edited) == len(vehicle) and data.count(vehicle) == 1
    data = data.replace(vehicle, edited)
    if fix_hash:   # a careful edit: the recorded SHA-256 made to match
        data = data.replace(hashlib.sha256(vehicle).hexdigest().encode(),
                            hashlib.sha256(edited).hexdigest().encode())
    mcap_file.write_bytes(data)
    return folder


@pytest.mark.parametrize('fix_hash, said', [(False, 'not the one recorded'),
                                            (True, 'no longer validates')])
def test_a_tampered_vehicle_attachment_is_refused_in_one_line(recorded, tmp_path, fix_hash,
                                                              said):
    folder = _tampered(recorded, tmp_path, b'fairing_station', b'fairing_statioN', fix_hash)
    proc = run_cli('rerun', str(folder), '--csv', str(tmp_path / 'x.csv'), check=False)
    assert proc.returncode == 2 and said in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'x.csv').exists()


def test_a_run_without_vehicle_or_flight_carries_its_parameters(tmp_path):
    run_cli('simulate', '--duration', '1', '--set', 'damping_ratio=0.02', '--csv',
            str(tmp_path / 'a.csv'), '--out', str(tmp_path / 'bag'))
    carried = provenance.read(tmp_path / 'bag')
    assert carried.vehicle_data is None and carried.flight is None
    assert carried.differing() == {'damping_ratio': 0.02}
    run_cli('rerun', str(tmp_path / 'bag'), '--csv', str(tmp_path / 'b.csv'))
    assert (tmp_path / 'a.csv').read_bytes() == (tmp_path / 'b.csv').read_bytes()
