# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Gimballed engines of a vehicle file (docs/model.md section 10): the ``engines:`` block.

Engine e sits at a gimbal station x_e (a station of every mode's shape and slope) with thrust
T_e, a gimballed part of mass m_e whose mass centre lies l_e aft of the pivot, and moment of
inertia I_e of that part about the pivot. Its generalized force on mode i is

    Q_ie = phi_i(x_e) (T_e delta_e + m_e l_e delta_e'') - phi_i'(x_e) I_e delta_e''

and its gimbal angle delta_e follows a second-order actuator with rate and position limits
(:mod:`lv_aeroelastic.core.actuator`). Every value is checked with its name, value and range
in one line, as the rest of the vehicle file is.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

from .params import ParamSpec
from .vehicle import check_name, check_section
from ..errors import brief, FlightError, ParameterError


def _spec(name, value_type, default, unit, low=None, high=None):
    return ParamSpec(name, value_type, default, unit, '', low, high)


ACTUATOR_KEYS = {
    'frequency_hz': _spec('frequency_hz', float, None, 'Hz', 0.1, 1000.0),
    'damping_ratio': _spec('damping_ratio', float, None, '', 0.01, 0.99),
    'rate_limit_deg_s': _spec('rate_limit_deg_s', float, None, 'deg/s', 1e-3, 1e4),
    'position_limit_deg': _spec('position_limit_deg', float, None, 'deg', 1e-3, 45.0),
}
ENGINE_KEYS = {
    'name': _spec('name', str, None, ''),
    'station': _spec('station', str, None, ''),
    'thrust_n': _spec('thrust_n', float, None, 'N', 0.0, 1e9),
    'mass_kg': _spec('mass_kg', float, 0.0, 'kg', 0.0, 1e6),
    'cg_offset_m': _spec('cg_offset_m', float, 0.0, 'm', 0.0, 100.0),
    'inertia_kg_m2': _spec('inertia_kg_m2', float, 0.0, 'kg m^2', 0.0, 1e8),
    'actuator': None,
}


@dataclasses.dataclass(frozen=True)
class ActuatorSpec:
    """
    A gimbal actuator: delta'' = w_a^2 (delta_c - delta) - 2 zeta_a w_a delta'.

    The command is clamped to +-position_limit, the rate held at +-rate_limit (docs/model.md 10).
    """

    frequency_hz: float
    damping_ratio: float
    rate_limit_deg_s: float
    position_limit_deg: float

    @property
    def omega(self) -> float:
        """w_a = 2 pi f_a (rad/s)."""
        return 2.0 * math.pi * self.frequency_hz

    @property
    def rate_limit(self) -> float:
        """Rate limit (rad/s)."""
        return math.radians(self.rate_limit_deg_s)

    @property
    def position_limit(self) -> float:
        """Command limit (rad)."""
        return math.radians(self.position_limit_deg)

    @property
    def pole(self) -> complex:
        """Upper pole -zeta w + i w sqrt(1 - zeta^2) of the unlimited actuator (1/s)."""
        z, w = self.damping_ratio, self.omega
        return complex(-z * w, w * math.sqrt(1.0 - z * z))


@dataclasses.dataclass(frozen=True)
class Engine:
    """One gimballed engine: station, thrust, the gimballed part, its actuator."""

    name: str
    station: str
    thrust_n: float
    mass_kg: float
    cg_offset_m: float
    inertia_kg_m2: float
    actuator: ActuatorSpec

    @property
    def mass_moment(self) -> float:
        """m_e l_e (kg m): the tail-wags-dog coefficient."""
        return self.mass_kg * self.cg_offset_m

    def thrust(self, thrust_scale: float = 1.0) -> float:
        """Thrust T_e (N): the file's ``thrust_n`` times the parameter ``thrust_scale``."""
        return self.thrust_n * thrust_scale

    @property
    def zero_frequency_hz(self) -> float:
        """Tail-wags-dog zero sqrt(T / (m l)) / (2 pi), inf without a swinging mass."""
        ml = self.mass_moment
        return math.sqrt(self.thrust_n / ml) / (2.0 * math.pi) if ml > 0.0 else math.inf

    def modal_coefficients(self, modes: Sequence, thrust_scale: float = 1.0
                           ) -> tuple[list[float], list[float]]:
        """
        Per mode: (phi_i(x_e) T_e / M_i, (phi_i(x_e) m_e l_e - phi_i'(x_e) I_e) / M_i).

        The modal acceleration of mode i is then ``c_i delta + k_i delta''`` (docs/model.md 10);
        T_e is ``thrust_n`` times ``thrust_scale`` (the live parameter of that name).
        """
        return self.coefficients([m.shape[self.station] for m in modes],
                                 [m.slope[self.station] for m in modes],
                                 [m.generalized_mass_kg for m in modes], self.thrust(thrust_scale))

    def coefficients(self, shape: Sequence[float], slope: Sequence[float],
                     mass: Sequence[float], thrust: float) -> tuple[list[float], list[float]]:
        """:meth:`modal_coefficients` of phi_i(x_e), phi_i'(x_e), M_i and T_e given."""
        c = [sh * thrust / m for sh, m in zip(shape, mass)]
        k = [(sh * self.mass_moment - sl * self.inertia_kg_m2) / m
             for sh, sl, m in zip(shape, slope, mass)]
        return c, k


def engines_from_data(data: Any, source: str, modes: Sequence) -> tuple[Engine, ...]:
    """Validate a vehicle file's ``engines:`` list against its modes; return the engines."""
    if data is None:
        return ()
    if not isinstance(data, list):
        raise ParameterError(f'{source}: engines must be a list')
    engines = []
    for k, item in enumerate(data):
        where = f'{source}: engines[{k}]'
        values = check_section(item, where, ENGINE_KEYS)
        check_name(values['name'], f'{where}.name')  # the one rule of vehicle names
        if 'actuator' not in item:
            raise ParameterError(f'{where}: actuator is required')
        actuator = ActuatorSpec(**check_section(item['actuator'], f'{where}.actuator',
                                                ACTUATOR_KEYS))
        station = values['station']
        for i, mode in enumerate(modes):
            for table in ('shape', 'slope'):
                if station not in getattr(mode, table):
                    raise ParameterError(f'{where}.station = {brief(station)} is not a station of '
                                         f'modes[{i}].{table}')
        engines.append(Engine(actuator=actuator, **values))
    names = [e.name for e in engines]
    if len(set(names)) != len(names):
        raise ParameterError(f'{source}: engine names must be unique, got {names}')
    return tuple(engines)


def check_command_engines(names, engine_names: Sequence[str], source: str) -> None:
    """
    Refuse commands for an engine the vehicle does not have: one line, the first such name.

    The one check of a flight's (or a sweep spec's) gimbal commands against the vehicle, for
    simulate, the node and sweep alike.
    """
    unknown = [name for name in names if name not in engine_names]
    if unknown:
        raise FlightError(f'{source}: gimbal command for unknown engine {brief(unknown[0])}; '
                          f'engines: {", ".join(engine_names) or "none"}')


def degree_like_commands(commands, engines: Sequence, source: str) -> list[str]:
    """
    Return one warning line per command column that looks like degrees, not radians.

    Commands are radians (REP 103); a column in degrees is clamped silently to the position
    limit, so a value beyond pi/2 rad, or beyond ten times the engine's position limit (a
    5 deg limit: 0.87 rad, while 5 written in degrees is 57 times the limit), is told once.
    ``commands`` maps engine names to arrays (a ``time_s`` key is skipped).
    """
    import numpy as np
    limits = {e.name: e.actuator.position_limit for e in engines}
    lines = []
    for name, values in commands.items():
        if name == 'time_s' or len(values) == 0:
            continue
        peak = float(np.max(np.abs(np.asarray(values, dtype=float))))
        limit = limits.get(name, math.inf)
        bound = min(math.pi / 2, 10.0 * limit)
        if peak > bound:
            lines.append(f'{source}: gimbal command column {name} reaches {peak:g} rad '
                         f'({math.degrees(peak):.0f} deg), beyond {bound:.3g} rad: commands '
                         'are radians (is it in degrees?); clamped to the position limit '
                         f'{limit:.4g} rad')
    return lines
