# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A vehicle: lateral bending modes in physical units, the fairing flow, sensor stations.

docs/model.md section 7 extends the paper's single normalized mode (Eq. 1) to modes i = 1..N,

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = phi_i(x_f) (F0 xi(t) + b(t)) / M_i,

sharing one fairing flow state (Fig. 2) that senses the fairing deflection
``y_f = sum_i phi_i(x_f) q_i``. With ``y_s = sum_i phi_i(x_f)^2 F0 / (M_i w_i^2)`` the
normalized ``z = y_f / y_s`` of one mode obeys Eq. (1) exactly, which is how the paper's
parameters become a one-mode vehicle (:func:`vehicle_from_parameters`).

:func:`vehicle_from_mapping` validates the vehicle file's mapping (the key names of
docs/vehicle_file.md): every value is checked with its name, value and allowed range, unknown
keys and stations missing from a mode are refused.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any, Mapping

import numpy as np

from .params import check_keys, ParamSpec, SPEC_BY_NAME
from ..errors import brief, did_you_mean, ParameterError

PLANES = ('pitch', 'yaw')
NORMALIZED_JOINT = 'bending_mode'
# One ROS name token (topic ``imu/<sensor>``, joint, column ``q_<mode>``, parameter
# ``fault_<sensor>``): no leading digit, no leading/trailing/doubled underscore (hidden or
# reserved in ROS 2 names).
NAME = re.compile(r'[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*')


def check_name(name: Any, what: str) -> str:
    """
    Return ``name`` if it can name a sensor, mode or engine; else a ParameterError.

    The one rule for every path (vehicle files, sweep vehicle data, the node, bags, the
    Python API; :class:`Mode` and :class:`Sensor` check it on construction): ASCII letters
    and digits in words joined by single underscores, starting with a letter.
    """
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise ParameterError(f'{what} {brief(name)} is not a valid name (ASCII letters and '
                             'digits, '
                             'single underscores between them, starting with a letter)')
    return name


def check_sensor_name(name: Any, what: str = 'sensor name') -> str:
    """Return a valid sensor name: :func:`check_name`, and ``fault_<name>`` is not taken."""
    check_name(name, what)
    if f'fault_{name}' in SPEC_BY_NAME:
        raise ParameterError(f'{what} {brief(name)} would make the parameter fault_{name}, which '
                             'the parameter table already has')
    return name


@dataclasses.dataclass(frozen=True)
class Mode:
    """One bending mode: frequency, damping, generalized mass, shape and slope at stations."""

    name: str
    frequency_hz: float
    damping_ratio: float
    generalized_mass_kg: float = 1.0
    shape: Mapping[str, float] = dataclasses.field(default_factory=dict)
    slope: Mapping[str, float] = dataclasses.field(default_factory=dict)
    initial_displacement: float = 0.0
    initial_velocity: float = 0.0
    # modal load coefficients at load stations: N m and N per unit q (mode-displacement method)
    moment: Mapping[str, float] = dataclasses.field(default_factory=dict)
    shear: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        check_name(self.name, 'mode name')

    @property
    def omega(self) -> float:
        """Circular frequency w = 2 pi f (rad/s)."""
        return 2.0 * math.pi * self.frequency_hz


@dataclasses.dataclass(frozen=True)
class Sensor:
    """An IMU at a station: rate gyro and accelerometer in the bending plane, noise model."""

    name: str
    frame_id: str = ''
    plane: str = 'pitch'
    rate_hz: float = 400.0
    gyro_noise_density: float = 0.0
    gyro_bias_random_walk: float = 0.0
    gyro_turn_on_bias_sigma: float = 0.0
    accel_noise_density: float = 0.0
    accel_bias_random_walk: float = 0.0
    accel_turn_on_bias_sigma: float = 0.0
    seed: int = 0
    # the instrument (docs/model.md 11): saturation and quantization (0: none), transport delay
    gyro_range_rad_s: float = 0.0
    gyro_resolution_rad_s: float = 0.0
    accel_range_m_s2: float = 0.0
    accel_resolution_m_s2: float = 0.0
    latency_s: float = 0.0

    def __post_init__(self):
        check_sensor_name(self.name)
        for signal, unit in (('gyro', 'rad_s'), ('accel', 'm_s2')):
            span = getattr(self, f'{signal}_range_{unit}')
            step = getattr(self, f'{signal}_resolution_{unit}')
            if span > 0.0 and step > span:
                raise ParameterError(f'sensor {self.name}: {signal}_resolution_{unit} = {step:g} '
                                     f'is larger than {signal}_range_{unit} = {span:g}')


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """
    Modes, flow and sensors of one vehicle (docs/model.md section 7).

    ``force_unit_n`` is the force that published forces are divided by: 1 N for a vehicle
    file, F0 for the normalized mode of the paper (its buffet is in units of F0).
    """

    fairing_station: str
    force_n: float
    critical_deflection_m: float
    flow_lag_s: float
    hysteresis_m: float
    modes: tuple[Mode, ...]
    sensors: tuple[Sensor, ...] = ()
    buffet: Any = None
    force_unit_n: float = 1.0
    normalized: bool = False
    source: str = ''
    engines: tuple = ()  # core.engines.Engine, docs/model.md section 10
    schedule: Any = None  # core.schedule.Schedule, docs/model.md section 11
    reference_dynamic_pressure_pa: float = 0.0  # qbar_ref (0: forces not scaled by qbar)

    @property
    def fairing_shape(self) -> tuple[float, ...]:
        """phi_i(x_f) of every mode."""
        return tuple(m.shape[self.fairing_station] for m in self.modes)

    def participation(self) -> tuple[float, ...]:
        """Return each mode's static participation at the fairing, phi^2 / (M w^2)."""
        return tuple(m.shape[self.fairing_station] ** 2 / (m.generalized_mass_kg * m.omega ** 2)
                     for m in self.modes)

    @property
    def static_deflection_m(self) -> float:
        """y_s: the static fairing deflection under F0 (docs/model.md section 7)."""
        return self.force_n * sum(self.participation())

    @property
    def dominant_mode(self) -> int:
        """Index of the mode with the largest static participation at the fairing."""
        share = self.participation()
        return max(range(len(share)), key=share.__getitem__)

    @property
    def critical_deflection(self) -> float:
        """Critical deflection z_cr = y_cr / y_s, normalized."""
        return self.critical_deflection_m / self.static_deflection_m

    @property
    def hysteresis(self) -> float:
        """Hysteresis h / y_s, normalized."""
        return self.hysteresis_m / self.static_deflection_m

    def __post_init__(self):
        run_column_sources(self)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names of the ``bending_mode`` JointState: one per mode."""
        return tuple(m.name for m in self.modes)

    @property
    def load_stations(self) -> tuple[str, ...]:
        """Stations with modal load coefficients (in every mode), in the first mode's order."""
        return tuple(self.modes[0].moment) if self.modes else ()

    @property
    def bending_plane(self) -> str:
        """Return the modes' plane: the one every sensor shares (pitch without any, or mixed)."""
        planes = {s.plane for s in self.sensors}
        return planes.pop() if len(planes) == 1 else 'pitch'

    def load_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """
        (moment, shear): (stations, modes) coefficients, so loads are ``matrix @ q``.

        The mode-displacement method: the internal bending moment at station s is
        ``M_s = sum_i m_si q_i`` and the shear ``V_s = sum_i v_si q_i``, with m_si, v_si the
        modal internal loads per unit modal displacement.
        """
        stations = self.load_stations
        return (np.array([[m.moment[s] for m in self.modes] for s in stations]).reshape(
                    len(stations), len(self.modes)),
                np.array([[m.shear[s] for m in self.modes] for s in stations]).reshape(
                    len(stations), len(self.modes)))


# The run file's columns named after a vehicle's modes, sensors, engines and load stations
# (CSV, Parquet,
# and the columns a bag's topics are read back into); core.simulation writes them.
MODE_COLUMNS = ('q_{}', 'qdot_{}')
# a scheduled vehicle's modes: the frequency in force (docs/model.md 11)
FREQUENCY_COLUMN = 'frequency_{}_hz'
SENSOR_COLUMNS = ('{}_rate_rad_s', '{}_accel_m_s2')
ENGINE_COLUMNS = ('gimbal_{}_rad', 'gimbal_{}_rate_rad_s')
LOAD_COLUMNS = ('{}_bending_moment_nm', '{}_shear_n')
VEHICLE_COLUMNS = ('fairing_deflection_m', 'buffet_force', 'dynamic_pressure_pa')


def run_column_sources(vehicle) -> dict[str, str]:
    """
    Return every run-file column of ``vehicle`` mapped to what it comes from.

    Two names that make the same column (a sensor ``gimbal_main`` and an engine ``main`` both
    make ``gimbal_main_rate_rad_s``; a mode ``a_rate_rad_s`` and a sensor ``q_a``) would lose
    one of them in every run file and mislabel the other in plots: a ParameterError naming
    both. Topics (``imu/<sensor>``) and joint names (one JointState per kind) only collide
    within one kind, whose names are unique already.
    """
    from .simulation import OUTPUT_COLUMNS
    sources = dict.fromkeys(OUTPUT_COLUMNS + VEHICLE_COLUMNS, 'a column of every run')
    groups = [('mode', [m.name for m in vehicle.modes], MODE_COLUMNS + (FREQUENCY_COLUMN,)),
              ('sensor', [s.name for s in vehicle.sensors], SENSOR_COLUMNS),
              ('engine', [e.name for e in vehicle.engines], ENGINE_COLUMNS),
              ('load station', list(vehicle.load_stations), LOAD_COLUMNS)]
    for kind, names, patterns in groups:
        for name in names:
            for pattern in patterns:
                column = pattern.format(name)
                source = f'{kind} {name!r}'
                other = sources.setdefault(column, source)
                if other != source:
                    raise ParameterError(
                        f'{vehicle.source or "vehicle"}: {source} and {other} would both make '
                        f'the run column {column}; rename one of them')
    return sources


def vehicle_from_parameters(params, buffet=None) -> Vehicle:
    """
    Return the paper's normalized mode as a one-mode vehicle: phi = 1, M = 1, F0 = w^2.

    Then q = z and the modal equation is Eq. (1) itself; thresholds and hysteresis keep their
    normalized values, and the buffet force is in units of F0.
    """
    w = 2.0 * math.pi * params.frequency_hz
    mode = Mode(NORMALIZED_JOINT, params.frequency_hz, params.damping_ratio, 1.0,
                {'fairing': 1.0}, {'fairing': 0.0}, params.initial_displacement,
                params.initial_velocity)
    return Vehicle('fairing', w * w, params.critical_deflection, params.flow_lag_s,
                   params.hysteresis, (mode,), (), buffet, force_unit_n=w * w, normalized=True,
                   source='parameters')


# --- the vehicle file --------------------------------------------------------------------

def _spec(name, value_type, default, unit, low=None, high=None):
    return ParamSpec(name, value_type, default, unit, '', low, high)


FLOW_KEYS = {
    'force_n': _spec('force_n', float, None, 'N', 1e-9, 1e12),
    'critical_deflection_m': _spec('critical_deflection_m', float, None, 'm', 0.0, 1e3),
    'flow_lag_s': _spec('flow_lag_s', float, None, 's', 1e-5, 1.0),
    'hysteresis_m': _spec('hysteresis_m', float, 0.0, 'm', 0.0, 1e3),
    # docs/model.md 11: F0 and the buffet RMS scale with qbar / qbar_ref (0: not scaled)
    'reference_dynamic_pressure_pa': _spec('reference_dynamic_pressure_pa', float, 0.0, 'Pa',
                                           0.0, 1e7),
}
MODE_KEYS = {
    'name': _spec('name', str, None, ''),
    'frequency_hz': _spec('frequency_hz', float, None, 'Hz', 0.01, 500.0),
    'damping_ratio': _spec('damping_ratio', float, None, '', 1e-4, 0.99),
    'generalized_mass_kg': _spec('generalized_mass_kg', float, 1.0, 'kg', 1e-9, 1e12),
    'shape': None,
    'slope': None,
    'moment': None,
    'shear': None,
    'initial_displacement': _spec('initial_displacement', float, 0.0, 'm', -1e6, 1e6),
    'initial_velocity': _spec('initial_velocity', float, 0.0, 'm/s', -1e6, 1e6),
}
SENSOR_KEYS = {
    'name': _spec('name', str, None, ''),
    'frame_id': _spec('frame_id', str, '', ''),
    'plane': _spec('plane', str, 'pitch', ''),
    'rate_hz': _spec('rate_hz', float, 400.0, 'Hz', 1.0, 10000.0),
    'gyro_noise_density': _spec('gyro_noise_density', float, 0.0, 'rad/s/sqrt(Hz)', 0.0, 10.0),
    'gyro_bias_random_walk': _spec('gyro_bias_random_walk', float, 0.0, 'rad/s^2/sqrt(Hz)',
                                   0.0, 10.0),
    'gyro_turn_on_bias_sigma': _spec('gyro_turn_on_bias_sigma', float, 0.0, 'rad/s', 0.0, 10.0),
    'accel_noise_density': _spec('accel_noise_density', float, 0.0, 'm/s^2/sqrt(Hz)',
                                 0.0, 1000.0),
    'accel_bias_random_walk': _spec('accel_bias_random_walk', float, 0.0, 'm/s^3/sqrt(Hz)',
                                    0.0, 1000.0),
    'accel_turn_on_bias_sigma': _spec('accel_turn_on_bias_sigma', float, 0.0, 'm/s^2',
                                      0.0, 1000.0),
    'seed': _spec('seed', int, 0, '', 0, 2 ** 63 - 1),
    'gyro_range_rad_s': _spec('gyro_range_rad_s', float, 0.0, 'rad/s', 0.0, 1e4),
    'gyro_resolution_rad_s': _spec('gyro_resolution_rad_s', float, 0.0, 'rad/s', 0.0, 1e4),
    'accel_range_m_s2': _spec('accel_range_m_s2', float, 0.0, 'm/s^2', 0.0, 1e6),
    'accel_resolution_m_s2': _spec('accel_resolution_m_s2', float, 0.0, 'm/s^2', 0.0, 1e6),
    'latency_s': _spec('latency_s', float, 0.0, 's', 0.0, 10.0),
}
TOP_KEYS = ('fairing_station', 'flow', 'modes', 'sensors', 'buffet', 'engines', 'schedule')


def check_section(data: Any, where: str, keys: Mapping[str, Any]) -> dict:
    """Check one mapping's keys and values against ``keys``; return the values, defaults in."""
    check_keys(data, where, keys)
    out = {}
    for key, spec in keys.items():
        if spec is None:
            continue
        if key not in data:
            if spec.default is None:
                raise ParameterError(f'{where}: {key} is required')
            out[key] = spec.default
            continue
        try:
            out[key] = spec.check(data[key])
        except ParameterError as err:
            raise ParameterError(f'{where}.{err}') from None
    return out


LOAD_LIMIT = 1e15   # |N m| or |N| per unit q: beyond any structure, below overflow


def _stations(data: Any, where: str, limit: float = 1e6) -> dict[str, float]:
    if not isinstance(data, Mapping) or not data:
        raise ParameterError(f'{where}: expected a mapping of station: value, got {brief(data)}')
    spec = _spec('value', float, None, '', -limit, limit)
    out = {}
    for station, value in data.items():
        try:
            out[str(station)] = spec.check(value)
        except ParameterError as err:
            raise ParameterError(f'{where}.{station}: {str(err).partition(": ")[2] or err}'
                                 ) from None
    return out


# Far beyond any real vehicle (a launcher model has tens of stations and modes); a file beyond
# them is refused in one line before the work it would cost (a 10 MB file of 300k stations
# took 43 s and 1 GB to read).
MAX_STATIONS = 1000        # per shape or slope table
MAX_MODES = 100
MAX_SENSORS = 100
MAX_ENGINES = 20
MAX_TABLE_VALUES = 100_000  # shape and slope values of all modes together
# YAML values a vehicle file within these limits holds at most (a key and a value per table
# entry, and the rest of the file), the bound its parser stops at
MAX_VEHICLE_NODES = 2 * MAX_TABLE_VALUES + 50 * (MAX_MODES + MAX_SENSORS + MAX_ENGINES) + 1000
LIMITS_TEXT = (f'a vehicle has at most {MAX_STATIONS} stations, {MAX_MODES} modes, '
               f'{MAX_SENSORS} sensors, {MAX_ENGINES} engines and {MAX_TABLE_VALUES} shape '
               'and slope values in all')


def _check_sizes(data: Mapping, source: str) -> None:
    """Refuse a vehicle mapping beyond the limits above, before anything is built."""
    for key, limit in (('modes', MAX_MODES), ('sensors', MAX_SENSORS),
                       ('engines', MAX_ENGINES)):
        items = data.get(key)
        if isinstance(items, (list, tuple)) and len(items) > limit:
            raise ParameterError(f'{source}: {len(items)} {key}; {LIMITS_TEXT}')
    total = 0
    for k, mode in enumerate(data.get('modes') or ()):
        for table in ('shape', 'slope'):
            values = mode.get(table) if isinstance(mode, Mapping) else None
            if isinstance(values, Mapping):
                if len(values) > MAX_STATIONS:
                    raise ParameterError(f'{source}: modes[{k}].{table} has {len(values)} '
                                         f'stations; {LIMITS_TEXT}')
                total += len(values)
    if total > MAX_TABLE_VALUES:
        raise ParameterError(f'{source}: {total} shape and slope values; {LIMITS_TEXT}')


def vehicle_from_mapping(data: Any, source: str = 'vehicle') -> Vehicle:
    """
    Validate a vehicle file's mapping (docs/vehicle_file.md's key names) and return the Vehicle.

    Sizes are bounded first (:data:`MAX_STATIONS`, :data:`MAX_MODES`, :data:`MAX_SENSORS`,
    :data:`MAX_ENGINES`, :data:`MAX_TABLE_VALUES`).
    """
    from .buffet import BuffetSpec
    from .engines import engines_from_data
    check_keys(data, source, TOP_KEYS)
    _check_sizes(data, source)
    for key in ('fairing_station', 'flow', 'modes'):
        if key not in data:
            raise ParameterError(f'{source}: {key} is required')
    fairing = data['fairing_station']
    if not isinstance(fairing, str) or not fairing:
        raise ParameterError(f'{source}: fairing_station must be a station name, '
                             f'got {brief(fairing)}')
    flow = check_section(data['flow'], f'{source}: flow', FLOW_KEYS)
    modes_data = data['modes']
    if not isinstance(modes_data, list) or not modes_data:
        raise ParameterError(f'{source}: modes must be a non-empty list')
    sensors_data = data.get('sensors') or []
    if not isinstance(sensors_data, list):
        raise ParameterError(f'{source}: sensors must be a list')
    sensors = []
    for k, item in enumerate(sensors_data):
        values = check_section(item, f'{source}: sensors[{k}]', SENSOR_KEYS)
        check_sensor_name(values['name'], f'{source}: sensors[{k}].name')
        if values['plane'] not in PLANES:
            raise ParameterError(f'{source}: sensors[{k}].plane = {brief(values["plane"])} '
                                 'is not one '
                                 f'of {", ".join(PLANES)}')
        values['frame_id'] = values['frame_id'] or values['name']
        try:
            sensors.append(Sensor(**values))
        except ParameterError as err:
            raise ParameterError(f'{source}: sensors[{k}]: {err}') from None
    names = [s.name for s in sensors]
    if len(set(names)) != len(names):
        raise ParameterError(f'{source}: sensor names must be unique, got {names}')
    modes = []
    needed = {fairing, *names}
    for k, item in enumerate(modes_data):
        where = f'{source}: modes[{k}]'
        values = check_section(item, where, MODE_KEYS)
        check_name(values['name'], f'{where}.name')
        for key in ('shape', 'slope'):
            if key not in item:
                raise ParameterError(f'{where}: {key} is required')
            values[key] = _stations(item[key], f'{where}.{key}')
        for station in sorted(needed):
            if station not in values['shape']:
                raise ParameterError(f'{where}.shape has no value at station {brief(station)}')
            if station in names and station not in values['slope']:
                raise ParameterError(f'{where}.slope has no value at sensor station '
                                     f'{brief(station)}')
        for key in ('moment', 'shear'):
            if key in item:
                values[key] = _stations(item[key], f'{where}.{key}', LOAD_LIMIT)
                for station in values[key]:
                    check_name(station, f'{where}.{key}: load station')
                    known = values['shape']
                    if station not in known:
                        raise ParameterError(
                            f'{where}.{key}: unknown station {brief(station)} (not in the '
                            f"mode's shape); {did_you_mean(station, known)}stations: "
                            f'{", ".join(known)}')
        modes.append(Mode(**values))
    _check_load_stations(modes, source)
    mode_names = [m.name for m in modes]
    if len(set(mode_names)) != len(mode_names):
        raise ParameterError(f'{source}: mode names must be unique, got {mode_names}')
    engines = engines_from_data(data.get('engines'), source, modes)
    schedule = None
    if data.get('schedule') is not None:
        from .schedule import schedule_from_mapping
        schedule = schedule_from_mapping(data['schedule'], modes, engines,
                                         f'{source}: schedule')
    vehicle = Vehicle(fairing, flow['force_n'], flow['critical_deflection_m'],
                      flow['flow_lag_s'], flow['hysteresis_m'], tuple(modes), tuple(sensors),
                      source=source, engines=engines, schedule=schedule,
                      reference_dynamic_pressure_pa=flow['reference_dynamic_pressure_pa'])
    if vehicle.static_deflection_m <= 0.0:
        raise ParameterError(f'{source}: no mode moves the fairing station {brief(fairing)} '
                             '(all shape values there are 0)')
    buffet = data.get('buffet')
    if buffet:
        spec = BuffetSpec.from_mapping(buffet, f'{source}: buffet')
        vehicle = dataclasses.replace(vehicle, buffet=spec if spec.enabled else None)
    return vehicle


def _check_load_stations(modes: list[Mode], source: str) -> None:
    """
    Refuse load coefficients that do not make a load; order every mode's tables alike.

    Each load station needs a moment and a shear coefficient in every mode (0 where a mode
    carries none), so the sum is over all of them.
    """
    stations = list(dict.fromkeys(st for m in modes for table in (m.moment, m.shear)
                                  for st in table))
    for station in stations:
        for k, mode in enumerate(modes):
            for key in ('moment', 'shear'):
                if station not in getattr(mode, key):
                    raise ParameterError(
                        f'{source}: modes[{k}].{key} has no value at load station '
                        f'{station!r}: a load station needs moment and shear in every mode '
                        '(0 where a mode carries none)')
    for mode in modes:   # one order for every table: the first mode's
        object.__setattr__(mode, 'moment', {st: mode.moment[st] for st in stations})
        object.__setattr__(mode, 'shear', {st: mode.shear[st] for st in stations})


def set_dotted(data: Mapping, path: str, value: Any) -> dict:
    """
    Return a copy of a vehicle mapping with the dotted ``path`` set to ``value``.

    Paths: ``modes.0.frequency_hz``, ``modes.bending_1.damping_ratio``, ``flow.flow_lag_s``,
    ``modes.0.shape.fairing``, ``engines.main.thrust_n``, ``engines.main.actuator.frequency_hz``,
    ``sensors.imu_fwd.gyro_noise_density``, ``schedule.update_rate_hz``. Every path must name a
    value that exists: a key of the mapping, or a key the file may leave at its default (a
    mode's ``initial_velocity``); a station a mode does not have (``modes.0.shape.new_station``),
    an unknown key or a section is refused, so that a dispersion never disperses nothing. A
    schedule column (``schedule.modes.bending_1.frequency_hz``: one value per row) is no single
    value either: refused, pointing to a sweep's ``{scale: ...}`` (sweep/spec.py), and
    ``schedule.time_s`` to the parameter ``flight_time_offset_s``.
    """
    import copy
    out = copy.deepcopy(dict(data))
    node: Any = out
    parts = path.split('.')
    for k, part in enumerate(parts[:-1]):
        if isinstance(node, list):
            match = [m for m in node if isinstance(m, Mapping) and m.get('name') == part]
            if part.isdigit() and int(part) < len(node):
                node = node[int(part)]
            elif match:
                node = match[0]
            else:
                raise ParameterError(f'vehicle path {brief(path)}: no item {brief(part)}')
        elif isinstance(node, Mapping) and part in node:
            node = node[part]
        else:
            raise ParameterError(f'vehicle path {brief(path)}: no key {".".join(parts[:k + 1])!r}')
    if not isinstance(node, dict):
        raise ParameterError(f'vehicle path {brief(path)} does not name a value')
    key = parts[-1]
    if key not in node and key not in _defaulted_keys(parts):
        known = sorted(set(node) | _defaulted_keys(parts))
        raise ParameterError(f'vehicle path {brief(path)}: unknown key {brief(key)} there; '
                             f'{did_you_mean(key, known)}known: {", ".join(map(str, known))}')
    if isinstance(node.get(key), list) and parts[0] == 'schedule':
        if parts == ['schedule', 'time_s']:
            raise ParameterError(f"vehicle path {brief(path)}: the rows' flight times are no "
                                 'value to set (shift the flight time with the parameter '
                                 'flight_time_offset_s)')
        raise ParameterError(f'vehicle path {brief(path)} is a schedule column (one value per '
                             'row), not a value: a sweep scales it as a whole, '
                             f'{path}: {{scale: <distribution>}}')
    if isinstance(node.get(key), (Mapping, list)):
        raise ParameterError(f'vehicle path {brief(path)} names a section, not a value')
    node[key] = value
    return out


#: the sections whose values a dotted path (a sweep dispersion, ``set_dotted``) may name
VALUE_SECTIONS = ('flow', 'modes', 'sensors', 'engines', 'schedule')


def section_keys(parts: list[str]) -> Mapping[str, Any]:
    """
    Return the key table of the section a dotted path's last part is a key of ({}: none).

    ``flow.<key>``, ``modes|sensors|engines.<i|name>.<key>``,
    ``engines.<i|name>.actuator.<key>`` and ``schedule.<key>`` (its one value,
    ``update_rate_hz``); a mode's ``shape``/``slope`` stations and a schedule's columns have no
    table.
    """
    from .engines import ACTUATOR_KEYS, ENGINE_KEYS
    if parts[0] == 'engines' and len(parts) == 4 and parts[2] == 'actuator':
        return ACTUATOR_KEYS
    return {('flow', 2): FLOW_KEYS, ('modes', 3): MODE_KEYS, ('sensors', 3): SENSOR_KEYS,
            ('engines', 3): ENGINE_KEYS, ('schedule', 2): _schedule_keys()}.get(
                (parts[0], len(parts)), {})


def _schedule_keys() -> dict[str, Any]:
    """Return the ``schedule:`` keys: ``update_rate_hz`` a value, the rest columns (None)."""
    from .schedule import DEFAULT_UPDATE_RATE_HZ, UPDATE_RATE_RANGE
    return {'time_s': None, 'modes': None, 'engines': None,
            'update_rate_hz': _spec('update_rate_hz', float, DEFAULT_UPDATE_RATE_HZ, 'Hz',
                                    *UPDATE_RATE_RANGE)}


def _defaulted_keys(parts: list[str]) -> set[str]:
    """Keys a vehicle file may leave out at the section a path ends in (they have defaults)."""
    return {k for k, spec in section_keys(parts).items()
            if spec is not None and spec.default is not None}


def dominant_parameters(params, vehicle: Vehicle | None):
    """
    Return the parameters of the normalized single mode that stands for ``vehicle``.

    Eqs. 23-49 are for one mode.

    The multiple-scales results are single-mode (docs/model.md section 7): a vehicle of several
    modes is reported through its dominant mode (largest static participation at the
    fairing) with the flow's normalized z_cr = y_cr / y_s and the initial fairing deflection
    over y_s. Without a vehicle (or for the normalized mode) the parameters themselves.
    """
    if vehicle is None or vehicle.normalized:
        return params
    from .params import make_parameters
    mode = vehicle.modes[vehicle.dominant_mode]
    phi = vehicle.fairing_shape
    y_s = vehicle.static_deflection_m
    return make_parameters({
        'frequency_hz': mode.frequency_hz, 'damping_ratio': mode.damping_ratio,
        'flow_lag_s': vehicle.flow_lag_s,
        'critical_deflection': min(vehicle.critical_deflection, 100.0),
        'hysteresis': min(vehicle.hysteresis, 100.0),
        'initial_displacement': sum(p * m.initial_displacement
                                    for p, m in zip(phi, vehicle.modes)) / y_s,
        'initial_velocity': sum(p * m.initial_velocity for p, m in zip(phi, vehicle.modes)) / y_s,
    }, base=params)
