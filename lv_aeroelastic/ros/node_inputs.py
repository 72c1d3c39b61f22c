# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The inputs of ``aeroelastic_node``, as :mod:`lv_aeroelastic.storage.inputs` lists them.

A mixin of :class:`~lv_aeroelastic.ros.node.Runtime`: the flight inputs from their topics (at
arrival) or from the node's own flight (at their times), gimbal commands (at arrival running
free, as a frame's answer in lockstep; docs/model.md section 10) and the rigid-body IMU overlay
(docs/model.md section 7). Each is checked by the table's check, recorded as the table says.
"""

from __future__ import annotations

import math

from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from ..errors import InputError
from ..storage import inputs, topics as interface
from ..storage.cdr_layouts import JointStateFields, parse_joint_state

AXES = ('x', 'y', 'z')
# a clock further ahead of the simulation than this (more than any tick period: rate_hz >= 1)
# jumped: the ticks catch it up in steps (Runtime._catch_up), and an input meanwhile applies
# at the time the simulation has reached
CATCH_UP_NS = 10_000_000_000


class NodeInputs:
    """Input callbacks of the Runtime (its attributes: sim, names, counters, clocks)."""

    def _take_input(self, index: int, msg: Float64) -> None:
        """Take a flight input (the table's FLIGHT_INPUTS[index]) from its topic, at arrival."""
        if not self.active:
            return
        value = msg.data
        spec = inputs.FLIGHT_INPUTS[index]
        try:
            spec.check(value)
        except InputError as err:
            self.counters['dropped_inputs'] += 1
            self.node.get_logger().warn(f'dropped input: {err}', throttle_duration_sec=1.0)
            return
        self._latest[index] = value
        if self.t0_ns is None:
            self._pending[index] = msg  # before the first tick (or /clock): applied at t0
            return
        now_ns = self._arrival_ns()
        if index == 0:
            self._mach_stamp_ns = now_ns
        if not math.isnan(self._latest[0]):
            # applied at its arrival time, as a replay of the recording applies it
            if self.sim.apply_inputs((now_ns - self.t0_ns) * 1e-9, *self._latest):
                self._publish_flow(now_ns)  # a regime change goes out now, not next tick
            self._stale = False
        self._record(self.names[spec.topic], msg, now_ns)

    def _take_atmosphere(self, spec, msg: Float64) -> None:
        """
        Take an altitude or a dynamic pressure from its topic (docs/model.md 11), held.

        A value outside the atmosphere or a negative qbar is dropped and counted (in
        ``/diagnostics`` and once at the end), not logged per message: a bad stream at 100 Hz
        would flood the log.
        """
        if not self.active:
            return
        take = self.sim.apply_altitude if spec is inputs.ALTITUDE else \
            self.sim.apply_dynamic_pressure
        try:
            take(msg.data)
        except InputError:
            self.counters['dropped_atmosphere_inputs'] += 1
            return
        if self.t0_ns is None:
            self._pending_atmosphere[spec.name] = msg
            return
        self._record(self.names[spec.topic], msg, self._arrival_ns())

    def _play_atmosphere(self, i: int, t_ns: int) -> None:
        """Apply and record the own flight's altitude and qbar of sample i, if it has them."""
        flight = self.flight
        for spec in inputs.ATMOSPHERE_INPUTS:
            column = getattr(flight, spec.csv_columns[0])
            if column is None:
                continue
            value = float(column[i])   # checked with the flight
            if spec is inputs.ALTITUDE:
                self.sim.apply_altitude(value)
            else:
                self.sim.apply_dynamic_pressure(value)
            self._record(self.names[spec.topic], Float64(data=value), self.t0_ns + t_ns)

    def _arrival_ns(self) -> int:
        """
        Return the time an input arriving now applies from, with the node's flight played to it.

        Never behind the state (a tick may have read the clock later). Running free only:
        lockstep places its inputs in frames (commands answer one, a change waits for the
        next). The node's own flight samples due by then go first, so every input reaches the
        simulation in time order, as a replay of the recording applies them (a sample left
        for the next tick would be behind a command or a change applied now).
        """
        clock_ns = self.node.get_clock().now().nanoseconds
        if clock_ns - self._last_ns > CATCH_UP_NS:
            clock_ns = self._last_ns   # far behind a clock that jumped: ticks catch up
        now_ns = max(clock_ns, self._last_ns)
        self._last_ns = now_ns
        if self.flight is not None:
            self._play_flight((now_ns - self.t0_ns) * 1e-9)
        return now_ns

    def _play_flight(self, t: float) -> None:
        """Apply the node's own flight samples due up to t, each at its time (as offline)."""
        flight = self.flight
        times = self._flight_ns
        while self._flight_next < times.size and times[self._flight_next] <= \
                int(round(t * 1e9)):
            i = self._flight_next
            self._flight_next += 1
            t_ns = int(times[i])
            sample = (float(flight.mach[i]), float(flight.aoa_rad[i]))
            # at the recorded nanosecond, so the replay of the bag applies the same double
            if self.sim.apply_inputs(t_ns * 1e-9, *sample):
                self._publish_flow(self.t0_ns + t_ns)
            for spec, value in zip(inputs.FLIGHT_INPUTS, sample):
                self._record(self.names[spec.topic], Float64(data=value), self.t0_ns + t_ns)
            if flight.altitude_m is not None or flight.dynamic_pressure_pa is not None:
                self._play_atmosphere(i, t_ns)

    def _on_command(self, data: bytes) -> None:
        """
        Take a gimbal command: from its arrival (free-running) or as a frame's answer.

        Taken as its CDR bytes (a raw subscription) and read by
        :func:`~lv_aeroelastic.storage.cdr_layouts.parse_joint_state`: a lockstep frame waits
        for it, and a message object would cost it several times as much. Bytes that do not
        read as a JointState are dropped like any other bad command. In lockstep one that
        comes while the node is inactive is still placed in its frame (held for activation).
        """
        if not self.active and self.lockstep is None:
            return
        try:
            command = parse_joint_state(data)
            angles = inputs.check_gimbal_command(command.name, command.position, self.engines)
        except (InputError, ValueError) as err:
            self.counters['dropped_commands'] += 1
            self.node.get_logger().warn(f'dropped command: {err}', throttle_duration_sec=1.0)
            return
        if self.lockstep is not None:
            self.lockstep.answer(command.stamp_ns, angles, command)
            return
        if self.t0_ns is None:
            self._pending_command = (angles, command)  # applied at t0, as Mach is
            return
        self.apply_command(self._arrival_ns(), angles, command)

    def apply_command(self, t_ns: int, angles: dict, command: JointStateFields) -> None:
        """Hold ``angles`` from t_ns (zero-order hold, docs/model.md 10) and record the command."""
        if angles:  # an empty command (no engines: a bare lockstep answer) changes nothing
            self.sim.command((t_ns - self.t0_ns) * 1e-9, angles)
        self._command_ns = t_ns
        self.counters['commands'] += 1
        self._record_command(command, t_ns)

    def _on_rigid(self, name: str, msg: Imu) -> None:
        """Republish a rigid-body IMU message plus the bending contribution now."""
        if not self.active:
            return
        if self.lockstep is not None:
            # not a lockstep input (the table's live[1]): no frame to place it in, and taken
            # it would withhold the readings the flight software answers each frame with
            self.counters['dropped_inputs'] += 1
            self.node.get_logger().warn(
                f'dropped {inputs.RIGID_IMU.topic_of(name)}: the rigid overlay is not taken '
                'in lockstep', throttle_duration_sec=1.0)
            return
        if self.t0_ns is None:
            return
        now_ns = self._arrival_ns()
        self._rigid_ns[name] = now_ns
        self.counters['rigid_inputs'] += 1
        self._record(self.names[inputs.RIGID_IMU.topic_of(name)], msg, now_ns)
        t = (now_ns - self.t0_ns) * 1e-9
        sim = self.sim
        # the readings due up to now go out first (this sensor's are withheld)
        self._publish_imu(sim.take_imu_rows(t), now_ns)
        data = sim.solver.sample([t], modal=True)  # the state now: the solver is at t
        model = sim.imus[name]
        rate, accel = model.bending(data['qdot'], data['qddot'])
        out = self._overlay(name, msg, float(rate[0]), float(accel[0]))
        if out is not None:
            self.pubs[interface.imu_topic(name)].publish(out)
            self._record(self.names[interface.imu_topic(name)], out, now_ns)

    def _overlay(self, name: str, msg: Imu, rate: float, accel: float) -> Imu | None:
        """
        ``msg`` plus the bending rate and acceleration on the plane's axes, under the fault.

        off: nothing; stuck: the last fault-free output's vectors again; bias: the value
        added to both signal axes; noise: no effect (the overlay adds no noise to scale).
        """
        fault = self.sim.sensor_faults[name]
        if fault.kind == 'off':
            return None
        model = self.sim.imus[name]
        gyro, acc = AXES[model.gyro_axis], AXES[model.accel_axis]
        w, a = msg.angular_velocity, msg.linear_acceleration
        if fault.kind == 'stuck' and name in self._overlay_last:
            (w.x, w.y, w.z), (a.x, a.y, a.z) = self._overlay_last[name]
            return msg
        setattr(w, gyro, getattr(w, gyro) + rate)
        setattr(a, acc, getattr(a, acc) + accel)
        if fault.kind == 'bias':
            setattr(w, gyro, getattr(w, gyro) + fault.value)
            setattr(a, acc, getattr(a, acc) + fault.value)
        elif fault.kind == 'none':
            self._overlay_last[name] = ((w.x, w.y, w.z), (a.x, a.y, a.z))
        return msg
