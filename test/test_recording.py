# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Bags: read back by independent readers, crash safety, repair, replay of recorded flights."""

import json
import math
import os
import signal
import time

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.errors import FlightError, RecordingError
from lv_aeroelastic.storage import msgdefs
from lv_aeroelastic.storage.bags import (BagWriter, read_bag, read_metadata, Recorder,
                                         unique_bag_path)
from lv_aeroelastic.storage.config import load_params_file
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.runfiles import read_run
from mcap.reader import make_reader
import numpy as np
import pytest
from ros_helpers import CONFIG, Listener, run_cli, start, stop
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores

VEHICLE = str(CONFIG / 'default_vehicle.yaml')


def rosbags_read(folder):
    """Decode every message with the rosbags library (its own MCAP reader and CDR decoder)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with RosbagsReader(folder) as reader:
        for connection, timestamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, connection.msgtype)
            out.setdefault(connection.topic, []).append((timestamp, msg))
        counts = {c.topic: c.msgcount for c in reader.connections}
    return out, counts


@pytest.fixture(scope='module')
def offline_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp('bags') / 'offline'
    summary = json.loads(run_cli('simulate', '--params', VEHICLE, '--flight', 'default',
                                 '--rate', '500', '--out', str(folder)).stdout)
    return folder, summary


def test_offline_bag_round_trip_with_rosbags(offline_bag):
    folder, summary = offline_bag
    messages, counts = rosbags_read(folder)
    n = summary['samples']
    for topic in ('/displacement', '/force', '/envelope', '/amplitude', '/bending_mode'):
        assert counts[topic] == len(messages[topic]) == n
    assert counts['/mach'] == counts['/angle_of_attack'] == 405
    joint = [m for _, m in messages['/bending_mode']]
    z = np.array([m.data for _, m in messages['/displacement']])
    assert np.array_equal(z, np.array([j.position[0] for j in joint]))
    assert joint[0].name == ['bending_mode'] and joint[0].header.frame_id == 'bending_mode'
    stamps = np.array([t for t, _ in messages['/displacement']])
    assert np.all(np.diff(stamps) == 2_000_000)                  # 500 Hz, nanoseconds
    header_ns = [j.header.stamp.sec * 10**9 + j.header.stamp.nanosec for j in joint]
    assert header_ns == [t for t, _ in messages['/bending_mode']]
    status = messages['/diagnostics'][0][1].status[0]
    assert {kv.key for kv in status.values} >= {'regime', 'effective_damping', 'limit_cycle'}
    flows = [m.data for _, m in messages['/flow_state']]
    assert any(f.startswith('regime:active') for f in flows)
    assert abs(np.abs(z).max() - summary['peak_response']) < 1e-9


def test_mcap_profile_schemas_and_summary(offline_bag):
    folder, _ = offline_bag
    with open(next(folder.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2'
    assert summary is not None and summary.chunk_indexes
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    schemas = {s.name: s for s in summary.schemas.values()}
    joint = schemas['sensor_msgs/msg/JointState']
    assert joint.encoding == 'ros2msg'
    text = joint.data.decode()
    assert text == msgdefs.definition('sensor_msgs/msg/JointState')
    # dependency names exactly as the fields write them, as rosbag2 does (Foxglove needs it)
    assert 'MSG: std_msgs/Header' in text and 'MSG: builtin_interfaces/Time' in text
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    assert summary.statistics.message_count == sum(summary.statistics.channel_message_counts
                                                   .values())
    meta = read_metadata(folder)
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == summary.statistics.message_count
    topic = next(t for t in meta['topics_with_message_count']
                 if t['topic_metadata']['name'] == '/displacement')
    assert topic['topic_metadata']['type'] == 'std_msgs/msg/Float64'
    assert topic['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    assert topic['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'


def test_info_export_plot_on_a_bag(offline_bag, tmp_path):
    folder, summary = offline_bag
    info = json.loads(run_cli('info', str(folder)).stdout)
    assert info['complete'] and info['topics']['/displacement']['count'] == summary['samples']
    assert info['time_in_regime_s'] == pytest.approx(summary['time_in_regime_s'], abs=0.01)
    csv_path = tmp_path / 'x.csv'
    run_cli('export', str(folder), '--csv', str(csv_path))
    data = np.loadtxt(csv_path, delimiter=',', skiprows=1)
    # the seven columns, then buffet_force: the default vehicle flies with buffet
    assert data.shape == (summary['samples'], 8)
    assert open(csv_path).readline().strip().endswith(',regime_active,buffet_force')
    png = tmp_path / 'x.png'
    run_cli('plot', str(next(folder.glob('*.mcap'))), '--out', str(png))
    assert png.stat().st_size > 10_000


def test_replay_of_a_recorded_bag_reproduces_it(offline_bag):
    folder, _ = offline_bag
    flight = read_flight(folder)
    recorded = read_run(folder)
    params = make_parameters(load_params_file(VEHICLE))
    again = Simulation(params, always_active=False).run(flight=flight, times=recorded.time_s)
    # the bag holds float64 values and ns times: the replay is exact but for round-off
    assert np.max(np.abs(again.displacement - recorded.displacement)) < 1e-9


def test_flight_from_a_foreign_bag_with_other_topic_names(tmp_path):
    """A rosbag2 MCAP bag written by another tool (rosbags) with namespaced topics."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    store = get_typestore(Stores.ROS2_JAZZY)
    float64 = store.types['std_msgs/msg/Float64']
    folder = tmp_path / 'foreign'
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        mach = writer.add_connection('/vehicle/air_data/mach_number', 'std_msgs/msg/Float64',
                                     typestore=store)
        aoa = writer.add_connection('/vehicle/air_data/alpha', 'std_msgs/msg/Float64',
                                    typestore=store)
        for i in range(100):
            t = 5_000_000_000 + i * 20_000_000
            writer.write(mach, t, store.serialize_cdr(float64(data=0.8 + 0.002 * i),
                                                      'std_msgs/msg/Float64'))
            writer.write(aoa, t + 1, store.serialize_cdr(float64(data=0.01),
                                                         'std_msgs/msg/Float64'))
    flight = read_flight(folder, mach_topic='air_data/mach_number', aoa_topic='air_data/alpha')
    assert flight.time_s[0] == 0.0 and flight.duration == pytest.approx(1.98, abs=1e-6)
    assert flight.mach[-1] == pytest.approx(0.998) and flight.aoa_rad[-1] == 0.01
    with pytest.raises(FlightError, match='no .mach. topic'):
        read_flight(folder)
    proc = run_cli('simulate', '--flight', str(folder), '--mach-topic', 'air_data/mach_number',
                   '--aoa-topic', 'air_data/alpha', '--rate', '100')
    assert json.loads(proc.stdout)['time_in_regime_s'] > 0.5


def test_unknown_or_malformed_files(tmp_path):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file at all')
    for path in (junk, tmp_path / 'missing.csv', tmp_path / 'flight.txt'):
        if path.suffix == '.txt':
            path.write_text('x')
        with pytest.raises(FlightError):
            read_flight(path)


def test_never_overwrites_a_bag(tmp_path):
    folder = tmp_path / 'b'
    writer = BagWriter(folder)
    writer.close()
    with pytest.raises(RecordingError, match='refusing to overwrite'):
        BagWriter(folder)
    assert unique_bag_path(folder) != folder and not unique_bag_path(folder).exists()


def test_disk_full_keeps_the_caller_running(tmp_path):
    """A write error (ENOSPC from /dev/full) stops the recording with a reason, nothing else."""
    writer = BagWriter(tmp_path / 'full')
    writer.add_topic('/displacement', 'std_msgs/msg/Float64', {'history': 'keep_last'})
    writer._writer._stream = open('/dev/full', 'wb')  # the kernel's full disk
    recorder = Recorder(writer, flush_interval_s=0.05)
    for i in range(2000):
        recorder.write('/displacement', b'\x00\x01\x00\x00' + bytes(8), i)
        time.sleep(0.0002)
    deadline = time.monotonic() + 5
    while recorder.error is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert recorder.error is not None and 'No space left' in recorder.error
    recorder.write('/displacement', b'', 1)
    assert recorder.dropped >= 1
    recorder.close()


def test_node_unwritable_record_path_keeps_simulating():
    from std_msgs.msg import Float64
    listener = Listener()
    listener.listen(Float64, 'displacement')
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p',
                 'record_path:=/proc/lv_aeroelastic_cannot_write_here')
    try:
        assert listener.wait_for('displacement', 200, timeout=30)
        assert node.poll() is None
    finally:
        listener.close()
        out = stop(node)
    assert 'cannot create bag' in out and 'simulating without recording' in out


def _record_then(sig, tmp_path, seconds):
    bag = tmp_path / f'sig{int(sig)}'
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p', f'record_path:={bag}')
    mcap_file = bag / f'{bag.name}_0.mcap'
    deadline = time.monotonic() + 30
    while not (mcap_file.exists() and mcap_file.stat().st_size > 0):
        assert time.monotonic() < deadline, stop(node)
        time.sleep(0.05)
    started = time.monotonic()
    time.sleep(seconds)
    os.killpg(node.pid, sig)
    out, _ = node.communicate(timeout=30)
    return bag, time.monotonic() - started, out


def test_sigterm_finishes_the_file(tmp_path):
    bag, _, out = _record_then(signal.SIGTERM, tmp_path, 2.0)
    assert 'recording closed' in out and 'Traceback' not in out
    contents = read_bag(bag)
    assert contents.complete
    with open(contents.file, 'rb') as stream:
        assert make_reader(stream).get_summary() is not None
    meta = read_metadata(bag)
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts['/displacement'] == sum(1 for m in contents.messages
                                          if m[0] == '/displacement') > 1000


def test_sigkill_loses_at_most_the_last_second_and_repairs(tmp_path):
    bag, elapsed, _ = _record_then(signal.SIGKILL, tmp_path, 4.0)
    assert read_metadata(bag) is None                 # killed: rosbag2 would not have one
    contents = read_bag(bag)
    assert not contents.complete
    z = [m for m in contents.messages if m[0] == '/displacement']
    span = (z[-1][1] - z[0][1]) * 1e-9
    # chunks are flushed at least once a second; allow one more for start-up skew
    assert span > elapsed - 2.0 and len(z) > 900 * (elapsed - 2.0)
    report = json.loads(run_cli('repair', str(bag)).stdout)
    assert report['complete'] and report['messages'] == len(contents.messages)
    messages, counts = rosbags_read(bag)             # an independent reader accepts it
    assert counts['/displacement'] == len(z)
    assert all(math.isfinite(m.data) for _, m in messages['/displacement'])


def test_live_recording_at_1khz_keeps_every_tick(tmp_path):
    """
    Record twenty seconds at 1 kHz: every published tick is in the bag.

    Timing itself (tick intervals, overruns with and without recording) is measured by
    ``make bench`` as ratios, not asserted here.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    listener = Listener()
    listener.listen(DiagnosticArray, '/diagnostics')
    bag = tmp_path / 'long'
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p', f'record_path:={bag}')
    try:
        assert listener.wait_for('/diagnostics', 1, timeout=30)
        time.sleep(20.0)
        kv = {v.key: v.value for v in listener.got('/diagnostics')[-1][1].status[0].values}
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out
    assert int(kv['recording_dropped']) == 0 and int(kv['recording_backlog']) < 5000
    contents = read_bag(bag)
    assert contents.complete
    z = [m for m in contents.messages if m[0] == '/displacement']
    ticks = int(kv['ticks'])
    assert len(z) >= ticks > 15000                    # all of them, and more since then
