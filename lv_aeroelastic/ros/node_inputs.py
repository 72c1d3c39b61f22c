# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The inputs of ``aeroelastic_node``, as :mod:`lv_aeroelastic.storage.inputs` lists them.

A mixin of :class:`~lv_aeroelastic.ros.node.Runtime`: the flight inputs from their topics (at
arrival) or from the node's own flight (at their times), gimbal commands (at arrival running
free, or the flight's own at their times; as a frame's answer in lockstep; docs/model.md section
10) and the rigid-body IMU overlay (docs/model.md section 7). Each is checked by the table's
check, recorded as the table says. Running free the topics are polled
(:mod:`~lv_aeroelastic.ros.intake`) from the tick and a steady-clock timer: a refusal is a
counter, the log gets a summary at most once a second.
"""

from __future__ import annotations

import math

from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from .intake import Budget, float64_value, PolledSubscription, Refusals
from ..errors import bounded, InputError
from ..storage import inputs, topics as interface
from ..storage.cdr_layouts import JointStateFields, parse_joint_state

AXES = ('x', 'y', 'z')
# a clock further ahead of the simulation than this (more than any tick period: rate_hz >= 1)
# jumped: the ticks catch it up in steps (Runtime._catch_up), and an input meanwhile applies
# at the time the simulation has reached
CATCH_UP_NS = 10_000_000_000
POLL_S = 0.001         # inputs are taken at least this often (steady clock), and each tick
COMMAND_DEPTH = 100    # gimbal_command history in lockstep (a frame takes each)
RIGID_PER_POLL = 2     # rigid IMU messages of one sensor overlaid per poll, at most
RIGID_RATE_FACTOR = 2  # and at most this times the sensor's rate_hz a second (a burst of 4)


class NodeInputs:
    """Input callbacks of the Runtime (its attributes: sim, names, counters, clocks)."""

    def _create_inputs(self, sensors: list, depth: int) -> list:
        """
        Subscribe the inputs; return the subscriptions the executor serves (lockstep's).

        Running free every input is a :class:`~lv_aeroelastic.ros.intake.PolledSubscription`
        read by :meth:`poll_inputs`; in lockstep the commands answer frames, so they stay a
        callback (raw CDR): a frame waits for one.
        """
        node = self.node
        self.refusals = Refusals(node.get_logger(), self.counters)
        self._polled_flight = [] if self.params.flight else [
            PolledSubscription(node, Float64, spec.topic, self.input_qos)
            for spec in inputs.FLIGHT_INPUTS]   # else the node plays its own flight
        self._polled_atmosphere = [] if self.params.flight else [
            PolledSubscription(node, Float64, spec.topic, self.input_qos)
            for spec in inputs.ATMOSPHERE_INPUTS]
        self._polled_rigid = {name: PolledSubscription(
            node, Imu, inputs.RIGID_IMU.topic_of(name), self.input_qos) for name in sensors}
        # each overlay samples the solver and publishes: a budget, twice the sensor's rate
        self._rigid_budget = {name: Budget(RIGID_RATE_FACTOR * self.sim.imus[name].rate, 4)
                              for name in sensors}
        # commands are reliable: a lost one would hold the previous angle a frame longer
        served = []
        self._polled_command = None
        if self.params.lockstep:
            self.command_sub = node.create_subscription(
                JointState, inputs.GIMBAL_COMMAND.topic, self._on_command,
                QoSProfile(depth=max(depth, COMMAND_DEPTH)), raw=True)
            served.append(self.command_sub)
        else:
            # of what one poll takes only the newest valid command applies: a short history
            # (DDS drops the oldest of a flood, not the node)
            self._polled_command = self.command_sub = PolledSubscription(
                node, JointState, inputs.GIMBAL_COMMAND.topic, QoSProfile(depth=depth))
        self._deactivated = False   # what arrives from now to the first activation is taken
        self._polled = [*self._polled_flight, *self._polled_atmosphere,
                        *self._polled_rigid.values(),
                        *([self._polled_command] if self._polled_command else [])]
        return served

    def _destroy_inputs(self) -> None:
        for sub in getattr(self, '_polled', ()):
            sub.destroy()
        self._polled = []

    def drain_inputs(self) -> None:
        """Discard what arrived while deactivated (a managed node's inputs wait in DDS)."""
        if self._deactivated:
            for sub in self._polled:
                sub.drain()
        self._deactivated = False

    def poll_inputs(self) -> None:
        """
        Take what arrived since the last poll, a bounded amount of work whatever arrived.

        Messages taken in one poll (at most a history's depth) all arrive now: each is read
        and checked, but of the flight inputs and the commands only the newest valid one can
        matter (the later one of two at one instant holds), so the others are counted as
        coalesced; of a rigid IMU the newest RIGID_PER_POLL are overlaid.
        """
        if self.active:
            for index, sub in enumerate(self._polled_flight):
                batch = sub.take()
                if batch:
                    self._take_flight_batch(index, batch)
            for spec, sub in zip(inputs.ATMOSPHERE_INPUTS, self._polled_atmosphere):
                batch = sub.take()
                if batch:
                    self._take_atmosphere_batch(spec, batch)
            if self._polled_command is not None:
                batch = self._polled_command.take()
                if batch:
                    self._take_command_batch(batch)
            for name, sub in self._polled_rigid.items():
                batch = sub.take()
                if batch:
                    self._take_rigid_batch(name, batch)
        self.refusals.summarise()

    def _take_flight_batch(self, index: int, batch: list) -> None:
        spec = inputs.FLIGHT_INPUTS[index]
        value = None
        for data in batch:
            try:
                sample = float64_value(data)
                spec.check(sample)
            except (InputError, ValueError) as err:
                self.refusals.refuse('dropped_inputs', spec.topic, err)
                continue
            if value is not None:
                self.counters['coalesced_inputs'] += 1
            value = sample
        if value is not None:
            self._take_input(index, value)

    def _take_command_batch(self, batch: list) -> None:
        if self._flight_commands:
            # the node's flight plays its own commands: one source, as simulate --params
            self.counters['refused_commands'] += len(batch)
            if not self._warned_refused:
                self._warned_refused = True
                self.node.get_logger().warn(
                    f'gimbal_command refused: the flight {bounded(self.params.flight)} plays '
                    'its own gimbal commands (as simulate --params does); refused messages '
                    'are counted in /diagnostics refused_commands')
            return
        newest = None
        for data in batch:   # each read and checked: a refusal is counted exactly
            try:
                command = parse_joint_state(data)
                angles = inputs.check_gimbal_command(command.name, command.position,
                                                     self.engines)
            except (InputError, ValueError) as err:
                self.refusals.refuse('dropped_commands', 'gimbal_command', err)
                continue
            if newest is not None:
                self.counters['coalesced_commands'] += 1   # superseded at the same instant
            newest = (angles, command)
        if newest is None:
            return
        if self.t0_ns is None:
            self._pending_command = newest  # applied at t0, as Mach is
        else:
            self.apply_command(self._arrival_ns(), *newest)

    def _take_rigid_batch(self, name: str, batch: list) -> None:
        topic = inputs.RIGID_IMU.topic_of(name)
        if self.lockstep is not None:
            # not a lockstep input (the table's live[1]): no frame to place it in, and taken
            # it would withhold the readings the flight software answers each frame with
            for _ in batch:
                self.refusals.refuse('dropped_inputs', topic,
                                     'the rigid overlay is not taken in lockstep')
            return
        if self.t0_ns is None:
            return
        allowed = min(RIGID_PER_POLL, self._rigid_budget[name].take(len(batch)))
        if len(batch) > allowed:
            self.counters['coalesced_inputs'] += len(batch) - allowed
            batch = batch[len(batch) - allowed:]
        for data in batch:
            try:
                msg = deserialize_message(data, Imu)
            except Exception as err:  # noqa: B902 - rclpy raises a bare error on bad CDR
                self.refusals.refuse('dropped_inputs', topic, err)
                continue
            self._on_rigid(name, msg)

    def _take_input(self, index: int, value: float) -> None:
        """Take a valid flight input (the table's FLIGHT_INPUTS[index]), arrived now."""
        spec = inputs.FLIGHT_INPUTS[index]
        self._latest[index] = value
        if self.t0_ns is None:
            self._pending[index] = Float64(data=value)  # before the first tick: at t0
            return
        now_ns = self._arrival_ns()
        if index == 0:
            self._mach_stamp_ns = now_ns
        if not math.isnan(self._latest[0]):
            # applied at its arrival time, as a replay of the recording applies it
            if self.sim.apply_inputs((now_ns - self.t0_ns) * 1e-9, *self._latest):
                self._publish_flow(now_ns)  # a regime change goes out now, not next tick
            self._stale = False
        if self.recorder is not None or self.live is not None:
            self._record(self.names[spec.topic], Float64(data=value), now_ns)

    def _take_atmosphere_batch(self, spec, batch: list) -> None:
        """
        Take an altitude or a dynamic pressure from its topic (docs/model.md 11), held.

        As a flight input: each message read and checked, the newest valid one held. A value
        outside the atmosphere or a negative qbar is a refusal (counted in ``/diagnostics``
        dropped_atmosphere_inputs, summarised by :class:`~lv_aeroelastic.ros.intake.Refusals`
        and once at the end), not logged per message: a bad stream at 100 Hz would flood the log.
        """
        value = None
        for data in batch:
            try:
                sample = float64_value(data)
                spec.check(sample)
            except (InputError, ValueError) as err:
                self.refusals.refuse('dropped_atmosphere_inputs', 'altitude or dynamic_pressure',
                                     err)
                continue
            if value is not None:
                self.counters['coalesced_inputs'] += 1
            value = sample
        if value is None:
            return
        take = self.sim.apply_altitude if spec is inputs.ALTITUDE else \
            self.sim.apply_dynamic_pressure
        if self.t0_ns is None:   # before the first tick: at t0, recorded then
            take(0.0, value)   # checked above: the table's check is the atmosphere's own
            self._pending_atmosphere[spec.name] = Float64(data=value)
            return
        now_ns = self._arrival_ns()
        take((now_ns - self.t0_ns) * 1e-9, value)   # at its arrival, as a replay applies it
        self._record(self.names[spec.topic], Float64(data=value), now_ns)

    def _play_atmosphere(self, i: int, t_ns: int) -> None:
        """Apply and record the own flight's altitude and qbar of sample i, if it has them."""
        flight = self.flight
        for spec in inputs.ATMOSPHERE_INPUTS:
            column = getattr(flight, spec.csv_columns[0])
            if column is None:
                continue
            value = float(column[i])   # checked with the flight
            if math.isnan(value):
                continue   # before the column's first value
            take = self.sim.apply_altitude if spec is inputs.ALTITUDE else \
                self.sim.apply_dynamic_pressure
            take(t_ns * 1e-9, value)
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
        """
        Apply the node's own flight samples and commands due up to t, each at its time.

        In time order, a sample before a command at the same time, as ``simulate`` applies a
        flight (Simulation.blocks); a flight's gimbal commands hold from their times.
        """
        until = int(round(t * 1e9))
        times, command_times = self._flight_ns, self._flight_command_ns
        while True:
            i, k = self._flight_next, self._command_next
            sample_ns = times[i] if i < times.size else None
            command_ns = command_times[k] if k < command_times.size else None
            if sample_ns is not None and sample_ns <= until and (
                    command_ns is None or sample_ns <= command_ns):
                self._flight_next += 1
                self._play_sample(i, int(sample_ns))
            elif command_ns is not None and command_ns <= until:
                self._command_next += 1
                self._play_command(k, int(command_ns))
            else:
                return

    def _play_sample(self, i: int, t_ns: int) -> None:
        flight = self.flight
        sample = (float(flight.mach[i]), float(flight.aoa_rad[i]))
        if flight.altitude_m is not None or flight.dynamic_pressure_pa is not None:
            self._play_atmosphere(i, t_ns)   # before the row's Mach, as simulate takes a row
        # at the recorded nanosecond, so the replay of the bag applies the same double
        if self.sim.apply_inputs(t_ns * 1e-9, *sample):
            self._publish_flow(self.t0_ns + t_ns)
        for spec, value in zip(inputs.FLIGHT_INPUTS, sample):
            self._record(self.names[spec.topic], Float64(data=value), self.t0_ns + t_ns)

    def _play_command(self, k: int, t_ns: int) -> None:
        """Hold the flight's k-th gimbal command from t_ns, recorded as a gimbal_command."""
        angles = {name: float(values[k]) for name, values in self.flight.commands.items()}
        names = tuple(angles)
        command = JointStateFields(self.t0_ns + t_ns, '', names, tuple(angles.values()), (),
                                   ())
        self.apply_command(self.t0_ns + t_ns, angles, command)

    def _on_command(self, data: bytes) -> None:
        """
        Take a gimbal command as a lockstep frame's answer (a callback: the frame waits for it).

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
            self.refusals.refuse('dropped_commands', 'gimbal_command', err)
            return
        if self.lockstep is not None:
            self.lockstep.answer(command.stamp_ns, angles, command)

    def apply_command(self, t_ns: int, angles: dict, command: JointStateFields) -> None:
        """Hold ``angles`` from t_ns (zero-order hold, docs/model.md 10) and record the command."""
        if angles:  # an empty command (no engines: a bare lockstep answer) changes nothing
            self.sim.command((t_ns - self.t0_ns) * 1e-9, angles)
        self._command_ns = t_ns
        self.counters['commands'] += 1
        self._record_command(command, t_ns)

    def _on_rigid(self, name: str, msg: Imu) -> None:
        """Republish a rigid-body IMU message plus the bending contribution now."""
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
