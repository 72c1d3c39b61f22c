# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The outputs of ``aeroelastic_node``: one sample of every topic of storage/topics.py.

A mixin of :class:`~lv_aeroelastic.ros.node.Runtime`: the Float64 outputs, ``bending_mode``,
``gimbal_state`` (per engine delta, delta', T delta; docs/model.md section 10), ``loads/<station>``
(bending moment and shear of the mode-displacement method), the IMU readings at
their own stamps, ``flow_state`` on change and ``/diagnostics`` with the transport counters,
command age, saturation and the lockstep's state. Each is recorded as it is published.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import String

from ..core import diagnostics
from ..storage import topics as interface
from ..storage.cdr_layouts import joint_layout
from ..storage.messages import float64, flow_state_text


def stamp_of(t_ns: int):
    """Return the builtin_interfaces/Time of integer nanoseconds."""
    from builtin_interfaces.msg import Time
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class NodeOutputs:
    """
    Publishing of the Runtime (its attributes: sim, pubs, names, params, recorder).

    The periodic outputs are packed once as CDR (:meth:`FixedLayout.packer
    <lv_aeroelastic.storage.cdr_layouts.FixedLayout.packer>`, the bytes ``serialize_message``
    gives with zeroed padding) and those bytes are both recorded and published (serialized:
    no message object, no conversion). As gz-sim does, a sample goes onto DDS only while its
    publisher has a matched subscription; the recording keeps every one. A lockstep run
    loses nothing by it: frame 0 waits until every subscriber the graph knows of is matched
    (:mod:`.lockstep`), and a matched reliable reader gets every sample. A ``bending_mode``
    or ``gimbal_state`` sample that no subscription, bag or live-view client takes is not even
    computed. The latched topics (``flow_state``, ``faults``) and ``/diagnostics`` are always
    published.
    """

    def _is_matched(self, pub) -> bool:
        """Whether ``pub`` has a matched subscription (lockstep: as noted each watch period)."""
        matched = self._matched   # Runtime.refresh_matches
        return pub.get_subscription_count() > 0 if matched is None else pub in matched

    def _kept(self, topic: str) -> bool:
        """Whether a sample of ``topic`` is recorded or served to the live view."""
        return self.active and (self.recorder is not None
                                or (self.live is not None and self.live.serves(topic)))

    def _send(self, pub, topic: str, data: bytes, t_ns: int, matched: bool | None = None) -> None:
        """Publish a serialized sample if a subscription is matched; record it."""
        if self._is_matched(pub) if matched is None else matched:
            pub.publish(data)
        self._record_bytes(topic, data, t_ns)

    def _packer(self, kind: str):
        """Return the CDR packer of ``bending_mode`` or ``gimbal_state`` (current frame_id)."""
        frame_id = self.params.frame_id   # a live parameter: one packer per value seen
        key = (kind, frame_id)
        pack = self._packers.get(key)
        if pack is None:
            names = self._joint_names if kind == 'bending_mode' else self.engines
            pack = self._packers[key] = joint_layout(frame_id, names).packer()
        return pack

    def _publish(self, now_ns: int, age: float) -> None:
        sim = self.sim
        s = sim.solver
        v = sim.vehicle
        y = s.y
        # z = y_f / y_s exactly as ExactSolver.z computes it, from one phi @ q
        values = [y / s.system.y_s, s.force, float(sim.envelope(s.t)), s.amplitude]
        if self.vehicle is not None:
            values.append(y)
        if self.buffet:
            values.append(s.buffet_force / v.force_unit_n)
        send = self._send
        for (pub, name), value in zip(self._float_pubs, values):
            send(pub, name, float64(value), now_ns)
        pub, name = self.pubs['bending_mode'], self.names['bending_mode']
        matched = self._is_matched(pub)
        if matched or self._kept(name):   # a sample that goes nowhere is not made (gz-sim)
            if self.vehicle is None:
                joint = [values[0], s.v, values[1]]
            else:
                # modal force phi_i(x_f) F, F = F0 xi + b (the linearized model has no F0 xi)
                total = ((0.0 if s.linear_active else v.force_n * values[1])
                         + s.buffet_force) / v.force_unit_n
                if s.schedule_epoch != self._shape_epoch:   # the fairing's shape in force
                    self._fairing_shape = s.system.phi.tolist()
                    self._shape_epoch = s.schedule_epoch
                joint = s.q.tolist() + s.qd.tolist() + [phi * total
                                                        for phi in self._fairing_shape]
            send(pub, name, self._packer('bending_mode')(now_ns, joint), now_ns, matched)
        if self.engines:
            self._publish_gimbal(now_ns)
        if self._load_out:
            self._publish_loads(now_ns, s.q.tolist())
        self._publish_flow(now_ns)
        if now_ns - self._last_diag_ns >= 1_000_000_000:
            self._last_diag_ns = now_ns
            self._publish_diagnostics(stamp_of(now_ns), now_ns, age)

    def _gimbal_states(self) -> list:
        """Each engine's actuator state now, in file order (core GimbalState records)."""
        states = self.sim.gimbal_state()
        return list(states.values()) if isinstance(states, dict) else list(states)

    def _publish_gimbal(self, now_ns: int) -> None:
        """gimbal_state: position delta (rad), velocity delta' (rad/s), effort T delta (N)."""
        pub, name = self.pubs[interface.GIMBAL_STATE], self.names[interface.GIMBAL_STATE]
        matched = self._is_matched(pub)
        if not (matched or self._kept(name)):
            return  # nobody reads it and nothing records it: not computed
        states = self._gimbal_states()
        values = [st.angle_rad for st in states] + [st.rate_rad_s for st in states] + \
            [st.lateral_force_n for st in states]
        self._send(pub, name, self._packer(interface.GIMBAL_STATE)(now_ns, values), now_ns,
                   matched)

    def _publish_loads(self, now_ns: int, q: list) -> None:
        """loads/<station>: bending moment sum m_i q_i (N m) and shear sum v_i q_i (N)."""
        for pub, name, pack, moment, shear in self._load_out:
            matched = self._is_matched(pub)
            if not (matched or self._kept(name)):
                continue   # nobody reads it and nothing records it: not computed
            m = math.fsum(c * x for c, x in zip(moment, q))
            v = math.fsum(c * x for c, x in zip(shear, q))
            self._send(pub, name, pack(now_ns, [m, v]), now_ns, matched)

    def _publish_imu(self, readings: dict, now_ns: int) -> None:
        """
        Each IMU reading at its own stamp, t0 + t; withheld while a rigid input is fresh.

        A sensor with a latency delivers its readings later (Simulation.take_imu_rows); each is
        recorded at its delivery time, stamp + latency_s.
        """
        timeout_ns = self.params.input_timeout_s * 1e9
        t0_ns = self.t0_ns
        send = self._send
        sent = self.imu_sent   # lockstep: the frame's readings, kept to offer again
        for name, samples in readings.items():
            rigid_ns = self._rigid_ns.get(name)
            if rigid_ns is not None and now_ns - rigid_ns <= timeout_ns:
                continue  # the rigid overlay is in charge of this sensor
            pub, record_name, pack, delay_ns = self._imu_out[name]
            for t, values in samples:  # Simulation.take_imu_rows: (t, [w_xyz, a_xyz]) floats
                t_ns = t0_ns + int(round(t * 1e9))
                data = pack(t_ns, values)
                # recorded at its delivery s + latency (docs/model.md 11), as offline bags are
                send(pub, record_name, data, t_ns + delay_ns)
                if sent is not None:
                    sent.setdefault(name, []).append((pub, data))

    def _publish_flow(self, now_ns: int) -> None:
        """Publish ``flow_state`` if the regime or a side changed since the last one."""
        flow = (self.sim.active, self.sim.solver.flow.describe())
        if flow != self._last_flow:
            self._last_flow = flow
            msg = String(data=flow_state_text(*flow))
            self.pubs['flow_state'].publish(msg)
            self._record(self.names['flow_state'], msg, now_ns)

    def publish_diagnostics(self, now_ns: int, warning: str = '', record: bool = True) -> None:
        """Publish /diagnostics now (lockstep: a late answer), ``warning`` raising the level."""
        self._publish_diagnostics(stamp_of(now_ns), now_ns, 0.0, warning, record)

    def _command_status(self, now_ns: int) -> dict:
        """Command age (simulated s) and each engine's state and saturation."""
        if not self.engines:
            return {}
        age = (now_ns - self._command_ns) * 1e-9 if self._command_ns is not None \
            else math.inf
        out = {'command_age_s': f'{age:.3f}'}
        for state in self._gimbal_states():
            out[f'gimbal_{state.name}_rad'] = f'{state.angle_rad:.6g}'
            out[f'gimbal_{state.name}_saturation'] = saturation_text(state)
        return out

    def _publish_diagnostics(self, stamp, now_ns: int, age: float, warning: str = '',
                             record: bool = True) -> None:
        # the core's key/values: analytic values (the dominant mode for a vehicle, labelled),
        # each mode's amplitude, the faults; the node adds its transport counters
        extra = dict(self.counters, input_age_s=f'{age:.3f}')
        extra.update(self._command_status(now_ns))
        lock_level, lock_text = diagnostics.OK, ''
        if self.lockstep is not None:
            lock_level, lock_text, values = self.lockstep.status()
            extra.update(values)
        if self.recorder is not None:
            extra.update(recording=self.recorder.error or str(self.recorder.writer.folder),
                         recording_backlog=self.recorder.backlog(),
                         recording_dropped=self.recorder.dropped)
        level, text, values = diagnostics.simulation_status(self.sim, extra)
        if self._stale:
            level, text = max(level, diagnostics.WARN), f'stale input ({age:.1f} s): {text}'
        if self.recorder is not None and self.recorder.error:
            level, text = max(level, diagnostics.WARN), f'{self.recorder.error}; {text}'
        if warning or lock_text:
            level, text = max(level, lock_level, diagnostics.WARN if warning else 0), \
                f'{warning or lock_text}; {text}'
        status = DiagnosticStatus(level=bytes([level]), name=diagnostics.NAME, message=text,
                                  hardware_id='lv_aeroelastic',
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = stamp
        self.diag_pub.publish(array)
        if record:   # not before the simulation clock starts (lockstep's frame 0 waiting)
            self._record(interface.DIAGNOSTICS, array, now_ns)


def saturation_text(state) -> str:
    """Return an engine's saturation for diagnostics: none, rate, position or both."""
    rate = bool(getattr(state, 'rate_limited', False))
    position = bool(getattr(state, 'position_limited', False))
    return {(False, False): 'none', (True, False): 'rate', (False, True): 'position',
            (True, True): 'rate+position'}[(rate, position)]
