# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Flight profiles: Mach and angle of attack against time.

A flight is arrays of time, Mach and angle of attack (radians, REP 103), and optionally gimbal
commands (rad) per engine at their own times (docs/model.md sec. 10); reading one from a CSV or a
bag is :mod:`lv_aeroelastic.storage.flights`. Samples and commands hold until the next one
(zero-order hold), as a receiving node would see them. A constant-acceleration pass: with
c = 1000 ft/s at 1 g the 0.1 Mach regime lasts about 3 s (Eq. 48).
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
import math

import numpy as np

from .flow_state import check_inputs
from ..errors import FlightError, InputError


@dataclasses.dataclass
class Flight:
    """
    Input samples: times in seconds from the flight origin, Mach, angle of attack (rad).

    ``commands`` maps an engine name to its gimbal commands (rad), held from the matching
    ``command_time_s`` (default: the rows' ``time_s``, as a CSV's ``gimbal_<engine>_rad``
    columns are). ``command_stamp_ns``: the header stamps of recorded commands (a bag's,
    e.g. the lockstep frame each one answers), which ``simulate --out`` records again; None:
    each command is stamped with its time. ``always_active``: a run in the regime throughout,
    without Mach and angle-of-attack samples (a node's ``flight:=none`` recording, whose gimbal
    commands still replay); ``time_s`` may then be empty.
    """

    time_s: np.ndarray
    mach: np.ndarray
    aoa_rad: np.ndarray
    origin_ns: int = 0
    source: str = ''
    commands: dict = dataclasses.field(default_factory=dict)
    command_time_s: np.ndarray | None = None
    command_stamp_ns: np.ndarray | None = None
    always_active: bool = False
    altitude_m: np.ndarray | None = None            # per sample, docs/model.md 11
    dynamic_pressure_pa: np.ndarray | None = None   # per sample; wins over altitude_m

    def __post_init__(self):
        self.time_s = np.asarray(self.time_s, dtype=float)
        self.mach = np.asarray(self.mach, dtype=float)
        self.aoa_rad = np.asarray(self.aoa_rad, dtype=float)
        if not (self.time_s.shape == self.mach.shape == self.aoa_rad.shape):
            raise FlightError(f'{self.source}: columns of different lengths')
        if self.time_s.size == 0 and not self.always_active:
            raise FlightError(f'{self.source}: no samples')
        if np.any(np.diff(self.time_s) < 0.0):
            raise FlightError(f'{self.source}: time goes backwards')
        for i in range(self.time_s.size):
            if not math.isfinite(self.time_s[i]):
                raise FlightError(f'{self.source}: sample {i + 1}: time is not finite')
            try:
                check_inputs(float(self.mach[i]), float(self.aoa_rad[i]))
            except InputError as err:
                raise FlightError(f'{self.source}: sample {i + 1} (t={self.time_s[i]:g} s): '
                                  f'{err}') from None
        self._check_commands()
        self._check_atmosphere()

    def _check_atmosphere(self) -> None:
        """
        Refuse an altitude outside the atmosphere or a negative qbar, naming the sample.

        NaN is "no value yet" (a bag's topic that starts later); a CSV never holds one.
        """
        from .atmosphere import check_altitude, check_dynamic_pressure
        for name, check in (('altitude_m', check_altitude),
                            ('dynamic_pressure_pa', check_dynamic_pressure)):
            values = getattr(self, name)
            if values is None:
                continue
            values = np.asarray(values, dtype=float)
            setattr(self, name, values)
            if values.shape != self.time_s.shape:
                raise FlightError(f'{self.source}: {name} has {values.size} values for '
                                  f'{self.time_s.size} samples')
            for i, value in enumerate(values.tolist()):
                if math.isnan(value):
                    continue   # before the column's first value (a bag): no input yet
                try:
                    check(value)
                except InputError as err:
                    raise FlightError(f'{self.source}: sample {i + 1} (t={self.time_s[i]:g} s): '
                                      f'{name}: {err}') from None

    @property
    def dynamic_pressure(self) -> np.ndarray | None:
        """Return qbar per sample (Pa): given, else from Mach and altitude; None without."""
        from .atmosphere import dynamic_pressure_column
        return dynamic_pressure_column(self.mach, self.altitude_m, self.dynamic_pressure_pa)

    def _check_commands(self) -> None:
        """Refuse command columns of the wrong length, out of order or not finite."""
        self.commands = {str(k): np.asarray(v, dtype=float) for k, v in self.commands.items()}
        if self.command_time_s is not None:
            self.command_time_s = np.asarray(self.command_time_s, dtype=float)
            times = self.command_time_s
            if not np.isfinite(times).all():
                raise FlightError(f'{self.source}: a gimbal command time is not finite')
            if np.any(np.diff(times) < 0.0):
                raise FlightError(f'{self.source}: gimbal command time goes backwards')
        size = self.command_times.size
        if self.command_stamp_ns is not None:
            self.command_stamp_ns = np.asarray(self.command_stamp_ns, dtype=np.int64)
            if self.command_stamp_ns.shape != (size,):
                raise FlightError(f'{self.source}: {self.command_stamp_ns.size} command stamps '
                                  f'for {size} command times')
        for name, values in self.commands.items():
            if values.shape != (size,):
                raise FlightError(f'{self.source}: gimbal_{name}_rad has {values.size} values '
                                  f'for {size} command times')
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                k = int(bad[0])
                raise FlightError(f'{self.source}: gimbal_{name}_rad at t='
                                  f'{self.command_times[k]:g} s is not finite')

    @property
    def command_times(self) -> np.ndarray:
        """Return the times of the gimbal commands (s from the flight origin)."""
        return self.time_s if self.command_time_s is None else self.command_time_s

    @property
    def duration(self) -> float:
        """
        Time of the flight's last input: its last Mach/AoA sample or gimbal command, if later.

        What ``simulate --flight`` runs without ``--duration``: a recorded closed loop whose
        commands go on after the last Mach sample (a node playing a short flight file, which
        holds its last row) is replayed to its last command, not cut at that row. Each input
        holds after its last value; the node playing a flight (parameter ``flight``) holds
        them too and runs until ``duration_s`` (0: until stopped).
        """
        last = float(self.time_s[-1]) if self.time_s.size else 0.0
        times = self.command_times
        return max(last, float(times[-1])) if self.commands and times.size else last


def constant_acceleration_pass(mach_start: float = 0.78, mach_end: float = 1.04,
                               acceleration_mps2: float = 9.80665,
                               speed_of_sound_mps: float = 304.8, aoa_deg: float = 0.5,
                               rate_hz: float = 50.0) -> Flight:
    """Mach rising at ``a / c`` per second (Eq. 48) at a constant small angle of attack."""
    mach_rate = acceleration_mps2 / speed_of_sound_mps
    duration = (mach_end - mach_start) / mach_rate
    t = np.arange(0.0, duration + 0.5 / rate_hz, 1.0 / rate_hz)
    return Flight(t, mach_start + mach_rate * t, np.full(t.size, math.radians(aoa_deg)),
                  source='constant acceleration pass')


def merge_topics(mach: list[tuple[int, float]], aoa: list[tuple[int, float]],
                 source: str, origin_ns: int | None = None,
                 held: Mapping[str, list[tuple[int, float]]] | None = None) -> Flight:
    """
    Zero-order-hold merge of (log time ns, value) streams into one flight.

    The flight starts at the first Mach sample; angle of attack is 0 until its first sample.
    ``held`` maps a Flight column (``altitude_m``, ``dynamic_pressure_pa``) to its stream:
    each of its samples is a row too (where it changes the run, as live), NaN before its first.
    """
    if not mach:
        raise FlightError(f'{source}: no Mach samples')
    held = {name: stream for name, stream in (held or {}).items() if stream}
    names = list(held)
    events = sorted([(t, 0, v) for t, v in mach] + [(t, 1, v) for t, v in aoa]
                    + [(t, 2 + k, v) for k, name in enumerate(names) for t, v in held[name]])
    first = mach[0][0] if origin_ns is None else origin_ns
    current = [math.nan, 0.0] + [math.nan] * len(names)
    times, rows = [], []
    for t, kind, value in events:
        current[kind] = value
        if math.isnan(current[0]):
            continue
        if times and times[-1] == t:
            rows[-1] = list(current)
        else:
            times.append(t)
            rows.append(list(current))
    origin = min(first, times[0])
    columns = np.array(rows, dtype=float).reshape(len(rows), 2 + len(names))
    extra = {name: columns[:, 2 + k] for k, name in enumerate(names)}
    return Flight((np.array(times, dtype=np.int64) - origin) * 1e-9, columns[:, 0],
                  columns[:, 1], origin_ns=origin, source=source, **extra)
