# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Flights from files: a CSV ``time_s,mach,aoa_deg``, an MCAP file or a rosbag2 folder.

Bags hold ``mach`` and ``angle_of_attack`` topics of std_msgs/Float64 (radians, REP 103),
read at their log times (:func:`lv_aeroelastic.storage.bags.read_flight_from_bag`). The
embedded default is ``config/flights/transonic_1g.csv``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path
import re

import numpy as np

from . import inputs, msgdefs
from .config import decode_text
from ..core.flight import Flight
from ..errors import FlightError, InputError, LvAeroelasticError, RecordingError
from ..resources import config_dir

CSV_HEADER = ('time_s', 'mach', 'aoa_deg')
DEFAULT_FLIGHT = 'transonic_1g.csv'
HEAD_BYTES = 64 * 1024
FLOW_STATE = 'flow_state'   # the output of storage/topics.py that says whether in the regime


def _header(path: Path) -> tuple[list[str], int]:
    """
    Return the column names of a flight CSV and its comment lines before the header.

    Lines starting with ``#`` before the header are comments (where a flight comes from);
    the head is checked to be UTF-8 first.
    """
    try:
        with open(path, 'rb') as stream:
            head = stream.read(HEAD_BYTES)
    except OSError as err:
        raise FlightError(f'cannot read flight {path}: {err.strerror}') from None
    cut = head.rfind(b'\n') + 1 if len(head) == HEAD_BYTES else len(head)
    try:
        text = decode_text(head[:cut or len(head)], path, 'flight')
    except LvAeroelasticError as err:
        raise FlightError(str(err)) from None
    lines = text.splitlines()
    comments = next((k for k, line in enumerate(lines) if not line.startswith('#')), len(lines))
    try:
        first = next(csv.reader(io.StringIO('\n'.join(lines[comments:comments + 1]))), [])
    except csv.Error as err:
        raise FlightError(f'flight {path} is not a CSV file: {err}') from None
    names = [c.strip() for c in first]
    missing = [c for c in CSV_HEADER if c not in names]
    if missing or len(set(names)) != len(names) or not all(names):
        raise FlightError(f'flight {path}: expected a header with {",".join(CSV_HEADER)} '
                          f'(and other columns, each named once), got {",".join(names)!r}'[:300])
    return names, comments


def _bad_line(path: Path, width: int, comments: int = 0) -> str | None:
    """
    Say which line of a CSV pyarrow refused, and why: found again by a streaming re-read.

    Only on the error path; memory stays one line (pyarrow's own message names no line).
    """
    try:
        with open(path, newline='', encoding='utf-8-sig', errors='replace') as stream:
            for number, row in enumerate(csv.reader(stream), start=1):
                if number <= 1 + comments or not row:
                    continue
                if len(row) != width:
                    return f'line {number}: expected {width} values, got {len(row)}'
                for cell in row:
                    try:
                        float(cell)
                    except ValueError:
                        return f'line {number}: not a number: {cell[:40]!r}'
    except (OSError, csv.Error):
        return None
    return None


def _one_line(err: BaseException) -> str:
    return ' '.join(str(err).split())[:200]


def _numpy(column) -> np.ndarray:
    """
    Copy a float64 Arrow column (no nulls) into one numpy array, chunk by chunk.

    ``ChunkedArray.to_numpy`` would import pandas (45 MB and 0.4 s) for the same copy.
    """
    out = np.empty(len(column), dtype=np.float64)
    pos = 0
    for chunk in column.chunks:
        n = len(chunk)
        out[pos:pos + n] = np.frombuffer(chunk.buffers()[1], dtype=np.float64, count=n,
                                         offset=chunk.offset * 8)
        pos += n
    return out


def _first_bad(mask: np.ndarray) -> int | None:
    bad = np.flatnonzero(mask)
    return int(bad[0]) if bad.size else None


def read_csv_table(path: str | Path) -> tuple[Flight, dict[str, np.ndarray]]:
    """
    Read a flight CSV: ``time_s,mach,aoa_deg`` and any other numeric columns, in any order.

    Returns the Flight and the other columns by name (float64 arrays, one value per sample;
    e.g. gimbal commands). pyarrow's CSV reader parses straight into float64 arrays, so
    memory is a few times the numbers, not the text (a 57 MB flight must not take 1 GB).
    Times must be finite, >= 0 (seconds from the start of the run) and increasing.
    """
    import pyarrow as pa
    from pyarrow import csv as pacsv
    path = Path(path)
    names, comments = _header(path)
    try:
        table = pacsv.read_csv(
            path,
            read_options=pacsv.ReadOptions(column_names=names, skip_rows=1 + comments,
                                           use_threads=False),
            convert_options=pacsv.ConvertOptions(
                column_types={n: pa.float64() for n in names}, null_values=[],
                strings_can_be_null=False, quoted_strings_can_be_null=False))
    except OSError as err:
        raise FlightError(f'cannot read flight {path}: {err.strerror}') from None
    except (pa.ArrowInvalid, pa.ArrowException) as err:
        where = _bad_line(path, len(names), comments) or _one_line(err)
        raise FlightError(f'flight {path}: {where}') from None
    columns = {n: _numpy(table.column(n)) for n in names}
    del table
    t = columns['time_s']
    if t.size == 0:
        raise FlightError(f'flight {path} has a header but no samples')
    k = _first_bad(~np.isfinite(t) | (t < 0.0))
    if k is not None:
        raise FlightError(f'flight {path}, sample {k + 1}: time_s = {t[k]:g} (times are '
                          'seconds from the start of the run: finite and >= 0)')
    k = _first_bad(np.diff(t) <= 0.0)
    if k is not None:
        how = 'repeats' if t[k + 1] == t[k] else 'goes backwards from'
        raise FlightError(f'flight {path}, sample {k + 2}: time {how} {t[k]:g} s (to '
                          f'{t[k + 1]:g} s; times must increase)')
    for name, values in columns.items():
        k = _first_bad(~np.isfinite(values))
        if k is not None:
            raise FlightError(f'flight {path}, sample {k + 1}: {name} = {values[k]} is not '
                              'finite')
    flight = Flight(t, columns['mach'], np.radians(columns['aoa_deg']), source=str(path))
    return flight, {n: v for n, v in columns.items() if n not in CSV_HEADER}


def read_csv(path: Path) -> Flight:
    """
    Read a ``time_s,mach,aoa_deg`` CSV and its ``gimbal_<engine>_rad`` columns, if any.

    Each row's commands hold from its time (docs/model.md 10); other extra columns are ignored.
    """
    return _with_commands(*read_csv_table(path))[0]


def read_flight(path: str | Path | None = None, mach_topic: str = inputs.MACH.bag_topic,
                aoa_topic: str = inputs.ANGLE_OF_ATTACK.bag_topic) -> Flight:
    """
    Read a flight from a CSV, an MCAP file or a bag folder; None gives the default.

    A bag's recorded ``gimbal_command`` messages come with it (:func:`read_bag_commands`), a
    CSV's ``gimbal_<engine>_rad`` columns (commands held from their row's time).
    """
    return read_flight_table(path, mach_topic, aoa_topic)[0]


def read_flight_table(path: str | Path | None = None, mach_topic: str = inputs.MACH.bag_topic,
                      aoa_topic: str = inputs.ANGLE_OF_ATTACK.bag_topic
                      ) -> tuple[Flight, dict[str, np.ndarray]]:
    """
    Return a flight (with its commands, as :func:`read_flight`) and its other columns by name.

    A CSV's extra numeric columns (gimbal commands, say) come back one value per sample
    (:func:`read_csv_table`); a bag or the default flight has none (an empty dict).
    """
    if path is None:
        return _with_commands(*read_csv_table(config_dir() / 'flights' / DEFAULT_FLIGHT))
    path = Path(path)
    if is_bag(path):
        from .bags import read_flight_from_bag  # mcap is imported only for bag flights
        try:
            flight = read_flight_from_bag(path, mach_topic, aoa_topic)
        except FlightError:
            # no Mach: a flight:=none recording is in the regime throughout (read again only
            # on this path: a pass over a long bag takes seconds)
            origin = recorded_in_regime(path) if mach_topic == inputs.MACH.bag_topic else None
            if origin is None:
                raise
            flight = Flight([], [], [], origin_ns=origin, source=str(path), always_active=True)
        times, commands, stamps = read_bag_commands(path, flight.origin_ns)
        if commands:  # a recorded closed loop: its commands replay at their times
            flight = dataclasses.replace(flight, commands=commands, command_time_s=times,
                                         command_stamp_ns=stamps)
        return flight, {}
    if path.suffix.lower() == '.csv':
        return _with_commands(*read_csv_table(path))
    if not path.exists():
        raise FlightError(f'flight {path} does not exist')
    raise FlightError(f'flight {path}: unknown format (expected .csv, .mcap or a bag folder)')


def is_bag(path: str | Path) -> bool:
    """Whether a flight path names a bag (a folder or an MCAP file, any case) and not a CSV."""
    path = Path(path)
    return path.is_dir() or path.suffix.lower() == '.mcap'


def _with_commands(flight: Flight, extra: dict) -> tuple[Flight, dict]:
    """
    Return a CSV flight with its ``gimbal_<engine>_rad`` columns as held commands (MODEL 10).

    And its ``altitude_m`` and ``dynamic_pressure_pa`` columns (the inputs table's atmosphere
    rows, docs/model.md 11), checked sample by sample.
    """
    commands = command_columns(extra)
    changes: dict = {'commands': commands} if commands else {}
    for spec in inputs.ATMOSPHERE_INPUTS:
        column = spec.csv_columns[0]
        if column in extra:
            changes[column] = extra[column]
    return (dataclasses.replace(flight, **changes) if changes else flight), extra


def command_columns(columns: dict) -> dict:
    """{engine: commands} of a flight CSV's ``gimbal_<engine>_rad`` columns (the inputs table)."""
    pattern = re.compile(re.escape(inputs.GIMBAL_COMMAND.csv_columns[0]).replace(
        re.escape('{engine}'), '(.+)') + r'\Z')
    out = {}
    for name, values in columns.items():
        match = pattern.match(name)
        if match:
            out[match.group(1)] = np.asarray(values, dtype=float)
    return out


def recorded_in_regime(path: str | Path) -> int | None:
    """
    Return the time origin (ns) of a node's bag recorded in the regime throughout, else None.

    That is a bag of lv_aeroelastic with no Mach topic whose first ``flow_state`` is in the
    regime: only ``flight:=none`` starts a run so (docs/model.md section 3: without inputs the
    coupling is active throughout, as ``simulate`` without ``--flight``).
    """
    from .bags import Decoder, read_bag, read_origin
    from .messages import flow_state_text
    wanted = (inputs.MACH.bag_topic, FLOW_STATE)

    def keep(topic: str) -> bool:
        return any(topic.lstrip('/') == w or topic.endswith('/' + w) for w in wanted)
    try:
        contents = read_bag(path, keep)
    except RecordingError as err:
        raise FlightError(str(err)) from None
    names = {w: sorted((t for t in contents.types if t.lstrip('/') == w
                        or t.endswith('/' + w)), key=len) for w in wanted}
    if names[inputs.MACH.bag_topic] or not names[FLOW_STATE]:
        return None
    flow = names[FLOW_STATE][0]
    first = next((data for topic, _, _, data in contents.messages if topic == flow), None)
    origin = read_origin(contents.file)
    if first is None or origin is None or \
            msgdefs.normalize(contents.types[flow]) != 'std_msgs/msg/String':
        return None
    try:
        text = Decoder(contents)(flow, first).data
    except RecordingError as err:
        raise FlightError(str(err)) from None
    return origin if text.startswith(flow_state_text(True, '').strip()) else None


def read_bag_commands(path: str | Path, origin_ns: int
                      ) -> tuple[np.ndarray, dict, np.ndarray]:
    """
    Return the ``gimbal_command`` messages recorded: (times, {engine: rad}, header stamps).

    Times are seconds from origin_ns, stamps the messages' header stamps (ns). Each message
    holds from its log time (the node applied it then: at its arrival running free, at its
    frame in lockstep); an engine a message does not name keeps its previous command (0
    before its first). Refused (FlightError): a NaN/inf angle or ragged message.
    """
    from .bags import Decoder, read_bag
    try:
        contents = read_bag(path)
    except RecordingError as err:
        raise FlightError(str(err)) from None
    wanted = inputs.GIMBAL_COMMAND.bag_topic
    topics = [t for t in contents.types if t.lstrip('/') == wanted or t.endswith('/' + wanted)]
    if not topics:
        return np.empty(0), {}, np.empty(0, dtype=np.int64)
    topic = min(topics, key=len)
    decode = Decoder(contents)
    times, rows, stamps = [], [], []
    for name, log_ns, _, data in contents.messages:
        if name == topic:
            msg = decode(name, data)
            try:
                rows.append(inputs.check_gimbal_command(list(msg.name), list(msg.position),
                                                        list(msg.name)))
            except InputError as err:
                raise FlightError(f'{path}: {err}') from None
            times.append(log_ns)
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    engines = list(dict.fromkeys(e for row in rows for e in row))
    held = dict.fromkeys(engines, 0.0)
    columns = {e: [] for e in engines}
    for row in rows:
        held.update(row)
        for e in engines:
            columns[e].append(held[e])
    t = (np.array(times, dtype=np.int64) - origin_ns) * 1e-9
    return (t, {e: np.array(v, dtype=float) for e, v in columns.items()},
            np.array(stamps, dtype=np.int64))
