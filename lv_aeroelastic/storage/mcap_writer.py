# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A small MCAP writer (https://mcap.dev/spec, major version 0) whose chunks numpy builds whole.

The bags' writer (:class:`~.bags.BagWriter`): schema, channel, metadata and attachment
records in the data section as they come (so a file cut short still names its topics and
carries what made it), messages in zstd chunks each followed by its message index records,
then a summary (the schemas and channels repeated, statistics, chunk, attachment and metadata
indexes, summary offsets) and the footer
with the summary's CRC, as the ``mcap`` library writes it.

Two ways in. :meth:`McapWriter.add_message` takes one message (the live node's recorder, a
few thousand a second). :meth:`McapWriter.write_streams` takes whole streams of one time
range as arrays (``simulate --out``, millions of messages): fixed-size payloads as
``(n, size)`` uint8 arrays, message record headers written by numpy, the streams merged in
log-time order (ties in the order the streams are given) by joining runs of records in one
copy, message indexes as arrays, one compression call per chunk. Every chunk is written as
soon as it is built, so a process killed while writing loses at most the chunk in progress.

The file is what the ``mcap`` library's writer makes of the same messages in the same order
(the tests read it with that library, rosbags and Foxglove's rules), but for where the
schema and channel records sit (before the chunks, not inside the first) and zstd level 1.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

MAGIC = b'\x89MCAP0\r\n'
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = range(1, 9)
ATTACHMENT, ATTACHMENT_INDEX = 0x09, 0x0A
STATISTICS, METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = 0x0B, 0x0C, 0x0D, 0x0E, 0x0F
#: zstd level of the chunks: 1 compresses the bags' records about twice as fast as the mcap
#: library's 3, and as small (12.3 MB against 12.5 MB for two minutes of the two-mode vehicle)
ZSTD_LEVEL = 1
#: a message record's fixed part: opcode, record length, channel, sequence, log and publish
#: times (then the data)
_HEAD = struct.Struct('<BQHIQQ')
HEAD_SIZE = _HEAD.size   # 31


def _string(text: str) -> bytes:
    data = text.encode()
    return struct.pack('<I', len(data)) + data


def _string_map(pairs: dict) -> bytes:
    body = b''.join(_string(k) + _string(v) for k, v in pairs.items())
    return struct.pack('<I', len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return struct.pack('<BQ', op, len(body)) + body


class _Unit:
    """
    Streams sharing every log time, adjacent in tie order: one fixed-size row per time.

    Row ``i`` holds the records of all member streams at ``times[i]``, in their order
    (``columns``: each member's channel and offset in the row).
    """

    def __init__(self, times: np.ndarray, members: list):
        self.times = times
        self.members = members               # [(channel, sequence0, payloads (n, size))]
        self.size = sum(HEAD_SIZE + p.shape[1] for _, _, p in members)

    def rows(self) -> tuple[np.ndarray, list]:
        """Return the rows as an (n, size) uint8 array and (channel, column offset) per member."""
        n = self.times.size
        fields, template, columns, at = {}, bytearray(), [], 0
        for k, (channel, _, payloads) in enumerate(self.members):
            size = payloads.shape[1]
            for name, fmt, offset in (('seq', '<u4', 11), ('log', '<u8', 15),
                                      ('pub', '<u8', 23)):
                fields[f'{name}{k}'] = (fmt, at + offset)
            fields[f'data{k}'] = (f'V{size}', at + HEAD_SIZE)
            template += _HEAD.pack(MESSAGE, 22 + size, channel, 0, 0, 0) + bytes(size)
            columns.append((channel, at))
            at += HEAD_SIZE + size
        rows = np.empty((n, self.size), dtype=np.uint8)
        rows[:] = np.frombuffer(bytes(template), dtype=np.uint8)   # opcodes, lengths, channels
        view = rows.view(np.dtype({'names': list(fields), 'formats': [f for f, _ in
                                                                      fields.values()],
                                   'offsets': [o for _, o in fields.values()],
                                   'itemsize': self.size}))[:, 0]
        for k, (_, sequence0, payloads) in enumerate(self.members):
            view[f'seq{k}'] = (sequence0 + np.arange(n, dtype=np.int64)) & 0xFFFFFFFF
            view[f'log{k}'] = self.times
            view[f'pub{k}'] = self.times
            view[f'data{k}'] = np.ascontiguousarray(payloads).view(
                f'V{payloads.shape[1]}')[:, 0]
        return rows, columns


def _units(streams) -> list:
    """Group ``(channel, times, sequence0, payloads)`` streams into units (see _Unit)."""
    units = []
    for channel, times, sequence0, payloads in streams:
        times = np.asarray(times, dtype=np.int64)
        if times.size == 0:
            continue
        if times.size > 1 and (np.diff(times) < 0).any():   # each stream in its time order
            order = np.argsort(times, kind='stable')
            times = times[order]
            payloads = (payloads[order] if isinstance(payloads, np.ndarray)
                        else [payloads[k] for k in order.tolist()])
        if not isinstance(payloads, np.ndarray):
            # variable size (strings): the same row form, one message per row, its own width
            records = [_HEAD.pack(MESSAGE, 22 + len(p), channel, (sequence0 + k) & 0xFFFFFFFF,
                                  t, t) + p
                       for k, (t, p) in enumerate(zip(times.tolist(), payloads))]
            units.append(('var', times, channel, records))
            continue
        last = units[-1] if units else None
        if (last is not None and last[0] == 'fixed' and last[1].times.size == times.size
                and np.array_equal(last[1].times, times)):
            last[1].members.append((channel, sequence0, payloads))
            last[1].size += HEAD_SIZE + payloads.shape[1]
        else:
            units.append(('fixed', _Unit(times, [(channel, sequence0, payloads)])))
    return units


def _join_runs(tags: np.ndarray, flats: list, bounds: list) -> bytes:
    """
    Join the merged records: runs of one unit's consecutive records, in one copy.

    ``tags``: the unit of each record in merged order; ``flats``: each unit's records as one
    buffer; ``bounds``: where each of its records starts in it (and the end).
    """
    n = tags.size
    first_of_run = np.flatnonzero(np.concatenate(([True], tags[1:] != tags[:-1])))
    run_end = np.append(first_of_run[1:], n)
    local = np.empty(n, dtype=np.int64)   # a record's rank in its unit
    for k in range(len(flats)):
        mine = tags == k
        local[mine] = np.arange(int(mine.sum()))
    run_unit = tags[first_of_run]
    lo = local[first_of_run]
    hi = lo + (run_end - first_of_run)
    byte_lo, byte_hi = np.empty_like(lo), np.empty_like(hi)
    for k in range(len(flats)):
        mine = run_unit == k
        byte_lo[mine] = bounds[k][lo[mine]]
        byte_hi[mine] = bounds[k][hi[mine]]
    return b''.join([flats[g][a:b] for g, a, b in zip(run_unit.tolist(), byte_lo.tolist(),
                                                      byte_hi.tolist())])


class McapWriter:
    """
    Write one MCAP file to a binary stream (see the module docstring).

    Schemas and channels get ids 1, 2, ... in the order they are registered.
    """

    def __init__(self, stream, *, profile: str, library: str, chunk_size: int,
                 compression: str = 'zstd'):
        if compression not in ('zstd', 'lz4', ''):
            raise ValueError(f'unknown MCAP chunk compression {compression!r}')
        self._stream = stream
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self._compress = self._compressor(compression)
        self.position = 0
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._attachment_indexes: list[bytes] = []
        self.channel_counts: dict[int, int] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns = 0
        # the chunk that add_message fills
        self._open = bytearray()
        self._open_index: list[tuple[int, int, int]] = []   # (channel, log time, offset)
        self._write(MAGIC + _record(HEADER, _string(profile) + _string(library)))

    @staticmethod
    def _compressor(kind: str):
        if kind == 'zstd':
            import zstandard
            return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
        if kind == 'lz4':
            import lz4.frame
            return lz4.frame.compress
        return bytes

    def _write(self, data) -> None:
        self._stream.write(data)
        self.position += len(data)

    # --- records outside the chunks ------------------------------------------------------------
    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; return its id."""
        schema_id = len(self._schemas) + 1
        record = _record(SCHEMA, struct.pack('<H', schema_id) + _string(name) +
                         _string(encoding) + struct.pack('<I', len(data)) + data)
        self._schemas.append(record)
        self._write(record)
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict) -> int:
        """Write a Channel record; return its id."""
        channel_id = len(self._channels) + 1
        record = _record(CHANNEL, struct.pack('<HH', channel_id, schema_id) + _string(topic) +
                         _string(message_encoding) + _string_map(metadata))
        self._channels.append(record)
        self.channel_counts[channel_id] = 0
        self._write(record)
        return channel_id

    def add_metadata(self, name: str, data: dict) -> None:
        """Write a Metadata record (indexed in the summary)."""
        self._finish_open()
        record = _record(METADATA, _string(name) + _string_map(data))
        self._metadata_indexes.append(_record(METADATA_INDEX, struct.pack(
            '<QQ', self.position, len(record)) + _string(name)))
        self._write(record)

    def add_attachment(self, name: str, media_type: str, data: bytes, log_time: int = 0,
                       create_time: int = 0) -> None:
        """Write an Attachment record (CRC of the fields before it), indexed in the summary."""
        self._finish_open()
        data = bytes(data)
        fields = struct.pack('<QQ', log_time, create_time) + _string(name) + \
            _string(media_type) + struct.pack('<Q', len(data)) + data
        record = _record(ATTACHMENT, fields + struct.pack('<I', zlib.crc32(fields)))
        self._attachment_indexes.append(_record(ATTACHMENT_INDEX, struct.pack(
            '<QQQQQ', self.position, len(record), log_time, create_time, len(data)) +
            _string(name) + _string(media_type)))
        self._write(record)

    # --- messages one at a time ------------------------------------------------------------------
    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        """Append one message to the open chunk; write the chunk once it is full."""
        self._open_index.append((channel_id, log_time, len(self._open)))
        self._open += _HEAD.pack(MESSAGE, 22 + len(data), channel_id, sequence & 0xFFFFFFFF,
                                 log_time, publish_time)
        self._open += data
        self.channel_counts[channel_id] += 1
        self.message_count += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if log_time > self.end_ns:
            self.end_ns = log_time
        if len(self._open) >= self.chunk_size:
            self._finish_open()

    def _finish_open(self) -> None:
        if not self._open_index:
            return
        index = np.array(self._open_index, dtype=np.int64)
        indexes = {}
        for channel in dict.fromkeys(index[:, 0].tolist()):
            rows = index[index[:, 0] == channel]
            indexes[channel] = (rows[:, 1], rows[:, 2])
        self._write_chunk(bytes(self._open), int(index[:, 1].min()), int(index[:, 1].max()),
                          indexes)
        self._open = bytearray()
        self._open_index = []

    # --- whole streams ---------------------------------------------------------------------------
    def write_streams(self, streams) -> None:
        """
        Write whole streams of one time range, merged in log-time order, in full chunks.

        ``streams``: ``(channel, times, sequence0, payloads)`` in tie order (at equal log
        times, earlier streams first); ``times`` int64 ns (log = publish time; a stream out
        of time order is sorted, its sequence numbers counting in time order),
        ``payloads`` an (n, size) uint8 array or a list of bytes. The last chunk may be
        short: nothing stays buffered here afterwards.
        """
        self._finish_open()
        units = _units(streams)
        if not units:
            return
        times = np.concatenate([u[1].times if u[0] == 'fixed' else u[1] for u in units])
        tags = np.repeat(np.arange(len(units)),
                         [(u[1].times if u[0] == 'fixed' else u[1]).size for u in units])
        order = np.lexsort((tags, times))
        tags = tags[order]
        times = times[order]
        # each unit's records as one flat buffer, and where each record starts in it
        flats, bounds, record_size = [], [], np.empty(order.size, dtype=np.int64)
        index_parts = []                        # (channel, positions in merged order, column)
        for k, unit in enumerate(units):
            mine = np.flatnonzero(tags == k)
            if unit[0] == 'fixed':
                rows, columns = unit[1].rows()
                flats.append(memoryview(rows.reshape(-1)))
                bounds.append(unit[1].size * np.arange(mine.size + 1, dtype=np.int64))
                index_parts += [(channel, mine, column) for channel, column in columns]
                for channel, _, _ in unit[1].members:
                    self.channel_counts[channel] += mine.size
            else:
                _, _, channel, records = unit
                flats.append(memoryview(b''.join(records)))
                bounds.append(np.concatenate(([0], np.cumsum([len(r) for r in records]))))
                index_parts.append((channel, mine, 0))
                self.channel_counts[channel] += mine.size
            record_size[mine] = np.diff(bounds[-1])
        ends = np.cumsum(record_size)
        starts = ends - record_size
        out = _join_runs(tags, flats, bounds)
        self.message_count += sum(len(s[1]) for s in streams)
        first, last = int(times[0]), int(times[-1])
        self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
        self.end_ns = max(self.end_ns, last)
        self._write_chunks(memoryview(out), times, starts, ends, index_parts)

    def _write_chunks(self, view, times, starts, ends, index_parts) -> None:
        """Cut merged records into chunks of whole records, each the first to reach chunk_size."""
        cut, lo = [0], 0
        while lo < times.size:
            hi = int(np.searchsorted(ends, starts[lo] + self.chunk_size, side='left')) + 1
            lo = min(hi, times.size)
            cut.append(lo)
        for a, b in zip(cut[:-1], cut[1:]):
            base = int(starts[a])
            indexes = {}
            for channel, positions, column in index_parts:
                i, j = np.searchsorted(positions, (a, b))
                if j > i:
                    picked = positions[i:j]
                    indexes[channel] = (times[picked], starts[picked] - base + column)
            self._write_chunk(view[base:int(ends[b - 1])], int(times[a]), int(times[b - 1]),
                              indexes)

    def _write_chunk(self, data, start_ns: int, end_ns: int, indexes: dict) -> None:
        """Write a Chunk record of ``data`` (records), then its message indexes."""
        compressed = self._compress(data)
        head = struct.pack('<QQQI', start_ns, end_ns, len(data), zlib.crc32(data)) + \
            _string(self.compression) + struct.pack('<Q', len(compressed))
        chunk_start = self.position
        self._write(struct.pack('<BQ', CHUNK, len(head) + len(compressed)) + head)
        self._write(compressed)
        chunk_length = self.position - chunk_start
        offsets, parts, index_start = [], [], self.position
        for channel, (t_ns, at) in sorted(indexes.items()):
            pairs = np.empty((t_ns.size, 2), dtype='<u8')
            pairs[:, 0] = t_ns
            pairs[:, 1] = at
            offsets.append(struct.pack('<HQ', channel, index_start + sum(map(len, parts))))
            parts.append(_record(MESSAGE_INDEX, struct.pack('<HI', channel, 16 * t_ns.size) +
                                 pairs.tobytes()))
        indexes_bytes = b''.join(parts)
        self._write(indexes_bytes)
        offset_map = b''.join(offsets)
        self._chunk_indexes.append(_record(CHUNK_INDEX, struct.pack(
            '<QQQQ', start_ns, end_ns, chunk_start, chunk_length) +
            struct.pack('<I', len(offset_map)) + offset_map +
            struct.pack('<Q', len(indexes_bytes)) + _string(self.compression) +
            struct.pack('<QQ', len(compressed), len(data))))

    # --- the end ---------------------------------------------------------------------------------
    def flush(self) -> None:
        """Write the open chunk and push everything to the operating system."""
        self._finish_open()
        self._stream.flush()

    def finish(self) -> None:
        """Write the open chunk, Data End, the summary, the footer and the closing magic."""
        self._finish_open()
        self._write(_record(DATA_END, struct.pack('<I', 0)))
        summary_start = self.position
        groups = []
        counts = b''.join(struct.pack('<HQ', c, n) for c, n in self.channel_counts.items()
                          if n)   # as the mcap library: channels with messages
        statistics = [_record(STATISTICS, struct.pack(
            '<QHIIIIQQ', self.message_count, len(self._schemas), len(self._channels),
            len(self._attachment_indexes), len(self._metadata_indexes),
            len(self._chunk_indexes), self.start_ns or 0, self.end_ns) +
            struct.pack('<I', len(counts)) + counts)]
        body = bytearray()
        for op, records in ((SCHEMA, self._schemas), (CHANNEL, self._channels),
                            (STATISTICS, statistics), (CHUNK_INDEX, self._chunk_indexes),
                            (ATTACHMENT_INDEX, self._attachment_indexes),
                            (METADATA_INDEX, self._metadata_indexes)):
            if records:
                groups.append((op, summary_start + len(body), sum(map(len, records))))
                body += b''.join(records)
        offset_start = summary_start + len(body)
        for op, start, length in groups:
            body += _record(SUMMARY_OFFSET, struct.pack('<BQQ', op, start, length))
        crc = zlib.crc32(struct.pack('<BQQQ', FOOTER, 20, summary_start, offset_start),
                         zlib.crc32(body))
        self._write(bytes(body) + _record(FOOTER, struct.pack('<QQI', summary_start,
                                                              offset_start, crc)) + MAGIC)
        self._stream.flush()
