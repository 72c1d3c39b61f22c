# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A run read back from a bag (folder or .mcap) of the node or ``simulate --out``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import topics as interface
from .cdr_layouts import imu_layout, joint_layout, parse_float64, wrench_layout
from .inputs import FAULTS, MACH
from ..core.simulation import ImuSamples, load_columns, Output
from ..errors import ParameterError, RecordingError


def _decode_joints(decode, topic, payloads):
    """(names, t_ns, position, velocity, effort (n, N)) of JointState payloads."""
    first = decode(topic, payloads[0])
    names = tuple(first.name)
    n = len(names)
    parsed = joint_layout(first.header.frame_id, names).parse(payloads)
    if parsed is None:   # another layout (e.g. Fast-CDR's padding bytes): decode each
        rows = [decode(topic, p) for p in payloads]
        values = np.array([list(m.position) + list(m.velocity) + list(m.effort)
                           for m in rows], dtype=float).reshape(len(rows), 3 * n)
    else:
        values = parsed[1]
    return names, values[:, :n], values[:, n:2 * n], values[:, 2 * n:]


def _decode_imu(decode, topic, payloads):
    """(stamps ns, angular velocity (n, 3), linear acceleration (n, 3)) of Imu payloads."""
    first = decode(topic, payloads[0])
    covariances = (list(first.angular_velocity_covariance),
                   list(first.linear_acceleration_covariance),
                   list(first.orientation_covariance))
    parsed = imu_layout(first.header.frame_id, covariances).parse(payloads)
    if parsed is None:
        rows = [decode(topic, p) for p in payloads]
        values = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z,
                            m.linear_acceleration.x, m.linear_acceleration.y,
                            m.linear_acceleration.z] for m in rows], dtype=float)
        values = values.reshape(len(rows), 6)
    else:
        values = parsed[1]
    return values[:, :3], values[:, 3:]


def read_changes(path: str | Path) -> list[tuple[float, dict]]:
    """
    Return the parameter changes and faults a node recorded on ``faults``.

    Each message is JSON ``{"t": seconds since the run start, "changed": {name: value}, ...}``
    (the node's start-up faults come first, at t = 0); ``Simulation.run(..., changes=...)``
    applies them at their times, so the replay reproduces the run.
    """
    from .bags import Decoder, read_bag
    contents = read_bag(path)
    names = [t for t in contents.types if t.rsplit('/', 1)[-1] == FAULTS.bag_topic]
    if not names:
        return []
    decode = Decoder(contents)
    out = []
    for topic, _, _, data in contents.messages:
        if topic == names[0]:
            out.append(_change(path, topic, len(out) + 1, decode(topic, data)))
    return out


def _change(path, topic: str, number: int, msg) -> tuple[float, dict]:
    """
    Return one recorded change (t, {name: value}); refuse what the node never writes.

    A bag of another tool may have a topic of that name holding anything: a message that is
    not a JSON object with a finite ``t`` >= 0 and a ``changed`` map is one RecordingError
    naming it (the values themselves are checked when they are applied, as a live change).
    """
    import json
    text = getattr(msg, 'data', None)
    where = f'{path}: {topic} message {number}'
    if not isinstance(text, str):
        raise RecordingError(f"{where} is not a std_msgs/String of the node's JSON changes")
    try:
        record = json.loads(text)
    except ValueError:
        raise RecordingError(f'{where} is not JSON: {text[:60]!r}') from None
    t = record.get('t') if isinstance(record, dict) else None
    changed = record.get('changed') if isinstance(record, dict) else None
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
        raise RecordingError(f'{where}: "t" must be the seconds since the run start (a finite '
                             f'number >= 0), got {text[:80]!r}')
    if not isinstance(changed, dict):
        raise RecordingError(f'{where}: "changed" must map parameter names to values, got '
                             f'{text[:80]!r}')
    return float(t), dict(changed)


def _gimbal_columns(decode, topic, grouped, times) -> dict:
    """``gimbal_<engine>_rad`` and ``_rate_rad_s`` from gimbal_state (docs/model.md 10)."""
    if topic is None or not grouped[topic][0]:
        return {}
    g_times = np.array(grouped[topic][0], dtype=np.int64)
    names, delta, rate, _ = _decode_joints(decode, topic, grouped[topic][1])
    same = g_times.size == times.size and np.array_equal(g_times, times)
    out = {}
    for i, name in enumerate(names):
        out[f'gimbal_{name}_rad'] = delta[:, i] if same else np.interp(times, g_times,
                                                                       delta[:, i])
    for i, name in enumerate(names):
        out[f'gimbal_{name}_rate_rad_s'] = rate[:, i] if same else np.interp(
            times, g_times, rate[:, i])
    return out


def _load_columns(decode, load_topics: dict, grouped, times) -> dict:
    """``<station>_bending_moment_nm``, ``<station>_shear_n`` from ``loads/<station>``."""
    out = {}
    for station, topic in sorted(load_topics.items()):
        stamps, payloads = grouped[topic]
        if not payloads:
            continue
        l_times = np.array(stamps, dtype=np.int64)
        pair = None
        for plane in ('pitch', 'yaw'):   # the writers' own layout: numpy, no decoding
            parsed = wrench_layout(station, plane).parse(payloads)
            if parsed is not None:
                pair = parsed[1]
                break
        if pair is None:   # another writer's frame_id or padding: decode each message
            six = np.array([(w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y,
                             w.torque.z) for w in (decode(topic, p).wrench for p in payloads)])
            # the pair sits on its plane's axes, the other components 0 (docs/model.md 7)
            at = interface.wrench_axes('yaw' if np.any(six[:, [1, 5]]) else 'pitch')
            pair = six[:, list(at)]
        moment, shear = pair[:, 0], pair[:, 1]
        same = l_times.size == times.size and np.array_equal(l_times, times)
        name_m, name_v = load_columns(station)
        out[name_m] = moment if same else np.interp(times, l_times, moment)
        out[name_v] = shear if same else np.interp(times, l_times, shear)
    return out


def read_bag_run(path: str | Path) -> Output:
    """
    Return a run from a bag (folder or .mcap) of the node or ``simulate --out``.

    Times are the log times from the first displacement message. ``regime_active`` follows
    the ``flow_state`` messages in file order. A vehicle bag's extra columns are
    ``fairing_deflection_m``, ``q_<mode>``, ``qdot_<mode>`` (the joints) and ``buffet_force``;
    its normalized velocity, which the bag does not carry, is ``dz/dt = sum c_i q_i'`` with
    the c_i fitted by least squares to ``z = sum c_i q_i`` (exact: z is that linear
    combination, c_i = phi_i(x_f) / y_s), NaN if the fit is not exact. IMU topics fill
    ``Output.imu`` (log times), in the order the bag declares them (the vehicle's).
    """
    from .bags import Decoder, read_bag
    path = Path(path)
    contents = read_bag(path)
    decode = Decoder(contents)
    by_suffix = {}
    for topic in sorted(contents.types, key=len, reverse=True):
        by_suffix[topic.rsplit('/', 1)[-1]] = topic
    imu_topics = {t.rsplit('/', 1)[-1]: t for t in contents.types
                  if t.rsplit('/', 2)[-2:-1] == ['imu']}
    load_topics = {t.rsplit('/', 1)[-1]: t for t in contents.types
                   if t.rsplit('/', 2)[-2:-1] == ['loads']}
    wanted = {'displacement', 'force', 'envelope', 'amplitude', 'bending_mode', 'flow_state',
              interface.FAIRING_DEFLECTION, interface.BUFFET_FORCE, interface.GIMBAL_STATE}
    keep = {by_suffix[s] for s in wanted if s in by_suffix} | set(imu_topics.values()) | \
        set(load_topics.values())
    grouped: dict[str, tuple[list, list]] = {t: ([], []) for t in keep}
    for topic, log_ns, _, data in contents.messages:
        if topic in grouped:
            grouped[topic][0].append(log_ns)
            grouped[topic][1].append(data)

    def series(short):
        topic = by_suffix.get(short)
        if topic is None or not grouped[topic][0]:
            return None, None
        times, payloads = grouped[topic]
        values = parse_float64(payloads)
        if values is None:
            values = np.array([decode(topic, p).data for p in payloads], dtype=float)
        return np.array(times, dtype=np.int64), values

    times, z = series('displacement')
    if times is None:
        raise RecordingError(f'{path}: no displacement messages')
    origin = int(times[0])

    def aligned(short):
        t, v = series(short)
        if t is None:
            return None
        if t.size == times.size and np.array_equal(t, times):
            return v
        return np.interp(times, t, v)

    nan = np.full(times.size, math.nan)
    regime = np.zeros(times.size, dtype=bool)
    flow_topic = by_suffix.get('flow_state')
    if flow_topic is not None and grouped[flow_topic][0]:
        # each sample takes the latest flow_state at or before it (the last one in file
        # order when several share a time)
        f_times = np.array(grouped[flow_topic][0], dtype=np.int64)
        active = np.array([decode(flow_topic, d).data.startswith('regime:active')
                           for d in grouped[flow_topic][1]])
        latest = np.searchsorted(f_times, times, side='right') - 1
        regime = np.where(latest >= 0, active[np.maximum(latest, 0)], False)
    extra, effort, names = {}, None, ()
    velocity = nan
    joint_topic = by_suffix.get('bending_mode')
    if joint_topic is not None and grouped[joint_topic][0]:
        j_times = np.array(grouped[joint_topic][0], dtype=np.int64)
        names, q, qd, effort = _decode_joints(decode, joint_topic, grouped[joint_topic][1])
        if not (j_times.size == times.size and np.array_equal(j_times, times)):
            q, qd, effort = (np.column_stack([np.interp(times, j_times, a[:, i])
                                              for i in range(a.shape[1])])
                             for a in (q, qd, effort))
    deflection = aligned(interface.FAIRING_DEFLECTION)
    if deflection is not None:
        extra['fairing_deflection_m'] = deflection
        if names:
            for i, name in enumerate(names):
                extra[f'q_{name}'] = q[:, i]
                extra[f'qdot_{name}'] = qd[:, i]
            coef, *_ = np.linalg.lstsq(q, z, rcond=None)
            scale = max(float(np.abs(z).max()), 1e-300)
            if np.abs(q @ coef - z).max() <= 1e-9 * scale:
                velocity = qd @ coef
    elif names:
        velocity = qd[:, 0]
    extra.update(_gimbal_columns(decode, by_suffix.get(interface.GIMBAL_STATE), grouped, times))
    extra.update(_load_columns(decode, load_topics, grouped, times))
    buffet = aligned(interface.BUFFET_FORCE)
    if buffet is not None:
        extra['buffet_force'] = buffet
    imu = {}
    # in the vehicle's order: the writer declares the IMU topics in it (channel ids)
    order = {t: (getattr(contents.channels.get(t), 'id', 0), t) for t in imu_topics.values()}
    for sensor, topic in sorted(imu_topics.items(), key=lambda item: order[item[1]]):
        t_i, payloads = grouped[topic]
        if payloads:
            w, a = _decode_imu(decode, topic, payloads)
        else:
            w = a = np.empty((0, 3))
        imu[sensor] = ImuSamples((np.array(t_i, dtype=np.int64) - origin) * 1e-9, w, a)
    extra.update(_schedule_columns(path, (times - origin) * 1e-9))
    columns = [aligned(n) for n in ('force', 'envelope', 'amplitude')]
    return Output((times - origin) * 1e-9, z, velocity,
                  *[c if c is not None else nan for c in columns],
                  regime.astype(float), extra=extra, effort=effort, imu=imu,
                  joint_names=names)


def _schedule_columns(path: Path, time_s: np.ndarray) -> dict:
    """
    Return a scheduled vehicle's ``frequency_<mode>_hz`` at the bag's sample times.

    The values in force are a function of the run's time alone (docs/model.md 11), so they
    come from the vehicle and parameters the bag carries, as an offline run's columns do:
    exact for a lockstep or offline bag, whose times are the run's; a free-running node's
    times are its ticks' log times, within a tick of its run time. Nothing for a bag that
    carries no scheduled vehicle.
    """
    from . import provenance
    from ..core.schedule import ScheduleClock
    from ..core.vehicle import FREQUENCY_COLUMN
    try:
        carried = provenance.read(path)
        vehicle = carried.vehicle()
    except (RecordingError, ParameterError):
        return {}
    if vehicle is None or vehicle.schedule is None:
        return {}
    clock = ScheduleClock(vehicle, carried.params.flight_time_offset_s)
    frequencies = clock.per_mode(clock.values_at(time_s), 'frequency_hz')
    scale = carried.params.fault_frequency_scale
    return {FREQUENCY_COLUMN.format(m.name): frequencies[:, i] * scale
            for i, m in enumerate(vehicle.modes)}


def read_inputs(path: str | Path, names=(MACH.name,)) -> dict:
    """
    Return flight inputs a bag recorded: {name: (time_s, values)}, in the order of ``names``.

    Scalar (Float64) rows of the inputs table (:data:`.inputs.INPUTS`) named in ``names`` whose
    topic the bag holds, on :func:`read_bag_run`'s time base (log times from the first
    displacement message), in the topic's units.
    """
    from .bags import Decoder, read_bag
    from .inputs import INPUTS
    contents = read_bag(Path(path))
    decode = Decoder(contents)
    wanted = {}
    for spec in sorted(INPUTS, key=lambda row: (names.index(row.name)
                                                if row.name in names else len(names))):
        if spec.name in names and spec.type_name == interface.FLOAT64 and spec.bag_topic:
            for topic in contents.types:
                if topic.rsplit('/', 1)[-1] == spec.bag_topic:
                    wanted[topic] = spec.name
    series = {topic: ([], []) for topic in wanted}
    origin = None
    for topic, log_ns, _, data in contents.messages:
        if origin is None and topic.rsplit('/', 1)[-1] == 'displacement':
            origin = log_ns
        if topic in series:
            series[topic][0].append(log_ns)
            series[topic][1].append(data)
    if origin is None:
        raise RecordingError(f'{path}: no displacement messages')
    out = {}
    for topic, name in wanted.items():
        times, payloads = series[topic]
        if not payloads:
            continue
        values = parse_float64(payloads)
        if values is None:
            values = np.array([decode(topic, p).data for p in payloads], dtype=float)
        out[name] = ((np.array(times, dtype=np.int64) - origin) * 1e-9, values)
    return out
