# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Scheduled vehicles simulated (docs/model.md 11): the values applied, live and offline alike.

The schedule is a source of solver events: at each update time the modal data and thrust of
the interval's midpoint come into force, q and q' continuous. A schedule held at other values
than the file's constants is the vehicle with those constants (each scheduled key reaches
the plant: frequency, damping, mass, shapes and slopes, thrust); the live path, one tick at a
time, gives the offline run's readings; against a reference that interpolates the schedule
continuously, the modal data converge at second order in the update interval, the shapes at
first order.
"""

import dataclasses
import math

from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.schedule import schedule_from_mapping
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle
import numpy as np
from reference_modal import reference_modal
import yaml

PARAMS = make_parameters()
DURATION = 2.0
# held values other than two_mode_example's constants, one per kind of scheduled key
HELD = {'modes.bending_1.frequency_hz': 2.1, 'modes.bending_1.damping_ratio': 0.02,
        'modes.bending_2.generalized_mass_kg': 4000.0, 'modes.bending_1.shape.fairing': 0.9,
        'modes.bending_2.shape.imu_fwd': 0.4, 'modes.bending_1.slope.imu_fwd': 0.05,
        'modes.bending_2.slope.imu_aft': 0.35, 'engines.main.thrust_n': 450000.0}


def base():
    return load_vehicle(config_dir() / 'vehicles' / 'two_mode_example.yaml')


def nested(columns: dict, times: list) -> dict:
    """Return the ``schedule:`` mapping of dotted columns (values per row)."""
    out: dict = {'time_s': times}
    for path, values in columns.items():
        node = out
        parts = path.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = values
    return out


def scheduled(columns: dict, times: list, rate: float = 100.0):
    v = base()
    data = dict(nested(columns, times), update_rate_hz=rate)
    return dataclasses.replace(v, schedule=schedule_from_mapping(data, v.modes, v.engines))


def with_constants(values: dict):
    """two_mode_example with ``values`` as its constants."""
    v = base()
    modes = list(v.modes)
    engines = list(v.engines)
    for path, value in values.items():
        section, owner, *rest = path.split('.')
        if section == 'engines':
            engines = [dataclasses.replace(e, thrust_n=value) if e.name == owner else e
                       for e in engines]
            continue
        k = next(i for i, m in enumerate(modes) if m.name == owner)
        if len(rest) == 1:
            modes[k] = dataclasses.replace(modes[k], **{rest[0]: value})
        else:
            table = dict(getattr(modes[k], rest[0]), **{rest[1]: value})
            modes[k] = dataclasses.replace(modes[k], **{rest[0]: table})
    return dataclasses.replace(v, modes=tuple(modes), engines=tuple(engines))


def flight():
    """Into the regime at 0.3 s, gimbal commands every 30 ms (off the IMU grids)."""
    ticks = np.arange(0, int(DURATION * 1000.0) + 1, 30)
    return Flight(np.array([0.0, 0.3]), np.array([0.7, 0.9]), np.array([0.0, 0.0]),
                  commands={'main': 0.002 * np.sin(ticks * 0.01)},
                  command_time_s=(ticks + 0.3) / 1000.0)


def columns(run):
    # z = y_f / y_s has the nominal vehicle's y_s in a scheduled run (one scale for z over the
    # flight): the physical columns are compared
    out = {'force': run.force, **run.extra}
    for name, s in run.imu.items():
        out[f'{name}_w'], out[f'{name}_a'] = s.angular_velocity, s.linear_acceleration
    return out


def test_a_held_schedule_is_the_vehicle_with_those_constants():
    """
    Every scheduled key reaches the plant; the update events change the result by round-off.

    Rows at 0 and 1 s hold each value; the run goes on past the last row (held there too).
    The updates cut the segments, so the bits differ: 1e-9 of each column's largest value.
    """
    held = Simulation(PARAMS, always_active=False,
                      vehicle=scheduled({k: [v, v] for k, v in HELD.items()}, [0.0, 1.0]))
    plain = Simulation(PARAMS, always_active=False, vehicle=with_constants(HELD))
    got, want = columns(held.run(DURATION, 1000.0, flight())), \
        columns(plain.run(DURATION, 1000.0, flight()))
    nominal = columns(Simulation(PARAMS, always_active=False, vehicle=base()).run(
        DURATION, 1000.0, flight()))
    assert np.array_equal(got['frequency_bending_1_hz'], np.full(2001, 2.1))
    for key, value in want.items():
        scale = np.abs(value).max()
        assert np.all(np.abs(got[key] - value) <= 1e-9 * scale), key
        if key.startswith(('imu', 'q_', 'fairing')):   # (the gimbal is the actuator's)
            # and the held values matter: the file's constants give another run
            assert np.abs(nominal[key] - value).max() > 1e-3 * scale, key


def ramp():
    """Every kind of key ramping over the run (rows at 0, 0.8 and 2 s)."""
    columns = {k: [v, 0.5 * (v + value), value] for k, value in HELD.items()
               for v in [_constant(k)]}
    return scheduled(columns, [0.0, 0.8, 2.0])


def _constant(path):
    section, owner, *rest = path.split('.')
    v = base()
    if section == 'engines':
        return next(e for e in v.engines if e.name == owner).thrust_n
    mode = next(m for m in v.modes if m.name == owner)
    return getattr(mode, rest[0]) if len(rest) == 1 else getattr(mode, rest[0])[rest[1]]


def test_live_readings_of_a_ramping_schedule_are_the_offline_ones():
    """
    One tick at a time with commands between: the offline run's readings and state.

    The IMUs read the shapes and slopes in force at their own times (an update on a reading's
    time is in force for it, live and offline); 1e-12 of each axis's largest value, the
    round-off of numpy's vectorized evaluation against one time's.
    """
    ticks = np.arange(0, int(DURATION * 1000.0) + 1)
    sim = Simulation(PARAMS, always_active=False, vehicle=ramp(), record=False)
    sim.go_live()
    sim.apply_inputs(0.0, 0.7, 0.0)
    live = {name: [] for name in sim.imus}
    command_times = flight().command_time_s
    commands = flight().commands['main']
    c = 0
    for j in ticks.tolist():
        t = j / 1000.0
        if t >= 0.3 and sim.mach == 0.7:
            sim.apply_inputs(0.3, 0.9, 0.0)
        for name, rows in sim.take_imu_rows(t).items():
            live[name] += [(k, *r) for k, r in rows]
        while c < command_times.size and command_times[c] < (j + 1) / 1000.0:
            sim.command(float(command_times[c]), {'main': float(commands[c])})
            c += 1
    offline = Simulation(PARAMS, always_active=False, vehicle=ramp()).run(
        DURATION, 1000.0, flight())
    for name, s in offline.imu.items():
        got = np.array(live[name])
        want = np.column_stack([s.time_s, s.angular_velocity, s.linear_acceleration])
        assert got.shape == want.shape and np.array_equal(got[:, 0], want[:, 0]), name
        scale = np.abs(want[:, 1:]).max(axis=0) + 1e-300
        assert np.all(np.abs(got[:, 1:] - want[:, 1:]) <= 1e-12 * scale), name
    assert math.isclose(sim.solver.z, offline.displacement[-1], rel_tol=1e-12, abs_tol=1e-15)
    # the ramp reached the plant: the frequency in force at the end is the last interval's
    f = offline.extra['frequency_bending_1_hz']
    assert f[0] < f[1000] < f[-1] and math.isclose(f[-1], 2.1, rel_tol=1e-3)


def two_mode_mapping(rate: float, shapes: bool) -> dict:
    """two_mode_example without its engine (the reference has none), modes ramping over 6 s."""
    data = yaml.safe_load((config_dir() / 'vehicles' / 'two_mode_example.yaml').read_text())
    data.pop('engines')
    first = {'frequency_hz': [1.8, 2.2, 2.9], 'damping_ratio': [0.01, 0.015, 0.02],
             'generalized_mass_kg': [8000.0, 7000.0, 5000.0]}
    if shapes:
        first.update(shape={'fairing': [1.0, 0.9, 0.8], 'imu_fwd': [0.85, 0.8, 0.7]},
                     slope={'imu_fwd': [0.07, 0.075, 0.085]})
    data['schedule'] = {'time_s': [0.0, 3.0, 6.0], 'update_rate_hz': rate,
                        'modes': {'bending_1': first,
                                  'bending_2': {'frequency_hz': [5.2, 5.6, 6.5]}}}
    return data


def errors(shapes: bool, rates) -> list[float]:
    """Largest error of q (of each mode's largest) against the continuous reference, per rate."""
    times = np.arange(0.0, 6.0, 1e-3)
    ref = reference_modal(two_mode_mapping(rates[0], shapes), 6.0, times)
    out = []
    for rate in rates:
        v = vehicle_from_mapping(two_mode_mapping(rate, shapes), 'scheduled')
        run = Simulation(PARAMS, vehicle=v).run(times=times)
        assert len(run.flow_changes) > 40       # the flow alternates throughout
        out.append(max(np.abs(run.extra[f'q_{m.name}'] - ref['q'][:, i]).max()
                       / np.abs(ref['q'][:, i]).max() for i, m in enumerate(v.modes)))
    return out


def test_modal_data_converge_at_second_order_to_the_continuous_reference():
    """
    Frequencies, damping and mass applied at each interval's midpoint: error O(dt^2).

    The reference (test/reference_modal.py) interpolates the schedule continuously. Halving the
    update interval divides the error by 4 (measured 4.06 at 100 -> 200 Hz, and 4.0 at 200 ->
    400 Hz): 3.5 required; at 200 Hz the error is 9e-6 of each mode's amplitude over a ramp
    far steeper than an ascent's (bending_1 from 1.8 to 2.9 Hz in 6 s).
    """
    coarse, fine = errors(False, (100.0, 200.0))
    assert coarse / fine > 3.5 and fine < 2e-5, (coarse, fine)


def test_shapes_converge_at_first_order_to_the_continuous_reference():
    """
    Shapes held at the midpoint value within each interval: O(dt) (docs/model.md 11).

    y_f = sum phi_i q_i is off by up to dt/2 |phi'| |q| at an interval's ends, and the flow's
    thresholds read y_f, so the crossing times and the forcing carry that first-order error:
    halving the interval halves it (measured 2.4 and 2.5 from 100 to 200 and 400 Hz; 1.8
    required); 5e-4 of the amplitude at 200 Hz with the fairing's shape moving 20 % in 6 s.
    """
    coarse, fine = errors(True, (100.0, 200.0))
    assert coarse / fine > 1.8 and fine < 1e-3, (coarse, fine)


def test_the_linearized_model_follows_the_schedule_too():
    """
    The linearized model on a scheduled vehicle, from the start and switched to live.

    Schedule updates pass their values to the solver without building the vehicle in force;
    the linearized model reads that vehicle (its dominant mode), so there it is built. Either
    way the modal constants in force are those of the vehicle the schedule gives for the
    interval (ScheduleClock.locate), at every update.
    """
    from lv_aeroelastic.core.schedule import ScheduleClock
    vehicle = load_vehicle(config_dir() / 'vehicles' / 'ascent_example.yaml')
    linear = {'model': 'linearized', 'linearized_amplitude': 1.0, 'flight_time_offset_s': 50.0}
    runs = [Simulation(make_parameters(linear), vehicle=vehicle, always_active=True)]
    switched = Simulation(make_parameters({'flight_time_offset_s': 50.0}), vehicle=vehicle,
                          always_active=True)
    switched.advance(0.5)
    switched.reconfigure(make_parameters(linear))
    runs.append(switched)
    clock = ScheduleClock(vehicle, 50.0)
    for sim in runs:
        for t in (0.73, 1.2, 2.005):
            sim.advance(t)
            expected = [m.omega for m in clock.locate(sim.solver.t).modes]
            assert sim.solver.linear and sim.solver.system.omega.tolist() == expected
        assert expected[0] != vehicle.modes[0].omega    # the schedule moved it
