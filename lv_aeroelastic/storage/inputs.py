# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The inputs of lv_aeroelastic, one row each: the one table of what crosses that edge.

The outputs are :mod:`lv_aeroelastic.storage.topics`; this is the other edge. Each
:class:`InputSpec` says, for one input: its name and relative topic, its message type, the
core's check of one value (raises :class:`~lv_aeroelastic.errors.InputError`, so nothing
invalid reaches the integrator), how the node applies it (from its arrival, free-running; from
its header stamp, in lockstep; or from the simulation time it carries), its recording QoS, and
how an offline replay applies it: the columns of a flight CSV and the topic of a bag flight.
The node, ``flight_replay``, the flight readers, the run-file bag reader and the command line
read this table instead of naming Mach and angle of attack themselves, so a new input is a row.

docs/model.md sections 3 (Mach, angle of attack), 7 (rigid IMUs), 10 (gimbal commands, lockstep)
and the faults (docs/node.md, "Faults"). ``faults`` carries every live change the simulation
takes: parameter changes, faults and the ``reset`` service (``{"reset": true}``,
Simulation.change).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Callable, Mapping, Sequence

from . import topics
from ..core.atmosphere import check_altitude, check_dynamic_pressure
from ..core.flow_state import check_aoa, check_mach
from ..errors import bounded, InputError


class Applied(enum.Enum):
    """When the node applies a sample (docs/model.md section 10)."""

    ARRIVAL = 'arrival'   # at the node clock's time when it arrives (free-running)
    STAMP = 'stamp'       # from its header stamp (lockstep: the frame it answers)
    CARRIED = 'carried'   # at the simulation time the message carries (faults' "t")


class Recording(enum.Enum):
    """The QoS an input is recorded with (rosbag2's offered_qos_profiles)."""

    SENSOR = 'sensor'       # best-effort with ``sensor_qos`` (the default), else reliable
    RELIABLE = 'reliable'   # reliable keep-last
    LATCHED = 'latched'     # reliable, transient local, depth 1


@dataclasses.dataclass(frozen=True)
class InputSpec:
    """
    One input.

    ``topic`` may hold ``{sensor}`` (one topic per vehicle sensor). ``live`` is how the node
    applies it free-running and in lockstep (None: not taken in that mode). ``csv_columns``
    are a flight CSV's columns (``{engine}``: one per engine) and ``csv_unit`` the unit they are
    written in when it is not the topic's; ``bag_topic`` the topic a bag flight is read from
    (empty: not read from bags); ``offline`` says in words how a replay applies it.
    """

    name: str
    topic: str
    type_name: str
    check: Callable | None
    live: tuple[Applied | None, Applied | None]
    recording: Recording
    csv_columns: tuple[str, ...] = ()
    csv_unit: str = ''
    bag_topic: str = ''
    offline: str = ''

    def topic_of(self, sensor: str = '') -> str:
        """Return the relative topic (a sensor's own for a per-sensor row)."""
        return self.topic.format(sensor=sensor) if '{sensor}' in self.topic else self.topic

    def qos(self, sensor_qos: bool, depth: int = 10) -> dict:
        """Return the recording QoS (rosbag2 shape); ``sensor_qos`` as the node's parameter."""
        if self.recording is Recording.LATCHED:
            return topics.STATE_QOS
        if self.recording is Recording.SENSOR and sensor_qos:
            return topics.qos_profile(False, depth)
        return topics.qos_profile(True, depth)


def check_gimbal_command(names: Sequence[str], positions: Sequence[float],
                         engines: Sequence[str]) -> dict[str, float]:
    """
    Return a gimbal command as {engine: commanded angle (rad)}, or raise InputError.

    sensor_msgs/JointState: ``name`` the engine names, ``position`` the commanded angles.
    Refused: lengths that differ, a name that is not an engine of the vehicle (or twice),
    a NaN or infinite angle. The actuator clamps to its position limit (docs/model.md 10).
    """
    if len(names) != len(positions):
        raise InputError(f'gimbal_command: {len(names)} names but {len(positions)} positions')
    out = {}
    for name, value in zip(names, positions):
        if name not in engines:
            raise InputError(f'gimbal_command: {bounded(name)!r} is not an engine '
                             f'({", ".join(engines) or "the vehicle has none"})')
        if name in out:
            raise InputError(f'gimbal_command: {bounded(name)!r} twice')
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f'gimbal_command: {bounded(name)} = {value!r} rad is not finite')
        out[name] = value
    return out


def gimbal_column(engine: str) -> str:
    """Return the commanded-angle column of an engine (flight CSV, run files)."""
    return f'gimbal_{engine}_rad'


MACH = InputSpec(
    'mach', 'mach', topics.FLOAT64, check_mach, (Applied.ARRIVAL, None), Recording.SENSOR,
    csv_columns=('mach',), bag_topic='mach',
    offline='flight samples, held until the next (CSV row time, bag log time)')
ANGLE_OF_ATTACK = InputSpec(
    'angle_of_attack', 'angle_of_attack', topics.FLOAT64, check_aoa, (Applied.ARRIVAL, None),
    Recording.SENSOR, csv_columns=('aoa_deg',), csv_unit='deg', bag_topic='angle_of_attack',
    offline='with Mach, held; 0 until its first sample')
GIMBAL_COMMAND = InputSpec(
    'gimbal_command', 'gimbal_command', topics.JOINT_STATE, check_gimbal_command,
    (Applied.ARRIVAL, Applied.STAMP), Recording.RELIABLE,
    csv_columns=('gimbal_{engine}_rad',), bag_topic='gimbal_command',
    offline='commands held from their time (CSV row, bag log time) to the next')
FAULTS = InputSpec(
    'faults', topics.FAULTS, topics.STRING, None, (Applied.CARRIED, Applied.CARRIED),
    Recording.LATCHED, bag_topic=topics.FAULTS,
    offline='the JSON changes at their "t" (runfiles.read_changes, Simulation.run changes=)')
RIGID_IMU = InputSpec(
    'rigid_imu', 'imu/{sensor}/rigid', topics.IMU, None, (Applied.ARRIVAL, None),
    Recording.SENSOR,
    offline='not replayed: the overlay (rigid + bending) is recorded on imu/<sensor>')

# docs/model.md 11: qbar = 0.7 p(h) M^2 from the standard atmosphere, or given (it wins)
ALTITUDE = InputSpec(
    'altitude', 'altitude', topics.FLOAT64, check_altitude, (Applied.ARRIVAL, None),
    Recording.SENSOR, csv_columns=('altitude_m',), bag_topic='altitude',
    offline='geometric altitude (m), held like Mach; qbar from it and the Mach held then')
DYNAMIC_PRESSURE = InputSpec(
    'dynamic_pressure', 'dynamic_pressure', topics.FLOAT64, check_dynamic_pressure,
    (Applied.ARRIVAL, None), Recording.SENSOR, csv_columns=('dynamic_pressure_pa',),
    bag_topic='dynamic_pressure', offline='qbar (Pa), held; wins over altitude_m')

INPUTS: tuple[InputSpec, ...] = (MACH, ANGLE_OF_ATTACK, GIMBAL_COMMAND, FAULTS, RIGID_IMU,
                                 ALTITUDE, DYNAMIC_PRESSURE)
INPUT_BY_NAME: dict[str, InputSpec] = {spec.name: spec for spec in INPUTS}
# the flight pair: Float64 topics without stamps, from a flight file or flight_replay
FLIGHT_INPUTS: tuple[InputSpec, ...] = (MACH, ANGLE_OF_ATTACK)
# the atmosphere pair: optional Float64 topics and flight columns, each held from its time
ATMOSPHERE_INPUTS: tuple[InputSpec, ...] = (ALTITUDE, DYNAMIC_PRESSURE)


def flight_csv_header(engines: Sequence[str] = ()) -> tuple[str, ...]:
    """Return a flight CSV's header: ``time_s``, the flight inputs' columns, then each engine's."""
    columns = ['time_s'] + [c for spec in FLIGHT_INPUTS for c in spec.csv_columns]
    return tuple(columns) + tuple(gimbal_column(e) for e in engines)


def flight_topics(overrides: Mapping[str, str] | None = None) -> dict[str, str]:
    """{input name: bag topic} of the flight pair (``overrides``: e.g. --mach-topic)."""
    overrides = overrides or {}
    return {spec.name: overrides.get(spec.name) or spec.bag_topic for spec in FLIGHT_INPUTS}


def to_topic_unit(spec: InputSpec, value: float) -> float:
    """Return a CSV value in the topic's unit (REP 103: the angle of attack in radians)."""
    return math.radians(value) if spec.csv_unit == 'deg' else value
