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

from ..errors import ParameterError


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

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        if self.value_type is str:
            if not isinstance(value, str):
                raise ParameterError(f'{self.name}: expected a string, got {value!r}')
            return value
        if self.value_type is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ('true', 'false'):
                return value.lower() == 'true'
            raise ParameterError(f'{self.name}: expected true or false, got {value!r}')
        if isinstance(value, bool):
            raise ParameterError(f'{self.name}: expected a number, got {value!r}')
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f'{self.name}: expected a number, got {value!r}') from None
        if not math.isfinite(number):
            raise ParameterError(f'{self.name}: must be finite, got {value!r}')
        if self.value_type is int:
            if number != int(number):
                raise ParameterError(f'{self.name}: expected an integer, got {value!r}')
            number = int(number)
        if (self.minimum is not None and number < self.minimum) or (
                self.maximum is not None and number > self.maximum):
            raise ParameterError(
                f'{self.name} = {value!r} is outside the allowed range '
                f'[{self.minimum:g}, {self.maximum:g}] {self.unit}'.rstrip())
        return number

    @property
    def range_text(self) -> str:
        """Human-readable allowed range."""
        if self.minimum is None:
            return ''
        return f'[{self.minimum:g}, {self.maximum:g}] {self.unit}'.rstrip()


SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('frequency_hz', float, 2.0, 'Hz', 'bending mode natural frequency f, Eq. (1)',
              0.01, 100.0),
    ParamSpec('damping_ratio', float, 0.01, '', 'structural damping ratio zeta, 0 < zeta < 1',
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
)

SPEC_BY_NAME: dict[str, ParamSpec] = {spec.name: spec for spec in SPECS}

Parameters = dataclasses.make_dataclass(
    'Parameters', [(s.name, s.value_type, dataclasses.field(default=s.default)) for s in SPECS],
    frozen=True, namespace={'__doc__': 'One validated set of every parameter (see SPECS).'})


def check_combination(values: Mapping[str, Any]) -> None:
    """Refuse combinations that each value alone cannot: the Mach band must be a band."""
    if values['mach_min'] >= values['mach_max']:
        raise ParameterError(
            f"mach_min = {values['mach_min']:g} must be below mach_max = {values['mach_max']:g}")


def make_parameters(overrides: Mapping[str, Any] | None = None,
                    base: Any = None) -> Any:
    """Build a validated :class:`Parameters` from ``base`` (or the defaults) and overrides."""
    values = dataclasses.asdict(base) if base is not None else {
        s.name: s.default for s in SPECS}
    for name, value in (overrides or {}).items():
        spec = SPEC_BY_NAME.get(name)
        if spec is None:
            raise ParameterError(f'unknown parameter {name!r}; known: {", ".join(SPEC_BY_NAME)}')
        values[name] = spec.check(value)
    check_combination(values)
    return Parameters(**values)


def parse_assignments(items: list[str]) -> dict[str, Any]:
    """Parse ``KEY=VALUE`` strings of the command line (values as YAML scalars)."""
    result = {}
    for item in items:
        key, sep, text = item.partition('=')
        if not sep or not key:
            raise ParameterError(f'--set expects KEY=VALUE, got {item!r}')
        try:
            result[key.strip()] = yaml.safe_load(text)
        except yaml.YAMLError:
            result[key.strip()] = text
    return result
