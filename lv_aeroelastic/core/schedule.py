# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Modal data and thrust over flight time: the vehicle file's ``schedule:`` (docs/model.md 11).

Rows at flight times tau_0 < tau_1 < ... give, per mode, any of its frequency, damping ratio,
generalized mass and its shape and slope at stations, and per engine its thrust. Between rows
a value is linear in tau, held at the ends (:meth:`Schedule.at`). The solver applies them
piecewise constant: on each interval [t_k, t_k+1) between the update grid ``t0 + k /
update_rate_hz`` and the rows' own times the values are those at the interval's midpoint
(:meth:`Schedule.piecewise`), a second-order approximation of the continuous coefficients in
1 / update_rate_hz; every t_k is an event of the solver, q and q' continuous across it.

A column is named by its dotted path in the vehicle file (``modes.bending_1.frequency_hz``,
``modes.bending_1.shape.fairing``, ``engines.main.thrust_n``); a CSV table names it without
the section (``bending_1.frequency_hz``), which :func:`schedule_from_columns` resolves
against the vehicle's modes and engines. Every refusal is a :class:`ScheduleError` carrying
the offending key and row, so that the file reader can name the line.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from ..errors import did_you_mean, ParameterError

MODE_COLUMNS = ('frequency_hz', 'damping_ratio', 'generalized_mass_kg')
STATION_TABLES = ('shape', 'slope')
ENGINE_COLUMNS = ('thrust_n',)
DEFAULT_UPDATE_RATE_HZ = 100.0
UPDATE_RATE_RANGE = (0.1, 10000.0)
# the ranges the constant values of a vehicle file have (core.vehicle, core.engines)
RANGES = {'frequency_hz': (0.01, 500.0), 'damping_ratio': (1e-4, 0.99),
          'generalized_mass_kg': (1e-9, 1e12), 'shape': (-1e6, 1e6), 'slope': (-1e6, 1e6),
          'thrust_n': (0.0, 1e9)}


class ScheduleError(ParameterError):
    """A refused schedule: ``key`` its dotted path below ``schedule``, ``row`` its row (from 0)."""

    def __init__(self, text: str, key: tuple = (), row: int | None = None):
        super().__init__(text)
        self.key = tuple(key)
        self.row = row


@dataclasses.dataclass(frozen=True)
class Schedule:
    """
    A validated schedule: row times (flight time, s) and one column per scheduled value.

    ``columns`` maps a dotted path (``modes.<mode>.frequency_hz``, ``modes.<mode>.shape.
    <station>``, ``engines.<engine>.thrust_n``) to its values at the rows, float64 arrays.
    """

    time_s: np.ndarray
    columns: Mapping[str, np.ndarray]
    update_rate_hz: float = DEFAULT_UPDATE_RATE_HZ

    @property
    def names(self) -> tuple[str, ...]:
        """Return the scheduled values' dotted paths, in the file's order."""
        return tuple(self.columns)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (row times (R,), values (R, C)) with C in :attr:`names` order."""
        return self.time_s, self._values.copy()

    def at_one(self, tau: float) -> list[float]:
        """
        :meth:`at` of one flight time, as floats: the same bits, without a numpy call.

        np.interp's own arithmetic, fp_j + slope_j (tau - tau_j) with slope_j = (fp_j+1 -
        fp_j) / (tau_j+1 - tau_j), on the row pair that holds tau; the ends held. In plain
        floats: a schedule update takes it 100 times a second.
        """
        times = self._times_list
        if tau >= times[-1]:
            return list(self._value_rows[-1])
        j = bisect.bisect_right(times, tau) - 1
        if j < 0:
            return list(self._value_rows[0])
        d = tau - times[j]
        pairs = zip(self._slope_rows[j], self._value_rows[j])
        return [slope * d + value for slope, value in pairs]

    def __post_init__(self):
        values = np.column_stack([np.asarray(self.columns[n], dtype=float) for n in self.names]) \
            if self.columns else np.empty((self.time_s.size, 0))
        object.__setattr__(self, '_values', values)
        object.__setattr__(self, '_times_list', np.asarray(self.time_s, dtype=float).tolist())
        steps = np.diff(np.asarray(self.time_s, dtype=float))[:, None]
        object.__setattr__(self, '_slopes', (values[1:] - values[:-1]) / steps
                           if values.shape[0] > 1 else np.empty((0, values.shape[1])))
        object.__setattr__(self, '_value_rows', values.tolist())
        object.__setattr__(self, '_slope_rows', self._slopes.tolist())

    def at(self, tau) -> np.ndarray:
        """Values at flight time(s) tau, linear between rows and held at the ends: (.., C)."""
        tau = np.asarray(tau, dtype=float)
        out = np.stack([np.interp(tau, self.time_s, self.columns[n]) for n in self.names],
                       axis=-1) if self.columns else np.empty(tau.shape + (0,))
        return out

    def _grid_index(self, t, t0: float) -> np.ndarray:
        """Index k of the grid interval [t0 + k / rate, t0 + (k + 1) / rate) holding t."""
        # a time computed as t0 + k / rate may land a rounding below its grid point
        return np.floor((np.asarray(t, dtype=float) - t0) * self.update_rate_hz + 1e-9)

    def update_times(self, t_start: float, t_end: float, offset_s: float = 0.0,
                     t0: float = 0.0) -> np.ndarray:
        """
        Return the interval starts t_k in [t_start, t_end): grid and row times, sorted.

        The grid is ``t0 + k / update_rate_hz`` (k integer); a row at flight time tau_r falls
        at t = tau_r - offset_s. t_start itself is always one (the values from it are those of
        the interval it lies in).
        """
        rate = self.update_rate_hz
        k0 = int(self._grid_index(t_start, t0))
        k1 = int(math.ceil((t_end - t0) * rate))
        grid = t0 + np.arange(k0, k1 + 1, dtype=float) / rate
        rows = self.time_s - offset_s
        times = np.concatenate((grid, rows, [t_start]))
        return np.unique(times[(times >= t_start) & (times < t_end)])

    def bounds(self, t, offset_s: float = 0.0, t0: float = 0.0) -> tuple:
        """
        Return (start, end) of the whole update interval holding each time t.

        The interval boundaries are the grid and the row times, whatever span is asked for,
        so the values on an interval do not depend on where a run or a block starts or ends.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = self._grid_index(t, t0)
        start = t0 + k / self.update_rate_hz
        end = t0 + (k + 1.0) / self.update_rate_hz
        rows = self.time_s - offset_s
        for row in rows:
            start = np.where((row <= t) & (row > start), row, start)
            end = np.where((row > t) & (row < end), row, end)
        return start, end

    def piecewise(self, t_start: float, t_end: float, offset_s: float = 0.0,
                  t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """
        Return (t_k (K,), values (K, C)): the values held on each [t_k, t_k+1), t_K = t_end.

        Each interval's values are :meth:`at` the midpoint of its whole update interval in
        flight time (docs/model.md 11): the source of schedule events for the solver.
        """
        starts = self.update_times(t_start, t_end, offset_s, t0)
        low, high = self.bounds(starts, offset_s, t0)
        return starts, self.at(0.5 * (low + high) + offset_s)


def mode_column(mode: str, key: str, station: str | None = None) -> str:
    """Return the schedule column of a mode's value: ``modes.<mode>.<key>[.<station>]``."""
    return f'modes.{mode}.{key}' + (f'.{station}' if station else '')


def thrust_column(engine: str) -> str:
    """Return the schedule column of an engine's thrust: ``engines.<engine>.thrust_n``."""
    return f'engines.{engine}.thrust_n'


def _fail(text: str, key: Sequence = (), row: int | None = None):
    raise ScheduleError(text, tuple(str(k) for k in key), row)


def _numbers(values: Any, key: tuple, where: str, size: int | None) -> np.ndarray:
    """Return a column as float64, refusing non-lists, non-numbers, NaN and wrong lengths."""
    name = f'{where}.{".".join(key)}'
    if isinstance(values, (str, bytes, Mapping)) or not hasattr(values, '__iter__'):
        _fail(f'{name}: expected a list of numbers, got {values!r}'[:200], key)
    out = []
    for r, item in enumerate(values):
        if isinstance(item, bool):
            _fail(f'{name}[{r}]: expected a number, got {item!r}', key, r)
        try:
            number = float(item)
        except (TypeError, ValueError):
            _fail(f'{name}[{r}]: expected a number, got {item!r}'[:200], key, r)
        if not math.isfinite(number):
            _fail(f'{name}[{r}] = {item!r} is not finite', key, r)
        out.append(number)
    if size is not None and len(out) != size:
        _fail(f'{name} has {len(out)} values but time_s has {size}', key)
    return np.array(out, dtype=float)


def _check_range(column: np.ndarray, kind: str, key: tuple, where: str) -> None:
    low, high = RANGES[kind]
    bad = np.flatnonzero((column < low) | (column > high))
    if bad.size:
        r = int(bad[0])
        positive = ' (must be positive)' if kind in ('frequency_hz', 'generalized_mass_kg') \
            and column[r] <= 0.0 else ''
        _fail(f'{where}.{".".join(key)}[{r}] = {column[r]:g} is outside [{low:g}, {high:g}]'
              f'{positive}', key, r)


def _times(data: Mapping, where: str) -> np.ndarray:
    if 'time_s' not in data:
        _fail(f'{where}: time_s is required', ('time_s',))
    times = _numbers(data['time_s'], ('time_s',), where, None)
    if times.size == 0:
        _fail(f'{where}.time_s: at least one row is needed', ('time_s',))
    steps = np.flatnonzero(np.diff(times) <= 0.0)
    if steps.size:
        r = int(steps[0]) + 1
        _fail(f'{where}.time_s[{r}] = {times[r]:g} does not increase strictly (after '
              f'{times[r - 1]:g})', ('time_s',), r)
    return times


def _rate(data: Mapping, where: str) -> float:
    value = data.get('update_rate_hz', DEFAULT_UPDATE_RATE_HZ)
    low, high = UPDATE_RATE_RANGE
    try:
        rate = float(value) if not isinstance(value, bool) else math.nan
    except (TypeError, ValueError):
        rate = math.nan
    if not low <= rate <= high:   # NaN too
        _fail(f'{where}.update_rate_hz = {value!r} is outside [{low:g}, {high:g}] Hz',
              ('update_rate_hz',))
    return rate


def _section(data: Any, key: tuple, where: str, known: Sequence[str], what: str = '') -> Mapping:
    """Refuse a non-mapping or a key not in ``known`` (``what``: the thing a key names)."""
    if not isinstance(data, Mapping):
        _fail(f'{where}.{".".join(key)}: expected a mapping, got {data!r}'[:200], key)
    for k in data:
        if k not in known:
            label = f'no {what} {k!r}; ' if what else f'unknown key {k!r}; '
            listed = f'{what}s' if what else 'known'
            _fail(f'{where}.{".".join(key + (str(k),))}: {label}{did_you_mean(k, known)}'
                  f'{listed}: {", ".join(known) or "none"}', key + (str(k),))
    return data


def schedule_from_mapping(data: Any, modes: Sequence, engines: Sequence = (),
                          where: str = 'schedule') -> Schedule:
    """
    Validate a vehicle file's ``schedule:`` mapping against its modes and engines.

    ``modes`` and ``engines`` are the vehicle's (objects with ``name``, modes with ``shape``
    and ``slope`` mappings of their stations). Refused (:class:`ScheduleError`, with the key
    and row): times not strictly increasing, a column whose length differs from ``time_s``, an
    unknown mode, station or engine, a value out of its constant's range (a non-positive
    frequency or mass), NaN.
    """
    _section(data, (), where, ('time_s', 'update_rate_hz', 'modes', 'engines'))
    times = _times(data, where)
    rate = _rate(data, where)
    mode_of = {m.name: m for m in modes}
    columns: dict[str, np.ndarray] = {}
    modes_data = _section(data.get('modes') or {}, ('modes',), where, tuple(mode_of), 'mode')
    for name, entry in modes_data.items():
        mode = mode_of[name]
        _section(entry, ('modes', name), where, MODE_COLUMNS + STATION_TABLES)
        for key, values in entry.items():
            if key in STATION_TABLES:
                stations = tuple(getattr(mode, key))
                _section(values, ('modes', name, key), where, stations, 'station')
                for station, column in values.items():
                    path = ('modes', name, key, str(station))
                    columns['.'.join(path)] = _column(column, path, key, where, times.size)
            else:
                path = ('modes', name, key)
                columns['.'.join(path)] = _column(values, path, key, where, times.size)
    engine_names = tuple(e.name for e in engines)
    engines_data = _section(data.get('engines') or {}, ('engines',), where, engine_names,
                            'engine')
    for name, entry in engines_data.items():
        _section(entry, ('engines', name), where, ENGINE_COLUMNS)
        for key, values in entry.items():
            path = ('engines', name, key)
            columns['.'.join(path)] = _column(values, path, key, where, times.size)
    return Schedule(times, columns, rate)


def _column(values: Any, path: tuple, kind: str, where: str, size: int) -> np.ndarray:
    column = _numbers(values, path, where, size)
    _check_range(column, kind, path, where)
    return column


def columns_to_mapping(time_s: Sequence[float], columns: Mapping[str, Sequence[float]],
                       modes: Sequence, engines: Sequence = (), update_rate_hz: Any = None,
                       where: str = 'schedule') -> dict:
    """
    Return the ``schedule:`` mapping of a table whose columns name ``<mode|engine>.<key>``.

    The CSV form: ``bending_1.frequency_hz``, ``bending_1.shape.fairing``, ``main.thrust_n``.
    A name that is neither a mode nor an engine is refused with the column as key.
    """
    mode_names = tuple(m.name for m in modes)
    engine_names = tuple(e.name for e in engines)
    out: dict = {'time_s': list(time_s)}
    if update_rate_hz is not None:
        out['update_rate_hz'] = update_rate_hz
    for column, values in columns.items():
        owner, _, rest = str(column).partition('.')
        section = 'modes' if owner in mode_names else 'engines' if owner in engine_names \
            else None
        if section is None or not rest:
            known = mode_names + engine_names
            _fail(f'{where}: column {column!r}: {owner!r} is no mode or engine; '
                  f'{did_you_mean(owner, known)}modes and engines: {", ".join(known)}',
                  (str(column),))
        node = out.setdefault(section, {}).setdefault(owner, {})
        parts = rest.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                _fail(f'{where}: column {column!r} conflicts with another', (str(column),))
        node[parts[-1]] = list(values)
    return out


def frozen(vehicle: Any, tau: float) -> Any:
    """
    Return the vehicle at flight time tau with its schedule's values as constants, unscheduled.

    The frozen-time plant of docs/model.md 11: each scheduled value is :meth:`Schedule.at`
    tau (linear between rows, held at the ends), every other value the file's constant.
    """
    schedule = vehicle.schedule
    if schedule is None:
        return vehicle
    if not math.isfinite(tau):
        raise ParameterError(f'flight time {tau!r} s is not a finite number')
    return with_values(vehicle, schedule.at(tau))


def with_values(vehicle: Any, values: Sequence[float]) -> Any:
    """Return the vehicle with the schedule's columns set to ``values`` (in names order)."""
    return _Setter(vehicle)(values)


def _set(obj: Any, changes: dict) -> Any:
    """
    Return a copy of the frozen dataclass ``obj`` with ``changes``, without re-validating.

    The schedule's values were checked against the ranges of the keys they set when it was
    read (and a value between two rows lies between two checked ones), so the copy skips
    ``dataclasses.replace``'s field walk and ``__post_init__``: a schedule update costs
    microseconds, not the hundreds a replace of every mode and the vehicle takes.
    """
    out = object.__new__(type(obj))
    out.__dict__.update(obj.__dict__)
    out.__dict__.update(changes)
    return out


class InForce(NamedTuple):
    """
    What a schedule update sets, in plain floats, without the vehicle built (the solver's).

    Per mode: frequency (Hz), damping ratio, generalized mass and phi(x_f); ``stations``:
    per sensor and engine station, (phi, phi') of every mode; ``thrust_n`` per engine.
    """

    frequency_hz: list
    damping_ratio: list
    generalized_mass_kg: list
    fairing: list
    stations: dict
    thrust_n: list


class _Setter:
    """The columns of a vehicle's schedule mapped once to the fields they set."""

    def __init__(self, vehicle: Any):
        self.vehicle = vehicle
        index = {name: k for k, name in enumerate(vehicle.schedule.names)}
        self.modes = []    # per mode: [(column, field, station or None)]
        for mode in vehicle.modes:
            targets = []
            for path, k in index.items():
                section, owner, *rest = path.split('.')
                if section == 'modes' and owner == mode.name:
                    targets.append((k, rest[0], rest[1] if len(rest) > 1 else None))
            self.modes.append(targets)
        self.engines = [index.get(thrust_column(e.name)) for e in vehicle.engines]

        def source(mode, key, station=None):   # (column, the constant): one is used
            value = getattr(mode, key)
            return index.get(mode_column(mode.name, key, station)), \
                value[station] if station else value
        modes = vehicle.modes
        self._mode_sources = [[source(m, key) for m in modes] for key in MODE_COLUMNS] + [
            [source(m, 'shape', vehicle.fairing_station) for m in modes]]
        stations = [s.name for s in vehicle.sensors] + [e.station for e in vehicle.engines]
        self._station_sources = {
            station: tuple([source(m, key, station) for m in modes] for key in STATION_TABLES)
            for station in dict.fromkeys(stations)}
        self._thrust_sources = [(k, float(e.thrust_n))
                                for e, k in zip(vehicle.engines, self.engines)]

    def in_force(self, values: Sequence[float]) -> InForce:
        """Return what ``values`` set (:meth:`__call__`'s vehicle's values, without it)."""
        def pick(sources):
            return [values[k] if k is not None else c for k, c in sources]
        frequency, damping, mass, fairing = (pick(x) for x in self._mode_sources)
        stations = {name: (pick(shape), pick(slope))
                    for name, (shape, slope) in self._station_sources.items()}
        return InForce(frequency, damping, mass, fairing, stations, pick(self._thrust_sources))

    def __call__(self, values: Sequence[float]) -> Any:
        values = [float(v) for v in values]
        modes = []
        for mode, targets in zip(self.vehicle.modes, self.modes):
            changes: dict = {}
            for k, key, station in targets:
                if station is None:
                    changes[key] = values[k]
                else:
                    table = changes.setdefault(key, dict(getattr(mode, key)))
                    table[station] = values[k]
            modes.append(_set(mode, changes) if changes else mode)
        engines = tuple(engine if k is None else _set(engine, {'thrust_n': values[k]})
                        for engine, k in zip(self.vehicle.engines, self.engines))
        return _set(self.vehicle, {'modes': tuple(modes), 'engines': engines, 'schedule': None})


class ScheduleClock:
    """
    The schedule as a source of solver events: the update interval at t and its values.

    :meth:`locate` gives the vehicle of the interval holding t (:meth:`Schedule.bounds`,
    values at the midpoint of the interval in flight time: docs/model.md 11) and sets
    :attr:`next_time`, the interval's end. Where the values are held (before the first row,
    after the last) the interval runs to the next row time (or forever): the grid points
    there change nothing, so they are no events.
    """

    def __init__(self, vehicle: Any, offset_s: float = 0.0, t0: float = 0.0):
        self.vehicle = vehicle
        self.schedule = vehicle.schedule
        self.offset_s = float(offset_s)
        self.t0 = float(t0)
        self._rows = (self.schedule.time_s - self.offset_s).tolist()
        self._setter = _Setter(vehicle)
        self.next_time = math.inf
        self.values = None

    def interval(self, t: float) -> tuple[float, float]:
        """
        Return (start, end) of the update interval holding t.

        :meth:`Schedule.bounds` in plain floats (the same operations, so the same bits):
        the grid interval, cut by the last row at or before t and the first after it.
        """
        rows = self._rows
        if t < rows[0]:
            return -math.inf, rows[0]
        if t >= rows[-1]:
            return rows[-1], math.inf
        rate = self.schedule.update_rate_hz
        k = math.floor((t - self.t0) * rate + 1e-9)
        start, end = self.t0 + k / rate, self.t0 + (k + 1.0) / rate
        r = bisect.bisect_right(rows, t)    # rows[r - 1] <= t < rows[r]
        return max(start, rows[r - 1]), min(end, rows[r])

    def locate(self, t: float) -> Any:
        """Return the vehicle in force at t and set :attr:`next_time` (the next update)."""
        self._take(t)
        return self.vehicle_in_force()

    def advance(self, t: float) -> InForce:
        """Set the values in force at t and :attr:`next_time`; return what they set."""
        self._take(t)
        return self._setter.in_force(self.values)

    def _take(self, t: float) -> None:
        """Set :attr:`values` to those of the interval holding t, :attr:`next_time` its end."""
        start, end = self.interval(t)
        if math.isinf(start):
            tau = self._rows[0]
        elif math.isinf(end):
            tau = self._rows[-1]
        else:
            tau = 0.5 * (start + end)
        self.next_time = end
        self.values = self.schedule.at_one(tau + self.offset_s)

    def vehicle_in_force(self) -> Any:
        """Return the vehicle of the values in force (:meth:`advance`'s last)."""
        return self._setter(self.values)

    def per_mode(self, values: np.ndarray, key: str, station: str | None = None
                 ) -> np.ndarray:
        """
        Return each mode's ``key`` at the rows of ``values`` (from :meth:`values_at`): (n, N).

        ``key`` a mode column (``frequency_hz``, ...) or, with ``station``, ``shape`` or
        ``slope``; an unscheduled one is the mode's constant on every row.
        """
        names = self.schedule.names
        columns = []
        for mode in self.vehicle.modes:
            path = mode_column(mode.name, key, station)
            if path in names:
                columns.append(values[:, names.index(path)])
            else:
                constant = getattr(mode, key)[station] if station else getattr(mode, key)
                columns.append(np.full(values.shape[0], float(constant)))
        return np.column_stack(columns)

    def values_at(self, times: np.ndarray) -> np.ndarray:
        """Return the values in force at each of ``times`` (n, C), as :meth:`locate` gives."""
        times = np.asarray(times, dtype=float)
        start, end = self.schedule.bounds(times, self.offset_s, self.t0)
        tau = np.clip(0.5 * (start + end), self._rows[0], self._rows[-1])
        return self.schedule.at(tau + self.offset_s)
