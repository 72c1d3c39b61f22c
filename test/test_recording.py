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


def _displacement(topic):
    """Whether a recorded topic is the node's displacement (in the test's namespace)."""
    return topic == '/displacement' or topic.endswith('/displacement')


def _readable(mcap_file):
    """Return the displacement messages readable now from a bag file being written."""
    try:
        return [m for m in read_bag(mcap_file).messages if _displacement(m[0])]
    except RecordingError:
        return []


def _record_then(sig, tmp_path, ticks):
    """
    Record until ``ticks`` outputs are heard and the file grew by a flush, then send ``sig``.

    Returns the bag, the outputs heard, the displacement messages that were readable from
    the file just before the signal, and the node's output. Counted, not timed: however slow
    the machine, at least ``ticks`` outputs were published (the listener can miss some, never
    invent any), and the file had been flushed while the node ran (it grew after that).
    """
    from std_msgs.msg import Float64
    bag = tmp_path / f'sig{int(sig)}'
    listener = Listener()
    listener.listen(Float64, 'displacement')
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p', f'record_path:={bag}')
    mcap_file = bag / f'{bag.name}_0.mcap'

    def size():
        return mcap_file.stat().st_size if mcap_file.exists() else 0
    try:
        assert listener.wait_for('displacement', ticks, timeout=120), stop(node)
        before = size()
        deadline = time.monotonic() + 60
        while size() <= before:                   # a flush while the node runs
            assert time.monotonic() < deadline, 'the file never grew while recording'
            time.sleep(0.05)
        heard = len(listener.got('displacement'))
        on_disk = _readable(mcap_file) if sig == signal.SIGKILL else []
        os.killpg(node.pid, sig)
        out, _ = node.communicate(timeout=60)
    finally:
        listener.close()
        if node.poll() is None:
            stop(node)
    return bag, heard, on_disk, out


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGHUP], ids=['SIGTERM', 'SIGHUP'])
def test_sigterm_finishes_the_file(tmp_path, sig):
    """
    SIGTERM: the bag is complete (summary, metadata) and holds at least every output heard.

    SIGHUP (the terminal or ssh session closed) too: by default it ended the process at once.
    """
    bag, heard, _, out = _record_then(sig, tmp_path, 1000)
    assert 'recording closed' in out and 'Traceback' not in out
    contents = read_bag(bag)
    assert contents.complete
    with open(contents.file, 'rb') as stream:
        assert make_reader(stream).get_summary() is not None
    meta = read_metadata(bag)
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    (name,) = [t for t in counts if _displacement(t)]
    recorded = sum(1 for m in contents.messages if _displacement(m[0]))
    assert counts[name] == recorded >= heard >= 1000


def test_sigkill_keeps_what_was_flushed_and_repairs(tmp_path):
    """
    SIGKILL: everything flushed before the kill is still there, readable, and repair finishes it.

    The recorder flushes a chunk at least once a second while it runs (the file grew while
    the node ran, :func:`_record_then`); what the kill loses is only what was not flushed.
    How many seconds that is depends on the machine's load and is not asserted.
    """
    bag, _, on_disk, _ = _record_then(signal.SIGKILL, tmp_path, 1000)
    assert read_metadata(bag) is None                 # killed: rosbag2 would not have one
    contents = read_bag(bag)
    assert not contents.complete
    z = [m for m in contents.messages if _displacement(m[0])]
    assert len(z) >= len(on_disk) > 0
    assert z[:len(on_disk)] == on_disk                # the flushed part, unchanged
    report = json.loads(run_cli('repair', str(bag)).stdout)
    assert report['complete'] and report['messages'] == len(contents.messages)
    messages, counts = rosbags_read(bag)             # an independent reader accepts it
    (name,) = [t for t in counts if _displacement(t)]
    assert counts[name] == len(z)
    assert all(math.isfinite(m.data) for _, m in messages[name])


def test_live_recording_at_1khz_keeps_every_tick(tmp_path):
    """
    Record 10000 ticks at 1 kHz: every published tick is in the bag, nothing dropped.

    Counted, not timed: the run lasts until /diagnostics reports 10000 ticks, however long
    that takes; the bag then holds at least as many displacement samples as the last
    /diagnostics counted ticks. Timing itself (tick intervals, overruns, the writer's
    backlog with and without recording) is ``make bench``, as ratios.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    listener = Listener()
    listener.listen(DiagnosticArray, '/diagnostics')
    bag = tmp_path / 'long'
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p', f'record_path:={bag}')

    def last():
        heard = listener.got('/diagnostics')
        return {v.key: v.value for v in heard[-1][1].status[0].values} if heard else {}
    try:
        deadline = time.monotonic() + 180
        while int(last().get('ticks', 0)) < 10000:
            assert time.monotonic() < deadline and node.poll() is None, last()
            time.sleep(0.2)
        kv = last()
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out
    assert int(kv['recording_dropped']) == 0
    contents = read_bag(bag)
    assert contents.complete
    z = [m for m in contents.messages if _displacement(m[0])]
    assert len(z) >= int(kv['ticks']) >= 10000       # all of them, and more since then
