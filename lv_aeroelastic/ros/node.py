# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``aeroelastic_node``: the bending-mode response on the ROS 2 graph, in real time.

A thin adapter over :class:`~lv_aeroelastic.simulation.Simulation`: it declares the
parameters of :mod:`lv_aeroelastic.params`, applies each valid Mach and angle-of-attack sample
at its arrival time, and on a timer at ``rate_hz`` advances the exact solver to the node
clock's time, whatever interval has really passed (late ticks cost no accuracy; the
simulation never drifts from the clock; with ``use_sim_time`` it follows ``/clock``).
Everything it receives and publishes can be recorded to a bag
(:mod:`lv_aeroelastic.recording`), off the tick path.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from .main import run
from .parameters import declare, ros_value
from ..core import diagnostics
from ..core.flow_state import check_aoa, check_mach
from ..core.params import make_parameters, SPECS
from ..core.simulation import Simulation
from ..errors import InputError, ParameterError, RecordingError
from ..storage import topics as interface
from ..storage.bags import BagWriter, Recorder, unique_bag_path
from ..storage.messages import flow_state_text

NODE_NAME = 'aeroelastic_node'
OUTPUT_DEPTH = 10


class AeroelasticNode(Node):
    """Subscribes mach and angle_of_attack; publishes displacement, force, envelope, ..."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        try:
            self.params = make_parameters(declare(self, SPECS))
        except rclpy.exceptions.ParameterException as err:
            raise ParameterError(str(err)) from None
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.sim: Simulation | None = None
        self.t0_ns: int | None = None
        self._latest = [math.nan, 0.0]
        self._pending: dict[int, Float64] = {}
        self._last_ns = 0
        self._mach_stamp_ns: int | None = None
        self.counters = {'ticks': 0, 'tick_overruns': 0, 'dropped_inputs': 0,
                         'stale_input_exits': 0}
        self._stale = False
        self._last_tick_wall = None
        self._last_flow = None
        self._last_diag_ns = 0
        self.recorder: Recorder | None = None

        input_qos = (qos_profile_sensor_data if self.params.sensor_qos
                     else QoSProfile(depth=OUTPUT_DEPTH))
        self.create_subscription(Float64, 'mach', self._on_mach, input_qos)
        self.create_subscription(Float64, 'angle_of_attack', self._on_aoa, input_qos)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        classes = {interface.FLOAT64: Float64, interface.STRING: String,
                   interface.JOINT_STATE: JointState}
        self.pubs = {name: self.create_publisher(
            classes[type_name], name, latched if name == 'flow_state' else OUTPUT_DEPTH)
            for name, type_name in interface.OUTPUTS.items()}
        self.diag_pub = self.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                              OUTPUT_DEPTH)
        self.create_service(Trigger, 'reset', self._on_reset)
        # the absolute names after namespace and remapping, as a recording names them
        self.names = {name: self.resolve_topic_name(name)
                      for name in (*interface.INPUTS, *interface.OUTPUTS)}
        if self.params.record_path:
            self._start_recording(self.params.record_path, input_qos)
        self.timer = self.create_timer(1.0 / self.params.rate_hz, self._tick)
        self.get_logger().info(
            f'{NODE_NAME}: f={self.params.frequency_hz:g} Hz, zeta={self.params.damping_ratio:g},'
            f' dt={self.params.flow_lag_s:g} s, z_cr={self.params.critical_deflection:g}, '
            f'{self.params.rate_hz:g} Hz'
            + (f', recording to {self.recorder.writer.folder}' if self.recorder else ''))

    # parameters ---------------------------------------------------------------------------
    def _changes(self, parameters: list[Parameter]) -> dict:
        return {p.name: ros_value(p.value) for p in parameters
                if p.name in {s.name for s in SPECS}}

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        try:
            make_parameters(self._changes(parameters), base=self.params)
        except ParameterError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        old = self.params
        self.params = make_parameters(self._changes(parameters), base=old)
        if self.sim is not None:
            self.sim.reconfigure(self.params)
        if self.params.rate_hz != old.rate_hz:
            self.timer.cancel()
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / self.params.rate_hz, self._tick)
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}={p.value}' for p in parameters))

    # recording ----------------------------------------------------------------------------
    def _start_recording(self, path: str, input_qos: QoSProfile) -> None:
        try:
            writer = BagWriter(unique_bag_path(path))
        except RecordingError as err:
            self.get_logger().error(f'{err}; simulating without recording')
            return
        self.recorder = Recorder(writer)
        reliable = input_qos is not qos_profile_sensor_data
        for name, type_name in interface.INPUTS.items():
            self.recorder.add_topic(self.names[name], type_name,
                                    interface.qos_profile(reliable, input_qos.depth))
        for name, type_name in interface.OUTPUTS.items():
            self.recorder.add_topic(self.names[name], type_name, interface.STATE_QOS
                                    if name == 'flow_state' else interface.OUTPUT_QOS)
        self.recorder.add_topic(interface.DIAGNOSTICS, interface.DIAGNOSTIC_ARRAY,
                                interface.OUTPUT_QOS)

    def _record(self, topic: str, msg, t_ns: int) -> None:
        if self.recorder is not None:
            self.recorder.write(topic, serialize_message(msg), t_ns)

    def close(self) -> None:
        """Finish the recording (summary, metadata.yaml); safe to call twice."""
        if self.recorder is not None:
            self.recorder.close()
            if self.recorder.error:
                print(f'{NODE_NAME}: {self.recorder.error}', file=sys.stderr)
            else:
                print(f'{NODE_NAME}: recording closed: {self.recorder.writer.folder}',
                      file=sys.stderr)

    # inputs -------------------------------------------------------------------------------
    def _on_mach(self, msg: Float64) -> None:
        self._take_input(0, msg)

    def _on_aoa(self, msg: Float64) -> None:
        self._take_input(1, msg)

    def _take_input(self, index: int, msg: Float64) -> None:
        value = msg.data
        try:
            (check_mach if index == 0 else check_aoa)(value)
        except InputError as err:
            self.counters['dropped_inputs'] += 1
            self.get_logger().warn(f'dropped input: {err}', throttle_duration_sec=1.0)
            return
        self._latest[index] = value
        if self.sim is None:
            self._pending[index] = msg  # before the first tick (or /clock): applied at t0
            return
        # arrival time, never behind the state (a tick may have read the clock later)
        now_ns = max(self.get_clock().now().nanoseconds, self._last_ns)
        self._last_ns = now_ns
        if index == 0:
            self._mach_stamp_ns = now_ns
        if not math.isnan(self._latest[0]):
            # applied at its arrival time, as a replay of the recording applies it
            if self.sim.apply_inputs((now_ns - self.t0_ns) * 1e-9, *self._latest):
                self._publish_flow(now_ns)  # a regime change goes out now, not next tick
            self._stale = False
        self._record(self.names['mach' if index == 0 else 'angle_of_attack'], msg, now_ns)

    def _on_reset(self, request, response):
        if self.sim is not None:
            self.sim.reset(self.sim.solver.t)
        response.success = True
        response.message = 'bending mode reset to its initial condition'
        return response

    # the tick -----------------------------------------------------------------------------
    def _tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:
            return  # use_sim_time and no /clock yet
        wall = time.monotonic()
        if self._last_tick_wall is not None and \
                wall - self._last_tick_wall > 1.5 / self.params.rate_hz:
            self.counters['tick_overruns'] += 1
        self._last_tick_wall = wall
        if self.sim is None:
            self.t0_ns = now_ns
            self.sim = Simulation(self.params, always_active=False, t0=0.0, record=False)
            if self.recorder is not None:
                self.recorder.set_origin(now_ns)
            for index, msg in sorted(self._pending.items()):
                self._record(self.names[('mach', 'angle_of_attack')[index]], msg, now_ns)
                if index == 0:
                    self._mach_stamp_ns = now_ns
        if now_ns < self._last_ns:
            return  # the clock went back (sim time restarted); hold until it catches up
        self._last_ns = now_ns
        t = (now_ns - self.t0_ns) * 1e-9
        sim = self.sim
        if self._pending and not math.isnan(self._latest[0]):
            sim.apply_inputs(t, *self._latest)  # what arrived before the first tick
            self._stale = False
        self._pending.clear()
        age = (now_ns - self._mach_stamp_ns) * 1e-9 if self._mach_stamp_ns else math.inf
        if sim.active and age > self.params.input_timeout_s:
            sim.leave_regime(t)
            self._stale = True
            self.counters['stale_input_exits'] += 1
            self.get_logger().warn(f'no mach for {age:.2f} s: leaving the coupling regime',
                                   throttle_duration_sec=1.0)
        sim.advance(t)
        self.counters['ticks'] += 1
        self._publish(now_ns, age)

    def _publish(self, now_ns: int, age: float) -> None:
        s = self.sim.solver
        stamp = rclpy.time.Time(nanoseconds=now_ns).to_msg()
        values = {'displacement': s.z, 'force': s.force,
                  'envelope': float(self.sim.envelope(s.t)), 'amplitude': s.amplitude}
        for name, value in values.items():
            msg = Float64(data=value)
            self.pubs[name].publish(msg)
            self._record(self.names[name], msg, now_ns)
        joint = JointState()
        joint.header.stamp = stamp
        joint.header.frame_id = self.params.frame_id
        joint.name = [interface.JOINT_NAME]
        joint.position, joint.velocity, joint.effort = [s.z], [s.v], [s.force]
        self.pubs['bending_mode'].publish(joint)
        self._record(self.names['bending_mode'], joint, now_ns)
        self._publish_flow(now_ns)
        if now_ns - self._last_diag_ns >= 1_000_000_000:
            self._last_diag_ns = now_ns
            self._publish_diagnostics(stamp, now_ns, age)

    def _publish_flow(self, now_ns: int) -> None:
        """Publish ``flow_state`` if the regime or a side changed since the last one."""
        flow = (self.sim.active, self.sim.solver.flow.describe())
        if flow != self._last_flow:
            self._last_flow = flow
            msg = String(data=flow_state_text(*flow))
            self.pubs['flow_state'].publish(msg)
            self._record(self.names['flow_state'], msg, now_ns)

    def _publish_diagnostics(self, stamp, now_ns: int, age: float) -> None:
        extra = dict(self.counters, input_age_s=f'{age:.3f}')
        if self.recorder is not None:
            extra.update(recording=self.recorder.error or str(self.recorder.writer.folder),
                         recording_backlog=self.recorder.backlog(),
                         recording_dropped=self.recorder.dropped)
        level, text, values = diagnostics.simulation_status(self.sim, extra)
        if self._stale:
            level, text = max(level, diagnostics.WARN), f'stale input ({age:.1f} s): {text}'
        if self.recorder is not None and self.recorder.error:
            level, text = max(level, diagnostics.WARN), f'{self.recorder.error}; {text}'
        status = DiagnosticStatus(level=bytes([level]), name=diagnostics.NAME, message=text,
                                  hardware_id='lv_aeroelastic',
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = stamp
        self.diag_pub.publish(array)
        self._record(interface.DIAGNOSTICS, array, now_ns)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run lv_aeroelastic aeroelastic_node``."""
    return run(NODE_NAME, AeroelasticNode, (ParameterError,), args)


if __name__ == '__main__':
    sys.exit(main())
