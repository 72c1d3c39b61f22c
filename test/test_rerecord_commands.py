# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``simulate --flight BAG --out NEW`` records the flight's gimbal commands again.

A bag of a closed-loop run (a real lockstep node with flight_software_example, and a CSV flight
with ``gimbal_<engine>_rad`` columns) simulated to a new bag: the new bag holds the same
``gimbal_command`` messages (log times, stamps, values), so it replays in its turn and gives
the same outputs, bit for bit; the CSV and Parquet outputs keep the gimbal columns. The
recorded parameter changes and faults (``faults``) are recorded again as well.
"""

import sys

from lv_aeroelastic.storage.bags import Decoder, read_bag
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import ROOT, run_cli

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100  (tools/hil.py: the lockstep bench's own functions)

DURATION = 1.0
COLUMNS = ('gimbal_main_rad', 'gimbal_main_rate_rad_s')


def commands(bag):
    """[(log ns, stamp ns, names, positions, payload)] of a bag's gimbal_command."""
    contents = read_bag(bag)
    assert contents.complete
    decode = Decoder(contents)
    out = []
    for topic, log_ns, _, data in contents.messages:
        if topic.endswith('/gimbal_command'):
            msg = decode(topic, data)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            out.append((log_ns, stamp, tuple(msg.name), tuple(msg.position), bytes(data)))
    return out


def simulate(flight, out_dir, name, rate):
    paths = {k: out_dir / f'{name}.{k}' for k in ('csv', 'parquet')}
    run_cli('simulate', '--vehicle', str(hil.VEHICLE), '--flight', str(flight), '--duration',
            str(DURATION), '--rate', str(rate), '--out', str(out_dir / name),
            '--csv', str(paths['csv']), '--parquet', str(paths['parquet']))
    return out_dir / name, paths


def same_outputs(a, b):
    assert a.time_s.size == b.time_s.size
    for name in ('time_s', 'displacement', 'force'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert set(a.extra) == set(b.extra)
    for name in a.extra:
        np.testing.assert_array_equal(a.extra[name], b.extra[name], err_msg=name)


def check_rerecorded(original, tmp_path, rate):
    live = commands(original)
    assert len(live) > 10 and np.abs([p for *_, p, _ in live for p in p]).max() > 0
    first, files = simulate(original, tmp_path, 'first', rate)
    again = commands(first)
    # the same messages: log times, stamps, names, values (and bytes)
    assert [c[:4] for c in again] == [c[:4] for c in live]
    second, files2 = simulate(first, tmp_path, 'second', rate)
    assert commands(second) == again
    for kind in ('csv', 'parquet'):
        a, b = read_run(files[kind]), read_run(files2[kind])
        assert set(COLUMNS) <= set(a.extra), kind
        assert np.abs(a.extra['gimbal_main_rad']).max() > 1e-4
        same_outputs(a, b)
    same_outputs(read_run(first), read_run(second))
    return live, again


@pytest.mark.ros
def test_a_lockstep_bag_rerecords_its_commands(tmp_path):
    bag = tmp_path / 'lockstep'
    hil.run_lockstep(bag, hil.node_args(hil.VEHICLE, hil.FLIGHT, DURATION, bag),
                     hil.fsw_args(hil.GAIN, None), timeout=300)
    live, again = check_rerecorded(bag, tmp_path, hil.FRAME_HZ)
    # every frame's answer, stamped with its frame and held from it
    assert len(again) == len(live) == int(DURATION * hil.FRAME_HZ)
    assert all(log == stamp for log, stamp, *_ in again)
    assert [c[4] for c in again] == [c[4] for c in live]


def test_a_csv_flight_with_commands_rerecords_them(tmp_path):
    flight = tmp_path / 'commands.csv'
    t = [k / 100.0 for k in range(100)]
    angles = [0.02 * np.sin(7.0 * x) for x in t]
    flight.write_text('\n'.join(['time_s,mach,aoa_deg,gimbal_main_rad'] + [
        f'{x!r},0.6,0.5,{float(a)!r}' for x, a in zip(t, angles)]) + '\n')
    bag, _ = simulate(flight, tmp_path, 'from_csv', 200.0)
    live, again = check_rerecorded(bag, tmp_path, 200.0)
    # each row's command at its time, stamped with it
    assert [(log, stamp, pos[0]) for log, stamp, _, pos, _ in live] == \
        [(round(x * 1e9), round(x * 1e9), a) for x, a in zip(t, angles)]


def test_a_bag_with_faults_rerecords_them(tmp_path):
    """The recorded changes (``faults``) go into the new bag too, and replay from it."""
    import json
    from lv_aeroelastic.storage import messages
    from lv_aeroelastic.storage.bags import BagWriter
    from lv_aeroelastic.storage.runfiles import read_changes
    qos = {'history': 'keep_last', 'depth': 1, 'reliability': 'reliable',
           'durability': 'transient_local'}
    bag = tmp_path / 'faults'
    writer = BagWriter(bag)
    writer.set_origin(0)
    writer.add_topic('/mach', 'std_msgs/msg/Float64', qos)
    writer.add_topic('/faults', 'std_msgs/msg/String', qos)
    writer.write('/mach', messages.float64(0.9), 0)
    changes = [(0.0, {}), (0.3, {'fault_imu_fwd': 'bias:0.01'}),
               (0.6, {'fault_frequency_scale': 1.1, 'fault_imu_fwd': 'none'})]
    for t, changed in changes:
        writer.write('/faults', messages.string(json.dumps(
            {'t': t, 'changed': changed, 'faults': {}})), round(t * 1e9))
    writer.close()
    first, files = simulate(bag, tmp_path, 'first', 400.0)
    assert read_changes(first) == changes
    second, files2 = simulate(first, tmp_path, 'second', 400.0)
    assert read_changes(second) == changes
    a, b = read_run(first), read_run(second)
    same_outputs(a, b)
    for name in a.imu:
        np.testing.assert_array_equal(a.imu[name].angular_velocity,
                                      b.imu[name].angular_velocity, err_msg=name)
    # and the changes did act: the bias is in the forward gyro (pitch: y) from 0.3 to 0.6 s
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.flights import read_flight
    plain = Simulation(make_parameters(), vehicle=load_vehicle(hil.VEHICLE),
                       always_active=False).run(DURATION, 400.0, flight=read_flight(bag))
    imu = a.imu['imu_fwd']
    t = imu.time_s
    np.testing.assert_allclose(t, plain.imu['imu_fwd'].time_s, rtol=0, atol=1e-9)  # ns
    bias = imu.angular_velocity[:, 1] - plain.imu['imu_fwd'].angular_velocity[:, 1]
    # a reading at a change's own time is taken before it (as live): (0.3, 0.6]
    assert np.all(bias[t <= 0.3 + 1e-9] == 0.0)
    np.testing.assert_allclose(bias[(t > 0.3 + 1e-9) & (t <= 0.6 + 1e-9)], 0.01, rtol=0,
                               atol=1e-12)
