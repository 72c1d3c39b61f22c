# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A vehicle file's ``schedule:`` as written: inline, or ``{file: modes.csv}`` beside the file.

The CSV has a header ``time_s,<mode>.<key>,<mode>.shape.<station>,<engine>.thrust_n,...``
and one row per flight time (docs/model.md 11). :func:`resolve` turns it into the inline
mapping that :func:`lv_aeroelastic.core.schedule.schedule_from_mapping` validates, and
:func:`with_line` puts the line of the refused key or row in front of the core's message:
the YAML line of the key or list item, or the CSV line of the row (the header for a column).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import yaml

from .config import decode_text, read_bytes
from ..core.schedule import columns_to_mapping, ScheduleError
from ..errors import ParameterError

FILE_KEYS = ('file', 'update_rate_hz')


class _Named:
    """A mode or engine as :func:`columns_to_mapping` needs it: its name."""

    def __init__(self, name):
        self.name = name


def _names(document: dict, section: str) -> list:
    items = document.get(section) or []
    return [_Named(m.get('name')) for m in items if isinstance(m, dict)] \
        if isinstance(items, list) else []


def read_table(path: Path) -> tuple[list[float], dict[str, list[float]]]:
    """Read a schedule CSV: (time_s, {column: values}); a bad cell refused with its line."""
    text = decode_text(read_bytes(path, 'schedule file'), path, 'schedule file')
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ParameterError(f'schedule file {path}: empty (expected a header with time_s)')
    header = [c.strip() for c in rows[0]]
    if 'time_s' not in header or len(set(header)) != len(header) or not all(header):
        raise ParameterError(f'schedule file {path} line 1: expected a header with time_s and '
                             f'columns each named once, got {",".join(header)!r}'[:300])
    columns: dict[str, list[float]] = {name: [] for name in header}
    for number, row in enumerate(rows[1:], start=2):
        if not row or not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ParameterError(f'schedule file {path} line {number}: expected '
                                 f'{len(header)} values, got {len(row)}')
        for name, cell in zip(header, row):
            try:
                columns[name].append(float(cell))
            except ValueError:
                raise ParameterError(f'schedule file {path} line {number}: {name} = '
                                     f'{cell.strip()[:40]!r} is not a number') from None
    return columns.pop('time_s'), columns


def table_path(document: Any, vehicle_path: str | Path) -> Path | None:
    """Return the schedule CSV a vehicle mapping names (beside the vehicle file), or None."""
    schedule = document.get('schedule') if isinstance(document, dict) else None
    if not isinstance(schedule, dict) or 'file' not in schedule:
        return None
    path = Path(str(schedule['file']))
    return path if path.is_absolute() else Path(vehicle_path).parent / path


def resolve(document: dict, vehicle_path: str | Path) -> dict:
    """
    Return the vehicle mapping with a ``schedule: {file: ...}`` read into the inline form.

    The file is found beside the vehicle file (a relative path). An inline schedule is left
    as it is.
    """
    path = table_path(document, vehicle_path)
    if path is None:
        return document
    schedule = document['schedule']
    unknown = [k for k in schedule if k not in FILE_KEYS]
    if unknown:
        raise ParameterError(f'vehicle file {vehicle_path}: schedule: unknown key '
                             f'{unknown[0]!r} beside file (known: {", ".join(FILE_KEYS)})')
    time_s, columns = read_table(path)
    where = f'schedule file {path}'
    try:
        inline = columns_to_mapping(time_s, columns, _names(document, 'modes'),
                                    _names(document, 'engines'),
                                    schedule.get('update_rate_hz'), where)
    except ScheduleError as err:
        raise ParameterError(f'{where} line 1: {err}') from None
    out = dict(document)
    out['schedule'] = inline
    return out


def _yaml_line(text: str, key: tuple, row: int | None) -> int | None:
    """Return the 1-based line of ``schedule.<key>[row]`` in a vehicle file's YAML text."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return None
    line = None
    for part in ('schedule',) + key:
        if not isinstance(node, yaml.MappingNode):
            return line
        match = [(k, v) for k, v in node.value if str(k.value) == part]
        if not match:
            return line
        line = match[0][0].start_mark.line + 1
        node = match[0][1]
    if row is not None and isinstance(node, yaml.SequenceNode) and row < len(node.value):
        line = node.value[row].start_mark.line + 1
    return line


def with_line(err: ScheduleError, document: Any, text: str | None, path: Any) -> str:
    """Return the core's message with the line of the refused key or row (raw ``document``)."""
    text_of = str(err)
    text_of = text_of[len(f'{path}: '):] if text_of.startswith(f'{path}: ') else text_of
    csv_path = table_path(document, path)
    if csv_path is not None:
        line = 1 if err.row is None else err.row + 2
        column = '.'.join(err.key[1:] if err.key[:1] in (('modes',), ('engines',)) else
                          err.key)
        return f'schedule file {csv_path} line {line}: {column}: {text_of}'
    line = _yaml_line(text, err.key, err.row) if text is not None else None
    return f'vehicle file {path} line {line}: {text_of}' if line else str(err)
