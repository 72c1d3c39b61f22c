# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Drive the exact solver and the flow state from inputs and produce the output stream.

Inputs (Mach, angle of attack, parameter changes and faults) ->
:class:`~lv_aeroelastic.core.flow_state.Regime` -> flow state -> buffet ->
:class:`~lv_aeroelastic.core.solver.ExactSolver` (one or several modes) -> outputs
(normalized displacement, velocity, force, the multiple-scales envelope, the simulated
amplitude, fairing deflection, modal coordinates, IMU signals). The offline command line runs
it over a whole flight in blocks of bounded size (:meth:`Simulation.blocks`), so memory does
not grow with the duration; the ROS node steps it in real time (:meth:`Simulation.apply_inputs`
and :meth:`Simulation.advance`, :meth:`Simulation.sample`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
import dataclasses
import enum
import math
import numbers

import numpy as np

from . import analytic
from .actuator import GimbalState
from .atmosphere import check_altitude, check_dynamic_pressure, DynamicPressure
from .flight import Flight
from .flow_state import check_inputs, Regime
from .params import make_parameters
from .schedule import ScheduleClock
from .sensors import apply_fault, ImuModel, SensorFault
from .solver import ExactSolver
from .timegrid import check_sampling, grid_count, grid_time, grid_times, RUN_MAX_SAMPLES, \
    samples_in
from .vehicle import ENGINE_COLUMNS, FREQUENCY_COLUMN, LOAD_COLUMNS, MODE_COLUMNS, \
    SENSOR_COLUMNS, Vehicle, VEHICLE_COLUMNS, vehicle_from_parameters
from ..errors import InputError, ParameterError


class BlockEvent(enum.IntEnum):
    """A block event's kind, in the order of events at one time (offline flights, replays)."""

    ALTITUDE = -2          # before the Mach of its row: that sample's qbar is the row's
    DYNAMIC_PRESSURE = -1
    INPUTS = 0             # Mach and angle of attack: the samples at its time see it
    CHANGE = 1             # a parameter change: the samples at its time are before it
    COMMAND = 2            # a gimbal command: likewise


RESET = 'reset'   # a change that returns the modes to their initial condition (recorded)
OUTPUT_COLUMNS = ('time_s', 'displacement', 'velocity', 'force', 'envelope', 'amplitude',
                  'regime_active')
BLOCK_SAMPLES = 65536


@dataclasses.dataclass
class ImuSamples:
    """One IMU's readings at its own rate: times, (n, 3) angular velocity and acceleration."""

    time_s: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray


@dataclasses.dataclass
class Output:
    """
    Sampled outputs: one array per column of :data:`OUTPUT_COLUMNS`, then ``extra`` columns.

    ``extra`` holds, in CSV order, the vehicle columns (``fairing_deflection_m``, ``q_<mode>``,
    ``qdot_<mode>``, ``<sensor>_rate_rad_s``, ``<sensor>_accel_m_s2``), then per engine in file
    order ``gimbal_<engine>_rad`` and ``gimbal_<engine>_rate_rad_s`` (docs/model.md section
    10), then per load station ``<station>_bending_moment_nm`` and ``<station>_shear_n``, then
    ``buffet_force``; ``effort`` the modal forces (n, N) of the ``bending_mode`` joints (fairing
    force and engines' generalized forces); ``imu`` each sensor's readings with noise at the
    sensor's rate.
    """

    time_s: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    envelope: np.ndarray
    amplitude: np.ndarray
    regime_active: np.ndarray
    flow_changes: list = dataclasses.field(default_factory=list)
    extra: dict = dataclasses.field(default_factory=dict)
    effort: np.ndarray | None = None
    imu: dict = dataclasses.field(default_factory=dict)
    joint_names: tuple = ()

    def columns(self):
        """Return the arrays in CSV column order."""
        return [getattr(self, name) for name in OUTPUT_COLUMNS] + list(self.extra.values())

    @property
    def column_names(self) -> tuple[str, ...]:
        """CSV header: the seven columns, then the extra ones."""
        return OUTPUT_COLUMNS + tuple(self.extra)

    def regime_intervals(self) -> list[tuple[float, float]]:
        """(start, end) times of the sampled regime-active stretches."""
        active = self.regime_active.astype(bool)
        edges = np.flatnonzero(np.diff(np.concatenate(([0], active.astype(int), [0]))))
        t = self.time_s
        pairs = zip(edges[::2], edges[1::2])
        return [(float(t[a]), float(t[min(b, t.size - 1)])) for a, b in pairs]

    @classmethod
    def concatenate(cls, blocks: list['Output']) -> 'Output':
        """Join consecutive blocks of one run."""
        if not blocks:
            return cls(*[np.empty(0) for _ in OUTPUT_COLUMNS])
        first = blocks[0]
        cat = np.concatenate
        imu = {name: ImuSamples(cat([b.imu[name].time_s for b in blocks]),
                                cat([b.imu[name].angular_velocity for b in blocks]),
                                cat([b.imu[name].linear_acceleration for b in blocks]))
               for name in first.imu}
        return cls(*[cat([getattr(b, k) for b in blocks]) for k in OUTPUT_COLUMNS],
                   flow_changes=[c for b in blocks for c in b.flow_changes],
                   extra={k: cat([b.extra[k] for b in blocks]) for k in first.extra},
                   effort=cat([b.effort for b in blocks]) if first.effort is not None else None,
                   imu=imu, joint_names=first.joint_names)


def load_columns(station: str) -> tuple[str, str]:
    """Run-file columns of a load station: bending moment (N m), shear (N)."""
    return tuple(pattern.format(station) for pattern in LOAD_COLUMNS)


def station_loads(vehicle: Vehicle, q: np.ndarray) -> dict[str, np.ndarray]:
    """
    Bending moment and shear at each load station from modal coordinates q (n, modes).

    The mode-displacement method: ``sum_i c_si q_i`` with the modes' load coefficients,
    exact wherever q is (the sample grid).
    """
    stations = vehicle.load_stations
    if not stations:
        return {}
    moment, shear = vehicle.load_matrices()
    m, v = q @ moment.T, q @ shear.T
    out = {}
    for k, station in enumerate(stations):
        name_m, name_v = load_columns(station)
        out[name_m], out[name_v] = m[:, k], v[:, k]
    return out


def buffet_source(params, vehicle: Vehicle):
    """Return (generator, spec, gain) of the run's buffet (vehicle's, else params'), or None."""
    if vehicle.normalized and not params.buffet_psd:
        return None
    from .buffet import BuffetGenerator, BuffetSpec
    if vehicle.normalized:
        spec = BuffetSpec.from_parameters(params)
        gain = vehicle.force_unit_n  # normalized PSD is in units of F0
    else:
        spec, gain = vehicle.buffet, 1.0
    if spec is None or not spec.enabled:
        return None
    return BuffetGenerator(spec), spec, gain


class Simulation:
    """
    One vehicle's bending modes coupled with the fairing flow, from a start time.

    Without inputs the coupling is active throughout (the paper's setting); once
    :meth:`apply_inputs` has been called the Mach / angle-of-attack regime decides. Without a
    ``vehicle`` the parameters' normalized single mode is simulated (docs/model.md section 1).
    """

    def __init__(self, params, always_active: bool = True, t0: float = 0.0,
                 record: bool = True, vehicle: Vehicle | None = None):
        self.params = params
        self.vehicle = vehicle if vehicle is not None else vehicle_from_parameters(params)
        # a scheduled vehicle (docs/model.md 11): the solver applies its updates; the readers
        # of mode shapes here (IMUs, the generalized forces, the frequency columns) take the
        # values in force at each sample from a clock of their own
        self._clock = ScheduleClock(self.vehicle, params.flight_time_offset_s, t0) \
            if self.vehicle.schedule is not None else None
        self._epoch = 0
        self.regime = Regime.from_parameters(params, active=always_active)
        self.solver = ExactSolver(params, active=always_active, t0=t0, record=record,
                                  vehicle=self.vehicle,
                                  buffet=buffet_source(params, self.vehicle))
        self.t0 = t0
        self.mach = math.nan
        self.aoa_rad = 0.0
        # docs/model.md 11: qbar from altitude (or given) and the force scale it gives the
        # flow-state force and the buffet, held from each input
        self.dynamic_pressure = DynamicPressure(self.vehicle.reference_dynamic_pressure_pa)
        self._qbar_track = None   # offline: (times, qbar) of the flight, held per sample
        self._engine_index = {e.name: k for k, e in enumerate(self.vehicle.engines)}
        self.imus = {s.name: ImuModel(self.vehicle, s) for s in self.vehicle.sensors}
        self.sensor_faults = {name: SensorFault() for name in self.imus}
        self._imu_next = dict.fromkeys(self.imus, 0)
        # the live path's schedule: each IMU's next grid time and the first of them, before
        # which no reading is due (-inf: to be made from _imu_next; inf: no IMUs)
        self._imu_times = [math.nan] * len(self.imus)
        self._imu_due = -math.inf if self.imus else math.inf
        self._imu_last: dict[str, tuple] = {}
        # the live path (node) samples the IMUs on their grid before every input it applies
        self.collect_imu = False
        self._pending_imu: dict[str, list] = {name: [] for name in self.imus}
        # readings in transit on the live path: sampled, not yet delivered (docs/model.md 11)
        self._latency = {name: m.sensor.latency_s for name, m in self.imus.items()
                         if m.sensor.latency_s > 0.0}
        self._in_transit: dict[str, list] = {name: [] for name in self._latency}
        self._restart_envelope()

    # envelope -----------------------------------------------------------------------------
    def _restart_envelope(self) -> None:
        """Restart the analytic envelope (dominant mode) from the simulated amplitude now."""
        v, s = self.vehicle, self.solver
        dom = v.modes[v.dominant_mode]
        self._env_t0 = s.t
        self._env_r0 = s.amplitude if s.amplitude > 0 else math.hypot(s.z, s.v / s.omega)
        self._envelope = (analytic.Envelope(self._env_r0, dom.frequency_hz, dom.damping_ratio,
                                            v.flow_lag_s, v.critical_deflection)
                          if self.regime.active else None)

    def _switch_envelope(self, t: float) -> None:
        """Restart Eq. (25) at a regime entry at t; at an exit, decay freely from r(t)."""
        if self.regime.active:
            self._restart_envelope()
        else:
            self._env_r0, self._env_t0 = float(self.envelope(t)), t
            self._envelope = None

    def envelope(self, t):
        """Multiple-scales r(t): Eq. (25) in the regime, free decay outside it."""
        if isinstance(t, float):
            if self._envelope is not None:
                return self._envelope.at(t - self._env_t0)
            return self._env_r0 * math.exp(-self.solver.zeta * self.solver.omega
                                           * (t - self._env_t0))
        dt = np.asarray(t, dtype=float) - self._env_t0
        if self._envelope is not None:
            return self._envelope(dt)
        return self._env_r0 * np.exp(-self.solver.zeta * self.solver.omega * dt)

    # stepping -----------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        """Whether the coupling regime is active."""
        return self.regime.active

    def advance(self, t: float) -> None:
        """Move to time t."""
        self.solver.advance(t)

    def apply_inputs(self, t: float, mach: float, aoa_rad: float) -> bool:
        """
        Advance to t and apply one validated input sample; report a regime change.

        Raises :class:`~lv_aeroelastic.errors.InputError` (and changes nothing) for
        non-finite or unphysical inputs.
        """
        check_inputs(mach, aoa_rad)
        self._to(t)
        was = self.regime.active
        active = self.regime.update(mach, aoa_rad)
        self.mach, self.aoa_rad = mach, aoa_rad
        self.dynamic_pressure.set_mach(mach)
        self.solver.set_inputs(active, math.degrees(aoa_rad), mach)
        self.solver.set_force_scale(self.dynamic_pressure.force_scale)   # qbar follows Mach
        if active != was:
            self._switch_envelope(t)
        return active != was

    def apply_altitude(self, t: float, altitude_m: float) -> None:
        """
        Advance to t and hold a geometric altitude (m): qbar and the force scale from it.

        InputError outside the atmosphere, and nothing changed.
        """
        check_altitude(altitude_m)
        self._to(t)
        self.dynamic_pressure.set_altitude(altitude_m)
        self.solver.set_force_scale(self.dynamic_pressure.force_scale)

    def apply_dynamic_pressure(self, t: float, qbar_pa: float) -> None:
        """
        Advance to t and hold a dynamic pressure given directly (Pa; wins over altitude).

        InputError if negative or not finite, and nothing changed.
        """
        check_dynamic_pressure(qbar_pa)
        self._to(t)
        self.dynamic_pressure.set_dynamic_pressure(qbar_pa)
        self.solver.set_force_scale(self.dynamic_pressure.force_scale)

    @property
    def flight_time(self) -> float:
        """Flight time now: t + flight_time_offset_s (docs/model.md 11)."""
        return self.solver.t + self.params.flight_time_offset_s

    @property
    def engine_names(self) -> tuple[str, ...]:
        """Engine names, in file order (the gimbal columns' order)."""
        return tuple(self._engine_index)

    def check_command(self, t: float, angles: Mapping[str, float]) -> dict[int, float]:
        """
        Validate a gimbal command without applying it: engine index -> angle (rad).

        Raises :class:`~lv_aeroelastic.errors.InputError` for a time before now, an unknown
        engine or an angle that is not a finite number.
        """
        if type(t) is not float and (not isinstance(t, numbers.Real) or isinstance(t, bool)) \
                or not math.isfinite(t):
            raise InputError(f'gimbal command: time {t!r} is not a finite number')
        if t < self.solver.t:
            raise InputError(f'gimbal command at t = {t:g} s is before the current time '
                             f'{self.solver.t:g} s')
        if not isinstance(angles, Mapping):
            raise InputError(f'gimbal command: expected engine: angle pairs, got {angles!r}')
        index = self._engine_index
        out = {}
        for name, value in angles.items():
            k = index.get(name) if isinstance(name, str) else None
            if k is None:
                raise InputError(f'gimbal command: unknown engine {name!r}; engines: '
                                 f'{", ".join(self.engine_names) or "none"}')
            if type(value) is not float and (isinstance(value, bool)  # the common case first
                                             or not isinstance(value, numbers.Real)):
                raise InputError(f'gimbal command {name} = {value!r} is not a number')
            if not math.isfinite(value):
                raise InputError(f'gimbal command {name} = {value!r} rad is not finite')
            out[k] = float(value)
        return out

    def command(self, t: float, angles: Mapping[str, float]) -> None:
        """
        Hold gimbal commands (rad, by engine name) from time t (zero-order hold, docs/model.md 10).

        Each angle is clamped to its actuator's position limit; engines not named keep their
        command. A refused command (:meth:`check_command`) changes nothing.
        """
        index = self.check_command(t, angles)
        self._to(t)
        self.solver.set_commands(index)

    def gimbal_state(self) -> dict[str, GimbalState]:
        """
        Each engine's actuator now: angle delta, rate delta', lateral thrust T delta (N).

        With the held and requested commands and the rate- and position-limit flags.
        """
        return {g.name: g for g in self.solver.gimbal_states()}

    def leave_regime(self, t: float) -> None:
        """Leave the regime at t (stale input): the force ramps out, the mode rings down."""
        self._to(t)
        if self.regime.active:
            self.regime.active = False
            self._switch_envelope(t)
            self.solver.set_inputs(False, math.degrees(self.aoa_rad), self.mach)

    def reconfigure(self, params) -> None:
        """Apply new parameters now without a jump in the state."""
        self.params = params
        self.regime = Regime.from_parameters(params, active=self.regime.active)
        self.solver.reconfigure(params)
        self._restart_envelope()

    def change(self, t: float, overrides: dict) -> None:
        """
        Advance to t and apply parameter changes and sensor faults (``fault_<sensor>``).

        ``RESET: True`` among them first returns the modes to their initial condition at t
        (the node's ``reset`` service). The node applies a live change at its time and
        records it; an offline replay of a bag applies the recorded changes the same way, so
        it reproduces the run.
        """
        overrides = dict(overrides)
        reset = overrides.pop(RESET, False)
        if reset is not True and reset is not False:
            raise ParameterError(f'{RESET}: expected true, got {reset!r}')
        model = {k: v for k, v in overrides.items() if not k.startswith('fault_')
                 or k in ('fault_flow_state', 'fault_frequency_scale')}
        # everything checked before anything moves: a refused change changes nothing
        params = make_parameters(model, base=self.params) if model else None
        keys = [key for key in overrides if key not in model]
        for key in keys:
            self._check_sensor(key[len('fault_'):])
        sensors = {key[len('fault_'):]: SensorFault.parse(overrides[key], key) for key in keys}
        self._to(t)
        if reset:
            self.reset(t)
        self.sensor_faults.update(sensors)
        if params is not None:
            self.reconfigure(params)

    def set_sensor_fault(self, name: str, text: str) -> None:
        """Inject an IMU fault: none, off, stuck, bias:<value>, noise:<factor>."""
        self._check_sensor(name)
        self.sensor_faults[name] = SensorFault.parse(text, f'fault_{name}')

    def _check_sensor(self, name: str) -> None:
        if name not in self.sensor_faults:
            raise ParameterError(f'fault_{name}: no sensor {name!r}; sensors: '
                                 f'{", ".join(self.sensor_faults) or "none"}')

    def reset(self, t: float) -> None:
        """Return the modes to their initial condition at time t."""
        self.solver.reset(t, active=self.regime.active)
        self._restart_envelope()

    def state(self) -> dict:
        """Return current outputs as scalars."""
        s = self.solver
        return {'time_s': s.t, 'displacement': s.z, 'velocity': s.v, 'force': s.force,
                'envelope': float(self.envelope(s.t)), 'amplitude': s.amplitude,
                'regime_active': self.regime.active}

    def go_live(self) -> None:
        """
        Prepare for stepping in real time (the node).

        IMU readings are taken on their grid at every input and tick, and the next buffet
        page is computed ahead on a thread.
        """
        self.collect_imu = True
        self.solver.live = True
        buffet = self.solver.buffet
        if buffet is not None:
            buffet.prefetch = True
            buffet.warm()  # the first pages now, not at the first tick

    # sensors ------------------------------------------------------------------------------
    def _to(self, t: float, imu: bool | None = None) -> None:
        """Advance to t; on the live path (or with ``imu``), take the IMU readings on the way."""
        if not t < math.inf:
            # NaN and inf never reach the solver (nor the readings' loop: an endless one)
            raise ValueError(f'cannot advance to t = {t!r}: not a finite time')
        if (self.collect_imu if imu is None else imu) and t >= self._imu_due \
                and self._collect_imu(t) == t:
            return  # the last reading was at t: the solver is there and nothing cut it since
        self.solver.advance(t)

    def _collect_imu(self, t: float) -> float:
        """
        Take every IMU reading due up to t in time order; return the last one's time.

        The solver advances to each grid time in order (sensors in file order at equal
        times, as the offline merge orders them), so the readings and their noise draws are
        the offline run's. The IMUs read at one time share its state and q''.
        """
        solver, t0, nxt, pending = self.solver, self.t0, self._imu_next, self._pending_imu
        times = self._imu_times  # each IMU's next grid time, in file order
        if self._imu_due == -math.inf:  # the first collection, or after offline blocks
            times[:] = [grid_time(t0, nxt[name], model.rate) for name, model in self.imus.items()]
        last = -math.inf
        while (time_k := min(times)) <= t:
            solver.advance(time_k)
            if solver.schedule_epoch != self._epoch:
                self._restation()
            qdot, qddot = solver.qd, solver.acceleration()
            for k, (name, model) in enumerate(self.imus.items()):
                if times[k] == time_k:
                    readings = self._imu_readings(name, *model.bending_now(qdot, qddot))
                    if readings is not None:
                        pending[name].append((time_k, *readings))
                    times[k] = grid_time(t0, nxt[name], model.rate)
            last = time_k
        self._imu_due = time_k  # nothing to take before then (a command between readings)
        return last

    def _restation(self) -> None:
        """Give the IMUs the mode shapes and slopes of the schedule's values in force now."""
        for model in self.imus.values():
            model.restation(*self.solver.station(model.sensor))
        self._epoch = self.solver.schedule_epoch

    def take_imu(self, t: float) -> dict[str, ImuSamples]:
        """
        Advance to t (the node's tick) and return every IMU reading due since the last call.

        Readings are at the sensors' own grid times ``t0 + k / rate``, exactly those of an
        offline run of the same inputs, with the same noise.
        """
        self._to(t, imu=True)
        out = {}
        for name, pending in self._delivered(t).items():
            times, w, a = zip(*pending)
            out[name] = ImuSamples(np.array(times), *self.imus[name].vectors(w, a))
        return out

    def _delivered(self, t: float) -> dict[str, list]:
        """
        Return each IMU's readings delivered by t, in order: (time_k, w, a) triples.

        A reading sampled at s is delivered at the first call with t >= s + latency_s (within
        a nanosecond, so a latency of whole frames or ticks lands on its frame); those still
        in transit wait for a later call.
        """
        out = {}
        for name, pending in self._pending_imu.items():
            delay = self._latency.get(name)
            if delay is not None:
                transit = self._in_transit[name]
                transit.extend(pending)
                pending.clear()
                n = 0
                while n < len(transit) and transit[n][0] + delay <= t + 1e-9:
                    n += 1
                if n:
                    out[name] = transit[:n]
                    del transit[:n]
            elif pending:
                out[name] = pending[:]
                pending.clear()
        return out

    def take_imu_rows(self, t: float) -> dict[str, list[tuple[float, list[float]]]]:
        """
        :meth:`take_imu` in plain floats, as the node publishes them (no arrays on the way).

        name -> [(time_s, [w_x, w_y, w_z, a_x, a_y, a_z]), ...]: the same readings, bit for bit.
        """
        self._to(t, imu=True)
        out = {}
        for name, pending in self._delivered(t).items():
            row = self.imus[name].row
            out[name] = [(time_k, row(w, a)) for time_k, w, a in pending]
        return out

    def imu_times(self, name: str, t_end: float) -> np.ndarray:
        """Return the next sample times of IMU ``name`` up to t_end (grid t0 + k / rate)."""
        rate = self.imus[name].rate
        return grid_times(self.t0, self._imu_next[name], grid_count(self.t0, rate, t_end), rate)

    def _imu_readings(self, name: str, rate, accel):
        """
        Return the two signals' readings of samples after faults: (w, a), None when off.

        ``rate``, ``accel``: the bending signals of consecutive samples ((n,) arrays) or of
        one (floats, the live path); see :meth:`ImuModel.measure`.
        """
        model = self.imus[name]
        w, a = model.measure(rate, accel)
        if model.has_effects:
            w, a = model.instrument(w, a)
        one = isinstance(w, float)
        n = 1 if one else w.size
        self._imu_next[name] += n
        fault = self.sensor_faults[name]
        if fault.kind == 'none':
            if n:
                self._imu_last[name] = (w, a) if one else (float(w[-1]), float(a[-1]))
            return w, a
        return apply_fault(fault, w, a, rate, accel, self._imu_last.get(name))

    # offline ------------------------------------------------------------------------------
    def blocks(self, duration: float = 0.0, rate_hz: float = 1000.0,
               flight: Flight | None = None, progress=None, times: np.ndarray | None = None,
               changes: list | None = None, block_samples: int = BLOCK_SAMPLES
               ) -> Iterator[Output]:
        """
        Sample the response at ``rate_hz`` for ``duration`` s from t0 (or at ``times``), in blocks.

        Flight samples (altitude and qbar where they change, then Mach and angle of attack),
        the flight's gimbal commands and parameter ``changes`` ((t, overrides) pairs) are
        applied at their times (at equal times in :class:`BlockEvent` order, as a live run
        applies them in arrival order); the trajectory depends on the inputs only,
        never on the sampling rate or the block size. Memory is bounded by ``block_samples``
        whatever the duration.

        A sample at the time of a gimbal command or a parameter change is the left limit,
        the state the event finds: q'' (and the accelerations made of it) jumps there, at a
        command since the actuator's delta'' does (docs/model.md section 10), at a change of
        the stiffness or damping with it, and every sample at that time, the run file's row
        as the IMUs' readings, is taken before the event. That is the causal choice: in
        lockstep the command at t answers the readings of t, so they cannot include it, and
        a live node applies a change after the tick it published; a run file that took the
        value just after would show accelerations no IMU reads. A flight's Mach and angle
        of attack samples hold from their times for the run file's rows (zero-order hold,
        the first at t0); the readings at their times precede them, as live.
        """
        if times is None:
            check_sampling(duration, rate_hz)
            n = samples_in(duration, rate_hz)
            index = range(0, n, block_samples)
            chunks = (grid_times(self.t0, k, min(n, k + block_samples), rate_hz) for k in index)
            t_last = grid_time(self.t0, n - 1, rate_hz)
        else:
            times = np.asarray(times, dtype=float)
            if times.ndim != 1 or not np.isfinite(times).all() or (np.diff(times) < 0.0).any():
                raise ParameterError('sample times must be finite and non-decreasing, one axis')
            chunks = (times[k:k + block_samples] for k in range(0, times.size, block_samples))
            t_last = float(times[-1]) if times.size else self.t0
        events = []
        if flight is not None:
            keep = flight.time_s + self.t0 <= t_last
            events += [(t, BlockEvent.INPUTS, (m, a)) for t, m, a in zip(
                flight.time_s[keep] + self.t0, flight.mach[keep], flight.aoa_rad[keep])]
            events += self._atmosphere_events(flight, keep)
            self._track_atmosphere(flight)
        events += [(t + self.t0, BlockEvent.CHANGE, c) for t, c in (changes or [])
                   if t + self.t0 <= t_last]
        if flight is not None and flight.commands:
            events += self._command_events(flight, t_last)
        events.sort(key=lambda e: (e[0], e[1]))
        cursor = [0]
        live, self.collect_imu = self.collect_imu, False  # blocks sample the IMUs themselves
        try:
            for chunk in chunks:
                yield self._block(chunk, events, cursor)
                if progress is not None and chunk.size:
                    progress(float(chunk[-1] - self.t0))
        finally:
            self.collect_imu = live

    def _track_atmosphere(self, flight: Flight) -> None:
        """Keep a flight's qbar per sample for the run file's column."""
        qbar = flight.dynamic_pressure
        if qbar is not None:
            self._qbar_track = (flight.time_s + self.t0, qbar)

    def _atmosphere_events(self, flight: Flight, keep: np.ndarray) -> list:
        """
        Return a flight's altitude and qbar samples as block events: each where it changes.

        BlockEvent before the Mach sample of their row (their kinds sort first), so that sample's
        qbar is the row's, as a live node that heard both before its next tick has it.
        """
        out = []
        times = flight.time_s + self.t0
        for kind, column in ((BlockEvent.ALTITUDE, flight.altitude_m),
                             (BlockEvent.DYNAMIC_PRESSURE, flight.dynamic_pressure_pa)):
            if column is None:
                continue
            held = math.nan
            for k in np.flatnonzero(keep).tolist():
                value = float(column[k])
                if math.isfinite(value) and value != held:
                    out.append((float(times[k]), kind, value))
                    held = value
        return out

    def _command_events(self, flight: Flight, t_last: float) -> list:
        """Return the flight's gimbal commands as block events, checked against the engines."""
        from .engines import check_command_engines
        check_command_engines(flight.commands, self.engine_names, flight.source)
        times = flight.command_times + self.t0
        keep = np.flatnonzero(times <= t_last)
        columns = {name: values.tolist() for name, values in flight.commands.items()}
        return [(float(times[k]), BlockEvent.COMMAND,
                 {name: col[k] for name, col in columns.items()}) for k in keep.tolist()]

    def run(self, duration: float = 0.0, rate_hz: float = 1000.0, flight: Flight | None = None,
            progress=None, times: np.ndarray | None = None, changes: list | None = None
            ) -> Output:
        """All of :meth:`blocks` at once (tests, plots, short runs)."""
        if times is None:
            check_sampling(duration, rate_hz)
        n = samples_in(duration, rate_hz) if times is None else np.size(times)
        if n > RUN_MAX_SAMPLES:
            raise ParameterError(f'a run of {n:.3g} samples at once would not fit in memory '
                                 f'(at most {RUN_MAX_SAMPLES:.0e}): iterate over blocks(), '
                                 'whose memory is bounded, or simulate_to_files')
        return Output.concatenate(list(self.blocks(duration, rate_hz, flight, progress, times,
                                                   changes)))

    def _block(self, out_times: np.ndarray, events: list, cursor: list) -> Output:
        """One block: the output times, the IMU times up to its end, the inputs between."""
        t_end = float(out_times[-1]) if out_times.size else self.solver.t
        parts = [out_times] + [self.imu_times(name, t_end) for name in self.imus]
        tags = np.concatenate([np.full(p.size, k) for k, p in enumerate(parts)])
        merged = np.concatenate(parts)
        # by time; at one time the readings (tags 1..) before the outputs (tag 0): a reading
        # at an event's time is taken before the event, as live (a sensor reads the state
        # it has, and in lockstep the frame's command answers that reading). The outputs at
        # a gimbal command's or a change's time are taken before it too, so that a run
        # file's sensor columns are what the IMUs read (see :meth:`blocks`).
        order = np.lexsort((tags == 0, merged))
        merged, tags = merged[order], tags[order]
        modal = not self.vehicle.normalized or bool(self.imus)
        pieces = []
        imu_parts: dict[str, list] = {name: [] for name in self.imus}
        i = 0
        n_changes = len(self.solver.toggles)
        while True:
            k = cursor[0]
            t_next = events[k][0] if k < len(events) else math.inf
            j = int(np.searchsorted(merged, t_next, side='left'))
            command = k < len(events) and events[k][1] > BlockEvent.INPUTS   # command, change
            while j < merged.size and merged[j] == t_next and (tags[j] != 0 or command):
                j += 1  # the readings (and at a command, the outputs) at its time go before it
            if j > i:
                chunk = merged[i:j]
                sampled = self.solver.sample(chunk, modal=modal)
                sampled['_t'] = chunk
                sampled['envelope'] = self.envelope(chunk)
                sampled['regime_active'] = np.full(chunk.size, self.regime.active)
                pieces.append(sampled)
                # readings under the sensor faults in force now, before the next change
                for m, (name, model) in enumerate(self.imus.items(), start=1):
                    rows = tags[i:j] == m
                    readings = self._imu_readings(name, *self._bending(
                        model, chunk[rows], sampled['qdot'][rows], sampled['qddot'][rows]))
                    if readings is not None:
                        imu_parts[name].append(ImuSamples(chunk[rows], *model.vectors(*readings)))
                if self.imus:
                    self._imu_due = -math.inf  # the live schedule is remade from the counts
                i = j
            if i >= merged.size or k >= len(events):
                if i >= merged.size:
                    break
                continue
            _, kind, payload = events[k]
            cursor[0] += 1
            if kind == BlockEvent.INPUTS:
                self.apply_inputs(events[k][0], *payload)
            elif kind == BlockEvent.ALTITUDE:
                self.apply_altitude(events[k][0], payload)
            elif kind == BlockEvent.DYNAMIC_PRESSURE:
                self.apply_dynamic_pressure(events[k][0], payload)
            elif kind == BlockEvent.CHANGE:
                self.change(events[k][0], payload)
            else:
                self.command(events[k][0], payload)
        data = {key: np.concatenate([p[key] for p in pieces]) for key in pieces[0]} \
            if pieces else None
        return self._assemble(out_times, data, tags, list(self.solver.toggles[n_changes:]),
                              imu_parts)

    def _bending(self, model: ImuModel, times, qdot, qddot, values=None):
        """
        Return an IMU's bending signals at ``times`` (scheduled: the shapes at each).

        ``values``: the schedule's values at ``times`` where the caller has them already.
        """
        if self._clock is None:
            return model.bending(qdot, qddot)
        if values is None:
            values = self._clock.values_at(times)
        name = model.sensor.name
        return model.bending(qdot, qddot, (self._clock.per_mode(values, 'slope', name),
                                           self._clock.per_mode(values, 'shape', name)))

    def _assemble(self, out_times, data, tags, flow_changes, imu_parts) -> Output:
        v = self.vehicle
        if data is None:
            empty = np.empty(0)
            return Output(*[empty] * len(OUTPUT_COLUMNS))
        rows = tags == 0
        pick = {key: value[rows] for key, value in data.items()}
        extra = {}
        # the schedule's values at the rows: the IMUs' shapes, the modal forces, the frequencies
        scheduled = self._clock.values_at(out_times) if self._clock is not None else None
        if not v.normalized:
            extra[VEHICLE_COLUMNS[0]] = pick['fairing_deflection']
            for i, mode in enumerate(v.modes):
                for pattern, key in zip(MODE_COLUMNS, ('q', 'qdot')):
                    extra[pattern.format(mode.name)] = pick[key][:, i]
            for name, model in self.imus.items():
                signals = self._bending(model, out_times, pick['qdot'], pick['qddot'],
                                        scheduled)
                for pattern, values in zip(SENSOR_COLUMNS, signals):
                    extra[pattern.format(name)] = values
            for k, engine in enumerate(v.engines):
                for pattern, key in zip(ENGINE_COLUMNS, ('gimbal', 'gimbal_rate')):
                    extra[pattern.format(engine.name)] = pick[key][:, k]
            extra.update(station_loads(v, pick['q']))
        if self.solver.buffet is not None:
            extra[VEHICLE_COLUMNS[1]] = pick['buffet'] / v.force_unit_n
        if self._qbar_track is not None:   # held from each flight sample; NaN before the first
            times, qbar = self._qbar_track
            k = np.searchsorted(times, out_times, side='right') - 1
            extra[VEHICLE_COLUMNS[2]] = np.where(k >= 0, qbar[np.maximum(k, 0)], np.nan)
        total = pick['total_force'] if 'total_force' in pick else (
            v.force_n * pick['force'] + pick['buffet'])
        if self._clock is None:
            effort = np.outer(total, np.array(v.fairing_shape)) / v.force_unit_n
        else:
            effort = total[:, None] * self._clock.per_mode(
                scheduled, 'shape', v.fairing_station) / v.force_unit_n
            scale = self.params.fault_frequency_scale
            for mode, column in zip(v.modes, self._clock.per_mode(scheduled, 'frequency_hz').T):
                extra[FREQUENCY_COLUMN.format(mode.name)] = column * scale
        if 'engine_force' in pick:
            effort = effort + pick['engine_force'] / v.force_unit_n
        imu = {name: ImuSamples(*(np.concatenate([getattr(p, f) for p in parts])
                                  for f in ('time_s', 'angular_velocity', 'linear_acceleration')))
               if parts else ImuSamples(np.empty(0), np.empty((0, 3)), np.empty((0, 3)))
               for name, parts in imu_parts.items()}
        return Output(out_times, pick['displacement'], pick['velocity'], pick['force'],
                      pick['envelope'], pick['amplitude'], pick['regime_active'].astype(float),
                      flow_changes=flow_changes, extra=extra, effort=effort, imu=imu,
                      joint_names=v.joint_names)
