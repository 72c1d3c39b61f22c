# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Products of a run, offline: CSV, bag, and reading either back as a run.

A *run* is the sampled output of :class:`~lv_aeroelastic.simulation.Simulation` (the CSV
columns) plus the regime intervals; it can come from an offline simulation, from its CSV or
from a bag that the node or ``simulate --out`` recorded.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from . import messages, topics as interface
from .bags import BagWriter, Decoder, read_bag, unique_bag_path
from ..core import diagnostics
from ..core.simulation import Output, OUTPUT_COLUMNS
from ..errors import RecordingError


def write_csv(output: Output, path: str | Path) -> Path:
    """Write the run with the header ``time_s,displacement,...,regime_active``."""
    path = Path(path)
    data = np.column_stack([c.astype(float) for c in output.columns()])
    with open(path, 'w', newline='') as stream:
        stream.write(','.join(OUTPUT_COLUMNS) + '\n')
        np.savetxt(stream, data, delimiter=',', fmt=['%.6f'] + ['%.9g'] * 5 + ['%d'])
    return path


def read_csv(path: str | Path) -> Output:
    """Read a run CSV written by :func:`write_csv`."""
    path = Path(path)
    with open(path, newline='') as stream:
        header = next(csv.reader(stream), None)
    if header is None or tuple(header) != OUTPUT_COLUMNS:
        raise RecordingError(f'{path}: expected the header {",".join(OUTPUT_COLUMNS)}')
    data = np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2)
    return Output(*[data[:, i] for i in range(len(OUTPUT_COLUMNS))])


def write_bag(folder: str | Path, output: Output, params, flight=None,
              origin_ns: int = 0, frame_id: str = 'bending_mode') -> Path:
    """
    Record an offline run as the node would: same topics, types and QoS.

    Inputs are written at their flight times, outputs at every sample, ``flow_state`` on
    each change and ``/diagnostics`` once a second.
    """
    writer = BagWriter(unique_bag_path(folder))
    try:
        _write_rows(writer, output, params, flight, origin_ns, frame_id)
    finally:
        folder = writer.close()
    return folder


def _write_rows(writer, output, params, flight, origin_ns, frame_id):
    writer.set_origin(origin_ns)
    for name, type_name in interface.INPUTS.items():
        writer.add_topic('/' + name, type_name, interface.SENSOR_QOS)
    for name, type_name in interface.OUTPUTS.items():
        writer.add_topic('/' + name, type_name, interface.STATE_QOS
                         if name == 'flow_state' else interface.OUTPUT_QOS)
    writer.add_topic(interface.DIAGNOSTICS, interface.DIAGNOSTIC_ARRAY, interface.OUTPUT_QOS)
    rows = []
    if flight is not None:
        for t, mach, aoa in zip(flight.time_s, flight.mach, flight.aoa_rad):
            if t <= output.time_s[-1]:
                t_ns = origin_ns + int(round(t * 1e9))
                rows.append((t_ns, 0, '/mach', messages.float64(mach)))
                rows.append((t_ns, 0, '/angle_of_attack', messages.float64(aoa)))
    t_ns_all = origin_ns + np.round(output.time_s * 1e9).astype(np.int64)
    for i, t_ns in enumerate(t_ns_all.tolist()):
        z, v, xi = output.displacement[i], output.velocity[i], output.force[i]
        rows.append((t_ns, 1, '/displacement', messages.float64(z)))
        rows.append((t_ns, 1, '/force', messages.float64(xi)))
        rows.append((t_ns, 1, '/envelope', messages.float64(output.envelope[i])))
        rows.append((t_ns, 1, '/amplitude', messages.float64(output.amplitude[i])))
        rows.append((t_ns, 1, '/bending_mode', messages.joint_state(t_ns, frame_id, z, v, xi)))
    for t, active, sides in output.flow_changes:
        t_ns = origin_ns + int(round(t * 1e9))
        rows.append((t_ns, 2, '/flow_state',
                     messages.string(messages.flow_state_text(active, sides))))
    flow_times = [t for t, _, _ in output.flow_changes]
    step = max(1, int(round(1.0 / np.median(np.diff(output.time_s))))) if \
        output.time_s.size > 1 else 1
    for i in range(0, output.time_s.size, step):
        t = output.time_s[i]
        k = int(np.searchsorted(flow_times, t, side='right')) - 1
        state = {'flow_state': output.flow_changes[k][2] if k >= 0 else '',
                 'displacement': output.displacement[i], 'force': output.force[i]}
        if flight is not None:
            j = max(0, int(np.searchsorted(flight.time_s, t, side='right')) - 1)
            state.update(mach=flight.mach[j], angle_of_attack_rad=flight.aoa_rad[j])
        level, text, values = diagnostics.status(params, bool(output.regime_active[i]),
                                                 float(output.amplitude[i]), state)
        t_ns = int(t_ns_all[i])
        rows.append((t_ns, 3, interface.DIAGNOSTICS,
                     messages.diagnostic_array(t_ns, level, diagnostics.NAME, text, values)))
    rows.sort(key=lambda r: (r[0], r[1]))
    for t_ns, _, topic, data in rows:
        writer.write(topic, data, t_ns)


def read_run(path: str | Path) -> Output:
    """Return a run from a run CSV or a bag (folder or .mcap) of the node or ``simulate --out``."""
    path = Path(path)
    if path.suffix.lower() == '.csv':
        return read_csv(path)
    contents = read_bag(path)
    decode = Decoder(contents)
    series = {name: ([], []) for name in ('displacement', 'force', 'envelope', 'amplitude')}
    velocity, regime_changes = {}, []
    by_suffix = {}
    for topic in contents.types:
        by_suffix[topic.rsplit('/', 1)[-1]] = topic
    for topic, log_ns, _, data in contents.messages:
        short = topic.rsplit('/', 1)[-1]
        if by_suffix.get(short) != topic:
            continue
        if short in series:
            series[short][0].append(log_ns)
            series[short][1].append(decode(topic, data).data)
        elif short == 'bending_mode':
            velocity[log_ns] = decode(topic, data).velocity[0]
        elif short == 'flow_state':
            regime_changes.append((log_ns, decode(topic, data).data.startswith('regime:active')))
    times = np.array(series['displacement'][0], dtype=np.int64)
    if times.size == 0:
        raise RecordingError(f'{path}: no displacement messages')
    origin = int(times[0])

    def aligned(name):
        t, v = series[name]
        if len(t) == times.size and t == series['displacement'][0]:
            return np.array(v, dtype=float)
        if not t:
            return np.full(times.size, math.nan)
        return np.interp(times, np.array(t, dtype=np.int64), np.array(v, dtype=float))

    regime = np.zeros(times.size, dtype=bool)
    for log_ns, active in sorted(regime_changes):
        regime[times >= log_ns] = active
    vel = np.array([velocity.get(int(t), math.nan) for t in times])
    return Output((times - origin) * 1e-9, aligned('displacement'), vel, aligned('force'),
                  aligned('envelope'), aligned('amplitude'), regime.astype(float))
