# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``aeroelastic_node``: the bending modes on the ROS 2 graph, in real time.

A thin adapter over :class:`~lv_aeroelastic.core.simulation.Simulation`: it declares the
parameters of :mod:`lv_aeroelastic.core.params`, applies each valid Mach and angle-of-attack
sample at its arrival time, and on a timer at ``rate_hz`` advances the exact solver to the
node clock's time, whatever interval has really passed (late ticks cost no accuracy; the
simulation never drifts from the clock; with ``use_sim_time`` it follows ``/clock``).
Everything it receives and publishes can be recorded to a bag, off the tick path.

With ``vehicle`` (a vehicle file, MODEL.md section 7) it simulates N modes in physical units:
``bending_mode`` carries one joint per mode (q_i, q_i', modal force phi_i(x_f) F), the node
adds ``fairing_deflection`` y_f (m) and an ``imu/<sensor>`` (sensor_msgs/Imu) per sensor, at
the sensor's own grid t0 + k / rate with each reading stamped at its own time, so the readings
equal those of an offline run of the same inputs, noise included. Without it the paper's
normalized single mode (Eq. 1) is simulated exactly as before. Buffet (MODEL.md section 8)
adds ``buffet_force``.

Rigid-body overlay: while ``imu/<sensor>/rigid`` messages arrive (each fresher than
``input_timeout_s``), every one is republished on ``imu/<sensor>`` with its own stamp, frame
and covariances, plus the bending contribution at its arrival time (the bending rate added to
the plane's angular_velocity axis, the bending acceleration to the plane's
linear_acceleration axis, no noise of the node's own: the rigid source carries the sensor
errors), and the node's own readings of that sensor are withheld; they resume when the rigid
input stops.

Faults (issue 9) are parameters: ``fault_flow_state``, ``fault_frequency_scale`` and one
``fault_<sensor>`` per vehicle sensor (none, off, stuck, bias:<value>, noise:<factor>).
Every live change of a simulation parameter is applied at its time through
:meth:`Simulation.change`, logged, shown in ``/diagnostics`` and published (and recorded) on
the latched ``faults`` topic as JSON ``{"t": s, "changed": {...}, "faults": {...}}``: ``t``
the simulation time of the change, ``changed`` the overrides applied then, ``faults`` every
fault's value after it. ``Simulation.run(..., changes=[(t, changed), ...])`` over a bag's
``faults`` messages reproduces the run. The first message (t = 0) holds the start-up faults
that differ from the defaults.

With ``managed:=true`` the node is a lifecycle node (:mod:`lv_aeroelastic.ros.managed`); the
logic is the one :class:`Runtime` either way.
"""

from __future__ import annotations

import json
import math
import sys
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from rclpy.serialization import serialize_message
from rclpy.service import Service
from rclpy.subscription import Subscription
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from .main import run
from .parameters import declare, ros_value
from ..core import diagnostics
from ..core.flow_state import check_aoa, check_mach
from ..core.params import make_parameters, SPEC_BY_NAME, SPECS
from ..core.sensors import SensorFault
from ..core.simulation import Simulation
from ..core.vehicle import check_sensor_name
from ..errors import InputError, ParameterError, RecordingError
from ..storage import topics as interface
from ..storage.bags import BagWriter, Recorder, unique_bag_path
from ..storage.config import load_vehicle
from ..storage.messages import flow_state_text

NODE_NAME = 'aeroelastic_node'
OUTPUT_DEPTH = 10
# faults that are parameters of SPECS; a sensor's is fault_<sensor>
MODEL_FAULTS = ('fault_flow_state', 'fault_frequency_scale')
# parameters the simulation does not read: a live change of one is not a simulation change
NOT_SIMULATED = frozenset({'rate_hz'} | {s.name for s in SPECS if s.group == 'node'})
AXES = ('x', 'y', 'z')


def fault_name(sensor: str) -> str:
    """Return the fault parameter of a sensor: ``fault_<sensor>``."""
    return f'fault_{sensor}'


def faults_text(t: float, changed: dict, faults: dict) -> str:
    """Return the ``faults`` topic's JSON (floats as repr: ``t`` reads back the same)."""
    return json.dumps({'t': t, 'changed': changed, 'faults': faults}, separators=(',', ':'),
                      sort_keys=True)


def reason(err: Exception) -> str:
    """Return an rclpy parameter exception as 'name: text' (its args: text, name)."""
    if len(err.args) == 2 and isinstance(err.args[1], str):
        return f'{err.args[1]}: {err.args[0]}'
    return str(err)


def stamp_of(t_ns: int) -> Time:
    """Return the builtin_interfaces/Time of integer nanoseconds."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class Runtime:
    """
    The simulation, its inputs, outputs, faults and recording on one ROS node.

    Used by the plain :class:`AeroelasticNode` (configured and active from the start) and by
    the lifecycle shell of :mod:`lv_aeroelastic.ros.managed`: :meth:`configure` declares and
    validates the parameters, loads the vehicle and creates the topics; :meth:`activate`
    opens the recording and starts the timer (the simulation clock starts at the first tick
    after it); :meth:`deactivate` stops the timer, the inputs and the recording;
    :meth:`cleanup` closes the bag and removes what configure created.
    """

    def __init__(self, node: Node):
        self.node = node
        self.params = None
        self.vehicle = None
        self.sim: Simulation | None = None
        self.recorder: Recorder | None = None
        self.live = None  # the Foxglove live view (foxglove_port), a second sink
        self._recording_closed = False
        self.timer = None
        self.active = False
        self._entities: list = []
        self._callbacks_added = False
        self.counters: dict[str, int] = {}
        self.sensor_faults: dict[str, str] = {}   # fault_<sensor>: its parameter text
        self._startup: dict = {}

    # configuration ------------------------------------------------------------------------
    def configure(self) -> None:
        """Declare and validate parameters, load the vehicle, create topics; ParameterError."""
        node = self.node
        try:
            values = declare_missing(node, SPECS)
        except rclpy.exceptions.ParameterException as err:
            raise ParameterError(reason(err)) from None
        self.params = make_parameters(values)
        self.vehicle = load_vehicle(self.params.vehicle) if self.params.vehicle else None
        sensors = [s.name for s in self.vehicle.sensors] if self.vehicle else []
        for name in sensors:
            check_sensor_name(name, f'{self.params.vehicle}: sensor name')  # the one rule
        fault_specs = [fault_name(name) for name in sensors]
        try:
            texts = declare_strings(node, fault_specs, 'none', 'IMU fault: none, off, stuck, '
                                    'bias:<value> (added to the signal axes), noise:<factor> '
                                    '(the noise times factor)')
        except rclpy.exceptions.ParameterException as err:
            raise ParameterError(reason(err)) from None
        for name, text in texts.items():
            SensorFault.parse(text, name)
        self.sensor_faults = texts
        self.sim = Simulation(self.params, vehicle=self.vehicle, always_active=False, t0=0.0,
                              record=False)
        self.sim.go_live()  # IMU readings on the sensors' grid, as offline; buffet ahead
        for name, text in texts.items():
            self.sim.set_sensor_fault(name[len('fault_'):], text)
        # what a replay must apply at t = 0 to start as this run did
        self._startup = {k: getattr(self.params, k) for k in MODEL_FAULTS
                         if getattr(self.params, k) != SPEC_BY_NAME[k].default}
        self._startup.update({k: v for k, v in texts.items() if v != 'none'})
        self._reset_state()
        self._create_entities(sensors)
        if not self._callbacks_added:
            node.add_on_set_parameters_callback(self._validate_parameters)
            node.add_post_set_parameters_callback(self._apply_parameters)
            self._callbacks_added = True
        p = self.params
        if self.vehicle is None:
            text = (f'f={p.frequency_hz:g} Hz, zeta={p.damping_ratio:g}, dt={p.flow_lag_s:g} s,'
                    f' z_cr={p.critical_deflection:g}')
        else:
            text = (f'vehicle {p.vehicle}: {len(self.vehicle.modes)} modes, sensors '
                    f'{", ".join(sensors) or "none"}')
        node.get_logger().info(f'{NODE_NAME}: {text}, {p.rate_hz:g} Hz'
                               + (', buffet' if self.buffet else ''))

    def _reset_state(self) -> None:
        self.t0_ns: int | None = None
        self._latest = [math.nan, 0.0]
        self._pending: dict[int, Float64] = {}
        self._last_ns = 0
        self._mach_stamp_ns: int | None = None
        self.counters = {'ticks': 0, 'tick_overruns': 0, 'dropped_inputs': 0,
                         'stale_input_exits': 0, 'rigid_inputs': 0}
        self._stale = False
        self._last_tick_wall = None
        self._last_flow = None
        self._last_diag_ns = 0
        self._rigid_ns: dict[str, int] = {}
        self._overlay_last: dict[str, tuple] = {}

    def _create_entities(self, sensors: list[str]) -> None:
        node = self.node
        self.input_qos = (qos_profile_sensor_data if self.params.sensor_qos
                          else QoSProfile(depth=OUTPUT_DEPTH))
        self.latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.buffet = self.sim.solver.buffet is not None
        self.outputs = interface.run_outputs(self.vehicle is not None, sensors, self.buffet)
        classes = {interface.FLOAT64: Float64, interface.STRING: String,
                   interface.JOINT_STATE: JointState, interface.IMU: Imu}
        self.pubs = {name: node.create_publisher(
            classes[type_name], name, self.latched if name == 'flow_state' else OUTPUT_DEPTH)
            for name, type_name in self.outputs.items()}
        self.pubs[interface.FAULTS] = node.create_publisher(String, interface.FAULTS,
                                                            self.latched)
        self.diag_pub = node.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                              OUTPUT_DEPTH)
        subs = [node.create_subscription(Float64, 'mach', self._on_mach, self.input_qos),
                node.create_subscription(Float64, 'angle_of_attack', self._on_aoa,
                                         self.input_qos)]
        for name in sensors:
            subs.append(node.create_subscription(
                Imu, interface.rigid_topic(name),
                lambda msg, name=name: self._on_rigid(name, msg), self.input_qos))
        self._entities = [*self.pubs.values(), self.diag_pub, *subs,
                          node.create_service(Trigger, 'reset', self._on_reset)]
        # the absolute names after namespace and remapping, as a recording names them
        rigid = [interface.rigid_topic(name) for name in sensors]
        self.names = {name: node.resolve_topic_name(name) for name in (
            *interface.INPUTS, *rigid, *self.outputs, interface.FAULTS)}
        self.imu_msgs = {}
        for model_name, model in self.sim.imus.items():
            msg = Imu()
            msg.header.frame_id = model.sensor.frame_id
            # REP 145: no orientation estimate; white-noise variance on each rate/accel axis
            msg.orientation_covariance[0] = -1.0
            for k in (0, 4, 8):
                msg.angular_velocity_covariance[k] = model.gyro_variance
                msg.linear_acceleration_covariance[k] = model.accel_variance
            self.imu_msgs[model_name] = msg
        # the tick's publishing order, resolved once
        floats = ['displacement', 'force', 'envelope', 'amplitude']
        if self.vehicle is not None:
            floats.append(interface.FAIRING_DEFLECTION)
        if self.buffet:
            floats.append(interface.BUFFET_FORCE)
        self._float_pubs = [(self.pubs[name], self.names[name]) for name in floats]
        self._joint_names = list(self.sim.vehicle.joint_names)
        self._fairing_shape = list(self.sim.vehicle.fairing_shape)
        self._imu_out = {name: (self.pubs[interface.imu_topic(name)],
                                self.names[interface.imu_topic(name)], msg)
                         for name, msg in self.imu_msgs.items()}

    def activate(self) -> None:
        """Open the recording (first activation), start the timer and take inputs."""
        if self.params.record_path and self.recorder is None:
            self._start_recording(self.params.record_path)
        if self.params.foxglove_port and self.live is None:
            self._start_live_view()
        self._last_tick_wall = None
        self.timer = self.node.create_timer(1.0 / self.params.rate_hz, self._tick)
        self.active = True

    def deactivate(self) -> None:
        """Stop the timer, inputs and recording; the simulation state is kept."""
        self.active = False
        if self.timer is not None:
            self.timer.cancel()
            self.node.destroy_timer(self.timer)
            self.timer = None

    def cleanup(self) -> None:
        """Deactivate, close the bag, remove topics and the simulation (back to unconfigured)."""
        self.deactivate()
        self.close()
        self.recorder = None
        node = self.node
        for entity in self._entities:
            if isinstance(entity, Publisher):
                node.destroy_publisher(entity)
            elif isinstance(entity, Subscription):
                node.destroy_subscription(entity)
            elif isinstance(entity, Service):
                node.destroy_service(entity)
        self._entities = []
        self.sim = None

    def close(self) -> None:
        """Finish the recording (summary, metadata.yaml); safe to call twice."""
        if self.live is not None:
            self.live.close()
            self.live = None
        if self.recorder is not None and not self._recording_closed:
            self._recording_closed = True
            self.recorder.close()
            if self.recorder.error:
                print(f'{NODE_NAME}: {self.recorder.error}', file=sys.stderr)
            else:
                print(f'{NODE_NAME}: recording closed: {self.recorder.writer.folder}',
                      file=sys.stderr)

    # parameters ---------------------------------------------------------------------------
    def _split(self, parameters: list[Parameter]) -> tuple[dict, dict]:
        """(SPECS changes, sensor fault changes) among ``parameters``."""
        specs, sensors = {}, {}
        for p in parameters:
            if p.name in SPEC_BY_NAME:
                specs[p.name] = ros_value(p.value)
            elif p.name in self.sensor_faults:
                sensors[p.name] = p.value
        return specs, sensors

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        if self.params is None:
            return SetParametersResult(successful=True)
        specs, sensors = self._split(parameters)
        try:
            new = make_parameters(specs, base=self.params)
            for name, text in sensors.items():
                SensorFault.parse(text, name)
            if new.model == 'linearized' and self.sim is not None:
                # Eqs. 39-40 need a limit cycle (or linearized_amplitude): refuse it here,
                # not in the post-set callback
                Simulation(new, vehicle=self.vehicle, always_active=False, record=False)
        except ParameterError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        if self.params is None:
            return
        specs, sensors = self._split(parameters)
        old = self.params
        self.params = make_parameters(specs, base=old)
        self.sensor_faults.update(sensors)
        changed = {k: v for k, v in specs.items() if k not in NOT_SIMULATED}
        changed.update(sensors)
        if changed and self.sim is not None:
            self._change(changed)
        if self.params.rate_hz != old.rate_hz and self.timer is not None:
            self.timer.cancel()
            self.node.destroy_timer(self.timer)
            self.timer = self.node.create_timer(1.0 / self.params.rate_hz, self._tick)
        self.node.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}={p.value}' for p in parameters))

    def fault_values(self) -> dict:
        """Every fault's current value (the ``faults`` topic, diagnostics)."""
        out = {k: getattr(self.params, k) for k in MODEL_FAULTS}
        out.update(self.sensor_faults)
        return out

    def _change(self, changed: dict) -> None:
        """Apply simulation changes now (before the first tick: at t = 0) and publish them."""
        sim = self.sim
        if self.t0_ns is None:
            # not started: applied at t = 0 without advancing (no IMU reading is taken
            # before them), as a replay applies a change at t = 0 before sampling t = 0
            model = {k: v for k, v in changed.items() if k not in self.sensor_faults}
            for key, value in changed.items():
                if key in self.sensor_faults:
                    sim.set_sensor_fault(key[len('fault_'):], value)
            if model:
                sim.reconfigure(make_parameters(model, base=sim.params))
            self._startup.update(changed)
            return
        now_ns = max(self.node.get_clock().now().nanoseconds, self._last_ns)
        self._last_ns = now_ns
        t = (now_ns - self.t0_ns) * 1e-9
        sim.change(t, changed)
        self.node.get_logger().info(f'change at t={t:.6f} s: ' + ', '.join(
            f'{k}={v}' for k, v in changed.items()))
        self._publish_faults(t, changed, now_ns)

    def _publish_faults(self, t: float, changed: dict, now_ns: int) -> None:
        msg = String(data=faults_text(t, changed, self.fault_values()))
        self.pubs[interface.FAULTS].publish(msg)
        self._record(self.names[interface.FAULTS], msg, now_ns)

    # recording ----------------------------------------------------------------------------
    def _start_recording(self, path: str) -> None:
        try:
            writer = BagWriter(unique_bag_path(path))
        except RecordingError as err:
            self.node.get_logger().error(f'{err}; simulating without recording')
            return
        self.recorder = Recorder(writer)
        self._recording_closed = False
        self._add_topics(self.recorder)
        self.node.get_logger().info(f'recording to {writer.folder}')

    def _start_live_view(self) -> None:
        from .live_view import LiveView  # imports foxglove-sdk only when asked for
        try:
            self.live = LiveView(self.node, self.params.foxglove_host, self.params.foxglove_port,
                                 services={'reset': (Trigger, self._on_reset)},
                                 max_rate_hz=self.params.foxglove_rate_hz)
        except RecordingError as err:
            self.node.get_logger().error(f'{err}; simulating without it')
            return
        self._add_topics(self.live)

    def _add_topics(self, sink) -> None:
        """Declare every topic recorded or served on ``sink`` (Recorder, LiveView)."""
        reliable = self.input_qos is not qos_profile_sensor_data
        input_qos = interface.qos_profile(reliable, self.input_qos.depth)
        for name, type_name in interface.INPUTS.items():
            sink.add_topic(self.names[name], type_name, input_qos)
        for name in self.sim.imus:
            sink.add_topic(self.names[interface.rigid_topic(name)], interface.IMU, input_qos)
        for name, type_name in self.outputs.items():
            sink.add_topic(self.names[name], type_name, interface.STATE_QOS
                           if name == 'flow_state' else interface.OUTPUT_QOS)
        sink.add_topic(self.names[interface.FAULTS], interface.STRING, interface.STATE_QOS)
        sink.add_topic(interface.DIAGNOSTICS, interface.DIAGNOSTIC_ARRAY, interface.OUTPUT_QOS)

    def _record(self, topic: str, msg, t_ns: int) -> None:
        # one serialization feeds both sinks: the bag, and the live view when a client wants it
        live = self.live is not None and self.live.wants(topic)
        if self.active and (self.recorder is not None or live):
            data = serialize_message(msg)
            if self.recorder is not None:
                self.recorder.write(topic, data, t_ns)
            if live:
                self.live.write(topic, data, t_ns)

    # inputs -------------------------------------------------------------------------------
    def _on_mach(self, msg: Float64) -> None:
        self._take_input(0, msg)

    def _on_aoa(self, msg: Float64) -> None:
        self._take_input(1, msg)

    def _take_input(self, index: int, msg: Float64) -> None:
        if not self.active:
            return
        value = msg.data
        try:
            (check_mach if index == 0 else check_aoa)(value)
        except InputError as err:
            self.counters['dropped_inputs'] += 1
            self.node.get_logger().warn(f'dropped input: {err}', throttle_duration_sec=1.0)
            return
        self._latest[index] = value
        if self.t0_ns is None:
            self._pending[index] = msg  # before the first tick (or /clock): applied at t0
            return
        # arrival time, never behind the state (a tick may have read the clock later)
        now_ns = max(self.node.get_clock().now().nanoseconds, self._last_ns)
        self._last_ns = now_ns
        if index == 0:
            self._mach_stamp_ns = now_ns
        if not math.isnan(self._latest[0]):
            # applied at its arrival time, as a replay of the recording applies it
            if self.sim.apply_inputs((now_ns - self.t0_ns) * 1e-9, *self._latest):
                self._publish_flow(now_ns)  # a regime change goes out now, not next tick
            self._stale = False
        self._record(self.names['mach' if index == 0 else 'angle_of_attack'], msg, now_ns)

    def _on_rigid(self, name: str, msg: Imu) -> None:
        """Republish a rigid-body IMU message plus the bending contribution now."""
        if not self.active or self.t0_ns is None:
            return
        now_ns = max(self.node.get_clock().now().nanoseconds, self._last_ns)
        self._last_ns = now_ns
        self._rigid_ns[name] = now_ns
        self.counters['rigid_inputs'] += 1
        self._record(self.names[interface.rigid_topic(name)], msg, now_ns)
        t = (now_ns - self.t0_ns) * 1e-9
        sim = self.sim
        # the readings due up to now go out first (this sensor's are withheld)
        self._publish_imu(sim.take_imu(t), now_ns)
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

    def _on_reset(self, request, response):
        if self.sim is not None and self.t0_ns is not None:
            self.sim.reset(self.sim.solver.t)
        response.success = True
        response.message = 'bending mode reset to its initial condition'
        return response

    # the tick -----------------------------------------------------------------------------
    def _start(self, now_ns: int) -> None:
        """Start the simulation clock at the first tick (t = 0 at now_ns)."""
        self.t0_ns = now_ns
        if self.recorder is not None:
            self.recorder.set_origin(now_ns)
        for index, msg in sorted(self._pending.items()):
            self._record(self.names[('mach', 'angle_of_attack')[index]], msg, now_ns)
            if index == 0:
                self._mach_stamp_ns = now_ns
        self._publish_faults(0.0, dict(self._startup), now_ns)

    def _tick(self) -> None:
        now_ns = self.node.get_clock().now().nanoseconds
        if now_ns == 0:
            return  # use_sim_time and no /clock yet
        wall = time.monotonic()
        if self._last_tick_wall is not None and \
                wall - self._last_tick_wall > 1.5 / self.params.rate_hz:
            self.counters['tick_overruns'] += 1
        self._last_tick_wall = wall
        if self.t0_ns is None:
            self._start(now_ns)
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
            self.node.get_logger().warn(
                f'no mach for {age:.2f} s: leaving the coupling regime',
                throttle_duration_sec=1.0)
        if sim.imus:
            readings = sim.take_imu(t)  # advances to t, with the readings due on the way
        else:
            sim.advance(t)
            readings = None
        self.counters['ticks'] += 1
        self._publish(now_ns, age)
        if readings:
            self._publish_imu(readings, now_ns)

    def _publish(self, now_ns: int, age: float) -> None:
        sim = self.sim
        s = sim.solver
        v = sim.vehicle
        stamp = stamp_of(now_ns)
        y = s.y
        # z = y_f / y_s exactly as ExactSolver.z computes it, from one phi @ q
        values = [y / s.system.y_s, s.force, float(sim.envelope(s.t)), s.amplitude]
        if self.vehicle is not None:
            values.append(y)
        if self.buffet:
            values.append(s.buffet_force / v.force_unit_n)
        for (pub, name), value in zip(self._float_pubs, values):
            msg = Float64(data=value)
            pub.publish(msg)
            self._record(name, msg, now_ns)
        joint = JointState()
        joint.header.stamp = stamp
        joint.header.frame_id = self.params.frame_id
        if self.vehicle is None:
            joint.name = [interface.JOINT_NAME]
            joint.position, joint.velocity, joint.effort = [values[0]], [s.v], [values[1]]
        else:
            # modal force phi_i(x_f) F, F = F0 xi + b (the linearized model has no F0 xi)
            total = ((0.0 if s.linear_active else v.force_n * values[1]) + s.buffet_force) \
                / v.force_unit_n
            joint.name = self._joint_names
            joint.position = s.q.tolist()
            joint.velocity = s.qd.tolist()
            joint.effort = [phi * total for phi in self._fairing_shape]
        self.pubs['bending_mode'].publish(joint)
        self._record(self.names['bending_mode'], joint, now_ns)
        self._publish_flow(now_ns)
        if now_ns - self._last_diag_ns >= 1_000_000_000:
            self._last_diag_ns = now_ns
            self._publish_diagnostics(stamp, now_ns, age)

    def _publish_imu(self, readings: dict, now_ns: int) -> None:
        """Each IMU reading at its own stamp, t0 + t; withheld while a rigid input is fresh."""
        timeout_ns = self.params.input_timeout_s * 1e9
        t0_ns = self.t0_ns
        for name, samples in readings.items():
            rigid_ns = self._rigid_ns.get(name)
            if rigid_ns is not None and now_ns - rigid_ns <= timeout_ns:
                continue  # the rigid overlay is in charge of this sensor
            pub, record_name, msg = self._imu_out[name]
            w, a, stamp = msg.angular_velocity, msg.linear_acceleration, msg.header.stamp
            for t, rate, accel in zip(samples.time_s.tolist(),
                                      samples.angular_velocity.tolist(),
                                      samples.linear_acceleration.tolist()):
                t_ns = t0_ns + int(round(t * 1e9))
                stamp.sec, stamp.nanosec = divmod(t_ns, 1_000_000_000)
                w.x, w.y, w.z = rate
                a.x, a.y, a.z = accel
                pub.publish(msg)
                self._record(record_name, msg, t_ns)

    def _publish_flow(self, now_ns: int) -> None:
        """Publish ``flow_state`` if the regime or a side changed since the last one."""
        flow = (self.sim.active, self.sim.solver.flow.describe())
        if flow != self._last_flow:
            self._last_flow = flow
            msg = String(data=flow_state_text(*flow))
            self.pubs['flow_state'].publish(msg)
            self._record(self.names['flow_state'], msg, now_ns)

    def _publish_diagnostics(self, stamp, now_ns: int, age: float) -> None:
        # the core's key/values: analytic values (the dominant mode for a vehicle, labelled),
        # each mode's amplitude, the faults; the node adds its transport counters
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


def declare_missing(node: Node, specs) -> dict:
    """Declare the parameters of ``specs`` not yet declared (a lifecycle re-configure)."""
    fresh = [s for s in specs if not node.has_parameter(s.name)]
    values = declare(node, fresh)
    for spec in specs:
        if spec.name not in values:
            value = node.get_parameter(spec.name).value
            values[spec.name] = ros_value(value) if spec.value_type is tuple else value
    return values


def declare_strings(node: Node, names: list[str], default: str, doc: str) -> dict:
    """Declare live string parameters (the sensors' faults); return their values."""
    out = {}
    for name in names:
        if not node.has_parameter(name):
            node.declare_parameter(name, default, ParameterDescriptor(
                name=name, description=doc,
                additional_constraints='none, off, stuck, bias:<value>, noise:<factor>'))
        out[name] = node.get_parameter(name).value
        if not isinstance(out[name], str):
            raise ParameterError(f'{name}: expected a string, got {out[name]!r}')
    return out


class AeroelasticNode(Node):
    """Subscribes mach and angle_of_attack; publishes displacement, force, envelope, ..."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.runtime = Runtime(self)
        self.runtime.configure()
        self.runtime.activate()

    def close(self) -> None:
        """Finish the recording (summary, metadata.yaml); safe to call twice."""
        self.runtime.close()


def managed_requested() -> bool:
    """
    Whether ``managed:=true`` was given (command line or params file) for this node.

    Read by a short-lived probe node of the same name, so every source of parameter
    overrides counts exactly as it will for the real node.
    """
    probe = rclpy.create_node(NODE_NAME, start_parameter_services=False, enable_rosout=False)
    try:
        value = probe.declare_parameter('managed', False).value
    except rclpy.exceptions.ParameterException as err:
        raise ParameterError(reason(err)) from None
    finally:
        probe.destroy_node()
    return bool(value)


def make_node() -> Node:
    """Return the plain node, or the lifecycle node with ``managed:=true``."""
    if managed_requested():
        from .managed import ManagedAeroelasticNode
        return ManagedAeroelasticNode()
    return AeroelasticNode()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run lv_aeroelastic aeroelastic_node``."""
    return run(NODE_NAME, make_node, (ParameterError,), args)


if __name__ == '__main__':
    sys.exit(main())
