# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A sweep's dispersion of a whole schedule column by a factor: ``{scale: <distribution>}``.

``schedule.modes.bending_1.frequency_hz: {scale: {normal: [1.0, 0.03]}}`` multiplies every
row of that column (docs/model.md 11) by the case's drawn factor (docs/sweeps.md, "Scheduled
vehicles"); the scaled values are checked by the schedule's ranges when the case's vehicle
is built.
"""

from __future__ import annotations

from typing import Mapping

from ..errors import brief, did_you_mean, ParameterError

SCALE = 'scale'   # {scale: <distribution>}: a factor on a schedule column


def schedule_columns(vehicle_data: Mapping | None) -> tuple[str, ...]:
    """
    Return the dotted paths of a vehicle mapping's schedule columns, ``schedule.<column>``.

    ``schedule.modes.<mode>.<key>``, ``schedule.modes.<mode>.<shape|slope>.<station>`` and
    ``schedule.engines.<engine>.thrust_n``, as the validated schedule names them (() without
    one); the mapping's schedule is inline (:meth:`SweepSpec._load_base` reads a file form in).
    """
    if vehicle_data is None or not isinstance(vehicle_data, Mapping) \
            or vehicle_data.get('schedule') is None:
        return ()
    from ..core.vehicle import vehicle_from_mapping
    schedule = vehicle_from_mapping(vehicle_data, 'vehicle').schedule
    return tuple(f'schedule.{name}' for name in schedule.names) if schedule else ()


def check_schedule_column(name: str, vehicle_data: Mapping | None) -> None:
    """Refuse a ``{scale: ...}`` dispersion whose path is not a column of the schedule."""
    where = f'dispersions.{name}.{SCALE}'
    columns = schedule_columns(vehicle_data)
    if name in columns:
        return
    hint = did_you_mean(name, columns)
    if not name.startswith('schedule.'):
        raise ParameterError(f'{where}: {brief(name)} is no schedule column; {hint}scale '
                             'multiplies one (schedule.modes.<mode>.<key>, schedule.engines.'
                             '<engine>.thrust_n), a single value takes its distribution '
                             f'directly ({name}: {{normal: [mean, sd]}})')
    if vehicle_data is None:
        raise ParameterError(f'{brief(name)} is a vehicle path; it needs base: {{vehicle: FILE}}')
    if not columns:
        raise ParameterError(f'{where}: the vehicle has no schedule: section to scale')
    if name == 'schedule.time_s':
        raise ParameterError(f"{where}: time_s holds the rows' flight times, not values: shift "
                             'the flight time with the parameter flight_time_offset_s')
    if name == 'schedule.update_rate_hz':
        raise ParameterError(f'{where}: scale multiplies a schedule column; {name} is a single '
                             f'value: give it its distribution directly ({name}: {{grid: [...]}})')
    raise ParameterError(f'{where}: the schedule has no column {brief(name[len("schedule."):])}'
                         f'; {hint}its columns: {", ".join(columns)}')


def scale_column(vehicle_data: Mapping, path: str, factor: float) -> dict:
    """
    Return a copy of a vehicle mapping with the schedule column ``path`` times ``factor``.

    ``path`` is one of :func:`schedule_columns`; every row's value becomes ``factor * value``
    (float64). Only the mappings along the path are copied (the rest is shared, unchanged).
    """
    parts = path.split('.')
    out = dict(vehicle_data)
    node = out
    for part in parts[:-1]:
        node[part] = dict(node[part])
        node = node[part]
    node[parts[-1]] = [float(factor) * float(v) for v in node[parts[-1]]]
    return out
