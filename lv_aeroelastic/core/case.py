# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
One dispersion case, the scalar reference path (docs/model.md section 9).

A case is one pass through the transonic regime: validated parameters, a constant-acceleration
flight (Mach rising at ``a / c``, Eq. 48) and the time simulated after the regime exit. The
pass is run through :class:`~lv_aeroelastic.core.simulation.Simulation` exactly as the offline
tool runs a flight (inputs applied at their sample times, zero-order hold, the Mach /
angle-of-attack regime decided at each sample), and the answers come from the event solution
(the solver's peaks, z' = 0 events, and its state at the regime changes), never from output
samples, so they do not depend on any output rate.

Flight keys (all optional, defaults of
:func:`~lv_aeroelastic.core.flight.constant_acceleration_pass`): ``mach_start``, ``mach_end``,
``acceleration_g``, ``speed_of_sound_mps``, ``aoa_deg`` and ``duration_s``. Without
``duration_s`` the flight is ``constant_acceleration_pass(mach_start, mach_end,
acceleration_g * g0, speed_of_sound_mps, aoa_deg, rate_hz=50)``. With ``duration_s`` the
flight lasts that long instead (``mach_end`` is not used, ``acceleration_g`` may be 0 for a
constant Mach): the same samples ``numpy.arange(0, duration_s + 0.01, 0.02)``, the same Mach
``mach_start + (a / c) t``. A flight that starts inside the regime and holds it for its whole
duration is how Fig. 10's "0-4 s in the regime" is expressed.

``commands`` (optional): gimbal commands given in the flight (docs/model.md section 10), a mapping
``{time_s: [...], <engine>: [rad, ...]}`` (a flight CSV's ``time_s`` and
``gimbal_<engine>_rad`` columns; the sweep spec reads them from a file), each held from its
time (zero-order hold) and applied after the flight sample of the same time, as an offline run
applies a flight CSV's commands.

Answers (:data:`ANSWERS`; ``None`` where undefined):

* ``time_in_regime_s``: ``t_out - t_in`` (0 if the regime is never entered). A regime never
  left ends, for the answers, at the flight's last sample (its inputs hold after it).
* ``peak_in_regime``: max |z| over [t_in, t_out], from the peaks inside and |z(t_in)|,
  |z(t_out)|.
* ``amplitude_at_exit``: |z| at the latest peak at or before t_out (``hypot(z_ic, v_ic / w)``
  if there is none).
* ``peak_after_exit``: max |z| over (t_out, t_out + after_exit_s]: the peaks inside and the
  end value (Ref. 3: it can exceed the limit cycle).
* ``limit_cycle``: Eq. (30), ``None`` when z_cr > f dt / zeta (no limit cycle).
* ``peak_over_limit_cycle``: ``peak_in_regime / limit_cycle``.
* ``envelope_at_exit``: the multiple-scales envelope (Eq. 25; Eq. 32 for z_cr = 0) after
  ``time_in_regime_s`` from ``r_entry``, the simulated amplitude at t_in (|z| at the latest
  peak at or before t_in, else ``hypot(z_ic, v_ic / w)``).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Mapping

import numpy as np

from . import analytic
from .flight import constant_acceleration_pass, Flight
from .flow_state import Regime
from .simulation import load_columns, Output, Simulation
from .timegrid import grid_count
from ..errors import brief, FlightError, LvAeroelasticError, ParameterError

FLIGHT_RATE_HZ = 50.0
G0 = analytic.G0

ANSWERS = ('time_in_regime_s', 'peak_in_regime', 'amplitude_at_exit', 'peak_after_exit',
           'limit_cycle', 'peak_over_limit_cycle', 'envelope_at_exit')

# name: (default, minimum, maximum, unit); duration_s None = "until mach_end"
FLIGHT_KEYS: dict[str, tuple[Any, float, float, str]] = {
    'mach_start': (0.78, 0.0, 50.0, ''),
    'mach_end': (1.04, 0.0, 50.0, ''),
    'acceleration_g': (1.0, 0.0, 100.0, 'g'),
    'speed_of_sound_mps': (304.8, 1.0, 2000.0, 'm/s'),
    'aoa_deg': (0.5, -180.0, 180.0, 'deg'),
    'duration_s': (None, 0.0, 1e5, 's'),
}
AFTER_EXIT_MAX_S = 1e5


def _number(name: str, value: Any, low: float, high: float, unit: str,
            error=FlightError) -> float:
    """Return a finite float within [low, high], or raise ``error`` naming value and range."""
    if isinstance(value, bool):
        raise error(f'{name}: expected a number, got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(f'{name}: expected a number, got {value!r}') from None
    if not math.isfinite(number) or not low <= number <= high:
        raise error(f'{name} = {value!r} is outside the allowed range [{low:g}, {high:g}] '
                    f'{unit}'.rstrip())
    return number


def flight_spec(values: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Validate flight keys and fill the defaults; raise FlightError naming a bad key or value."""
    values = dict(values or {})
    commands = values.pop('commands', None)
    unknown = sorted(set(values) - set(FLIGHT_KEYS))
    if unknown:
        raise FlightError(f'unknown flight key {unknown[0]!r}; known: '
                          f'{", ".join(FLIGHT_KEYS)}, commands')
    spec = {}
    for name, (default, low, high, unit) in FLIGHT_KEYS.items():
        value = values.get(name, default)
        spec[name] = None if value is None else _number(
            f'flight.{name}', value, low, high, unit)
    if spec['duration_s'] is None:
        if spec['acceleration_g'] <= 0.0:
            raise FlightError(f"flight.acceleration_g = {spec['acceleration_g']:g} must be "
                              'positive (or give flight.duration_s for a constant Mach)')
        if spec['mach_end'] <= spec['mach_start']:
            raise FlightError(f"flight.mach_end = {spec['mach_end']:g} must be above "
                              f"flight.mach_start = {spec['mach_start']:g}")
    elif spec['duration_s'] <= 0.0:
        raise FlightError(f"flight.duration_s = {spec['duration_s']:g} must be positive")
    if commands is not None:
        spec['commands'] = check_commands(commands)
    return spec


_CHECKED: dict[int, dict] = {}    # tables validated here (a sweep's cases share one)


def _refuse_non_numbers(name, column) -> None:
    """
    Refuse a boolean or a text in a command column, with its row and key.

    ``np.asarray(..., dtype=float)`` would read true as 1 rad and "0.5" as 0.5 rad.
    """
    if isinstance(column, np.ndarray) and column.dtype.kind in 'fiu':
        return
    if not isinstance(column, (list, tuple)):
        return   # not a list: the caller's "expected a list of finite numbers"
    for row, item in enumerate(column):
        if isinstance(item, bool) or not isinstance(item, numbers.Real):
            raise FlightError(f'flight.commands.{str(name)[:100]}[{row}] = {brief(item)} is not a '
                              'number (commands are radians; times seconds)')


def check_commands(value: Any) -> dict[str, list[float]]:
    """Validate a flight's ``commands`` table: ``time_s`` (>= 0, increasing), equal columns."""
    if _CHECKED.get(id(value)) is value:
        return value
    if not isinstance(value, Mapping) or 'time_s' not in value or len(value) < 2:
        raise FlightError('flight.commands: expected {time_s: [...], <engine>: [rad, ...]}, '
                          f'got {str(value)[:80]!r}')
    out = {}
    for name, column in value.items():
        _refuse_non_numbers(name, column)
        try:
            array = np.asarray(column, dtype=float)
        except (TypeError, ValueError):
            array = None
        if array is None or array.ndim != 1 or not np.isfinite(array).all():
            raise FlightError(f'flight.commands.{name}: expected a list of finite numbers')
        out[str(name)] = array.tolist()
    times = np.asarray(out['time_s'])
    if any(len(c) != times.size for c in out.values()) or times.size == 0:
        raise FlightError('flight.commands: every column needs one value per time_s')
    if times[0] < 0.0 or np.any(np.diff(times) <= 0.0):
        raise FlightError('flight.commands.time_s: times must be >= 0 and increase')
    if len(_CHECKED) >= 8:
        _CHECKED.clear()
    _CHECKED[id(out)] = out   # kept alive here, so its id is never another's
    return out


def make_flight(spec: Mapping[str, Any]) -> Flight:
    """Return the flight of a validated :func:`flight_spec` (see the module docstring)."""
    a = spec['acceleration_g'] * G0
    if spec['duration_s'] is None:
        flight = constant_acceleration_pass(spec['mach_start'], spec['mach_end'], a,
                                            spec['speed_of_sound_mps'], spec['aoa_deg'],
                                            rate_hz=FLIGHT_RATE_HZ)
    else:
        rate = a / spec['speed_of_sound_mps']
        # the same sample times and Mach formula as constant_acceleration_pass
        t = np.arange(0.0, spec['duration_s'] + 0.5 / FLIGHT_RATE_HZ, 1.0 / FLIGHT_RATE_HZ)
        flight = Flight(t, spec['mach_start'] + rate * t,
                        np.full(t.size, math.radians(spec['aoa_deg'])),
                        source='flight.duration_s')
    commands = spec.get('commands')
    if commands:
        flight.commands = {k: np.array(v) for k, v in commands.items() if k != 'time_s'}
        flight.command_time_s = np.array(commands['time_s'])
    return flight


def check_after_exit(value: Any) -> float:
    """Validate ``after_exit_s`` (seconds simulated after the regime exit)."""
    return _number('after_exit_s', value, 0.0, AFTER_EXIT_MAX_S, 's', ParameterError)


def regime_times(params, flight: Flight) -> tuple[float | None, float | None]:
    """
    Sample times of the regime entry and exit, decided as the simulation decides them.

    The same :class:`~lv_aeroelastic.core.flow_state.Regime` is stepped over the samples, so
    the times are exactly those at which the simulation changes regime. ``None`` for an entry
    that never happens or an exit that never happens. The Mach ramp is monotone and the angle
    of attack constant, so the regime is entered at most once.
    """
    regime = Regime.from_parameters(params, active=False)
    t_in = None
    for t, mach, aoa in zip(flight.time_s.tolist(), flight.mach.tolist(),
                            flight.aoa_rad.tolist()):
        active = regime.update(mach, aoa)
        if t_in is None and active:
            t_in = t
        elif t_in is not None and not active:
            return t_in, t
    return t_in, None


class _CaseSimulation(Simulation):
    """
    A Simulation that notes the solver state at each regime change and the last input.

    With a vehicle's sensors it also samples them on their own grid (as the node does) and
    keeps each station's largest bending rate, the gyro signal before its errors; with load
    stations it samples q on the grid ``k / rate_hz`` (the ``loads/<station>`` topic's) and
    keeps each station's largest |bending moment| and |shear| (mode-displacement method).
    """

    def __init__(self, params, vehicle=None):
        super().__init__(params, always_active=False, record=True, vehicle=vehicle)
        self.changes: list[tuple[float, bool, float]] = []
        self.last_input: tuple[float, float] | None = None
        self.peak_rate = dict.fromkeys(self.imus, 0.0)
        self.collect_imu = bool(self.imus)
        v = self.vehicle
        stations = () if v.normalized else v.load_stations
        self.load_names = [f'peak_{name}' for st in stations for name in load_columns(st)]
        if stations:
            moment, shear = v.load_matrices()
            # channels in answer order: each station's moment, then its shear
            self._load_coef = np.stack((moment, shear), axis=1).reshape(-1, len(v.modes))
        self.peak_load = np.zeros(len(self.load_names))
        self._load_rate = float(params.rate_hz)
        self._load_k = 0 if stations else None

    def _to(self, t: float, imu: bool | None = None) -> None:
        k = self._load_k
        if k is not None:
            while (t_k := k / self._load_rate) <= t:
                super()._to(t_k, imu)   # the readings due up to t_k first, as the kernel
                np.maximum(self.peak_load, np.abs(self._load_coef @ self.solver.q),
                           out=self.peak_load)
                k += 1
            self._load_k = k
        super()._to(t, imu)

    def advance(self, t: float) -> None:
        """Move to time t, taking the load samples on the way."""
        self._to(t, imu=False)

    def _imu_readings(self, name, rate, accel):
        # rate: one live sample's bending rate (a float) or a block's (an array)
        peak = abs(rate) if isinstance(rate, float) else float(np.abs(rate).max(initial=0.0))
        self.peak_rate[name] = max(self.peak_rate[name], peak)
        return super()._imu_readings(name, rate, accel)

    def apply_inputs(self, t: float, mach: float, aoa_rad: float) -> bool:
        changed = super().apply_inputs(t, mach, aoa_rad)
        z = self.solver.z
        if changed:
            self.changes.append((t, self.active, z))
        self.last_input = (t, z)
        return changed


@dataclasses.dataclass
class CaseRun:
    """A simulated case: its answers, the simulation (peaks, toggles) and the timeline."""

    answers: dict[str, Any]
    simulation: Simulation
    flight: Flight
    t_in: float | None
    t_out: float | None
    t_end: float
    output: Output | None = None


def simulate_case(params, flight: Mapping[str, Any], after_exit_s: float,
                  rate_hz: float | None = None, vehicle: Any = None) -> CaseRun:
    """
    Run one case; with ``rate_hz`` also sample the outputs (for ``sweep rerun``).

    The answers do not depend on ``rate_hz``: both ways the same inputs are applied at the same
    times, so the solver meets the same events (docs/model.md section 4).
    """
    spec = flight_spec(flight)
    after = check_after_exit(after_exit_s)
    fl = make_flight(spec)
    t_in, t_out = regime_times(params, fl)
    flight_end = float(fl.time_s[-1])   # the last Mach sample (commands may go on after it)
    t_end = (t_out if t_out is not None else flight_end) + after
    if vehicle is not None and vehicle.buffet is not None:
        # the case's own buffet seed (the sweep derives one per case), as for the parameters'
        vehicle = dataclasses.replace(vehicle, buffet=dataclasses.replace(
            vehicle.buffet, seed=params.buffet_seed))
    sim = _CaseSimulation(params, vehicle)
    output = None
    if fl.commands:
        from .engines import check_command_engines
        check_command_engines(fl.commands, sim.engine_names, 'flight.commands')
    if rate_hz is None:
        times = fl.time_s.tolist()
        machs, aoas = fl.mach.tolist(), fl.aoa_rad.tolist()
        commands = _command_rows(fl, t_end)
        c = 0
        for i, t in enumerate(times):
            if t > t_end:
                break
            while c < len(commands) and commands[c][0] < t:
                sim.command(*commands[c])
                c += 1
            sim.apply_inputs(t, machs[i], aoas[i])
        for row in commands[c:]:    # at a sample's time: after its inputs (Simulation.blocks)
            sim.command(*row)
        if sim.imus:
            sim.take_imu(t_end)
        sim.advance(t_end)
    else:
        # output samples on the rate grid, and exactly at t_end so the run ends where the
        # answers are taken
        times = np.arange(0.0, t_end, 1.0 / rate_hz)
        times = np.append(times[times < t_end], t_end)
        sim._load_k = None   # the run's own samples hold the loads: their peaks below
        output = sim.run(flight=fl, times=times)
        # the samples on the loads' grid k / rate_hz <= t_end (the answers path's, to round-off
        # in the sample times when rate_hz is the case's)
        count = grid_count(0.0, float(params.rate_hz), t_end)
        for k, name in enumerate(sim.load_names):
            column = output.extra[name[len('peak_'):]][:count]
            sim.peak_load[k] = float(np.abs(column).max(initial=0.0))
    if sim.solver.t != t_end:
        raise LvAeroelasticError(f'internal: the case ended at {sim.solver.t} instead of {t_end}')
    expected = [(t_in, True)] if t_in is not None else []
    expected += [(t_out, False)] if t_out is not None and t_out <= t_end else []
    if [(t, a) for t, a, _ in sim.changes] != expected:
        raise LvAeroelasticError(f'internal: regime changes {sim.changes} differ from the '
                                 f"flight's {expected}")
    answers = _answers(params, sim, t_in, t_out, flight_end, t_end)
    return CaseRun(answers, sim, fl, t_in, t_out, t_end, output)


def _command_rows(flight: Flight, t_end: float) -> list[tuple[float, dict]]:
    """Return the flight's gimbal commands at or before t_end: (time, {engine: rad})."""
    if not flight.commands:
        return []
    columns = {name: values.tolist() for name, values in flight.commands.items()}
    return [(t, {name: col[k] for name, col in columns.items()})
            for k, t in enumerate(flight.command_times.tolist()) if t <= t_end]


def run_case(params, flight: Mapping[str, Any] | None = None, after_exit_s: float = 0.0,
             vehicle: Any = None) -> dict[str, Any]:
    """
    Return the answers of one case (:data:`ANSWERS`, ``status``); raise if it is refused.

    Takes the case as arguments, or as the batch kernel's dict ``{'params', 'flight',
    'after_exit_s', 'vehicle'}`` in place of ``params``.
    """
    if isinstance(params, Mapping) and flight is None:
        case = params
        params, flight = case['params'], case['flight']
        after_exit_s, vehicle = case['after_exit_s'], case.get('vehicle')
    return simulate_case(params, flight, after_exit_s, vehicle=vehicle).answers


def _answers(params, sim: _CaseSimulation, t_in, t_out, flight_end, t_end) -> dict:
    # the multiple-scales values are the dominant mode's (docs/model.md section 7; for the
    # parameters' own mode, exactly the paper's)
    vehicle = sim.vehicle
    mode = vehicle.modes[vehicle.dominant_mode]
    f, zeta = mode.frequency_hz, mode.damping_ratio
    dt, z_cr = vehicle.flow_lag_s, vehicle.critical_deflection
    r_lc = analytic.limit_cycle_amplitude(f, zeta, dt, z_cr)
    limit_cycle = None if math.isnan(r_lc) else r_lc
    answers = dict.fromkeys(ANSWERS)
    answers['time_in_regime_s'] = 0.0
    answers['limit_cycle'] = limit_cycle
    answers['status'] = 'ok'
    answers.update({f'peak_{name}_rate_rad_s': value for name, value in sim.peak_rate.items()})
    answers.update(zip(sim.load_names, sim.peak_load.tolist()))
    if t_in is None:
        return answers
    solver = sim.solver
    z_in = sim.changes[0][2]
    if t_out is None:
        t_out = flight_end
        z_out = sim.last_input[1] if sim.last_input[0] == flight_end else None
    else:
        z_out = sim.changes[1][2]
    if z_out is None:
        raise LvAeroelasticError('internal: no state at the flight end')
    peaks = np.array(solver.peaks, dtype=float).reshape(-1, 2)
    tp, zp = peaks[:, 0], np.abs(peaks[:, 1])
    r_start = solver.start_amplitude   # of the vehicle in force at 0 (a schedule's)

    def latest_at_or_before(t):
        k = int(np.searchsorted(tp, t, side='right'))
        return float(zp[k - 1]) if k else r_start

    inside = zp[(tp >= t_in) & (tp <= t_out)]
    after = zp[(tp > t_out) & (tp <= t_end)]
    peak_in = max(abs(z_in), abs(z_out), float(inside.max()) if inside.size else 0.0)
    time_in = t_out - t_in
    r_entry = latest_at_or_before(t_in)
    answers.update(
        time_in_regime_s=time_in,
        peak_in_regime=peak_in,
        amplitude_at_exit=latest_at_or_before(t_out),
        peak_after_exit=max(abs(solver.z), float(after.max()) if after.size else 0.0),
        peak_over_limit_cycle=None if limit_cycle is None else peak_in / limit_cycle,
        envelope_at_exit=float(analytic.Envelope(r_entry, f, zeta, dt, z_cr)(time_in)),
    )
    return answers
