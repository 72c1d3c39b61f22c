# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The MCAP writer of the bags against the ``mcap`` library's reader, and a bag killed mid-run.

The reference order is built here from the streams alone (sorted by log time, ties in the
order the streams were given), without the writer's merge; the ``mcap`` library reads the
file in file order, through its summary and through the message indexes of each chunk.
"""

import io
import os
import signal
import subprocess
import sys
import time

from lv_aeroelastic.storage.bags import read_bag, read_metadata, repair
from lv_aeroelastic.storage.mcap_writer import McapWriter
from lv_aeroelastic.storage.runfiles import read_run, RUN_CHUNK_SIZE
from mcap.reader import make_reader, SeekingReader
from mcap.records import Chunk, Message, MessageIndex
from mcap.stream_reader import StreamReader
import numpy as np
import pytest
from ros_helpers import CONFIG, ROOT


def random_streams(rng, channels):
    """Streams with shared, own, random and tied times; fixed and variable payloads."""
    grid = np.arange(0, 2000) * 1_000_000
    out = []
    for k, channel in enumerate(channels):
        kind = k % 5
        if kind in (0, 1):      # two adjacent streams at the same times: one row each
            times = grid
        elif kind == 2:
            times = grid[::int(rng.integers(2, 9))]
        elif kind == 3:
            times = np.sort(rng.integers(0, int(grid[-1]), int(rng.integers(1, 700))))
        else:
            times = grid[::250]
        if k == 3:              # one stream out of time order, with equal times in it
            times = rng.permutation(np.repeat(times[:len(times) // 2], 2))
        if k % 7 == 6 or kind == 4:
            payloads = [bytes(rng.integers(0, 256, int(rng.integers(0, 90)), dtype=np.uint8))
                        for _ in times]
        else:
            size = int(rng.integers(8, 400))
            payloads = rng.integers(0, 256, (times.size, size), dtype=np.uint8)
        out.append((channel, times.astype(np.int64), int(rng.integers(0, 50)), payloads))
    return out


def reference(streams):
    rows = []
    for rank, (channel, times, seq0, payloads) in enumerate(streams):
        order = sorted(range(len(times)), key=lambda i: times[i])     # stable
        for k, i in enumerate(order):
            data = payloads[i] if isinstance(payloads, list) else payloads[i].tobytes()
            rows.append((int(times[i]), rank, channel, seq0 + k, data))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [(channel, seq, t, t, data) for t, _, channel, seq, data in rows]


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('compression', ['zstd', 'lz4', ''])
def test_streams_read_back_in_order_through_every_reader_path(seed, compression):
    rng = np.random.default_rng(seed)
    stream = io.BytesIO()
    writer = McapWriter(stream, profile='ros2', library='test',
                        chunk_size=int(rng.choice([300, 4096, 1 << 20])),
                        compression=compression)
    schema = writer.register_schema('std_msgs/msg/Float64', 'ros2msg', b'float64 data')
    channels = [writer.register_channel(f'/t{k}', 'cdr', schema, {'k': str(k)})
                for k in range(int(rng.integers(1, 9)))]
    writer.add_metadata('lv_aeroelastic', {'start_ns': '7'})
    expected = []
    # one message at a time first (the live recorder), then two batches of whole streams
    for k in range(40):
        writer.add_message(channels[k % len(channels)], k, bytes([k] * k), k + 1, k)
        expected.append((channels[k % len(channels)], k, k, k + 1, bytes([k] * k)))
    for batch in range(2):
        streams = random_streams(rng, channels)
        for s in streams:
            s[1][:] += 10_000 + batch * 10 ** 10
        writer.write_streams(streams)
        expected += reference(streams)
    writer.finish()
    data = stream.getvalue()

    got = [(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data)
           for m in StreamReader(io.BytesIO(data), record_size_limit=None).records
           if isinstance(m, Message)]
    assert got == expected                                   # file order = time order
    reader = make_reader(io.BytesIO(data))
    assert isinstance(reader, SeekingReader)
    summary = reader.get_summary()
    assert summary.statistics.message_count == len(expected)
    counts = {}
    for channel, *_ in expected:
        counts[channel] = counts.get(channel, 0) + 1
    assert dict(summary.statistics.channel_message_counts) == counts
    assert {c.compression for c in summary.chunk_indexes} == {compression}
    assert summary.statistics.chunk_count == len(summary.chunk_indexes)
    assert [m.name for m in reader.iter_metadata()] == ['lv_aeroelastic']
    indexed = [(c.id, m.sequence, m.log_time, m.publish_time, m.data)
               for _, c, m in reader.iter_messages(log_time_order=True)]
    assert sorted(indexed, key=lambda r: r[2]) == indexed
    assert sorted(indexed) == sorted(expected)
    # each chunk's message indexes point at its messages' records, in time order
    for index in summary.chunk_indexes:
        chunk = next(iter(StreamReader(io.BytesIO(data[index.chunk_start_offset:
                                                       index.chunk_start_offset +
                                                       index.chunk_length]),
                                       skip_magic=True, emit_chunks=True).records))
        assert isinstance(chunk, Chunk)
        for channel, offset in index.message_index_offsets.items():
            record = next(iter(StreamReader(io.BytesIO(data[offset:]), skip_magic=True).records))
            assert isinstance(record, MessageIndex) and record.channel_id == channel
            times = [t for t, _ in record.records]
            assert times == sorted(times) and times[0] >= index.message_start_time
            assert times[-1] <= index.message_end_time


KILLED = """
import sys
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.storage.runfiles import simulate_to_files
sim = Simulation(make_parameters({}), always_active=True, vehicle=load_vehicle(sys.argv[1]))
simulate_to_files(sim, 3600.0, 1000.0, bag=sys.argv[2])
"""


def test_bag_killed_while_writing_keeps_every_finished_chunk(tmp_path):
    """
    SIGKILL in the middle of a bag's writing: what reads back is a prefix of the run.

    Every topic's messages are there, in order and without a gap, up to where the file was
    cut; the unreadable tail is less than one chunk; repair finishes the file with them all.
    """
    vehicle = CONFIG / 'vehicles' / 'two_mode_example.yaml'
    target = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', KILLED, str(vehicle), str(target)],
                            env=dict(os.environ, PYTHONPATH=str(ROOT)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    mcap = target / 'bag_0.mcap'
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if mcap.exists() and mcap.stat().st_size > 3 * RUN_CHUNK_SIZE:
            break
        time.sleep(0.01)
    assert proc.poll() is None, 'the run ended before it could be killed'
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert read_metadata(target) is None
    # file order: log times never go back, each channel's sequence counts 0, 1, 2, ...
    sequences, last_time, readable_end = {}, -1, 0
    with open(mcap, 'rb') as stream:
        try:
            for record in StreamReader(stream, record_size_limit=None).records:
                if isinstance(record, Message):
                    assert record.log_time >= last_time
                    last_time = record.log_time
                    assert record.sequence == sequences.get(record.channel_id, 0)
                    sequences[record.channel_id] = record.sequence + 1
                readable_end = stream.tell()
        except Exception:  # noqa: B902 - the record the kill cut
            pass
    assert mcap.stat().st_size - readable_end < RUN_CHUNK_SIZE + 65536
    partial = read_bag(target)
    assert not partial.complete and len(partial.messages) == sum(sequences.values()) > 10000
    run = read_run(target)
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from lv_aeroelastic.storage.config import load_vehicle
    whole = Simulation(make_parameters({}), always_active=True,
                       vehicle=load_vehicle(vehicle)).run(run.time_s[-1], 1000.0)
    assert np.array_equal(run.displacement, whole.displacement)
    # (the cut may fall inside the last sample's messages: its deflection may be missing)
    assert np.array_equal(run.extra['fairing_deflection_m'][:-1],
                          whole.extra['fairing_deflection_m'][:-1])
    repair(target)
    fixed = read_bag(target)
    assert fixed.complete and len(fixed.messages) == len(partial.messages)
    assert read_metadata(target)['message_count'] == len(partial.messages)
