# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Every parameter of lv_aeroelastic, described once.

The ROS node declares its parameters from :data:`SPECS`, the offline command line parses
``--set KEY=VALUE`` with it and YAML files are validated against it, so a parameter's name,
unit, default and range exist in exactly one place.

Symbols follow the paper: f (``frequency_hz``), zeta (``damping_ratio``), dt (``flow_lag_s``),
z_cr (``critical_deflection``), Eq. (1) and Fig. 2.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import yaml

from ..errors import brief, did_you_mean, ParameterError


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """
    Description of one parameter.

    ``group`` is ``model`` for what the physics core reads, ``node`` for what only the
    ROS adapter reads (transport, recording). ``live`` tells whether a running node accepts
    a change without restarting.
    """

    name: str
    value_type: type
    default: Any
    unit: str
    doc: str
    minimum: float | None = None
    maximum: float | None = None
    group: str = 'model'
    live: bool = True
    choices: tuple[str, ...] = ()

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        if self.value_type is tuple:
            return self._check_array(value)
        if self.value_type is str:
            if not isinstance(value, str):
                raise ParameterError(f'{self.name}: expected a string, got {brief(value)}'
                                     + quote_hint(value))
            if self.choices and value not in self.choices:
                raise ParameterError(f'{self.name} = {brief(value)} is not one of '
                                     f'{", ".join(self.choices)}')
            return value
        if self.value_type is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ('true', 'false'):
                return value.lower() == 'true'
            raise ParameterError(f'{self.name}: expected true or false, got {brief(value)}')
        if isinstance(value, bool):
            raise ParameterError(f'{self.name}: expected a number, got {brief(value)}')
        if self.value_type is int and isinstance(value, int):
            number = value  # exact: a 64-bit seed does not survive a trip through float
        elif self.value_type is int and isinstance(value, str) and value.strip().isdigit():
            number = int(value)
        else:
            number = self._number(value)
        if (self.minimum is not None and number < self.minimum) or (
                self.maximum is not None and number > self.maximum):
            raise ParameterError(
                f'{self.name} = {brief(value)} is outside the allowed range '
                f'[{self.minimum:g}, {self.maximum:g}] {self.unit}'.rstrip())
        return number

    def _number(self, value: Any):
        """Return a finite float (a whole one for an integer parameter), or raise."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f'{self.name}: expected a number, got {brief(value)}') from None
        if not math.isfinite(number):
            raise ParameterError(f'{self.name}: must be finite, got {brief(value)}')
        if self.value_type is int:
            if number != int(number):
                raise ParameterError(f'{self.name}: expected an integer, got {brief(value)}')
            number = int(number)
        return number

    def _check_array(self, value: Any) -> tuple[float, ...]:
        """Check a double array: every element a finite number within the range."""
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            raise ParameterError(f'{self.name}: expected a list of numbers, got {brief(value)}')
        element = dataclasses.replace(self, value_type=float)
        out = []
        for i, item in enumerate(value):
            try:
                out.append(element.check(item))
            except ParameterError as err:
                raise ParameterError(f'{self.name}[{i}]: {err}') from None
        return tuple(out)

    @property
    def range_text(self) -> str:
        """Human-readable allowed range."""
        if self.minimum is None:
            return ''
        return f'[{self.minimum:g}, {self.maximum:g}] {self.unit}'.rstrip()


SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('frequency_hz', float, 2.0, 'Hz', 'bending mode natural frequency f, Eq. (1)',
              0.01, 100.0),
    ParamSpec('damping_ratio', float, 0.01, '', 'structural damping ratio zeta, Eq. (1)',
              1e-4, 0.99),
    ParamSpec('flow_lag_s', float, 0.01, 's', 'time dt a flow-state change takes (force lag)',
              1e-5, 1.0),
    ParamSpec('critical_deflection', float, 0.5, '',
              'normalized deflection z_cr at which the flow state changes (Fig. 2)', 0.0, 100.0),
    ParamSpec('hysteresis', float, 0.0, '',
              "extra return travel h before a changed side reverts (0 = the paper's model)",
              0.0, 100.0),
    ParamSpec('initial_displacement', float, 1.0, '', 'initial normalized displacement z_ic',
              -1000.0, 1000.0, live=False),
    ParamSpec('initial_velocity', float, 0.0, '1/s', 'initial normalized velocity dz/dt',
              -1e5, 1e5, live=False),
    ParamSpec('mach_min', float, 0.85, '', 'lower Mach edge of the flow-alternation regime',
              0.0, 5.0),
    ParamSpec('mach_max', float, 0.95, '', 'upper Mach edge of the flow-alternation regime',
              0.0, 5.0),
    ParamSpec('mach_hysteresis', float, 0.005, '',
              'Mach band outside the edges before the regime is left', 0.0, 0.5),
    ParamSpec('aoa_max_deg', float, 4.0, 'deg',
              'largest |angle of attack| of the flow-alternation regime', 0.0, 90.0),
    ParamSpec('aoa_hysteresis_deg', float, 0.1, 'deg',
              'angle-of-attack band beyond aoa_max_deg before the regime is left', 0.0, 10.0),
    ParamSpec('aoa_per_unit_z_deg', float, 0.0, 'deg',
              'nose rotation per unit z that biases the thresholds (0 = no bias)', 0.0, 90.0),
    ParamSpec('rate_hz', float, 1000.0, 'Hz', 'output (publish, sample) rate', 1.0, 10000.0),
    ParamSpec('input_timeout_s', float, 0.5, 's',
              'Mach older than this leaves the regime (stale input)', 0.01, 3600.0,
              group='node'),
    ParamSpec('record_path', str, '', '',
              'bag folder to record to (empty: no recording)', group='node', live=False),
    ParamSpec('sensor_qos', bool, True, '',
              'best-effort sensor-data QoS for inputs (false: reliable)', group='node',
              live=False),
    ParamSpec('frame_id', str, 'bending_mode', '', 'frame_id of the stamped outputs',
              group='node'),
    # a vehicle file: modes in physical units, sensor stations (docs/model.md section 7)
    ParamSpec('vehicle', str, '', '',
              'vehicle YAML file (empty: the normalized single mode of the parameters above)',
              live=False),
    # buffet (docs/model.md section 8); normalized runs: force in units of F0, PSD in 1/Hz
    ParamSpec('buffet_seed', int, 0, '', 'seed of the buffet force', 0, 2 ** 63 - 1,
              live=False),
    ParamSpec('buffet_rate_hz', float, 200.0, 'Hz',
              'samples per second of the buffet force (linear between them)', 1.0, 10000.0,
              live=False),
    ParamSpec('buffet_psd_frequency_hz', tuple, (), 'Hz',
              'frequencies of the one-sided buffet PSD table (increasing)', 1e-6, 1e5,
              live=False),
    ParamSpec('buffet_psd', tuple, (), '1/Hz',
              'one-sided buffet force PSD at those frequencies (empty: no buffet)', 0.0, 1e12,
              live=False),
    ParamSpec('buffet_mach', tuple, (), '', 'Mach numbers of the buffet RMS scale table',
              0.0, 50.0, live=False),
    ParamSpec('buffet_rms_scale', tuple, (), '',
              'buffet RMS scale at those Mach numbers (linear, held at the ends)', 0.0, 1e6,
              live=False),
    # the paper's alternate approach: constant aerodynamic damping and stiffness (Eqs. 39-40)
    ParamSpec('model', str, 'nonlinear', '',
              'nonlinear: flow-state force (Fig. 2); linearized: Eqs. 39-40 in the regime',
              choices=('nonlinear', 'linearized')),
    ParamSpec('linearized_amplitude', float, 0.0, '',
              'amplitude r of Eqs. 39-40 for the linearized model (0: the limit cycle, Eq. 30)',
              0.0, 1000.0),
    # faults, for testing flight software (live)
    ParamSpec('fault_flow_state', str, 'none', '',
              'none; frozen: the sides keep their state; off: no flow-state force',
              choices=('none', 'frozen', 'off')),
    ParamSpec('fault_frequency_scale', float, 1.0, '',
              'every mode frequency times this factor (a model error)', 0.25, 4.0),
    ParamSpec('managed', bool, False, '',
              'run as a lifecycle node (configure, activate, deactivate, cleanup)',
              group='node', live=False),
    # closing the loop (docs/model.md section 10): the node's own flight, lockstep frames
    ParamSpec('flight', str, '', '',
              "'' = mach and angle_of_attack from their topics; default = the embedded pass; "
              'a CSV or bag path; none = always in the regime. The node plays its Mach and '
              'angle of attack on its clock, holding the last (gimbal commands come from '
              'gimbal_command; duration_s ends the run)',
              group='node', live=False),
    ParamSpec('duration_s', float, 0.0, 's',
              'simulated seconds after which the node ends, closing its recording (0: never)',
              0.0, 1e7, group='node', live=False),
    ParamSpec('lockstep', bool, False, '',
              'own time and /clock; integrate each frame once a gimbal_command stamped in '
              'it arrives (needs flight)', group='node', live=False),
    ParamSpec('lockstep_rate_hz', float, 400.0, 'Hz', 'lockstep frames per simulated second',
              1.0, 10000.0, group='node', live=False),
    ParamSpec('lockstep_timeout_s', float, 1.0, 's',
              'wall seconds a frame waits for its answer before a warning and a re-offer '
              'of its /clock and IMU readings (again at each further timeout)',
              0.001, 3600.0, group='node'),
    # live view (docs/live_view.md): a Foxglove WebSocket server in the node
    ParamSpec('foxglove_port', int, 0, '',
              'Foxglove WebSocket live view port (0: off)', 0, 65535, group='node',
              live=False),
    ParamSpec('foxglove_host', str, '127.0.0.1', '',
              'address the Foxglove live view listens on', group='node', live=False),
    ParamSpec('foxglove_rate_hz', float, 100.0, 'Hz',
              'most messages per second the live view serves per topic (0: every one; '
              'the bag keeps them all)', 0.0, 10000.0, group='node', live=False),
    # the engines' thrust (docs/model.md section 10), live: last, so that the seeded draws of
    # test/test_ranges.py over the parameters before it stay the same sets
    ParamSpec('thrust_scale', float, 1.0, '',
              "every engine's thrust_n times this factor (throttling), from the next segment",
              0.0, 2.0),
    # a whole ascent (docs/model.md 11): flight time = t + this, for the vehicle's schedule
    ParamSpec('flight_time_offset_s', float, 0.0, 's',
              'flight time at the start of the run (flight time = t + this; 0: lift-off)',
              -1e6, 1e6, live=False),
)

SPEC_BY_NAME: dict[str, ParamSpec] = {spec.name: spec for spec in SPECS}

Parameters = dataclasses.make_dataclass(
    'Parameters', [(s.name, s.value_type, dataclasses.field(default=s.default)) for s in SPECS],
    frozen=True, namespace={'__doc__': 'One validated set of every parameter (see SPECS).'})
Parameters.__module__ = __name__  # picklable: sweep workers and Dask receive parameter sets


def check_keys(data: Any, where: str, known) -> Mapping:
    """
    Refuse a section that is not a mapping or has unknown keys, naming them.

    The one check of every mapping a user writes: vehicle files, buffet sections, sweep specs.
    """
    if not isinstance(data, Mapping):
        raise ParameterError(f'{where}: expected a mapping of {", ".join(known)}, '
                             f'got {brief(data)}')
    unknown = [k for k in data if k not in known]
    if unknown:
        raise ParameterError(f'{where}: unknown key {brief(unknown[0])}; '
                             f'{did_you_mean(unknown[0], known)}known: {", ".join(known)}')
    return data


def check_table(x_name: str, x: tuple, y_name: str, y: tuple) -> None:
    """Refuse a table whose columns differ in length or whose abscissae do not increase."""
    if len(x) != len(y):
        raise ParameterError(f'{x_name} has {len(x)} values but {y_name} has {len(y)}')
    if any(b <= a for a, b in zip(x, x[1:])):
        raise ParameterError(f'{x_name} must increase strictly, got {list(x)}')


def check_combination(values: Mapping[str, Any]) -> None:
    """Refuse combinations that each value alone cannot: bands must be bands, tables tables."""
    if values['mach_min'] >= values['mach_max']:
        raise ParameterError(
            f"mach_min = {values['mach_min']:g} must be below mach_max = {values['mach_max']:g}")
    check_table('buffet_psd_frequency_hz', values['buffet_psd_frequency_hz'],
                'buffet_psd', values['buffet_psd'])
    check_table('buffet_mach', values['buffet_mach'], 'buffet_rms_scale',
                values['buffet_rms_scale'])


def make_parameters(overrides: Mapping[str, Any] | None = None,
                    base: Any = None) -> Any:
    """Build a validated :class:`Parameters` from ``base`` (or the defaults) and overrides."""
    values = dataclasses.asdict(base) if base is not None else {
        s.name: s.default for s in SPECS}
    for name, value in (overrides or {}).items():
        spec = SPEC_BY_NAME.get(name)
        if spec is None:
            raise ParameterError(f'unknown parameter {brief(name)}; '
                                 f'{did_you_mean(name, SPEC_BY_NAME)}'
                                 f'known: {", ".join(SPEC_BY_NAME)}')
        values[name] = spec.check(value)
    check_combination(values)
    return Parameters(**values)


def quote_hint(value: Any) -> str:
    """
    Return the fix for a boolean given where text is expected ('' for anything else).

    YAML 1.1 (PyYAML, and ROS's params-file and ``-p`` parser) reads unquoted off, on, yes,
    no, true and false as booleans, so ``fault_flow_state: off`` is not the text 'off'.
    """
    if not isinstance(value, bool):
        return ''
    return ('; YAML reads unquoted off/on/yes/no/true/false as booleans: quote the text '
            '("off" in a YAML file, -p name:="\'off\'" on a ROS command line)')


def parse_assignments(items: list[str]) -> dict[str, Any]:
    """Parse ``KEY=VALUE`` strings of the command line (values as YAML scalars)."""
    result = {}
    for item in items:
        key, sep, text = item.partition('=')
        if not sep or not key:
            raise ParameterError(f'--set expects KEY=VALUE, got {brief(item)}')
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        spec = SPEC_BY_NAME.get(key.strip())
        if spec is not None and spec.value_type is str and not isinstance(value, str):
            # YAML 1.1 reads off, no, on as booleans: a string parameter keeps what was typed
            value = text.strip()
        result[key.strip()] = value
    return result
