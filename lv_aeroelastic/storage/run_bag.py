# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A run as a bag: the node's topics, types and QoS, each block's messages merged in time order."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import topics as interface
from .cdr_layouts import (command_layout, float64_array, imu_covariances, imu_layout,
                          joint_layout, wrench_layout)
from .inputs import ANGLE_OF_ATTACK, ATMOSPHERE_INPUTS, FAULTS, FLIGHT_INPUTS, GIMBAL_COMMAND, \
    MACH
from .run_common import _reason, RunWriter
from ..core import diagnostics
from ..core.simulation import load_columns, Output
from ..errors import RecordingError

#: A block's messages are merged and written in pieces of this many output samples (bounded
#: memory: about 15 MB of records for a vehicle with two IMUs).
BAG_PIECE = 16384
#: Chunk size of the offline bags (uncompressed): the live recorder's is CHUNK_SIZE (bags.py)
RUN_CHUNK_SIZE = 1 << 20


def _ns(origin_ns: int, t_s) -> np.ndarray:
    return origin_ns + np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)


class BagRunWriter(RunWriter):
    """
    Record a run as the node records itself: the same topics, types and QoS, per block.

    Outputs (``displacement``, ``force``, ``envelope``, ``amplitude``, ``bending_mode`` with
    one joint per mode, ``fairing_deflection`` for a vehicle file, ``buffet_force`` with
    buffet) at every sample; ``imu/<sensor>`` at the sensor's own sample times; the inputs
    at their flight times (the flight's gimbal commands on ``gimbal_command``, with their
    recorded stamps, and the replayed ``changes`` on ``faults``, so the bag replays as the
    flight did); ``flow_state`` at the start and
    at each change; ``/diagnostics``
    once a second. Payloads are built with numpy (:class:`FixedLayout`,
    :func:`float64_payloads`) and merged in time order.
    """

    kind = 'bag'

    def __init__(self, folder: str | Path, params, *, vehicle_file: bool = False,
                 sensors: dict | None = None, buffet: bool = False, flight=None,
                 origin_ns: int = 0, t0: float = 0.0, initial_flow: tuple | None = None,
                 engines: dict | None = None, changes: list | None = None,
                 loads: dict | None = None, carried=None, latency: dict | None = None):
        self.params = params
        # load station: bending plane (loads/<station>, docs/model.md 7 mode-displacement loads)
        self.loads = dict(loads or {})
        self._load_layouts = {st: wrench_layout(st, plane) for st, plane in self.loads.items()}
        self.engines = dict(engines or {})  # name: thrust T (N), for gimbal_state's T delta
        self.frame_id = params.frame_id
        self.flight = flight
        self.origin_ns = int(origin_ns)
        self.t0 = t0
        self.sensors = dict(sensors or {})   # name: (frame_id, covariances)
        self.vehicle_file = vehicle_file
        from .bags import BagWriter, unique_bag_path
        self.writer = BagWriter(unique_bag_path(folder), chunk_size=RUN_CHUNK_SIZE)
        self.folder = self.writer.folder
        self.path = self.folder
        self._flow = initial_flow            # (active, sides) of the latest flow_state
        self._pending_initial = initial_flow is not None
        self._next_diag_ns = None
        self._input_done = -1                # index of the last flight sample written
        self._command_done = -1              # and of the last gimbal command
        self._command_layout = None
        if flight is not None and flight.commands:
            self._command_layout = command_layout(tuple(flight.commands))
        self._faults = self._fault_messages(changes or [])
        self._joint_layout = None
        self._imu_layouts = {name: imu_layout(frame, cov)
                             for name, (frame, cov) in self.sensors.items()}
        self.latency = dict(latency or {})   # name: latency_s (docs/model.md 11)
        self._imu_carry: dict = {}
        self.messages = 0
        self.last_time = None
        self.closed = False
        outputs = interface.run_outputs(vehicle_file, tuple(self.sensors), buffet,
                                        bool(self.engines), tuple(self.loads))
        self._gimbal_layout = joint_layout(self.frame_id, tuple(self.engines)) \
            if self.engines else None
        try:
            from . import provenance
            provenance.write(carried, self.writer)   # first: a bag cut short still has it
            self.writer.set_origin(self.origin_ns)
            for spec in (*FLIGHT_INPUTS, *self._atmosphere()):
                self.writer.add_topic('/' + spec.topic, spec.type_name, spec.qos(True, 5))
            if self._command_layout is not None:
                self.writer.add_topic('/' + GIMBAL_COMMAND.topic, GIMBAL_COMMAND.type_name,
                                      GIMBAL_COMMAND.qos(True, 100))
            if self._faults:
                self.writer.add_topic('/' + FAULTS.topic, FAULTS.type_name, FAULTS.qos(True))
            for name, type_name in outputs.items():
                self.writer.add_topic('/' + name, type_name, self._qos(name))
            self.writer.add_topic(interface.DIAGNOSTICS, interface.DIAGNOSTIC_ARRAY,
                                  interface.OUTPUT_QOS)
        except OSError as err:
            raise self._fail(err) from None

    def _atmosphere(self) -> tuple:
        """Return the altitude and dynamic-pressure rows of the inputs table the flight has."""
        if self.flight is None:
            return ()
        return tuple(spec for spec in ATMOSPHERE_INPUTS
                     if getattr(self.flight, spec.csv_columns[0]) is not None)

    @staticmethod
    def _qos(name: str) -> dict:
        if name == 'flow_state':
            return interface.STATE_QOS      # latched: a late joiner gets the state
        if name.startswith('imu/'):
            return interface.SENSOR_QOS     # sensor data, as IMU drivers offer it
        return interface.OUTPUT_QOS

    def _fault_messages(self, changes: list) -> list:
        """
        Return the ``faults`` messages of ``changes`` as the node writes them: (log ns, data).

        JSON ``{"t", "changed", "faults"}`` (``faults``: every fault in force after it),
        keys sorted, floats as repr: read back by ``runfiles.read_changes`` to the same doubles.
        """
        import json
        from . import messages
        held = {'fault_flow_state': self.params.fault_flow_state,
                'fault_frequency_scale': self.params.fault_frequency_scale}
        held.update({f'fault_{name}': 'none' for name in self.sensors})
        out = []
        for t, changed in sorted(changes, key=lambda c: c[0]):
            held.update({k: v for k, v in changed.items() if k.startswith('fault_')})
            text = json.dumps({'t': t, 'changed': changed, 'faults': held},
                              separators=(',', ':'), sort_keys=True)
            out.append((int(_ns(self.origin_ns, t + self.t0)), messages.string(text)))
        return out

    def _fault_stream(self, last_ns: int) -> list:
        """Return the ``faults`` messages due up to last_ns (each written once)."""
        due = [m for m in self._faults if m[0] <= last_ns]
        if not due:
            return []
        self._faults = self._faults[len(due):]
        return [('/' + FAULTS.topic, np.array([t for t, _ in due], dtype=np.int64),
                 lambda a, b, x=[p for _, p in due]: x[a:b])]

    @classmethod
    def for_simulation(cls, folder, sim, params=None, flight=None, origin_ns: int = 0,
                       changes: list | None = None, carried=None) -> 'BagRunWriter':
        """
        Return a writer for ``sim``'s run: its topics, sensors, covariances, start state.

        ``carried``: what made the run (:class:`~.provenance.Carried`), stored in the bag.
        """
        sensors = {name: (model.sensor.frame_id or name,
                          imu_covariances(model.gyro_variance, model.accel_variance))
                   for name, model in sim.imus.items()}
        return cls(folder, params if params is not None else sim.params,
                   vehicle_file=not sim.vehicle.normalized, sensors=sensors,
                   buffet=sim.solver.buffet is not None, flight=flight, origin_ns=origin_ns,
                   t0=sim.t0, initial_flow=(sim.active, sim.solver.flow.describe()),
                   engines={e.name: e.thrust_n for e in sim.vehicle.engines}, changes=changes,
                   loads=dict.fromkeys(sim.vehicle.load_stations, sim.vehicle.bending_plane),
                   carried=carried,
                   latency={name: model.sensor.latency_s for name, model in sim.imus.items()})

    # streams of one block: (topic, sorted t_ns, make(lo, hi) -> payloads)
    def _streams(self, block: Output) -> list:
        from . import messages
        t_ns = _ns(self.origin_ns, block.time_s)
        streams = []
        first = int(t_ns[0])
        if self.flight is not None:
            f_ns = _ns(self.origin_ns, self.flight.time_s + self.t0)
            upto = int(np.searchsorted(f_ns, int(t_ns[-1]), side='right'))
            lo = self._input_done + 1
            if upto > lo:
                sl = slice(lo, upto)
                for topic, values in (('/' + MACH.topic, self.flight.mach[sl]),
                                      ('/' + ANGLE_OF_ATTACK.topic, self.flight.aoa_rad[sl])):
                    streams.append((topic, f_ns[sl], lambda a, b, v=values:
                                    float64_array(v[a:b])))
                for spec in self._atmosphere():   # docs/model.md 11: as the node records them
                    column = getattr(self.flight, spec.csv_columns[0])[sl]
                    given = np.isfinite(column)
                    streams.append(('/' + spec.topic, f_ns[sl][given], lambda a, b,
                                    v=column[given]: float64_array(v[a:b])))
                self._input_done = upto - 1
            if self._command_layout is not None:
                streams += self._command_stream(int(t_ns[-1]))
        streams += self._fault_stream(int(t_ns[-1]))
        values = {'displacement': block.displacement, 'force': block.force,
                  'envelope': block.envelope, 'amplitude': block.amplitude}
        for name, array in values.items():
            streams.append(('/' + name, t_ns, lambda a, b, v=array: float64_array(v[a:b])))
        names = tuple(block.joint_names) or (interface.JOINT_NAME,)
        if self._joint_layout is None:
            self._joint_layout = joint_layout(self.frame_id, names)
        if self.vehicle_file:
            q = np.column_stack([block.extra[f'q_{m}'] for m in names])
            qd = np.column_stack([block.extra[f'qdot_{m}'] for m in names])
        else:
            q, qd = block.displacement[:, None], block.velocity[:, None]
        effort = block.effort if block.effort is not None else block.force[:, None]
        joints = np.hstack([q, qd, effort])
        streams.append(('/bending_mode', t_ns,
                        lambda a, b: self._joint_layout.payload_array(t_ns[a:b], joints[a:b])))
        if self.vehicle_file:
            y = block.extra['fairing_deflection_m']
            streams.append(('/' + interface.FAIRING_DEFLECTION, t_ns,
                            lambda a, b: float64_array(y[a:b])))
        if self._gimbal_layout is not None:   # docs/model.md 10: delta, delta', T delta
            delta = np.column_stack([block.extra[f'gimbal_{e}_rad'] for e in self.engines])
            gimbal = np.hstack([delta, np.column_stack([
                block.extra[f'gimbal_{e}_rate_rad_s'] for e in self.engines]),
                delta * np.array(list(self.engines.values()))])
            streams.append(('/' + interface.GIMBAL_STATE, t_ns,
                            lambda a, b: self._gimbal_layout.payloads(t_ns[a:b], gimbal[a:b])))
        for station, layout in self._load_layouts.items():
            pair = np.column_stack([block.extra[c] for c in load_columns(station)])
            streams.append(('/' + interface.loads_topic(station), t_ns,
                            lambda a, b, v=pair, lay=layout: lay.payload_array(t_ns[a:b],
                                                                               v[a:b])))
        if 'buffet_force' in block.extra:
            buffet = block.extra['buffet_force']
            streams.append(('/' + interface.BUFFET_FORCE, t_ns,
                            lambda a, b: float64_array(buffet[a:b])))
        for name, samples in block.imu.items():
            if name not in self._imu_layouts:
                continue
            i_ns, wa, log_ns = self._imu_delivered(name, samples, int(t_ns[-1]))
            if i_ns.size == 0:
                continue
            layout = self._imu_layouts[name]
            streams.append(('/' + interface.imu_topic(name), log_ns,
                            lambda a, b, t=i_ns, v=wa, lay=layout:
                            lay.payload_array(t[a:b], v[a:b])))
        # flow_state: the start state once, then each change at its own time
        flows = [(first, self._flow)] if self._pending_initial else []
        self._pending_initial = False
        flows += [(int(_ns(self.origin_ns, t)), (bool(active), sides))
                  for t, active, sides in block.flow_changes]
        if flows:
            f_times = np.array([t for t, _ in flows], dtype=np.int64)
            texts = [messages.string(messages.flow_state_text(*state)) for _, state in flows]
            streams.append(('/flow_state', f_times, lambda a, b, x=texts: x[a:b]))
        streams.append(self._diagnostics(block, t_ns, flows))
        return streams

    def _imu_delivered(self, name: str, samples, last_ns: int) -> tuple:
        """
        Return (stamps, readings, log times) of a sensor's readings delivered by last_ns.

        A reading sampled at s is stamped s and logged at s + latency_s, as the node
        publishes it (docs/model.md 11); one still in transit at the block's end waits for
        the next block, and one in transit when the run ends is not written (nor published).
        """
        stamps = _ns(self.origin_ns, samples.time_s)
        wa = np.hstack([samples.angular_velocity, samples.linear_acceleration])
        carry = self._imu_carry.pop(name, None)
        if carry is not None:
            stamps, wa = np.concatenate([carry[0], stamps]), np.vstack([carry[1], wa])
        delay = int(round(self.latency.get(name, 0.0) * 1e9))
        log_ns = stamps + delay
        keep = int(np.searchsorted(log_ns, last_ns, side='right'))
        if keep < stamps.size:
            self._imu_carry[name] = (stamps[keep:], wa[keep:])
        return stamps[:keep], wa[:keep], log_ns[:keep]

    def _command_stream(self, last_ns: int) -> list:
        """Return the flight's gimbal commands up to last_ns: at their times, with their stamps."""
        flight = self.flight
        c_ns = _ns(self.origin_ns, flight.command_times + self.t0)
        upto = int(np.searchsorted(c_ns, last_ns, side='right'))
        lo = self._command_done + 1
        if upto <= lo:
            return []
        self._command_done = upto - 1
        sl = slice(lo, upto)
        stamps = c_ns[sl] if flight.command_stamp_ns is None else flight.command_stamp_ns[sl]
        values = np.column_stack([v[sl] for v in flight.commands.values()])
        layout = self._command_layout
        return [('/' + GIMBAL_COMMAND.topic, c_ns[sl],
                 lambda a, b: layout.payload_array(stamps[a:b], values[a:b]))]

    def _diagnostics(self, block: Output, t_ns: np.ndarray, flows: list) -> tuple:
        """``/diagnostics`` at the first sample at least 1 s after the previous one."""
        from . import messages
        picks = []
        nxt = self._next_diag_ns if self._next_diag_ns is not None else int(t_ns[0])
        while True:
            k = int(np.searchsorted(t_ns, nxt, side='left'))
            if k >= t_ns.size:
                break
            picks.append(k)
            nxt = int(t_ns[k]) + 1_000_000_000
        self._next_diag_ns = nxt
        flow_ns = [t for t, _ in flows]
        states = [s for _, s in flows]
        payloads = []
        before = self._flow
        for k in picks:
            j = int(np.searchsorted(flow_ns, int(t_ns[k]), side='right')) - 1
            flow = states[j] if j >= 0 else before
            state = {'flow_state': flow[1] if flow else '',
                     'displacement': float(block.displacement[k]),
                     'force': float(block.force[k])}
            if self.vehicle_file:
                state['fairing_deflection_m'] = float(block.extra['fairing_deflection_m'][k])
            if self.flight is not None and self.flight.time_s.size:
                i = max(0, int(np.searchsorted(self.flight.time_s + self.t0,
                                               float(block.time_s[k]), side='right')) - 1)
                state.update(mach=float(self.flight.mach[i]),
                             angle_of_attack_rad=float(self.flight.aoa_rad[i]))
            level, text, values = diagnostics.status(
                self.params, bool(block.regime_active[k]), float(block.amplitude[k]), state)
            payloads.append(messages.diagnostic_array(int(t_ns[k]), level, diagnostics.NAME,
                                                      text, values))
        if states:
            self._flow = states[-1]
        return (interface.DIAGNOSTICS, t_ns[np.array(picks, dtype=np.intp)],
                lambda a, b, x=payloads: x[a:b])

    def write(self, block: Output) -> None:
        """Write the block's messages in time order (inputs, outputs, flow, diagnostics)."""
        if block.time_s.size == 0:
            return
        streams = self._streams(block)
        t_out = _ns(self.origin_ns, block.time_s)
        # pieces cut at output sample times; every stream's messages before a cut go first
        cuts = t_out[BAG_PIECE::BAG_PIECE]
        bounds = [np.concatenate(([0], np.searchsorted(times, cuts, side='left'),
                                  [len(times)])) for _, times, _ in streams]
        try:
            for p in range(cuts.size + 1):
                piece = []
                for (topic, times, make), edge in zip(streams, bounds):
                    a, b = int(edge[p]), int(edge[p + 1])
                    if b > a:
                        piece.append((topic, np.asarray(times[a:b], dtype=np.int64),
                                      make(a, b)))
                self.writer.write_streams(piece)
                self.messages += sum(len(x[1]) for x in piece)
            self.writer.flush()
        except OSError as err:
            raise self._fail(err) from None
        self.last_time = float(block.time_s[-1])

    def _fail(self, err: OSError) -> RecordingError:
        from .bags import extent
        self.abort()
        held = extent(self.writer.file)   # what the flushed chunks hold, not the whole blocks
        if not held.messages:
            self.discard()
            return RecordingError(f'recording to {self.folder} failed: {_reason(err)}; no '
                                  'message was kept, and the bag was removed')
        return RecordingError(f'recording to {self.folder} failed: {_reason(err)}; '
                              f'{held.describe(self.origin_ns)} kept in {self.writer.file}, '
                              f'readable as it is; finish it with: lv_aeroelastic repair '
                              f'{self.folder}')

    def discard(self) -> None:
        """Remove the bag this writer created (after a failure that left nothing in it)."""
        self.abort()
        for name in (self.writer.file, self.folder / 'metadata.yaml'):
            name.unlink(missing_ok=True)
        try:
            self.folder.rmdir()
        except OSError:
            pass   # not empty: something else is in it, so it stays

    def abort(self) -> None:
        """Stop after a failure: release the file as it is (read_bag reads it, repair ends it)."""
        if self.closed:
            return
        self.closed = True
        self.writer.abort()   # the buffered tail cannot be written either; the file ends there

    def _finish(self) -> None:
        """Write the summary and metadata.yaml."""
        self.writer.close()


def write_bag(folder: str | Path, output: Output, params, flight=None,
              origin_ns: int = 0) -> Path:
    """Record a whole run as a bag (see :class:`BagRunWriter`), IMU covariances unknown (0)."""
    sensors = {name: (name, imu_covariances(0.0, 0.0)) for name in output.imu}
    writer = BagRunWriter(folder, params, vehicle_file='fairing_deflection_m' in output.extra,
                          sensors=sensors, buffet='buffet_force' in output.extra,
                          flight=flight, origin_ns=origin_ns)
    writer.write(output)
    return writer.close()
