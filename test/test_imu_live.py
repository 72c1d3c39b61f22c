# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The live IMU path (Simulation.take_imu, take_imu_rows) against the offline run, with faults."""

import dataclasses
import math

from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle
import numpy as np

PARAMS = make_parameters()
# (time, sensor, fault): each kind, on both sensors, some while another is in force; at 1 kHz
# ticks off both IMU grids (test_events_on_a_reading_time_come_after_it puts them on)
FAULTS = [(0.301, 'imu_fwd', 'stuck'), (0.501, 'imu_fwd', 'none'),
          (0.701, 'imu_aft', 'bias:0.01'), (0.901, 'imu_fwd', 'noise:3'),
          (1.101, 'imu_aft', 'off'), (1.301, 'imu_aft', 'none'), (1.351, 'imu_fwd', 'bias:-0.02'),
          (1.701, 'imu_fwd', 'none')]
DURATION = 2.0


def vehicle():
    """two_mode_example (noise, bias walk, an engine) with imu_aft at 250 Hz in yaw."""
    v = load_vehicle(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    fwd, aft = v.sensors
    return dataclasses.replace(v, sensors=(fwd, dataclasses.replace(aft, rate_hz=250.0,
                                                                    plane='yaw')))


def live_run(tick_hz, rows):
    """Run the node's path: ticks at tick_hz, the faults at ticks, a command after every third."""
    sim = Simulation(PARAMS, always_active=False, vehicle=vehicle(), record=False)
    sim.go_live()
    sim.apply_inputs(0.0, 0.9, 0.0)
    faults = list(FAULTS)
    got = {name: [] for name in sim.imus}
    for j in range(int(DURATION * tick_hz) + 1):
        t = j / tick_hz
        while faults and faults[0][0] <= t:
            _, name, fault = faults.pop(0)
            sim.change(t, {f'fault_{name}': fault})
        if rows:
            for name, readings in sim.take_imu_rows(t).items():
                got[name] += readings
        else:
            for name, s in sim.take_imu(t).items():
                got[name] += [(k, w + a) for k, w, a in zip(
                    s.time_s.tolist(), s.angular_velocity.tolist(),
                    s.linear_acceleration.tolist())]
        assert sim.solver.t == t
        if j % 3 == 0:  # between the IMUs' grid times (see FAULTS)
            sim.command((j + 0.3) / tick_hz, {'main': 0.002 * math.sin(j * 0.05)})
    return got


def test_rows_are_the_readings_bit_for_bit():
    """take_imu_rows hands the node take_imu's readings as floats, faults and all."""
    for tick_hz in (1000.0, 97.0):  # one reading a call, several
        arrays, rows = live_run(tick_hz, rows=False), live_run(tick_hz, rows=True)
        for name in arrays:
            assert len(rows[name]) > 100
            assert all(type(x) is float for _, r in rows[name] for x in r)
            assert np.array_equal(np.array([(k, *r) for k, r in rows[name]]),
                                  np.array([(k, *r) for k, r in arrays[name]]))


def test_live_readings_under_faults_are_the_offline_ones():
    """
    The live readings (one at a time, in floats) are the offline run's (blocks, arrays).

    The same grid times and noise draws; the values agree to round-off (1e-12 of the
    largest: numpy's vectorized exp and cos and its matrix product may differ in the last
    bit from one time's). off drops exactly the readings while it is in force; stuck repeats
    the last reading before it exactly; the off-plane axes stay zero.
    """
    live = live_run(1000.0, rows=True)
    ticks = np.arange(0, int(DURATION * 1000.0) + 1, 3)
    commands = {'main': 0.002 * np.sin(ticks * 0.05)}
    # the live commands' times, off the IMU grids (q'' jumps with the actuator's at a command)
    flight = Flight(np.array([0.0]), np.array([0.9]), np.array([0.0]), commands=commands,
                    command_time_s=(ticks + 0.3) / 1000.0)
    sim = Simulation(PARAMS, always_active=False, vehicle=vehicle())
    offline = sim.run(DURATION, 1000.0, flight=flight,
                      changes=[(t, {f'fault_{n}': f}) for t, n, f in FAULTS])
    for name, samples in offline.imu.items():
        got = np.array([(k, *r) for k, r in live[name]])
        assert np.array_equal(got[:, 0], samples.time_s)
        want = np.hstack([samples.angular_velocity, samples.linear_acceleration])
        scale = np.abs(want).max(axis=0) + 1e-300
        assert np.all(np.abs(got[:, 1:] - want) <= 1e-12 * scale), name
        off_axes = [k for k in range(6) if not np.any(want[:, k])]
        assert len(off_axes) == 4 and not np.any(got[:, 1:][:, off_axes])
    aft = np.array([k for k, _ in live['imu_aft']])
    assert not np.any((aft >= 1.101) & (aft < 1.301)) and np.any(aft >= 1.301)
    fwd = dict(live['imu_fwd'])
    stuck = [r for k, r in fwd.items() if 0.301 <= k < 0.501]
    before = fwd[max(k for k in fwd if k < 0.301)]
    assert len(stuck) > 50 and all(r == before for r in stuck)


def test_noise_is_the_same_however_live_and_offline_stretches_follow():
    """
    Live readings, an offline stretch, live again: the readings of one offline run.

    The live samples draw their noise ahead (sensors.DRAWS_AHEAD) and a block takes those
    first: a draw out of order would shift the noise by its sigma (6e-3 rad/s), not 1e-12.
    """
    whole = Simulation(PARAMS, vehicle=vehicle()).run(1.0, 1000.0).imu
    sim = Simulation(PARAMS, vehicle=vehicle())
    sim.go_live()
    got = {name: [] for name in sim.imus}
    for t in np.arange(1, 301) / 1000.0:
        for name, readings in sim.take_imu_rows(float(t)).items():
            got[name] += [(k, *r) for k, r in readings]
    for name, s in sim.run(times=np.arange(301, 600) / 1000.0).imu.items():
        got[name] += np.column_stack([s.time_s, s.angular_velocity,
                                      s.linear_acceleration]).tolist()
    for t in np.arange(600, 1001) / 1000.0:
        for name, readings in sim.take_imu_rows(float(t)).items():
            got[name] += [(k, *r) for k, r in readings]
    for name, s in whole.items():
        want = np.column_stack([s.time_s, s.angular_velocity, s.linear_acceleration])
        have = np.array(got[name])
        assert have.shape == want.shape and np.array_equal(have[:, 0], want[:, 0])
        assert np.all(np.abs(have[:, 1:] - want[:, 1:]) <= 1e-12 * np.abs(want[:, 1:]).max())


def test_events_on_a_reading_time_come_after_it():
    """
    A command or a fault at a reading's own time comes after that reading, live and offline.

    A lockstep frame's command is stamped with the reading it answers, so it lands on the
    IMU grid: the reading saw the state before it (q'' jumps with the actuator's delta'' at
    a command, so the accelerometer would differ by far more than round-off otherwise).
    """
    sim = Simulation(PARAMS, always_active=False, vehicle=vehicle(), record=False)
    sim.go_live()
    sim.apply_inputs(0.0, 0.9, 0.0)
    frames = 400
    commands = 0.004 * np.sin(np.arange(frames) * 0.2)
    faults = [(0.5, 'imu_fwd', 'bias:0.03'), (0.76, 'imu_fwd', 'none')]   # on every grid
    live = {name: [] for name in sim.imus}
    for j in range(frames):                       # frames of 4 ms: the 250 Hz grid
        t = j / 250.0
        for when, name, fault in faults:
            if when == t:
                sim.change(t, {f'fault_{name}': fault})
        sim.command(t, {'main': float(commands[j])})
        for name, readings in sim.take_imu_rows((j + 1) / 250.0).items():
            live[name] += [(k, *r) for k, r in readings]
    flight = Flight(np.array([0.0]), np.array([0.9]), np.array([0.0]),
                    commands={'main': commands}, command_time_s=np.arange(frames) / 250.0)
    offline = Simulation(PARAMS, always_active=False, vehicle=vehicle()).run(
        frames / 250.0, 250.0, flight=flight,
        changes=[(t, {f'fault_{n}': f}) for t, n, f in faults])
    jumps = 0.0
    for name, s in offline.imu.items():
        want = np.column_stack([s.time_s, s.angular_velocity, s.linear_acceleration])
        have = np.array(live[name])
        assert have.shape == want.shape and np.array_equal(have[:, 0], want[:, 0])
        scale = np.abs(want[:, 1:]).max()
        assert np.all(np.abs(have[:, 1:] - want[:, 1:]) <= 1e-12 * scale), name
        jumps = max(jumps, np.abs(np.diff(want[:, 4:], axis=0)).max() / scale)
    assert jumps > 1e-3   # the commands move the accelerometers: the check has teeth
