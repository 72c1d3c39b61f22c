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

With ``vehicle`` (a vehicle file, docs/model.md section 7) it simulates N modes in physical units:
``bending_mode`` carries one joint per mode (q_i, q_i', modal force phi_i(x_f) F), the node
adds ``fairing_deflection`` y_f (m) and an ``imu/<sensor>`` (sensor_msgs/Imu) per sensor, at
the sensor's own grid t0 + k / rate with each reading stamped at its own time, so the readings
equal those of an offline run of the same inputs, noise included. Without it the paper's
normalized single mode (Eq. 1) is simulated exactly as before. Buffet (docs/model.md section 8)
adds ``buffet_force``.

Rigid-body overlay: while ``imu/<sensor>/rigid`` messages arrive (each fresher than
``input_timeout_s``), every one is republished on ``imu/<sensor>`` with its own stamp, frame
and covariances, plus the bending contribution at its arrival time (the bending rate added to
the plane's angular_velocity axis, the bending acceleration to the plane's
linear_acceleration axis, no noise of the node's own: the rigid source carries the sensor
errors), and the node's own readings of that sensor are withheld; they resume when the rigid
input stops. Not in lockstep (inputs.RIGID_IMU): there it is dropped with a warning.

Faults are parameters: ``fault_flow_state``, ``fault_frequency_scale`` and one
``fault_<sensor>`` per vehicle sensor (none, off, stuck, bias:<value>, noise:<factor>).
Every live change of a simulation parameter is applied at its time through
:meth:`Simulation.change`, logged, shown in ``/diagnostics`` and published (and recorded) on
the latched ``faults`` topic as JSON ``{"t": s, "changed": {...}, "faults": {...}}``: ``t``
the simulation time of the change, ``changed`` the overrides applied then, ``faults`` every
fault's value after it. ``Simulation.run(..., changes=[(t, changed), ...])`` over a bag's
``faults`` messages reproduces the run. The first message (t = 0) holds the start-up faults
that differ from the defaults.

Closing the loop (docs/model.md section 10). The inputs come from the one table of
:mod:`lv_aeroelastic.storage.inputs`. ``gimbal_command`` (sensor_msgs/JointState: engine names,
commanded angles in rad) is applied from its arrival; unknown names, NaN/inf and ragged
messages are dropped and counted (``/diagnostics``; one log line a second at most). Running
free the inputs are taken by bounded polls (:mod:`lv_aeroelastic.ros.intake`), so a flood
costs a bounded amount of work per poll; what arrives in one poll arrives at one instant, so
only the newest valid sample of each input applies (the others counted as coalesced). A
``flight`` whose file carries gimbal commands plays them at their times, as ``simulate``
does; ``gimbal_command`` messages are then refused, counted and warned of once.
``gimbal_state`` carries each engine's delta, delta' and T delta at ``rate_hz``. ``flight``
makes the node play a flight on its own clock ('' keeps the topics; ``default``, a CSV or bag
path; ``none`` keeps the vehicle in the regime). ``lockstep:=true``
(:mod:`lv_aeroelastic.ros.lockstep`) makes the node own time: frames of 1 /
``lockstep_rate_hz``, each integrated once the flight software's command stamped in it has
arrived. ``duration_s`` ends the run (the bag is closed).

With ``managed:=true`` the node is a lifecycle node (:mod:`lv_aeroelastic.ros.managed`); the
logic is the one :class:`Runtime` either way.
"""

from __future__ import annotations

import json
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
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

from .lockstep import Lockstep
from .main import run
from .node_inputs import CATCH_UP_NS, NodeInputs, POLL_S
from .node_outputs import NodeOutputs, stamp_of  # noqa: F401 (stamp_of: the old name)
from .parameters import declare, ros_value
from ..core.params import make_parameters, quote_hint, SPEC_BY_NAME, SPECS
from ..core.sensors import SensorFault
from ..core.simulation import RESET, Simulation
from ..core.vehicle import check_sensor_name
from ..errors import bounded, FlightError, ParameterError, RecordingError
from ..storage import inputs, messages, topics as interface
from ..storage import provenance
from ..storage.bags import BagWriter, Recorder, unique_bag_path
from ..storage.cdr_layouts import imu_covariances, imu_layout, joint_layout, \
    JointStateFields, wrench_layout
from ..storage.config import load_vehicle_file
from ..storage.flights import read_flight
from ..storage.messages import float64, zero_padding

NODE_NAME = 'aeroelastic_node'
PADDED = {JointState: interface.JOINT_STATE, Imu: interface.IMU}  # CDR with alignment gaps
OUTPUT_DEPTH = 10
MAX_JOINT_LAYOUTS = 64   # recorded JointState layouts cached (names, lengths); then serialized
# A clock more than CATCH_UP_NS ahead of the simulation (a /clock jump, a stalled process) is
# caught up in steps of CATCH_UP_STEP_NS of simulated time, for at most CATCH_UP_WALL_S of wall
# time per tick, so the node keeps serving its services, inputs and signals meanwhile
CATCH_UP_STEP_NS = 1_000_000_000
CATCH_UP_WALL_S = 0.1
# faults that are parameters of SPECS; a sensor's is fault_<sensor>
MODEL_FAULTS = ('fault_flow_state', 'fault_frequency_scale')
# parameters the simulation does not read: a live change of one is not a simulation change
NOT_SIMULATED = frozenset({'rate_hz'} | {s.name for s in SPECS if s.group == 'node'})


def fault_name(sensor: str) -> str:
    """Return the fault parameter of a sensor: ``fault_<sensor>``."""
    return f'fault_{sensor}'


def faults_text(t: float, changed: dict, faults: dict) -> str:
    """Return the ``faults`` topic's JSON (floats as repr: ``t`` reads back the same)."""
    return json.dumps({'t': t, 'changed': changed, 'faults': faults}, separators=(',', ':'),
                      sort_keys=True)


def reason(err: Exception) -> str:
    """Return an rclpy parameter exception as 'name: text' (its args: text, name)."""
    text = str(err)
    if len(err.args) == 2 and isinstance(err.args[1], str):
        text = f'{err.args[1]}: {err.args[0]}'
    if isinstance(err, rclpy.exceptions.InvalidParameterTypeException) and \
            "of type 'BOOL', expecting type 'STRING'" in text:
        # off, on, yes, no: booleans to ROS's YAML parser (its text ends ': <name>')
        name = text.rsplit(': ', 1)[-1]
        return f'{name}: expected a string, got a boolean{quote_hint(True)}'
    return text


class Runtime(NodeInputs, NodeOutputs):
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
        self.vehicle_data: bytes | None = None   # the vehicle file as loaded: the bag keeps it
        self.sim: Simulation | None = None
        self.recorder: Recorder | None = None
        self.live = None  # the Foxglove live view (foxglove_port), a second sink
        self._recording_closed = False
        self.timer = None
        self.poll_timer = None
        self.active = False
        self._entities: list = []
        self._callbacks_added = False
        self.counters: dict[str, int] = {}
        self.sensor_faults: dict[str, str] = {}   # fault_<sensor>: its parameter text
        self._startup: dict = {}
        self.flight = None          # the flight the node plays itself (parameter flight)
        self.engines: list[str] = []
        self.lockstep = None
        self.imu_sent: dict | None = None   # lockstep: the IMU payloads sent in a frame
        self.done = False

    # configuration ------------------------------------------------------------------------
    def configure(self) -> None:
        """Declare and validate parameters, load the vehicle, create topics; ParameterError."""
        node = self.node
        try:
            values = declare_missing(node, SPECS)
        except rclpy.exceptions.ParameterException as err:
            raise ParameterError(reason(err)) from None
        self.params = make_parameters(values)
        self.flight = node_flight(self.params)
        self.vehicle, self.vehicle_data = load_vehicle_file(self.params.vehicle) \
            if self.params.vehicle else (None, None)
        self.engines = [e.name for e in getattr(self.vehicle, 'engines', ())]
        self._flight_commands = flight_commands(self.flight, self.engines, self.params)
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
        self.sim = Simulation(self.params, vehicle=self.vehicle, t0=0.0, record=False,
                              always_active=self.params.flight == 'none'
                              or getattr(self.flight, 'always_active', False))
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
                               + (', buffet' if self.buffet else '')
                               + (f', engines {", ".join(self.engines)}' if self.engines else '')
                               + (f', flight {p.flight}' if p.flight else '')
                               + (f', lockstep at {p.lockstep_rate_hz:g} Hz' if p.lockstep
                                  else ''))

    def _reset_state(self) -> None:
        self.done = False   # a configure after a finished run runs again
        self.t0_ns: int | None = None
        self._latest = [math.nan, 0.0]
        self._pending: dict[int, Float64] = {}
        self._last_ns = 0
        self._mach_stamp_ns: int | None = None
        self.counters = {'ticks': 0, 'tick_overruns': 0, 'dropped_inputs': 0,
                         'stale_input_exits': 0, 'rigid_inputs': 0,
                         'dropped_atmosphere_inputs': 0}
        self._pending_atmosphere: dict = {}   # altitude / qbar before t0: recorded at t0
        self._stale = False
        self._last_tick_wall = None
        self._last_flow = None
        self._last_diag_ns = 0
        self._rigid_ns: dict[str, int] = {}
        self._overlay_last: dict[str, tuple] = {}
        self.counters.update(commands=0, dropped_commands=0, coalesced_commands=0,
                             refused_commands=0, coalesced_inputs=0)
        self._command_ns: int | None = None
        self._pending_command = None
        self._warned_refused = False
        self._flight_next = self._command_next = 0
        self._flight_ns = None if self.flight is None else \
            np.round(self.flight.time_s * 1e9).astype(np.int64)
        self._flight_command_ns = np.round(self.flight.command_times * 1e9).astype(np.int64) \
            if self._flight_commands else np.zeros(0, dtype=np.int64)

    def _create_entities(self, sensors: list[str]) -> None:
        node = self.node
        self.input_qos = (qos_profile_sensor_data if self.params.sensor_qos
                          else QoSProfile(depth=OUTPUT_DEPTH))
        self.latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.buffet = self.sim.solver.buffet is not None
        loads = self.sim.vehicle.load_stations if self.vehicle is not None else ()
        self.outputs = interface.run_outputs(self.vehicle is not None, sensors, self.buffet,
                                             bool(self.engines), loads)
        classes = {interface.FLOAT64: Float64, interface.STRING: String,
                   interface.JOINT_STATE: JointState, interface.IMU: Imu,
                   interface.WRENCH_STAMPED: WrenchStamped}
        depth = self._output_depth()
        self.pubs = {name: node.create_publisher(
            classes[type_name], name, self.latched if name == 'flow_state' else depth)
            for name, type_name in self.outputs.items()}
        self.pubs[interface.FAULTS] = node.create_publisher(String, interface.FAULTS,
                                                            self.latched)
        self.diag_pub = node.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                              OUTPUT_DEPTH)
        subs = self._create_inputs(sensors, depth)
        self._entities = [*self.pubs.values(), self.diag_pub, *subs,
                          node.create_service(Trigger, 'reset', self._on_reset)]
        # the absolute names after namespace and remapping, as a recording names them
        rigid = [inputs.RIGID_IMU.topic_of(name) for name in sensors]
        self.names = {name: node.resolve_topic_name(name) for name in (
            *(spec.topic for spec in inputs.FLIGHT_INPUTS), inputs.GIMBAL_COMMAND.topic,
            *(spec.topic for spec in inputs.ATMOSPHERE_INPUTS),
            *rigid, *self.outputs, interface.FAULTS)}
        # the tick's publishing order and CDR packers, resolved once (node_outputs.py)
        floats = ['displacement', 'force', 'envelope', 'amplitude']
        if self.vehicle is not None:
            floats.append(interface.FAIRING_DEFLECTION)
        if self.buffet:
            floats.append(interface.BUFFET_FORCE)
        self._float_pubs = [(self.pubs[name], self.names[name]) for name in floats]
        self._joint_names = list(self.sim.vehicle.joint_names) if self.vehicle is not None \
            else [interface.JOINT_NAME]
        self._fairing_shape = list(self.sim.vehicle.fairing_shape)
        self._shape_epoch = -1 if self.sim.vehicle.schedule else 0   # -1: take it at once
        self._packers: dict = {}
        imu_topics = {interface.imu_topic(name) for name in self.sim.imus}
        self._output_pubs = [pub for name, pub in self.pubs.items() if name not in imu_topics]
        self._output_pubs.append(self.diag_pub)
        self._matched: set | None = None   # None: ask each publisher at each sample
        self._outputs_matched = False
        self._joint_packers: dict = {}
        self._imu_out = {}
        for name, model in self.sim.imus.items():
            # REP 145: no orientation estimate; white-noise variance on each rate/accel axis
            covariances = imu_covariances(model.gyro_variance, model.accel_variance)
            topic = interface.imu_topic(name)
            self._imu_out[name] = (self.pubs[topic], self.names[topic],
                                   imu_layout(model.sensor.frame_id, covariances).packer(),
                                   int(round(model.sensor.latency_s * 1e9)))
        self._load_out = []   # per load station: publisher, name, packer, moment, shear rows
        if loads:
            moment, shear = self.sim.vehicle.load_matrices()
            plane = self.sim.vehicle.bending_plane
            for k, station in enumerate(loads):
                topic = interface.loads_topic(station)
                self._load_out.append((self.pubs[topic], self.names[topic],
                                       wrench_layout(station, plane).packer(),
                                       moment[k].tolist(), shear[k].tolist()))
        if self.params.lockstep:
            self.lockstep = Lockstep(self, self.params.lockstep_rate_hz, self.params.rate_hz,
                                     self.params.lockstep_timeout_s)
            self._entities.append(self.lockstep.clock_pub)

    def _output_depth(self) -> int:
        """Output history: in lockstep deeper than one frame's samples (none is lost)."""
        if not self.params.lockstep:
            return OUTPUT_DEPTH
        fastest = max([self.params.rate_hz] + [m.rate for m in self.sim.imus.values()])
        return OUTPUT_DEPTH + math.ceil(fastest / self.params.lockstep_rate_hz)

    def activate(self) -> None:
        """Open the recording (first activation), start the timer and take inputs."""
        if self.params.record_path and self.recorder is None:
            self._start_recording(self.params.record_path)
        if self.params.foxglove_port and self.live is None:
            self._start_live_view()
        self._last_tick_wall = None
        self.drain_inputs()   # what waited while inactive (not since configure) is not applied
        if self.lockstep is None:  # in lockstep the frames advance time, not a timer
            self.timer = self.node.create_timer(1.0 / self.params.rate_hz, self._tick)
        self._update_poll_timer()
        self.active = True
        if self.lockstep is not None:   # the open frame offered again, a held answer taken
            self.lockstep.resume()

    def _update_poll_timer(self) -> None:
        """
        Poll the inputs every POLL_S on the steady clock, unless each tick already does.

        The ticks poll too; a timer of its own is needed when they are further apart (a
        lower rate_hz), may stand still (use_sim_time: /clock stopped) or do not run
        (lockstep).
        """
        needed = self.lockstep is not None or self.params.rate_hz * POLL_S < 1.0 or \
            self.node.get_parameter('use_sim_time').value
        if needed and self.poll_timer is None:
            self.poll_timer = self.node.create_timer(
                POLL_S, self.poll_inputs, clock=Clock(clock_type=ClockType.STEADY_TIME))
        elif not needed and self.poll_timer is not None:
            self._destroy_poll_timer()

    def _destroy_poll_timer(self) -> None:
        if self.poll_timer is not None:
            self.poll_timer.cancel()
            self.node.destroy_timer(self.poll_timer)
            self.poll_timer = None

    def deactivate(self) -> None:
        """Stop the timer, inputs and recording; the simulation state is kept."""
        self.active = False
        self._deactivated = True
        if self.timer is not None:
            self.timer.cancel()
            self.node.destroy_timer(self.timer)
            self.timer = None
        self._destroy_poll_timer()

    def cleanup(self) -> None:
        """Deactivate, close the bag, remove topics and the simulation (back to unconfigured)."""
        self.deactivate()
        self.close()
        self.recorder = None
        if self.lockstep is not None:
            self.lockstep.close()
            self.lockstep = None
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
        """Finish the recording (summary, metadata.yaml), end the inputs; safe to call twice."""
        self._destroy_poll_timer()
        self._destroy_inputs()
        dropped = self.counters.get('dropped_atmosphere_inputs', 0)
        if dropped:   # counted, never logged one by one: said once at the end
            print(f'{NODE_NAME}: dropped {dropped} altitude or dynamic_pressure inputs '
                  '(outside the standard atmosphere, or a negative or non-finite qbar)',
                  file=sys.stderr)
            self.counters['dropped_atmosphere_inputs'] = 0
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
        sim_time = self.node.get_parameter('use_sim_time').value
        if self.sim is not None and self.t0_ns is not None and any(
                p.name == 'use_sim_time' and p.value != sim_time for p in parameters):
            # the simulation's time is tied to its clock: the other time base is a jump of
            # decades (it would stop for good, or catch up for ever)
            return SetParametersResult(successful=False, reason='use_sim_time cannot change '
                                       'once the simulation clock has started: restart the '
                                       'node')
        specs, sensors = self._split(parameters)
        if self.lockstep is not None and 'rate_hz' in specs:
            return SetParametersResult(successful=False, reason='rate_hz cannot change in '
                                       'lockstep (the output grid of the frames)')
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
        if self.lockstep is not None:   # live: the next watch of a waiting frame uses it
            self.lockstep.timeout_s = self.params.lockstep_timeout_s
        if self.params.rate_hz != old.rate_hz and self.timer is not None:
            self.timer.cancel()
            self.node.destroy_timer(self.timer)
            self.timer = self.node.create_timer(1.0 / self.params.rate_hz, self._tick)
        if self.active and (self.params.rate_hz != old.rate_hz
                            or any(p.name == 'use_sim_time' for p in parameters)):
            self._update_poll_timer()
        self.node.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}={bounded(p.value)}' for p in parameters))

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
        if self.lockstep is not None:
            # at the next frame time, after its readings and before its outputs, as a replay
            # applies a change (the current frame's outputs are out already)
            self.lockstep.changes.append(changed)
            return
        self.apply_change(self._arrival_ns(), changed)

    def apply_change(self, now_ns: int, changed: dict) -> None:
        """Apply simulation changes at now_ns, log them and publish (record) them on faults."""
        t = (now_ns - self.t0_ns) * 1e-9
        self.sim.change(t, changed)
        self.node.get_logger().info(f'change at t={t:.6f} s: ' + ', '.join(
            f'{k}={bounded(v)}' for k, v in changed.items()))
        self._publish_faults(t, changed, now_ns)

    def _publish_faults(self, t: float, changed: dict, now_ns: int) -> None:
        msg = String(data=faults_text(t, changed, self.fault_values()))
        self.pubs[interface.FAULTS].publish(msg)
        # recorded while inactive too (managed): the change applies then, so a replay needs it
        self._record(self.names[interface.FAULTS], msg, now_ns, inactive=True)

    # recording ----------------------------------------------------------------------------
    def _start_recording(self, path: str) -> None:
        try:
            writer = BagWriter(unique_bag_path(path))
        except RecordingError as err:
            self.node.get_logger().error(f'{err}; simulating without recording')
            return
        try:   # what made the run, first in the file: a recording cut short still has it
            provenance.write(provenance.live(self.params, self.vehicle_data), writer)
        except OSError as err:
            writer.abort()
            self.node.get_logger().error(f'recording to {writer.folder} failed: '
                                         f'{err.strerror or err}; simulating without recording')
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
        # the inputs as the table records them (faults: latched, with the outputs)
        sensor_qos, depth = self.params.sensor_qos, self.input_qos.depth
        for spec in (*inputs.FLIGHT_INPUTS, inputs.GIMBAL_COMMAND, *inputs.ATMOSPHERE_INPUTS):
            sink.add_topic(self.names[spec.topic], spec.type_name, spec.qos(sensor_qos, depth))
        for name in self.sim.imus:
            sink.add_topic(self.names[inputs.RIGID_IMU.topic_of(name)],
                           inputs.RIGID_IMU.type_name, inputs.RIGID_IMU.qos(sensor_qos, depth))
        for name, type_name in self.outputs.items():
            sink.add_topic(self.names[name], type_name, interface.STATE_QOS
                           if name == 'flow_state' else interface.OUTPUT_QOS)
        sink.add_topic(self.names[inputs.FAULTS.topic], inputs.FAULTS.type_name,
                       inputs.FAULTS.qos(sensor_qos))
        sink.add_topic(interface.DIAGNOSTICS, interface.DIAGNOSTIC_ARRAY, interface.OUTPUT_QOS)

    def _record(self, topic: str, msg, t_ns: int, inactive: bool = False) -> None:
        """Record a message object (serialized now; ``inactive``: even while not active)."""
        live = self.live is not None and self.live.wants(topic)
        if (self.active or inactive) and (self.recorder is not None or live):
            kind, padded = type(msg), None
            # a Float64 is its 12 bytes, a JointState (gimbal_command) packed by its layout
            data = float64(msg.data) if kind is Float64 else \
                self._joint_payload(msg) if kind is JointState else None
            if data is None:
                data = serialize_message(msg)
                # Fast-CDR leaves padding bytes as it found them: zeroed (on the writer
                # thread), a run's bytes are a function of its values (lockstep: the same
                # bits every run)
                padded = PADDED.get(kind)
            if self.recorder is not None:
                self.recorder.write(topic, data, t_ns, padding=padded)
            if live:
                self.live.write(topic, data if padded is None else zero_padding(padded, data),
                                t_ns)

    def _joint_payload(self, msg: JointState) -> bytes | None:
        """Return a JointState's CDR (padding zeroed) by a cached packer; None: serialize."""
        stamp = msg.header.stamp
        return self._joint_bytes(stamp.sec * 1_000_000_000 + stamp.nanosec,
                                 msg.header.frame_id, msg.name, msg.position, msg.velocity,
                                 msg.effort)

    def _joint_bytes(self, stamp_ns: int, frame_id: str, names, position, velocity,
                     effort) -> bytes | None:
        """Return a JointState's CDR from its fields by a cached packer; None: no packer."""
        key = (frame_id, tuple(names), len(position), len(velocity), len(effort))
        pack = self._joint_packers.get(key, False)
        if pack is False:   # a new layout: cached while there is room (else serialized)
            if len(self._joint_packers) >= MAX_JOINT_LAYOUTS:
                return None
            try:
                pack = joint_layout(key[0], key[1], key[2:]).packer()
            except (RuntimeError, ValueError):   # no fixed layout (odd text): serialize
                pack = None
            self._joint_packers[key] = pack
        if pack is None:
            return None
        return pack(stamp_ns, [*position, *velocity, *effort])

    def _record_command(self, command: JointStateFields, t_ns: int) -> None:
        """Record a gimbal_command as :meth:`_record` records a JointState (the same bytes)."""
        topic = self.names[inputs.GIMBAL_COMMAND.topic]
        live = self.live is not None and self.live.wants(topic)
        if self.active and (self.recorder is not None or live):
            data = self._joint_bytes(*command)
            if data is None:   # an uncached layout: encoded, its padding zero
                data = messages.encode(interface.JOINT_STATE, {
                    'header': {'stamp': messages.stamp(command.stamp_ns),
                               'frame_id': command.frame_id},
                    'name': command.name, 'position': command.position,
                    'velocity': command.velocity, 'effort': command.effort})
            if self.recorder is not None:
                self.recorder.write(topic, data, t_ns)
            if live:
                self.live.write(topic, data, t_ns)

    def _record_bytes(self, topic: str, data: bytes, t_ns: int) -> None:
        """Record a payload already in its final CDR form (the packed outputs)."""
        # one payload feeds both sinks: the bag, and the live view when a client wants it
        if self.active:
            if self.recorder is not None:
                self.recorder.write(topic, data, t_ns)
            if self.live is not None and self.live.wants(topic):
                self.live.write(topic, data, t_ns)

    def _on_reset(self, request, response):
        if self.sim is not None and self.t0_ns is not None:
            # a change at its arrival, logged and recorded on faults: a replay resets too
            self._change({RESET: True})
        response.success = True
        response.message = 'bending mode reset to its initial condition'
        return response

    # the tick -----------------------------------------------------------------------------
    def _start(self, now_ns: int) -> None:
        """Start the simulation clock at the first tick (t = 0 at now_ns)."""
        self.t0_ns = now_ns
        self._last_ns = max(self._last_ns, now_ns)
        if self.recorder is not None:
            self.recorder.set_origin(now_ns)
        for index, msg in sorted(self._pending.items()):
            self._record(self.names[inputs.FLIGHT_INPUTS[index].topic], msg, now_ns)
            if index == 0:
                self._mach_stamp_ns = now_ns
        for name, msg in self._pending_atmosphere.items():
            self._record(self.names[inputs.INPUT_BY_NAME[name].topic], msg, now_ns)
        self._pending_atmosphere.clear()
        self._publish_faults(0.0, dict(self._startup), now_ns)

    def _tick(self) -> None:
        self.poll_inputs()   # what arrived goes first, at its arrival (before the clock read)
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
        if now_ns - self._last_ns > CATCH_UP_NS:
            now_ns = self._catch_up(now_ns)
        self._last_ns = now_ns
        t = (now_ns - self.t0_ns) * 1e-9
        sim = self.sim
        if self._pending and not math.isnan(self._latest[0]):
            sim.apply_inputs(t, *self._latest)  # what arrived before the first tick
            self._stale = False
        self._pending.clear()
        if self._pending_command is not None:
            self.apply_command(now_ns, *self._pending_command)
            self._pending_command = None
        age = 0.0  # the node's own flight is never stale
        if not self.params.flight:
            age = (now_ns - self._mach_stamp_ns) * 1e-9 if self._mach_stamp_ns else math.inf
            if sim.active and age > self.params.input_timeout_s:
                sim.leave_regime(t)
                self._stale = True
                self.counters['stale_input_exits'] += 1
                self.node.get_logger().warn(
                    f'no mach for {age:.2f} s: leaving the coupling regime',
                    throttle_duration_sec=1.0)
        self.emit(now_ns, age)
        duration = self.params.duration_s
        if duration > 0.0 and t >= duration:
            self.finish(f'{t:.3f} s simulated (duration_s)')

    def _catch_up(self, clock_ns: int) -> int:
        """
        Advance towards a clock far ahead in bounded steps; return the time reached.

        Every IMU reading and flight sample on the way goes out as usual; what is left is
        caught up at the next ticks (an hour's jump at 400 Hz IMUs is minutes of work).
        """
        deadline = time.monotonic() + CATCH_UP_WALL_S
        t_ns = self._last_ns
        while t_ns < clock_ns - CATCH_UP_STEP_NS and time.monotonic() < deadline:
            t_ns += CATCH_UP_STEP_NS
            self.advance_to(t_ns)
            self._last_ns = t_ns
        if t_ns < clock_ns - CATCH_UP_STEP_NS:
            self.node.get_logger().warn(
                f'{(clock_ns - t_ns) * 1e-9:.1f} s behind the clock (it jumped ahead): '
                'catching up', throttle_duration_sec=5.0)
            return t_ns
        return clock_ns

    def emit(self, now_ns: int, age: float = 0.0) -> None:
        """Advance to now_ns (the node's flight on the way): its IMU readings, the outputs."""
        self.advance_to(now_ns)
        self.publish_outputs(now_ns, age)

    def publish_outputs(self, now_ns: int, age: float = 0.0) -> None:
        """Publish and record every output's sample at now_ns (the solver is at now_ns)."""
        self.counters['ticks'] += 1
        self._publish(now_ns, age)

    def outputs_matched(self) -> bool:
        """Whether an output other than the IMUs (the latched ones too) has a subscription."""
        if self._matched is not None:
            return self._outputs_matched
        return any(pub.get_subscription_count() for pub in self._output_pubs)

    def refresh_matches(self) -> None:
        """
        Note which outputs have a matched subscription, for :meth:`_send` to read (lockstep).

        Lockstep refreshes it at frame 0 and every watch period (0.05 s of wall time): the
        subscribers of frame 0 stay matched, and a later one is served from its next refresh.
        """
        pubs = [*self.pubs.values(), self.diag_pub]
        self._matched = {pub for pub in pubs if pub.get_subscription_count()}
        self._outputs_matched = any(pub in self._matched for pub in self._output_pubs)

    def _advance(self, t_ns: int):
        """Advance to t_ns; return the IMU readings due on the way (None without IMUs)."""
        t = (t_ns - self.t0_ns) * 1e-9
        if self.flight is not None:
            self._play_flight(t)
        if self.sim.imus:
            return self.sim.take_imu_rows(t)  # advances to t, with the readings due on the way
        self.sim.advance(t)
        return None

    def advance_to(self, t_ns: int) -> None:
        """Advance to t_ns publishing only the IMU readings due (a lockstep frame's end)."""
        readings = self._advance(t_ns)
        if readings:
            self._publish_imu(readings, t_ns)

    def start_clock(self, t0_ns: int) -> None:
        """Start the simulation clock at t0_ns (lockstep: 0, so /clock and stamps are t)."""
        self._start(t0_ns)

    def finish(self, text: str) -> None:
        """End the run (duration_s reached): the node's main loop then closes it."""
        if not self.done:
            self.done = True
            self.node.get_logger().info(f'{NODE_NAME}: done: {text}')


def node_flight(params):
    """
    Return the flight the node plays itself (parameter ``flight``), or None.

    '' takes Mach and angle of attack from the topics (None), ``none`` keeps the vehicle in
    the regime (None; the Simulation is always active), ``default`` is the embedded pass, any
    other value a CSV or bag path. Lockstep needs one of the last three: the topics' Float64
    samples carry no stamps, so they cannot be placed in frames.
    """
    if params.lockstep and not params.flight:
        raise ParameterError(
            'lockstep:=true needs flight (default, none, or a CSV or bag path): the mach and '
            'angle_of_attack topics are Float64 without stamps, so their samples cannot be '
            'placed in lockstep frames')
    if params.flight in ('', 'none'):
        return None
    try:
        return read_flight(None if params.flight == 'default' else params.flight)
    except FlightError as err:
        raise ParameterError(f'flight: {err}') from None


def flight_commands(flight, engines: list, params) -> bool:
    """
    Whether the node's flight carries gimbal commands it plays (as ``simulate`` does).

    Refused as ``simulate`` refuses them: a command for an engine the vehicle lacks. And in
    lockstep, where the flight software's commands answer the frames.
    """
    if flight is None or not flight.commands:
        return False
    unknown = [name for name in flight.commands if name not in engines]
    if unknown:
        raise ParameterError(f'flight: {flight.source}: gimbal command for unknown engine '
                             f'{bounded(unknown[0])!r}; engines: {", ".join(engines) or "none"}')
    if params.lockstep:
        raise ParameterError(f'flight: {flight.source} carries gimbal commands, and in '
                             'lockstep the flight software commands: use a flight without '
                             'gimbal_<engine>_rad columns (or gimbal_command messages)')
    return True


def declare_missing(node: Node, specs) -> dict:
    """
    Declare the parameters of ``specs`` not yet declared (a lifecycle re-configure).

    Those declared by an earlier configure keep their values; an empty array is declared by
    type alone and stays uninitialized (get_parameter refuses it): its value is ().
    """
    fresh = [s for s in specs if not node.has_parameter(s.name)]
    values = declare(node, fresh)
    for spec in specs:
        if spec.name not in values:
            try:
                value = node.get_parameter(spec.name).value
            except rclpy.exceptions.ParameterUninitializedException:
                value = None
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

    @property
    def done(self) -> bool:
        """Whether the run has ended (duration_s): the shared main() then closes the node."""
        return self.runtime.done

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
