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
from pathlib import Path
import re

import numpy as np

from . import inputs
from ..core.flight import Flight
from ..errors import FlightError, InputError, RecordingError
from ..resources import config_dir

CSV_HEADER = ('time_s', 'mach', 'aoa_deg')
DEFAULT_FLIGHT = 'transonic_1g.csv'


def read_csv(path: Path) -> Flight:
    """Read a ``time_s,mach,aoa_deg`` CSV."""
    try:
        with open(path, newline='') as stream:
            rows = list(csv.reader(stream))
    except OSError as err:
        raise FlightError(f'cannot read flight {path}: {err.strerror}') from None
    except (UnicodeDecodeError, csv.Error) as err:
        raise FlightError(f'flight {path} is not a CSV file: {err}') from None
    if not rows or tuple(c.strip() for c in rows[0]) != CSV_HEADER:
        raise FlightError(f'flight {path}: expected the header {",".join(CSV_HEADER)}')
    values = []
    for number, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != 3:
            raise FlightError(f'flight {path}, line {number}: expected 3 values, got {len(row)}')
        try:
            values.append([float(x) for x in row])
        except ValueError:
            raise FlightError(f'flight {path}, line {number}: not a number in {row}') from None
    data = np.array(values, dtype=float).reshape(-1, 3)
    return Flight(data[:, 0], data[:, 1], np.radians(data[:, 2]), source=str(path))


def read_flight(path: str | Path | None = None, mach_topic: str = inputs.MACH.bag_topic,
                aoa_topic: str = inputs.ANGLE_OF_ATTACK.bag_topic) -> Flight:
    """
    Read a flight from a CSV, an MCAP file or a bag folder; None gives the default.

    A bag's recorded ``gimbal_command`` messages come with it (:func:`read_bag_commands`), a
    CSV's ``gimbal_<engine>_rad`` columns (commands held from their row's time).
    """
    if path is None:
        return read_csv(config_dir() / 'flights' / DEFAULT_FLIGHT)
    path = Path(path)
    if path.is_dir() or path.suffix.lower() == '.mcap':
        from .bags import read_flight_from_bag  # mcap is imported only for bag flights
        flight = read_flight_from_bag(path, mach_topic, aoa_topic)
        times, commands = read_bag_commands(path, flight.origin_ns)
        if commands:  # a recorded closed loop: its commands replay at their times
            flight = dataclasses.replace(flight, commands=commands, command_time_s=times)
        return flight
    if path.suffix.lower() == '.csv':
        return read_csv(path)
    if not path.exists():
        raise FlightError(f'flight {path} does not exist')
    raise FlightError(f'flight {path}: unknown format (expected .csv, .mcap or a bag folder)')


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


def read_bag_commands(path: str | Path, origin_ns: int) -> tuple[np.ndarray, dict]:
    """
    Return the ``gimbal_command`` messages recorded: (times s from origin_ns, {engine: rad}).

    Each message holds from its log time (the node applied it then: at its arrival running
    free, at its frame in lockstep); an engine a message does not name keeps its previous
    command (0 before its first). Refused (FlightError): a NaN/inf angle or ragged message.
    """
    from .bags import Decoder, read_bag
    try:
        contents = read_bag(path)
    except RecordingError as err:
        raise FlightError(str(err)) from None
    wanted = inputs.GIMBAL_COMMAND.bag_topic
    topics = [t for t in contents.types if t.lstrip('/') == wanted or t.endswith('/' + wanted)]
    if not topics:
        return np.empty(0), {}
    topic = min(topics, key=len)
    decode = Decoder(contents)
    times, rows = [], []
    for name, log_ns, _, data in contents.messages:
        if name == topic:
            msg = decode(name, data)
            try:
                rows.append(inputs.check_gimbal_command(list(msg.name), list(msg.position),
                                                        list(msg.name)))
            except InputError as err:
                raise FlightError(f'{path}: {err}') from None
            times.append(log_ns)
    engines = list(dict.fromkeys(e for row in rows for e in row))
    held = dict.fromkeys(engines, 0.0)
    columns = {e: [] for e in engines}
    for row in rows:
        held.update(row)
        for e in engines:
            columns[e].append(held[e])
    t = (np.array(times, dtype=np.int64) - origin_ns) * 1e-9
    return t, {e: np.array(v, dtype=float) for e, v in columns.items()}
