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
from pathlib import Path

import numpy as np

from ..core.flight import Flight
from ..errors import FlightError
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


def read_flight(path: str | Path | None = None, mach_topic: str = 'mach',
                aoa_topic: str = 'angle_of_attack') -> Flight:
    """Read a flight from a CSV, an MCAP file or a bag folder; None gives the default."""
    if path is None:
        return read_csv(config_dir() / 'flights' / DEFAULT_FLIGHT)
    path = Path(path)
    if path.is_dir() or path.suffix.lower() == '.mcap':
        from .bags import read_flight_from_bag  # mcap is imported only for bag flights
        return read_flight_from_bag(path, mach_topic, aoa_topic)
    if path.suffix.lower() == '.csv':
        return read_csv(path)
    if not path.exists():
        raise FlightError(f'flight {path} does not exist')
    raise FlightError(f'flight {path}: unknown format (expected .csv, .mcap or a bag folder)')
