# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A sweep specification (YAML) and the cases it defines (docs/model.md section 9).

Keys::

    cases: 20000                 # total number of cases
    seed: 1                      # non-negative integer
    base: {params: FILE}         # or {vehicle: FILE}; `set: {KEY: VALUE}` (or ["KEY=VALUE"])
    flight: {mach_start: 0.78, mach_end: 1.04, acceleration_g: 1.0,
             speed_of_sound_mps: 304.8, aoa_deg: 0.5}   # optional duration_s (core/case.py)
                                 # and commands: FLIGHT.csv (its gimbal_<engine>_rad columns)
    after_exit_s: 1.0            # simulated time after the regime exit
    dispersions:                 # a parameter, flight.<key>, or a vehicle path: flow.<key>,
                                 # modes|sensors|engines.<i|name>.<key>,
                                 # engines.<i|name>.actuator.<key>, modes.<i|name>.shape.<station>,
                                 # schedule.update_rate_hz
      frequency_hz: {uniform: [1.0, 3.0]}
      damping_ratio: {loguniform: [0.005, 0.03]}
      initial_displacement: {normal: [1.0, 0.2]}              # mean, sd
      flight.acceleration_g: {truncnormal: [1.0, 0.2, 0.6, 1.6]}   # mean, sd, low, high
      flow_lag_s: {grid: [0.005, 0.01, 0.02]}
      schedule.modes.bending_1.frequency_hz: {scale: {normal: [1.0, 0.03]}}   # a whole column
    levels: {peak_over_limit_cycle: [0.5, 0.9, 1.0]}   # exceedance levels (summary.json)
    plot: fig10                  # optional: the Fig. 10 figure in sweep.png
    chunk_size: 1000             # optional: cases per task

Cases and seeds: case k draws its random values from ``SeedSequence(seed).spawn(n)[k]``'s first
child and its ``buffet_seed`` from the second, i.e. ``SeedSequence(seed, spawn_key=(k, 0))``
and ``(k, 1)``, so a case is the same whatever the number of cases, the workers, the engine or
the order of execution. The random dispersions are drawn in the order they are listed, one
variate each (adding or reordering dispersions changes the draws; grids draw nothing). Grid
values cycle: with grids of n_1, n_2, ... values listed in that order, case k takes value
``k mod n_1`` of the first, ``(k // n_1) mod n_2`` of the second and so on (the first varies
fastest), so the cases cycle through the grids' product. ``buffet_seed`` comes from the case's
seed sequence unless the spec pins it (``base.set``) or disperses it.

A drawn value is validated as a parameter (:func:`~lv_aeroelastic.core.params.make_parameters`)
or a flight value; a refused value makes that case's status the error, it never stops the
sweep. A bad spec (unknown key, bad distribution) raises :class:`ParameterError` naming it.

A vehicle's ``schedule:`` (docs/model.md 11) is swept too: a column of it,
``schedule.modes.<mode>.<frequency_hz|damping_ratio|generalized_mass_kg>``,
``schedule.modes.<mode>.<shape|slope>.<station>`` or ``schedule.engines.<engine>.thrust_n``,
is dispersed as a whole by ``{scale: <distribution>}``: the case's factor (its drawn or grid
value, the column of cases.parquet) multiplies every row's value, and the vehicle built from
them checks them against the schedule's ranges (a non-positive frequency fails that case).
``scale`` takes nothing else (a single value takes its distribution directly). The parameter
``flight_time_offset_s`` moves the case along the schedule (flight time = t + it). A
``schedule: {file: CSV}`` is read in first: by the vehicle file's reader for ``base.vehicle``,
beside the spec for ``base.vehicle_data``, so the resolved spec carries it inline.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .schedule_scale import check_schedule_column, SCALE, scale_column, schedule_columns
from ..core.case import check_after_exit, FLIGHT_KEYS, flight_spec
from ..core.params import check_keys, make_parameters, parse_assignments, SPEC_BY_NAME
from ..core.vehicle import VALUE_SECTIONS
from ..errors import brief, did_you_mean, LvAeroelasticError, ParameterError

DISTRIBUTIONS = {'uniform': 2, 'loguniform': 2, 'normal': 2, 'truncnormal': 4, 'grid': None}
TOP_KEYS = ('cases', 'seed', 'base', 'flight', 'after_exit_s', 'dispersions', 'levels', 'plot',
            'chunk_size')
BASE_KEYS = ('params', 'vehicle', 'set', 'parameters', 'vehicle_data', 'from')
PLOTS = ('histograms', 'fig10')
DEFAULT_LEVELS = {'peak_over_limit_cycle': [0.5, 0.9, 1.0]}
MAX_CASES = 10 ** 9


def _int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ParameterError(f'{name}: expected an integer, got {brief(value)}')
    if not low <= int(value) <= high:
        raise ParameterError(f'{name} = {brief(value)} is outside the allowed range '
                             f'[{low}, {high}]')
    return int(value)


def _numbers(where: str, args: Any, count: int) -> list[float]:
    if not isinstance(args, (list, tuple)) or len(args) != count:
        raise ParameterError(f'{where}: expected a list of {count} numbers, got {brief(args)}')
    out = []
    for item in args:
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(
                item):
            raise ParameterError(f'{where}: expected finite numbers, got {brief(args)}')
        out.append(float(item))
    return out


@dataclasses.dataclass(frozen=True)
class Dispersion:
    """
    One dispersed value: its spec name, distribution and arguments, and what it sets.

    ``target`` is ``param`` (a parameter of core/params SPECS), ``flight`` (a flight key) or
    ``vehicle`` (a dotted path of the vehicle mapping); ``key`` the name within the target.
    With ``scale`` the value is a factor on the schedule column ``key`` names (every row's
    value times it; ``kind`` and ``args`` are the factor's distribution).
    """

    name: str
    kind: str
    args: tuple
    target: str
    key: str
    scale: bool = False

    @property
    def body(self) -> dict:
        """Return the spec's form of it: ``{kind: [args]}``, or ``{scale: {kind: [args]}}``."""
        body = {self.kind: list(self.args)}
        return {SCALE: body} if self.scale else body

    @property
    def random(self) -> bool:
        """Whether the value is drawn (not a grid)."""
        return self.kind != 'grid'

    def raw(self, rng: np.random.Generator) -> float:
        """
        Return exactly one variate from ``rng`` (later dispersions stay aligned).

        The value itself, or for ``truncnormal`` the uniform u in [0, 1) that :meth:`finish`
        turns into the value.
        """
        a = self.args
        if self.kind == 'uniform':
            return float(rng.uniform(a[0], a[1]))
        if self.kind == 'loguniform':
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        if self.kind == 'normal':
            return float(rng.normal(a[0], a[1]))
        return float(rng.uniform())

    def finish(self, raw: np.ndarray) -> np.ndarray:
        """Return the values of the :meth:`raw` variates of many cases (elementwise)."""
        if self.kind == 'truncnormal':
            return truncnormal_ppf(raw, *self.args)
        return raw

    def draw(self, rng: np.random.Generator) -> float:
        """One value from ``rng``."""
        return float(self.finish(np.array([self.raw(rng)]))[0])

    @property
    def column_kind(self) -> str:
        """Column type of its values: float, int, bool or str."""
        if self.random:
            return 'float'
        values = self.args
        if all(isinstance(v, bool) for v in values):
            return 'bool'
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            spec = SPEC_BY_NAME.get(self.key) if self.target == 'param' else None
            if spec is not None and spec.value_type is int:
                return 'int'
            return 'float'
        return 'str'


def truncnormal_ppf(u, mean: float, sd: float, low: float, high: float) -> np.ndarray:
    """
    Normal(mean, sd) restricted to [low, high] at u in [0, 1): the inverse CDF, in log space.

    A window far in a tail (its bounds many sd from the mean, where Phi underflows or rounds
    to 1) is inverted through ``log Phi``: with the bounds reflected into the lower tail
    (a < b <= 0; the variable's sign flips back after), ``log P = logaddexp(log(1 - u) +
    log Phi(a), log u + log Phi(b))`` and ``x = ndtri_exp(log P)``, accurate for any a, b
    (scipy.special's log_ndtr and ndtri_exp; tested from 0 to 400 sd). A window around the
    mean is the ordinary ``ndtri(Phi(a) + u (Phi(b) - Phi(a)))``. The result is clipped to
    the window against the final rounding.
    """
    from scipy.special import log_ndtr, ndtr, ndtri, ndtri_exp
    u = np.asarray(u, dtype=float)
    a, b = (low - mean) / sd, (high - mean) / sd
    if a < 0.0 < b:
        pa, pb = ndtr(a), ndtr(b)
        z = ndtri(pa + u * (pb - pa))
    else:
        # both bounds at or above the mean: the lower tail of -x, u running the other way
        # (P = Phi(hi) - u (Phi(hi) - Phi(lo))) so that x still rises with u
        flip = a >= 0.0
        lo, hi = (-b, -a) if flip else (a, b)
        with np.errstate(divide='ignore'):
            log_u, log_v = np.log(u), np.log1p(-u)   # log u, log (1 - u)
        if flip:
            log_u, log_v = log_v, log_u
        log_p = np.logaddexp(log_v + log_ndtr(lo), log_u + log_ndtr(hi))
        z = -ndtri_exp(log_p) if flip else ndtri_exp(log_p)
    return np.clip(mean + sd * z, low, high)


def _dispersion(name: Any, body: Any, vehicle_data: Mapping | None) -> Dispersion:
    if not isinstance(name, str):
        raise ParameterError(f'dispersions: key {brief(name)} must be a name')
    if not isinstance(body, Mapping) or len(body) != 1:
        raise ParameterError(f'dispersions.{name}: expected one of {{{", ".join(DISTRIBUTIONS)}: '
                             f'[...]}} (or {{scale: {{...}}}} for a schedule column), '
                             f'got {brief(body)}')
    (kind, args), = body.items()
    scale = kind == SCALE
    prefix = f'dispersions.{name}'
    if scale:   # {scale: {uniform: [...]}}: the factor's distribution inside
        prefix = f'{prefix}.{SCALE}'
        if not isinstance(args, Mapping) or len(args) != 1:
            raise ParameterError(f"{prefix}: expected the factor's distribution, one of "
                                 f'{{{", ".join(DISTRIBUTIONS)}: [...]}}, got {brief(args)}')
        (kind, args), = args.items()
    where = f'{prefix}.{kind}'
    if kind not in DISTRIBUTIONS:
        known = tuple(DISTRIBUTIONS) + (() if scale else (SCALE,))
        raise ParameterError(f'{prefix}: unknown distribution {brief(kind)}; '
                             f'{did_you_mean(kind, known)}known: {", ".join(known)}')
    if kind == 'grid':
        if not isinstance(args, (list, tuple)) or not args:
            raise ParameterError(f'{where}: expected a non-empty list of values, '
                                 f'got {brief(args)}')
        values = tuple(args)
        if scale:
            _numbers(where, list(values), len(values))   # factors: finite numbers
        else:
            _check_grid(where, name, values, vehicle_data)
    else:
        values = tuple(_numbers(where, args, DISTRIBUTIONS[kind]))
        if kind in ('uniform', 'loguniform') and not values[0] <= values[1]:
            raise ParameterError(f'{where}: low {values[0]:g} must not exceed high {values[1]:g}')
        if kind == 'loguniform' and values[0] <= 0.0:
            raise ParameterError(f'{where}: low must be positive, got {values[0]:g}')
        if kind in ('normal', 'truncnormal') and values[1] < 0.0:
            raise ParameterError(f'{where}: sd must not be negative, got {values[1]:g}')
        if kind == 'truncnormal' and not (values[1] > 0.0 and values[2] < values[3]):
            raise ParameterError(f'{where}: needs sd > 0 and low < high, got {list(values)}')
    if scale:
        check_schedule_column(name, vehicle_data)
        return Dispersion(name, kind, values, 'vehicle', name, scale=True)
    target, key = _target(name, vehicle_data)
    if kind != 'grid' and target == 'param' and SPEC_BY_NAME[key].value_type not in (float, int):
        raise ParameterError(f'dispersions.{name}: {kind} draws numbers; {key} takes '
                             f'{SPEC_BY_NAME[key].value_type.__name__} values (use a grid)')
    return Dispersion(name, kind, values, target, key)


def _value_kind(name: str, vehicle_data: Mapping | None) -> type | None:
    """Return the type of value a name takes: float (any number), bool, str, tuple, or None."""
    if name in SPEC_BY_NAME:
        kind = SPEC_BY_NAME[name].value_type
        return float if kind in (float, int) else kind
    if name.startswith('flight.'):
        return float
    node = _vehicle_node(vehicle_data, name) if vehicle_data is not None else None
    if isinstance(node, bool):
        return bool
    if isinstance(node, (int, float)):
        return float
    return str if isinstance(node, str) else None


def _check_grid(where: str, name: str, values: tuple, vehicle_data: Mapping | None) -> None:
    """Refuse a grid whose values are not of the kind the name takes (strings for a number)."""
    kind = _value_kind(name, vehicle_data)
    checks = {float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
              bool: lambda v: isinstance(v, bool), str: lambda v: isinstance(v, str),
              tuple: lambda v: isinstance(v, (list, tuple))}
    if kind is None:
        return
    words = {float: 'numbers', bool: 'true or false', str: 'strings', tuple: 'lists of numbers'}
    for value in values:
        if not checks[kind](value):
            raise ParameterError(f'{where}: {name} takes {words[kind]}, got {brief(value)} in '
                                 f'{list(values)}')


def _target(name: str, vehicle_data: Mapping | None) -> tuple[str, str]:
    """Return what a dispersion or ``set`` key names: (param|flight|vehicle, key)."""
    if name in SPEC_BY_NAME:
        return 'param', name
    if name.startswith('flight.'):
        key = name[len('flight.'):]
        if key not in FLIGHT_KEYS:
            raise ParameterError(f'{brief(name)}: unknown flight key {brief(key)}; '
                                 f'{did_you_mean(key, FLIGHT_KEYS)}known: '
                                 f'{", ".join(FLIGHT_KEYS)}')
        return 'flight', key
    if name.split('.', 1)[0] in VALUE_SECTIONS:
        if vehicle_data is None:
            raise ParameterError(f'{brief(name)} is a vehicle path; it needs '
                                 'base: {vehicle: FILE}')
        _check_vehicle_path(vehicle_data, name)
        return 'vehicle', name
    known = list(SPEC_BY_NAME) + [f'flight.{key}' for key in FLIGHT_KEYS]
    raise ParameterError(f'{brief(name)} is not a parameter; {did_you_mean(name, known)}known: '
                         f'{", ".join(SPEC_BY_NAME)}, a flight.<key> or a vehicle path '
                         '(modes|sensors|engines.<i|name>.<key>, '
                         'engines.<i|name>.actuator.<key>, flow.<key>, schedule.<column> '
                         'with {scale: ...})')


def _vehicle_api():
    try:
        from ..core.vehicle import set_dotted, vehicle_from_mapping
    except ImportError as err:
        raise ParameterError(f'vehicle sweeps need lv_aeroelastic.core.vehicle: {err}') from None
    return set_dotted, vehicle_from_mapping


def _vehicle_node(vehicle_data: Mapping, path: str) -> Any:
    """Return the value a dotted path names in the vehicle mapping (None: it names none)."""
    node: Any = vehicle_data
    for part in path.split('.'):
        if isinstance(node, list):
            named = [m for m in node if isinstance(m, Mapping) and m.get('name') == part]
            node = node[int(part)] if part.isdigit() and int(part) < len(node) else (
                named[0] if named else None)
        else:
            node = node.get(part) if isinstance(node, Mapping) else None
        if node is None:
            break
    return node


def _check_vehicle_path(vehicle_data: Mapping, path: str) -> None:
    """
    Refuse a dotted path that does not name a value the vehicle file has or accepts.

    ``set_dotted`` refuses a path into nothing (a station the mode does not have, a key no
    section knows); a key the file leaves at its default (``modes.0.initial_velocity``) is
    probed with its own value, the rest with the file's.
    """
    set_dotted, vehicle_from_mapping = _vehicle_api()
    node = _vehicle_node(vehicle_data, path)
    if isinstance(node, list) and path.startswith('schedule.'):
        try:   # a schedule column: set_dotted says it is scaled as a whole
            set_dotted(vehicle_data, path, None)
        except ParameterError as err:
            raise ParameterError(f'dispersion {brief(path)}: {err}') from None
    if isinstance(node, (Mapping, list)):
        raise ParameterError(f'dispersion {brief(path)}: names a section, not a value')
    probe = node if node is not None else _vehicle_default(path)
    try:
        vehicle_from_mapping(set_dotted(vehicle_data, path, probe), 'vehicle')
    except ParameterError as err:
        raise ParameterError(f'dispersion {brief(path)}: {err}') from None


def _vehicle_default(path: str) -> Any:
    """Return the default of a vehicle key a file may leave out (core.vehicle), else 1.0."""
    from ..core.vehicle import section_keys
    parts = path.split('.')
    spec = section_keys(parts).get(parts[-1])
    return spec.default if spec is not None and spec.default is not None else 1.0


@dataclasses.dataclass
class Case:
    """
    One case: its number, drawn values, and (unless refused) what the solver needs.

    ``error`` is the refusal text of a drawn value (the case then is not run).
    """

    case: int
    seed: int
    buffet_seed: int
    values: dict
    params: Any = None
    flight: dict | None = None
    after_exit_s: float = 0.0
    vehicle: Any = None
    error: str | None = None

    def solver_input(self) -> dict:
        """Return the case as the batch kernel takes it (``solve_batch(cases)``)."""
        return {'case': self.case, 'params': self.params, 'flight': self.flight,
                'after_exit_s': self.after_exit_s, 'vehicle': self.vehicle}


class SweepSpec:
    """A validated sweep specification; :meth:`case` builds case k."""

    def __init__(self, data: Mapping[str, Any], base_dir: str | Path = '.', source: str = ''):
        check_keys(data, source or 'sweep spec', TOP_KEYS)
        self.source = source
        self.inputs = [source] if source else []   # every file read (the spec, its base)
        self.cases = _int('cases', data.get('cases', 1), 1, MAX_CASES)
        self.seed = _int('seed', data.get('seed', 0), 0, 2 ** 63 - 1)
        self._load_base(data.get('base') or {}, Path(base_dir))
        flight = data.get('flight') or {}
        if not isinstance(flight, Mapping):
            raise ParameterError(f'flight: expected a mapping, got {brief(flight)}')
        if isinstance(flight.get('commands'), str):   # a flight CSV's gimbal columns, inline
            flight = {**flight, 'commands': self._commands(flight['commands'], Path(base_dir))}
        elif isinstance(flight.get('commands'), Mapping) and set(flight['commands']) == {
                'parquet'}:   # a resolved spec's large table, beside it
            flight = {**flight, 'commands': self._stored_commands(flight['commands']['parquet'],
                                                                  Path(base_dir))}
        self.flight = flight_spec(flight)
        if 'commands' in self.flight and self.vehicle_data is None:
            raise ParameterError('flight.commands: gimbal commands need a vehicle with engines '
                                 '(base.vehicle)')
        self.warnings: list[str] = []
        if 'commands' in self.flight:   # what simulate refuses, refused before any case runs
            from ..core.engines import check_command_engines, degree_like_commands
            check_command_engines([k for k in self.flight['commands'] if k != 'time_s'],
                                  [e.name for e in self.vehicle.engines], 'flight.commands')
            self.warnings = degree_like_commands(self.flight['commands'], self.vehicle.engines,
                                                 'flight.commands')
        self.after_exit_s = check_after_exit(data.get('after_exit_s', 1.0))
        dispersions = data.get('dispersions') or {}
        if not isinstance(dispersions, Mapping):
            raise ParameterError(f'dispersions: expected a mapping, got {brief(dispersions)}')
        self.dispersions = [_dispersion(k, v, self.vehicle_data) for k, v in dispersions.items()]
        self.warnings += self._schedule_warnings()
        self.grids = [d for d in self.dispersions if not d.random]
        self.levels = self._levels(data.get('levels'))
        self.plot = data.get('plot', 'histograms')
        if self.plot not in PLOTS:
            raise ParameterError(f'plot = {brief(self.plot)} is not one of {", ".join(PLOTS)}')
        self.chunk_size = None if data.get('chunk_size') is None else _int(
            'chunk_size', data['chunk_size'], 1, 10 ** 6)
        pinned = 'buffet_seed' in self.set_values or any(
            d.key == 'buffet_seed' for d in self.dispersions)
        self.derive_buffet_seed = not pinned

    # loading ------------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path, cases: int | None = None,
                  seed: int | None = None) -> 'SweepSpec':
        """Read a YAML spec; ``cases``, ``seed`` override the file's (``--cases``, ``--seed``)."""
        from ..storage.config import read_yaml
        path = Path(path)
        data = read_yaml(path, 'sweep spec')
        if isinstance(data, Mapping):
            data = dict(data)
            if cases is not None:
                data['cases'] = cases
            if seed is not None:
                data['seed'] = seed
        return cls(data, path.parent, str(path))

    def _find(self, name: str, base_dir: Path, key: str = 'base') -> Path:
        """Find a file the spec names at ``key``: as given (cwd), beside the spec, or the tree."""
        from ..resources import config_dir
        given = Path(name)
        for candidate in (given, base_dir / given, config_dir().parent / given):
            if candidate.is_file():
                self.inputs.append(str(candidate.resolve()))
                return candidate.resolve()
        raise ParameterError(f'{key}: cannot find {brief(name)} (looked in the working directory, '
                             f'{base_dir} and {config_dir().parent})')

    def _commands(self, name: str, base_dir: Path) -> dict:
        """Return ``flight.commands: FILE`` inline: a CSV's time_s, gimbal_<engine>_rad."""
        from ..storage.flights import command_columns, read_csv_table
        path = self._find(name, base_dir, 'flight.commands')
        self.origin['commands'] = str(path)
        flight, extra = read_csv_table(path)
        columns = command_columns(extra)
        if not columns:
            raise ParameterError(f'flight.commands: {path} has no gimbal_<engine>_rad column')
        return {'time_s': flight.time_s.tolist(), **{k: v.tolist() for k, v in columns.items()}}

    def _stored_commands(self, name: Any, base_dir: Path) -> dict:
        """Return ``commands: {parquet: FILE}`` inline: the table a sweep stored by its spec."""
        from .results import read_commands
        if not isinstance(name, str) or Path(name).name != name:
            raise ParameterError(f'flight.commands.parquet: expected a file name beside the '
                                 f'spec, got {brief(name)}')
        path = base_dir / name
        try:
            table = read_commands(path)
        except (OSError, ValueError) as err:   # pyarrow's errors derive from these
            raise ParameterError(f'flight.commands: cannot read {path}: {brief(err)}') from None
        self.inputs.append(str(path.resolve()))
        return table

    def _load_base(self, base: Any, base_dir: Path) -> None:
        from ..storage.config import load_params_file
        check_keys(base, 'base', BASE_KEYS)
        self.origin = dict(base.get('from') or {})
        values: dict[str, Any] = {}
        if base.get('params'):
            path = self._find(str(base['params']), base_dir)
            self.origin['params'] = str(path)
            values.update(load_params_file(path))
        values.update(base.get('parameters') or {})
        self.vehicle_data = self._inline_schedule(base.get('vehicle_data'), base_dir)
        if base.get('vehicle'):   # (its schedule: {file: CSV} is read in by the file's reader)
            from ..storage.config import load_vehicle_mapping
            path = self._find(str(base['vehicle']), base_dir)
            self.origin['vehicle'] = str(path)
            self.vehicle_data = load_vehicle_mapping(path)
        overrides = base.get('set') or {}
        if isinstance(overrides, list):
            overrides = parse_assignments([str(x) for x in overrides])
        if not isinstance(overrides, Mapping):
            raise ParameterError(f'base.set: expected a mapping or KEY=VALUE list, '
                                 f'got {brief(overrides)}')
        self.set_values = dict(overrides)
        for key, value in overrides.items():
            target, name = _target(str(key), self.vehicle_data)
            if target == 'flight':
                raise ParameterError(f'base.set: {brief(key)}: put flight values under flight:')
            if target == 'vehicle':
                set_dotted, _ = _vehicle_api()
                self.vehicle_data = set_dotted(self.vehicle_data, name, value)
            else:
                values[name] = value
        self.params = make_parameters(values)
        self.vehicle = None   # the base vehicle, as set (its engines check the commands)
        if self.vehicle_data is not None:
            _, vehicle_from_mapping = _vehicle_api()
            self.vehicle = vehicle_from_mapping(self.vehicle_data,
                                                self.origin.get('vehicle', 'vehicle'))

    def _inline_schedule(self, vehicle_data: Any, base_dir: Path) -> Any:
        """
        Return ``base.vehicle_data`` with a ``schedule: {file: CSV}`` read in (beside the spec).

        The inline form is what every case's vehicle, a scale dispersion and the resolved spec
        take; a relative CSV path is taken beside the spec, as ``base.vehicle``'s beside its file.
        """
        from ..storage.schedule_file import resolve, table_path
        if not isinstance(vehicle_data, Mapping):
            return vehicle_data
        anchor = base_dir / 'base.vehicle_data'   # stands for a vehicle file beside the spec
        path = table_path(dict(vehicle_data), anchor)
        if path is None:
            return vehicle_data
        if not path.is_file():
            raise ParameterError(f'base.vehicle_data: schedule: cannot find the schedule file '
                                 f'{brief(str(path))} (a relative file is beside the spec, in '
                                 f'{base_dir})')
        self.inputs.append(str(path.resolve()))
        self.origin['schedule'] = str(path.resolve())
        return resolve(dict(vehicle_data), anchor)

    def _schedule_warnings(self) -> list[str]:
        """
        Return the lines on a dispersion that a schedule voids, or that voids without one.

        A dispersed constant that the schedule sets over the whole flight (``modes.bending_1.
        frequency_hz`` with the column ``schedule.modes.bending_1.frequency_hz``) is not the
        value in force (the constant sets only the nominal vehicle: y_s, and the dominant
        mode's limit cycle and envelope answers); a dispersed ``flight_time_offset_s``
        without a schedule changes nothing.
        """
        columns = schedule_columns(self.vehicle_data)
        lines = []
        scheduled = self.vehicle is not None and self.vehicle.schedule is not None
        if not scheduled and any(d.target == 'param' and d.key == 'flight_time_offset_s'
                                 for d in self.dispersions):
            lines.append('dispersions.flight_time_offset_s: the vehicle has no schedule, so the '
                         'flight time changes nothing')
        for d in self.dispersions:
            column = self._scheduled_as(d) if columns and not d.scale else None
            if column in columns:
                lines.append(f'dispersions.{d.name}: the schedule sets this value over the '
                             f'whole flight ({column}): the drawn constant is not the value in '
                             'force (it sets only the nominal vehicle: y_s, the limit cycle); '
                             f'disperse the column with {column}: {{scale: <distribution>}}')
        return lines

    def _scheduled_as(self, d: Dispersion) -> str | None:
        """Return the schedule column a vehicle dispersion's constant would be, else None."""
        parts = d.key.split('.')
        if d.target != 'vehicle' or parts[0] not in ('modes', 'engines') or len(parts) < 3:
            return None
        items = self.vehicle_data.get(parts[0]) or []
        item = items[int(parts[1])] if parts[1].isdigit() and int(parts[1]) < len(items) \
            else None
        name = item.get('name') if isinstance(item, Mapping) else parts[1]
        return '.'.join(['schedule', parts[0], str(name)] + parts[2:])

    def _levels(self, levels: Any) -> dict[str, list[float]]:
        """Exceedance levels of any answer, a vehicle's per-sensor peak rates included."""
        from .results import answer_names
        answers = answer_names(self)
        out = {k: list(v) for k, v in DEFAULT_LEVELS.items()}
        if levels is None:
            return out
        if not isinstance(levels, Mapping):
            raise ParameterError(f'levels: expected {{answer: [levels]}}, got {brief(levels)}')
        for name, values in levels.items():
            if name not in answers:
                raise ParameterError(f'levels: {brief(name)} is not an answer; '
                                     f'{did_you_mean(name, answers)}answers: '
                                     f'{", ".join(answers)}')
            if not isinstance(values, (list, tuple)) or not values:
                raise ParameterError(f'levels.{name}: expected a list of numbers, '
                                     f'got {brief(values)}')
            out[name] = _numbers(f'levels.{name}', list(values), len(values))
        return out

    # the resolved spec ------------------------------------------------------------------
    def resolved(self) -> dict[str, Any]:
        """
        Return the spec as run, self-contained: base parameters (and vehicle) inline.

        ``SweepSpec(spec.resolved())`` defines the same cases without the files it came from.
        """
        base: dict[str, Any] = {'parameters': {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in dataclasses.asdict(self.params).items()}}
        if self.vehicle_data is not None:
            base['vehicle_data'] = self.vehicle_data
        origin = dict(self.origin)
        if self.set_values:
            origin.setdefault('set', self.set_values)
        if origin:
            base['from'] = origin
        data = {'cases': self.cases, 'seed': self.seed, 'base': base, 'flight': self.flight,
                'after_exit_s': self.after_exit_s,
                'dispersions': {d.name: d.body for d in self.dispersions},
                'levels': self.levels, 'plot': self.plot}
        if self.chunk_size is not None:
            data['chunk_size'] = self.chunk_size
        if not self.derive_buffet_seed and 'buffet_seed' in self.set_values:
            # keep the pin visible: the inline parameters alone would not say it was pinned
            base['set'] = {'buffet_seed': self.set_values['buffet_seed']}
        return data

    # cases --------------------------------------------------------------------------------
    def grid_values(self, k: int) -> dict[str, Any]:
        """Grid values of case k: mixed radix, the first grid varying fastest."""
        out = {}
        rest = k
        for d in self.grids:
            n = len(d.args)
            out[d.name] = d.args[rest % n]
            rest //= n
        return out

    def case(self, k: int) -> Case:
        """Build case k (0 <= k); refused values give a Case with ``error`` set."""
        ss_draws = np.random.SeedSequence(self.seed, spawn_key=(k, 0))
        # 53 bits: the parameter passes through a float (make_parameters), exact up to 2^53
        buffet_seed = int(np.random.SeedSequence(self.seed, spawn_key=(k, 1)).generate_state(
            1, np.uint64)[0] >> np.uint64(11))
        rng = np.random.Generator(np.random.PCG64(ss_draws))
        grid = self.grid_values(k)
        values = {}
        for d in self.dispersions:
            values[d.name] = d.draw(rng) if d.random else grid[d.name]
        case = Case(k, self.seed, buffet_seed, values, after_exit_s=self.after_exit_s)
        try:
            self._apply(case)
        except LvAeroelasticError as err:
            case.params = case.flight = case.vehicle = None
            case.error = str(err)
        return case

    def _apply(self, case: Case) -> None:
        overrides: dict[str, Any] = {}
        flight = dict(self.flight)
        vehicle_data = self.vehicle_data
        if self.derive_buffet_seed:
            overrides['buffet_seed'] = case.buffet_seed
        for d in self.dispersions:
            value = case.values[d.name]
            if d.target == 'param':
                overrides[d.key] = value
            elif d.target == 'flight':
                flight[d.key] = value
            elif d.scale:   # every row of the schedule column times the factor
                vehicle_data = scale_column(vehicle_data, d.key, value)
            else:
                set_dotted, _ = _vehicle_api()
                vehicle_data = set_dotted(vehicle_data, d.key, value)
        case.params = make_parameters(overrides, base=self.params)
        if not self.derive_buffet_seed:
            case.buffet_seed = case.params.buffet_seed
        case.flight = flight_spec(flight)
        if vehicle_data is not None:
            _, vehicle_from_mapping = _vehicle_api()
            case.vehicle = vehicle_from_mapping(vehicle_data, f'case {case.case} vehicle')

    def cases_between(self, start: int, stop: int) -> list[Case]:
        """Cases start .. stop - 1."""
        return [self.case(k) for k in range(start, stop)]
