# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Bags: MCAP files in the ROS 2 profile inside a rosbag2-style folder, and reading them back.

A bag is a folder ``NAME/`` holding ``NAME_0.mcap`` and a ``metadata.yaml`` in the shape
rosbag2 Jazzy writes (version 9, storage ``mcap``, per-topic type, ``cdr`` serialization,
offered QoS and type hash, counts, start time, duration), so ``ros2 bag info|play`` and
Foxglove open it. The MCAP file uses profile ``ros2``, ``ros2msg`` schemas holding the full
message definitions, ``cdr`` channels, zstd-compressed chunks with message indexes and a
summary (written by :mod:`.mcap_writer`). :class:`Recorder` moves the disk work onto a thread
that flushes a chunk at least once a second, so a crash loses at most the last second;
:func:`repair` rewrites a file that was never finished.
"""

from __future__ import annotations

import collections
import contextlib
import copy
import dataclasses
import fcntl
import io
import os
from pathlib import Path
import queue
import stat
import tempfile
import threading
import time
from typing import Iterator

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
import yaml

from . import msgdefs
from .mcap_writer import McapWriter
from .messages import zero_padding
from ..core.flight import Flight, merge_topics
from ..errors import FlightError, LvAeroelasticError, ParameterError, RecordingError

CHUNK_SIZE = 256 * 1024
ORIGIN_KEY = 'lv_aeroelastic'
FLUSH_INTERVAL_S = 1.0
LIBRARY = 'lv_aeroelastic'
DEFAULT_AOA_TOPIC = 'angle_of_attack'
MAGIC = b'\x89MCAP0\r\n'


@dataclasses.dataclass
class TopicInfo:
    """What metadata.yaml says of one topic."""

    name: str
    type_name: str
    qos: list
    count: int = 0


def unique_bag_path(path: str | Path) -> Path:
    """``path`` if free, else ``path`` with a timestamp suffix: a bag is never overwritten."""
    path = Path(path)
    if not path.exists() or (path.is_dir() and not any(path.iterdir())):
        return path
    stamp = time.strftime('%Y_%m_%d-%H_%M_%S')
    candidate = path.with_name(f'{path.name}_{stamp}')
    n = 1
    while candidate.exists():
        candidate = path.with_name(f'{path.name}_{stamp}_{n}')
        n += 1
    return candidate


def bag_files(path: str | Path) -> tuple[Path, Path]:
    """(bag folder, MCAP file) of a bag folder or of an MCAP file."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob('*.mcap'))
        if not files:
            raise RecordingError(f'{path}: no .mcap file in the bag folder')
        return path, files[0]
    if not path.exists():
        raise RecordingError(f'{path} does not exist')
    return path.parent, path


def write_metadata(folder: Path, mcap_file: Path, topics: list[TopicInfo], start_ns: int,
                   end_ns: int) -> Path:
    """Write ``metadata.yaml`` as rosbag2 Jazzy does (bagfile information version 9)."""
    count = sum(t.count for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    info = {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type_name,
                                'serialization_format': 'cdr', 'offered_qos_profiles': t.qos,
                                'type_description_hash': msgdefs.type_hash(t.type_name)},
             'message_count': t.count} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [mcap_file.name],
        'files': [{'path': mcap_file.name,
                   'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': None,
        'ros_distro': 'jazzy',
    }
    target = folder / 'metadata.yaml'
    tmp = target.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    os.replace(tmp, target)
    return target


def hold_writer_lock(stream) -> None:
    """
    Take the exclusive lock that says "being written" on an MCAP file's open stream.

    A ``flock`` on the file itself: it lasts as long as the stream is open in any process (a
    node, ``simulate --out``) and ends with it, SIGKILL included, so a killed writer leaves a
    bag :func:`repair` finishes, and a live one a bag it refuses. No lock file is left behind.
    """
    fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


@contextlib.contextmanager
def _no_live_writer(mcap_file: Path):
    """Hold the writer lock of ``mcap_file`` for a repair; refuse a file a writer holds."""
    with open(mcap_file, 'rb') as stream:
        try:
            fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RecordingError(f'{mcap_file} is being written by a live process (it holds '
                                 "the bag's lock); stop it first: repair left the bag "
                                 'unchanged') from None
        except OSError:
            pass   # a file system without flock: there is no lock to respect either
        yield


class BagWriter:
    """
    Write one bag folder; not thread-safe (see :class:`Recorder`).

    The MCAP file is locked (:func:`hold_writer_lock`) from its creation to its close.
    """

    def __init__(self, folder: str | Path, chunk_size: int = CHUNK_SIZE):
        folder = Path(folder)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise RecordingError(f'{folder} exists; refusing to overwrite a bag')
        try:
            folder.mkdir(parents=True, exist_ok=True)
            self.file = folder / f'{folder.name}_0.mcap'
            self._stream = open(self.file, 'xb')
            hold_writer_lock(self._stream)
        except OSError as err:
            raise RecordingError(f'cannot create bag {folder}: {err.strerror}') from None
        self.folder = folder
        self._writer = McapWriter(self._stream, profile='ros2', library=LIBRARY,
                                  chunk_size=chunk_size, compression='zstd')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self.start_ns: int | None = None
        self.end_ns = 0
        self.closed = False

    def set_origin(self, start_ns: int) -> None:
        """Store the simulation start time, so a replay of this bag lines up with it."""
        self._writer.add_metadata(ORIGIN_KEY, {'start_ns': str(int(start_ns))})

    def add_metadata(self, name: str, data: dict) -> None:
        """Write an MCAP Metadata record ``name``: a map of strings (what made the run)."""
        self._writer.add_metadata(name, data)

    def add_attachment(self, name: str, media_type: str, data: bytes) -> None:
        """Write an MCAP Attachment (a file the run was made from: its vehicle, flight)."""
        self._writer.add_attachment(name, media_type, data)

    def add_topic(self, name: str, type_name: str, qos: dict) -> None:
        """Declare a topic (absolute name, ``pkg/msg/Type``, offered QoS profile)."""
        if name in self._channels:
            return
        type_name = msgdefs.normalize(type_name)
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                type_name, 'ros2msg', msgdefs.definition(type_name).encode())
        qos_list = [copy.deepcopy(qos)]
        self._channels[name] = self._writer.register_channel(
            name, 'cdr', self._schemas[type_name],
            {'offered_qos_profiles': yaml.safe_dump(qos_list, sort_keys=False),
             'topic_type_hash': msgdefs.type_hash(type_name)})
        self.topics[name] = TopicInfo(name, type_name, qos_list)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one CDR-serialized message."""
        info = self.topics[topic]
        self._writer.add_message(self._channels[topic], log_time_ns, data,
                                 log_time_ns if publish_time_ns is None else publish_time_ns,
                                 info.count)
        info.count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        self.end_ns = max(self.end_ns, log_time_ns)

    def write_streams(self, streams) -> None:
        """
        Write whole streams of one time range in log-time order (``simulate --out``).

        ``streams``: ``(topic, sorted log times ns, payloads)`` in tie order, payloads an
        (n, size) uint8 array of fixed-size CDR messages or a list of bytes; see
        :meth:`McapWriter.write_streams`. Written in full chunks, the last one short.
        """
        batch = []
        for topic, times, payloads in streams:
            info = self.topics[topic]
            batch.append((self._channels[topic], times, info.count, payloads))
            if len(times):
                info.count += len(times)
                first, last = int(times[0]), int(times[-1])
                self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
                self.end_ns = max(self.end_ns, last)
        self._writer.write_streams(batch)

    def flush(self) -> None:
        """Finish the chunk in progress and push it to the file."""
        self._writer.flush()

    def close(self) -> Path:
        """Write the summary and metadata.yaml; return the bag folder."""
        if not self.closed:
            self.closed = True
            self._writer.finish()
            self._stream.close()
            write_metadata(self.folder, self.file, list(self.topics.values()),
                           self.start_ns or 0, self.end_ns)
        return self.folder

    def abort(self) -> None:
        """
        Stop after a write error without finishing: no summary, no second error.

        What was flushed stays a readable MCAP file (chunks with their indexes), and
        :func:`repair` finishes it.
        """
        if not self.closed:
            self.closed = True
            try:
                self._stream.close()
            except OSError:
                pass  # the disk is full: the chunks already written are what remains


class Recorder:
    """
    Record from a real-time loop: a queue and a writer thread that flushes every second.

    :meth:`write` never touches the disk and wakes nothing: it appends to a deque (a tenth of
    a microsecond). The writer thread takes what is queued every ``POLL_S``, in one go (a few
    microseconds a message). Measured in lockstep (``make bench``, 2 shared cores), waking it
    per frame instead costs a tenth of the frames per second: the woken thread competes with
    the node and the flight software for the cores and the GIL exactly while a frame is in
    flight. A write error (full disk, unwritable path) stops the recording, is kept in
    :attr:`error`, and later messages are counted in :attr:`dropped`; the caller keeps
    running.
    """

    POLL_S = 0.1

    def __init__(self, writer: BagWriter, flush_interval_s: float = FLUSH_INTERVAL_S):
        self.writer = writer
        self.flush_interval_s = flush_interval_s
        self.error: str | None = None
        self.dropped = 0
        self.written = 0
        self._queue: collections.deque = collections.deque()   # append/popleft: thread-safe
        self._wake: queue.SimpleQueue = queue.SimpleQueue()    # a token: stop now
        self._thread = threading.Thread(target=self._run, name='bag-writer', daemon=True)
        self._thread.start()

    def add_topic(self, name: str, type_name: str, qos: dict) -> None:
        """Declare a topic (from any thread, before its first message)."""
        self._queue.append(('topic', name, type_name, qos))

    def set_origin(self, start_ns: int) -> None:
        """Store the simulation start time in the bag (see :meth:`BagWriter.set_origin`)."""
        self._queue.append(('origin', start_ns))

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, padding: str | None = None) -> None:
        """
        Queue one serialized message (written at the writer thread's next poll).

        ``padding``: its type (JointState, Imu) if the bytes are rclpy's, whose alignment
        padding the writer thread zeroes (:func:`~.messages.zero_padding`) off the caller's
        time.
        """
        if self.error is not None:
            self.dropped += 1
            return
        self._queue.append(('msg', topic, data, log_time_ns, publish_time_ns, padding))

    def backlog(self) -> int:
        """Messages queued but not yet written."""
        return len(self._queue)

    def _run(self) -> None:
        last_flush = time.monotonic()
        pending = self._queue
        while True:
            try:
                self._wake.get(timeout=self.POLL_S)
            except queue.Empty:
                pass
            while pending:
                item = pending.popleft()
                if item[0] == 'stop':
                    return
                try:
                    if self.error is not None:
                        self.dropped += item[0] == 'msg'
                    elif item[0] == 'msg':
                        _, topic, data, log_ns, publish_ns, padding = item
                        if padding is not None:
                            data = zero_padding(padding, data)
                        self.writer.write(topic, data, log_ns, publish_ns)
                        self.written += 1
                    elif item[0] == 'topic':
                        self.writer.add_topic(*item[1:])
                    else:
                        self.writer.set_origin(item[1])
                except OSError as err:
                    self.error = f'recording to {self.writer.folder} failed: ' \
                        f'{err.strerror or err}'
            try:
                if self.error is None and time.monotonic() - last_flush >= self.flush_interval_s:
                    self.writer.flush()
                    last_flush = time.monotonic()
            except OSError as err:
                self.error = f'recording to {self.writer.folder} failed: {err.strerror or err}'

    def close(self) -> Path | None:
        """Write what is queued, finish the file and metadata.yaml; idempotent."""
        if self._thread.is_alive():
            self._queue.append(('stop',))
            self._wake.put(True)
            self._thread.join()
        if self.error is None:
            try:
                return self.writer.close()
            except OSError as err:
                self.error = f'closing {self.writer.folder} failed: {err.strerror or err}'
        return None


# reading --------------------------------------------------------------------------------------
@dataclasses.dataclass
class BagContents:
    """Messages of a bag as (topic, log time ns, publish time ns, raw CDR) plus their types."""

    types: dict[str, str]
    schemas: dict[str, Schema]
    channels: dict[str, Channel]
    messages: list[tuple[str, int, int, bytes]]
    complete: bool
    file: Path


def _records(mcap_file: Path, state: dict | None = None
             ) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """
    Every message up to the last complete record; stops quietly at a truncated tail.

    ``state['complete']`` becomes True once the footer and the closing magic are read: only
    then is the file whole (a file cut at a record boundary ends without an error too).
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(mcap_file, 'rb') as stream:
        reader = StreamReader(stream, record_size_limit=1 << 30)
        footer = False
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    channel = channels[record.channel_id]
                    yield schemas.get(channel.schema_id), channel, record
                elif isinstance(record, Footer):
                    footer = True   # the closing magic is read after it, in the loop
        except (McapError, EOFError, ValueError, OSError, IndexError, KeyError) as err:
            raise _Truncated(str(err)) from None
        except Exception as err:  # noqa: B902 - decompression errors of a cut chunk
            raise _Truncated(str(err)) from None
        if state is not None:
            state['complete'] = footer


class _Truncated(Exception):
    pass


def read_bag(path: str | Path, topics=None) -> BagContents:
    """
    Read a bag folder or MCAP file; a file cut short is read to its last complete chunk.

    ``topics`` (a set of names, or a predicate on a name) keeps only those topics' messages,
    so memory holds what is used; the types of every topic are returned all the same.
    """
    _, mcap_file = bag_files(path)
    types, schemas, channels, messages = {}, {}, {}, []
    state = {'complete': False}
    keep = topics if topics is None or callable(topics) else topics.__contains__
    try:
        check_magic(mcap_file)
        for schema, channel, message in _records(mcap_file, state):
            if channel.topic not in channels:
                channels[channel.topic] = channel
                if schema is not None:
                    schemas[channel.topic] = schema
                    types[channel.topic] = schema.name
            if keep is not None and not keep(channel.topic):
                continue
            messages.append((channel.topic, message.log_time, message.publish_time,
                             message.data))
    except _Truncated:
        pass
    except OSError as err:
        raise RecordingError(f'cannot read {mcap_file}: {err.strerror}') from None
    messages.sort(key=lambda m: m[1])
    return BagContents(types, schemas, channels, messages, state['complete'], mcap_file)


def check_magic(mcap_file: Path) -> None:
    """Refuse a file that does not start with the MCAP magic bytes (OSError if unreadable)."""
    with open(mcap_file, 'rb') as stream:
        if stream.read(len(MAGIC)) != MAGIC:
            raise RecordingError(f'{mcap_file} is not an MCAP file')


@dataclasses.dataclass
class Extent:
    """What a possibly unfinished MCAP file holds: messages, first and last log time."""

    messages: int = 0
    first_ns: int | None = None
    last_ns: int = 0
    complete: bool = False

    def describe(self, origin_ns: int | None = None) -> str:
        """``39.6 s (81234 messages)``: the time span kept, from ``origin_ns`` or the first."""
        if not self.messages:
            return 'no message'
        start = self.first_ns if origin_ns is None else min(origin_ns, self.first_ns)
        return f'{(self.last_ns - start) * 1e-9:.3g} s ({self.messages} messages)'


def extent(mcap_file: Path) -> Extent:
    """Scan an MCAP file to its last readable record (:func:`_records`); never raises."""
    out = Extent()
    state = {'complete': False}
    try:
        for _, _, message in _records(mcap_file, state):
            out.messages += 1
            t = message.log_time
            out.first_ns = t if out.first_ns is None else min(out.first_ns, t)
            out.last_ns = max(out.last_ns, t)
    except (_Truncated, OSError):
        pass
    out.complete = state['complete']
    return out


class Decoder:
    """Decode CDR payloads of a bag with the ``mcap_ros2`` dynamic decoders of its schemas."""

    def __init__(self, contents: BagContents):
        from mcap_ros2.decoder import DecoderFactory
        factory = DecoderFactory()
        self._decoders = {}
        self._types = {topic: schema.name for topic, schema in contents.schemas.items()}
        for topic, schema in contents.schemas.items():
            try:
                # the vendored rosidl parser prints its own line to stderr before raising
                with contextlib.redirect_stderr(io.StringIO()):
                    decoder = factory.decoder_for('cdr', schema)
            except Exception as err:  # noqa: B902 - a damaged schema fails in its parser
                raise RecordingError(f'the schema of {topic} ({schema.name}) does not parse '
                                     f'(damaged bag?): {type(err).__name__}') from None
            if decoder is None:
                raise RecordingError(f'no decoder for {topic} ({schema.name})')
            self._decoders[topic] = decoder

    def __call__(self, topic: str, data: bytes):
        """Return the decoded message (attribute access like a ROS message)."""
        try:
            return self._decoders[topic](data)
        except Exception as err:  # noqa: B902 - any damage to the bytes shows as some error
            raise RecordingError(f'a {topic} message does not decode as '
                                 f'{self._types.get(topic, "its type")} (damaged bag?): '
                                 f'{type(err).__name__}') from None


def _match(topics: set[str], wanted: str) -> str | None:
    wanted = wanted.lstrip('/')
    for topic in sorted(topics, key=len):
        if topic.lstrip('/') == wanted or topic.endswith('/' + wanted):
            return topic
    return None


def read_flight_from_bag(path: str | Path, mach_topic: str = 'mach',
                         aoa_topic: str = 'angle_of_attack') -> Flight:
    """
    Return a flight from the Mach and angle-of-attack (rad) Float64 topics of a bag, at log times.

    Topic names match with or without a namespace (``/ns/mach`` matches ``mach``); a topic
    that is not in the bag is an error listing the bag's topics, except the default
    ``angle_of_attack``, which may be absent (the angle of attack is then 0). A bag that
    lv_aeroelastic recorded keeps its time origin (the node's start), so a replay through
    ``simulate --flight`` lines up with the recorded outputs.
    """
    from . import inputs
    extra = {spec.bag_topic: spec for spec in inputs.ATMOSPHERE_INPUTS}
    wanted = {mach_topic.lstrip('/'), aoa_topic.lstrip('/'), *extra}
    try:   # only the candidates' messages are kept: a long recording is mostly outputs
        contents = read_bag(path, lambda t: any(t.lstrip('/') == w or t.endswith('/' + w)
                                                for w in wanted))
    except RecordingError as err:
        raise FlightError(str(err)) from None
    mach_name = _match(set(contents.types), mach_topic)
    if mach_name is None:
        raise FlightError(f'{path}: no {mach_topic!r} topic (topics: '
                          f'{", ".join(sorted(contents.types)) or "none"})')
    aoa_name = _match(set(contents.types), aoa_topic)
    if aoa_name is None and aoa_topic.lstrip('/') != DEFAULT_AOA_TOPIC:   # named: required
        raise FlightError(f'{path}: no {aoa_topic!r} topic (topics: '
                          f'{", ".join(sorted(contents.types)) or "none"})')
    for name in (mach_name, aoa_name):
        if name is not None and msgdefs.normalize(contents.types[name]) != 'std_msgs/msg/Float64':
            raise FlightError(f'{path}: {name} is {contents.types[name]}, '
                              'expected std_msgs/msg/Float64')
    decode = Decoder(contents)
    held = {name: _match(set(contents.types), name) for name in extra}
    held = {k: v for k, v in held.items() if v is not None and msgdefs.normalize(
        contents.types[v]) == 'std_msgs/msg/Float64'}
    streams = {mach_name: [], aoa_name: [], **{v: [] for v in held.values()}}
    for topic, log_ns, _, data in contents.messages:
        if topic in streams:
            streams[topic].append((log_ns, float(decode(topic, data).data)))
    origin = read_origin(contents.file)
    # each altitude and qbar sample a row of its own: it acts from its log time, as live
    return merge_topics(streams[mach_name], streams.get(aoa_name) or [], str(path), origin,
                        {extra[k].csv_columns[0]: streams[v] for k, v in held.items()})


def read_origin(mcap_file: Path) -> int | None:
    """Return the simulation start time (ns) that lv_aeroelastic stores in its bags, if any."""
    from mcap.records import Metadata
    try:
        with open(mcap_file, 'rb') as stream:
            for record in StreamReader(stream).records:
                if isinstance(record, Metadata) and record.name == ORIGIN_KEY:
                    return int(record.metadata['start_ns'])
                if isinstance(record, Message):
                    break
    except Exception:  # noqa: B902 - a damaged head has no origin
        return None
    return None


def head_records(mcap_file: Path) -> list:
    """
    Return the Metadata and Attachment records written before the first message.

    The writers put what made a run there when the bag is opened, so a recording cut short
    (SIGKILL) still carries it; a damaged head reads as far as it goes.
    """
    from mcap.records import Attachment, Chunk, DataEnd, Metadata
    out = []
    try:
        with open(mcap_file, 'rb') as stream:
            for record in StreamReader(stream, emit_chunks=True,
                                       record_size_limit=1 << 30).records:
                if isinstance(record, (Metadata, Attachment)):
                    out.append(record)
                elif isinstance(record, (Message, Chunk, DataEnd)):
                    break
    except Exception:  # noqa: B902 - a damaged head holds what was read before the damage
        pass
    return out


def _header_library(mcap_file: Path) -> str | None:
    """Return the ``library`` of the MCAP header record (the writer's name), or None."""
    try:
        with open(mcap_file, 'rb') as stream:
            for record in StreamReader(stream).records:
                return record.library if isinstance(record, Header) else None
    except Exception:  # noqa: B902 - a file cut inside its header has no header
        return None
    return None


def _is_our_metadata(target: Path, mcap_file: Path) -> bool:
    """Whether ``target`` is a rosbag2 metadata.yaml that lists ``mcap_file``."""
    info = read_metadata(target.parent)
    if not isinstance(info, dict):
        return False
    names = info.get('relative_file_paths') or []
    return isinstance(names, list) and mcap_file.name in names


def repair_target(path: str | Path) -> tuple[Path, Path, bool]:
    """
    Return (folder, MCAP file, whether to write metadata.yaml) of a bag ``repair`` may touch.

    Recognised before anything is written: an MCAP file (magic bytes) that lv_aeroelastic
    wrote (its header's library), alone or in a bag folder. metadata.yaml is rewritten only
    when it is a rosbag2 one that lists the file, and written when absent only into a folder
    that holds nothing but the MCAP file or is laid out as :class:`BagWriter` lays it out
    (``NAME/NAME_0.mcap``). Anything else is refused with one line: repair never rewrites a
    file it did not write.
    """
    path = Path(path)
    if not path.exists():
        raise RecordingError(f'{path} does not exist')
    if path.is_dir():
        files = sorted(p for p in path.glob('*.mcap') if p.is_file())
        if not files:
            raise RecordingError(f'{path} is not a bag folder (no .mcap file in it); '
                                 'nothing was changed')
        if len(files) > 1:
            raise RecordingError(f'{path} holds {len(files)} .mcap files; name the one to '
                                 'repair (nothing was changed)')
        folder, mcap_file = path, files[0]
    elif path.is_file():
        folder, mcap_file = path.parent, path
    else:
        raise RecordingError(f'{path} is neither a bag folder nor an MCAP file')
    try:
        check_magic(mcap_file)
    except OSError as err:
        raise RecordingError(f'cannot read {mcap_file}: {err.strerror}') from None
    except RecordingError:
        raise RecordingError(f'{mcap_file} is not an MCAP file (no MCAP magic bytes); '
                             'repair left it unchanged') from None
    library = _header_library(mcap_file)
    if library is None:
        raise RecordingError(f'{mcap_file} ends inside its MCAP header: nothing to repair '
                             '(left unchanged)')
    if library != LIBRARY:
        raise RecordingError(f'{mcap_file} was written by {library!r}, not {LIBRARY}: repair '
                             'rewrites only its own bags (left unchanged)')
    target = folder / 'metadata.yaml'
    if target.exists():
        if not _is_our_metadata(target, mcap_file):
            if path.is_dir():
                raise RecordingError(f'{target} is not a rosbag2 metadata.yaml of '
                                     f'{mcap_file.name}; repair left the bag unchanged '
                                     '(move that file away to have repair write one)')
            return folder, mcap_file, False
        return folder, mcap_file, True
    # absent: written into a folder that holds only the bag (or laid out as BagWriter does),
    # never beside files of other kinds
    alone = all(p == mcap_file or p.name.startswith('.') for p in folder.iterdir())
    return folder, mcap_file, alone or mcap_file.name == f'{folder.name}_0.mcap'


@dataclasses.dataclass
class Repaired:
    """What :func:`repair` did: the bag, what it holds, and whether a file was rewritten."""

    folder: Path
    file: Path
    extent: Extent
    rewritten: bool
    metadata: bool


def repair(path: str | Path) -> Repaired:
    """
    Rewrite an unfinished bag with a summary and regenerate metadata.yaml.

    Only a bag :func:`repair_target` recognises is touched, and not while a live process
    writes it (its lock, :func:`hold_writer_lock`). Everything up to the last
    complete chunk is kept; the rewritten file goes to a temporary file beside the original,
    which replaces it only once complete. A write that fails (full disk, a file size limit)
    removes the temporary file, leaves the original as it was and says what it holds. A file
    already complete is not rewritten; one with no whole chunk (nothing to keep) neither.
    """
    folder, mcap_file, with_metadata = repair_target(path)
    with _no_live_writer(mcap_file):
        return _repair(folder, mcap_file, with_metadata)


def _repair(folder: Path, mcap_file: Path, with_metadata: bool) -> Repaired:
    """:func:`repair` of a recognised bag whose writer is gone."""
    before = extent(mcap_file)
    if not before.complete and before.messages == 0:
        size = mcap_file.stat().st_size
        raise RecordingError(f'{mcap_file} holds no whole chunk ({size} bytes, cut before its '
                             'first complete block of messages): nothing to recover; repair '
                             'left it as it is')
    if before.complete:
        if with_metadata and not (folder / 'metadata.yaml').exists():
            _write_metadata_of(folder, mcap_file)
            return Repaired(folder, mcap_file, before, False, True)
        return Repaired(folder, mcap_file, before, False, False)
    fd, tmp_name = tempfile.mkstemp(prefix=f'.{mcap_file.name}.', suffix='.repair',
                                    dir=mcap_file.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, 'wb') as stream:
            os.fchmod(stream.fileno(), stat.S_IMODE(os.stat(mcap_file).st_mode))
            topics, start, end = _rewrite(mcap_file, stream)
        os.replace(tmp, mcap_file)
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise RecordingError(
                f'repairing {mcap_file} failed: {err.strerror or err}; the file is unchanged '
                f'and readable as it is: {before.describe(read_origin(mcap_file))} kept'
            ) from None
        raise
    if with_metadata:
        write_metadata(folder, mcap_file, list(topics.values()), start or 0, end)
    return Repaired(folder, mcap_file, extent(mcap_file), True, with_metadata)


def _write_metadata_of(folder: Path, mcap_file: Path) -> None:
    """Write metadata.yaml of a complete MCAP file from its messages."""
    topics: dict[str, TopicInfo] = {}
    start, end = None, 0
    for schema, channel, message in _records(mcap_file):
        info = topics.get(channel.topic)
        if info is None:
            info = topics[channel.topic] = TopicInfo(channel.topic, schema.name,
                                                     _qos(channel))
        info.count += 1
        start = message.log_time if start is None else min(start, message.log_time)
        end = max(end, message.log_time)
    write_metadata(folder, mcap_file, list(topics.values()), start or 0, end)


def _qos(channel: Channel) -> list:
    from .config import parse_yaml   # the one YAML reader (alias bombs refused)
    try:
        qos = parse_yaml(channel.metadata.get('offered_qos_profiles', '[]'), 'QoS profiles')
    except ParameterError:
        return []
    return qos if isinstance(qos, list) else []


def _rewrite(mcap_file: Path, stream) -> tuple[dict, int | None, int]:
    """Copy the readable messages of ``mcap_file`` into a new, finished MCAP ``stream``."""
    topics: dict[str, TopicInfo] = {}
    start, end = None, 0
    from mcap.records import Attachment
    writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
    writer.start(profile='ros2', library=LIBRARY)
    for record in head_records(mcap_file):   # the origin and what made the run
        if isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name,
                                  record.media_type, record.data)
        else:
            writer.add_metadata(record.name, dict(record.metadata))
    schema_ids, channel_ids = {}, {}
    try:
        for schema, channel, message in _records(mcap_file):
            if channel.topic not in channel_ids:
                if schema.name not in schema_ids:
                    schema_ids[schema.name] = writer.register_schema(
                        schema.name, schema.encoding, schema.data)
                channel_ids[channel.topic] = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_ids[schema.name],
                    dict(channel.metadata))
                topics[channel.topic] = TopicInfo(channel.topic, schema.name, _qos(channel))
            writer.add_message(channel_ids[channel.topic], message.log_time, message.data,
                               message.publish_time, message.sequence)
            topics[channel.topic].count += 1
            start = message.log_time if start is None else min(start, message.log_time)
            end = max(end, message.log_time)
    except _Truncated:
        pass
    writer.finish()
    return topics, start, end


def read_metadata(folder: Path) -> dict | None:
    """Return the rosbag2_bagfile_information of a bag folder, or None (absent or not one)."""
    target = Path(folder) / 'metadata.yaml'
    if not target.is_file():
        return None
    from .config import read_yaml   # the one YAML reader (duplicate keys refused)
    try:
        document = read_yaml(target, 'bag metadata')
    except LvAeroelasticError:
        return None
    info = document.get('rosbag2_bagfile_information') if isinstance(document, dict) else None
    return info if isinstance(info, dict) else None


__all__ = ['BagWriter', 'Recorder', 'RecordingError', 'read_bag', 'read_flight_from_bag',
           'repair', 'repair_target', 'extent', 'unique_bag_path', 'write_metadata', 'Decoder']
