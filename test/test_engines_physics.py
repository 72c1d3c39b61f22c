# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The exact solution with engines (docs/model.md section 10) against an independent reference.

reference_engines.py integrates the modes and actuators with scipy's DOP853 (rtol 1e-12)
and its own rate-limit events; it shares no code with the solver. Its own error is about
1e-12 of the amplitudes (the event times are found to ~1e-12 s), so the tolerances below
(1e-9 of the largest value) leave three orders of margin and still catch any error of the
model (a wrong sign, a missing term, an event a sub-step late).
"""

import math

from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
import numpy as np
import pytest
from reference_engines import reference_engines

EXAMPLE = config_dir() / 'vehicles' / 'two_mode_example.yaml'
DEFAULTS = make_parameters()
TOL = 1e-9


def example():
    return load_vehicle_mapping(EXAMPLE)


def sim_of(mapping, active=False):
    return Simulation(DEFAULTS, vehicle=vehicle_from_mapping(mapping), always_active=active)


def flight_of(commands, name='main', mach=0.5):
    """Return a flight at one Mach (0.5: outside the regime) with gimbal commands."""
    return Flight(np.array([0.0]), np.array([mach]), np.array([0.0]),
                  commands={name: np.array([c[name] for _, c in commands])} if commands else {},
                  command_time_s=np.array([t for t, _ in commands]), source='test')


def limit_commands():
    """Return steps that hit both limits, then jittered sinusoid commands."""
    commands = [(0.1, {'main': math.radians(4.0)}), (0.9, {'main': math.radians(-8.0)}),
                (1.6, {'main': math.radians(1.0)})]
    rng = np.random.default_rng(1)
    for k in range(200):
        t = 2.0 + 0.01 * k + rng.uniform(0.0, 0.003)
        commands.append((t, {'main': math.radians(3.0 * math.sin(2 * math.pi * 3.0 * t))}))
    return commands + [(4.5, {'main': 0.0})]


@pytest.fixture(scope='module')
def limited_run():
    data = example()
    commands = limit_commands()
    times = np.arange(0.0, 6.0 + 1e-9, 0.002)
    out = sim_of(data).run(times=times, flight=flight_of(commands))
    return data, commands, times, out, reference_engines(data, commands, times)


def test_agrees_with_the_reference_with_rate_and_position_limits_hit(limited_run):
    data, _, _, out, ref = limited_run
    q = np.column_stack([out.extra['q_bending_1'], out.extra['q_bending_2']])
    qd = np.column_stack([out.extra['qdot_bending_1'], out.extra['qdot_bending_2']])
    delta, rate = out.extra['gimbal_main_rad'], out.extra['gimbal_main_rate_rad_s']
    assert np.abs(q - ref['q']).max() <= TOL * np.abs(ref['q']).max()
    assert np.abs(qd - ref['qdot']).max() <= TOL * np.abs(ref['qdot']).max()
    assert np.abs(delta - ref['delta'][:, 0]).max() <= TOL * np.abs(ref['delta']).max()
    limit = math.radians(20.0)
    assert np.abs(rate - ref['delta_dot'][:, 0]).max() <= 1e-8 * limit
    # the limits were really hit: 45 % of the run at the rate limit, the -8 deg step clamped
    assert ref['limited_fraction'][0] > 0.3
    assert np.abs(rate).max() == pytest.approx(limit, rel=1e-12)
    assert np.mean(np.abs(np.abs(rate) - limit) < 1e-12) > 0.3
    assert delta.min() < math.radians(-4.9) and delta.min() > math.radians(-5.5)


def test_rate_limit_is_never_exceeded_and_the_flags_follow(limited_run):
    data, commands, _, _, _ = limited_run
    sim = sim_of(data)
    limit = math.radians(20.0)
    seen = set()
    for t, angles in commands[:3]:
        sim.command(t, angles)
        for tick in np.arange(t, t + 0.5, 0.01):
            sim.advance(float(tick))
            state = sim.gimbal_state()['main']
            assert abs(state.rate_rad_s) <= limit * (1 + 1e-12)
            seen.add((state.rate_limited, state.position_limited))
    assert (True, True) in seen and (True, False) in seen and (False, False) in seen


def one_mode(frequency_hz, damping_ratio, inertia=100.0, slope=-0.1):
    return {
        'fairing_station': 'fairing',
        'flow': {'force_n': 1000.0, 'critical_deflection_m': 0.01, 'flow_lag_s': 0.01},
        'modes': [{'name': 'm', 'frequency_hz': frequency_hz, 'damping_ratio': damping_ratio,
                   'generalized_mass_kg': 500.0, 'shape': {'fairing': 1.0, 'g': 0.8},
                   'slope': {'fairing': 0.1, 'g': slope}}],
        'engines': [{'name': 'main', 'station': 'g', 'thrust_n': 1e5, 'mass_kg': 300.0,
                     'cg_offset_m': 0.5, 'inertia_kg_m2': inertia,
                     'actuator': {'frequency_hz': 15.0, 'damping_ratio': 0.7,
                                  'rate_limit_deg_s': 1000.0, 'position_limit_deg': 10.0}}],
    }


@pytest.mark.parametrize('frequency_hz, damping_ratio', [
    (15.0, 0.7),                 # the actuator pole is the mode pole: the resonant solution
    (15.0 * (1 + 1e-9), 0.7),    # next to it: no loss of digits
    (15.0 * (1 + 1e-4), 0.7),
    (12.0, 0.05),
])
def test_exact_when_the_actuator_pole_meets_a_mode_pole(frequency_hz, damping_ratio):
    data = one_mode(frequency_hz, damping_ratio)
    commands = [(0.05, {'main': 0.05}), (0.3, {'main': -0.02}), (0.4133, {'main': 0.01})]
    times = np.arange(0.0, 1.0, 0.001)
    out = sim_of(data).run(times=times, flight=flight_of(commands))
    ref = reference_engines(data, commands, times)
    assert np.abs(out.extra['q_m'] - ref['q'][:, 0]).max() <= TOL * np.abs(ref['q']).max()
    assert (np.abs(out.extra['qdot_m'] - ref['qdot'][:, 0]).max()
            <= TOL * np.abs(ref['qdot']).max())


def test_tail_wags_dog_zero():
    """
    The response to a sinusoidal gimbal angle vanishes at sqrt(T / (m l)) when phi' I is small.

    One well-damped mode (transients gone after 4 s), a 0.1 deg sinusoidal command held at
    100 Hz. The steady ratio of modal to gimbal amplitude, projected on the drive frequency
    over whole periods, is M |H(w)|^-1 times |phi (T - m l w^2) + phi' I w^2|: it matches that
    closed form, its minimum over the sweep sits at the zero, and the zero of the measured
    numerator (linear in w^2) is sqrt(T phi / (m l phi - phi' I)), within 0.1 % of
    sqrt(T / (m l)) here.
    """
    thrust, ml, inertia, phi, slope, mass, f_m, z_m = 6e5, 960.0, 900.0, 0.9, 0.001, 8e3, 1.8, 0.5
    data = {
        'fairing_station': 'fairing',
        'flow': {'force_n': 1000.0, 'critical_deflection_m': 0.01, 'flow_lag_s': 0.01},
        'modes': [{'name': 'm', 'frequency_hz': f_m, 'damping_ratio': z_m,
                   'generalized_mass_kg': mass, 'shape': {'fairing': 1.0, 'g': phi},
                   'slope': {'fairing': 0.1, 'g': slope}}],
        'engines': [{'name': 'e', 'station': 'g', 'thrust_n': thrust, 'mass_kg': 1200.0,
                     'cg_offset_m': 0.8, 'inertia_kg_m2': inertia,
                     'actuator': {'frequency_hz': 15.0, 'damping_ratio': 0.7,
                                  'rate_limit_deg_s': 20.0, 'position_limit_deg': 5.0}}],
    }
    f_zero = math.sqrt(thrust / ml) / (2 * math.pi)
    w_m = 2 * math.pi * f_m
    freqs = np.array([3.0, 3.5, 4.0, 4.5, 5.0])
    measured, numerator = [], []
    for f in freqs:
        t_cmd = np.arange(0.0, 6.0, 0.01)
        flight = flight_of([(t, {'e': math.radians(0.1) * math.sin(2 * math.pi * f * t)})
                            for t in t_cmd], 'e')
        times = 4.0 + np.arange(0.0, 2.0, 0.001)   # 6 to 10 whole periods
        out = sim_of(data).run(times=times, flight=flight)
        phase = np.exp(-2j * np.pi * f * times)
        ratio = (out.extra['q_m'] @ phase) / (out.extra['gimbal_e_rad'] @ phase)
        w = 2 * math.pi * f
        h_inv = mass * (w_m ** 2 - w ** 2 + 2j * z_m * w_m * w)
        expected = (phi * (thrust - ml * w * w) + slope * inertia * w * w) / h_inv
        assert abs(ratio - expected) <= 1e-4 * abs(expected), f
        measured.append(abs(ratio))
        numerator.append((ratio * h_inv).real)
    assert freqs[int(np.argmin(measured))] == 4.0
    assert min(measured) < 0.05 * measured[0]
    # the numerator is linear in w^2: its zero is the tail-wags-dog zero
    a, b = np.polyfit((2 * np.pi * freqs) ** 2, numerator, 1)
    f_fit = math.sqrt(-b / a) / (2 * math.pi)
    exact = math.sqrt(thrust * phi / (ml * phi - slope * inertia)) / (2 * math.pi)
    assert f_fit == pytest.approx(exact, rel=1e-5)
    assert f_fit == pytest.approx(f_zero, rel=1e-3)


def test_output_rate_does_not_change_the_trajectory(limited_run):
    """100 Hz and 5 kHz sampling of the same commands: the same bits at the common times."""
    data, commands, _, _, _ = limited_run
    slow = sim_of(data).run(5.0, 100.0, flight=flight_of(commands))
    fast = sim_of(data).run(5.0, 5000.0, flight=flight_of(commands))
    for name in ('q_bending_1', 'qdot_bending_2', 'gimbal_main_rad', 'gimbal_main_rate_rad_s',
                 'imu_fwd_accel_m_s2'):
        assert np.array_equal(slow.extra[name], fast.extra[name][::50]), name


@pytest.mark.parametrize('mach', [0.5, 0.9])
def test_blocks_do_not_change_the_trajectory(limited_run, mach):
    """Cut into blocks of 777 samples (flow coupling off, or on at Mach 0.9): the same bits."""
    data, commands, _, _, _ = limited_run
    flight = flight_of(commands, mach=mach)
    whole = sim_of(data).run(5.0, 1000.0, flight=flight)
    parts = list(sim_of(data).blocks(5.0, 1000.0, flight=flight, block_samples=777))
    if mach > 0.85:
        assert whole.regime_active.all() and len(whole.flow_changes) > 10
    joined = type(whole).concatenate(parts)
    for name, column in zip(whole.column_names, whole.columns()):
        assert np.array_equal(column, joined.columns()[whole.column_names.index(name)]), name
    assert np.array_equal(whole.effort, joined.effort)


def test_live_stepping_with_commands_at_any_time_equals_the_offline_flight(limited_run):
    """
    Commands applied as they arrive (the node's path) give the offline flight's run.

    Commands between 100 Hz ticks, and a flight that carries them at the same times, IMU
    readings included, with the flow alternating. Same segments, same events; the values
    agree to round-off (1e-12 of the amplitude: numpy's vectorized exp and cos may differ in
    the last bit between an array of one time and of many, with or without engines).
    """
    data, commands, _, _, _ = limited_run
    duration = 5.0
    offline = sim_of(data).run(duration, 100.0, flight=flight_of(commands, mach=0.9))
    assert len(offline.flow_changes) > 10   # the flow alternates: crossings with engines
    live = sim_of(data)
    live.go_live()
    live.apply_inputs(0.0, 0.9, 0.0)
    q1, gimbal, imu = [], [], {name: [] for name in live.imus}
    pending = list(commands)
    for tick in np.arange(0.0, duration + 1e-9, 0.01):
        while pending and pending[0][0] <= tick:
            live.command(*pending.pop(0))
        for name, samples in live.take_imu(float(tick)).items():
            imu[name].append(samples.angular_velocity)
        now = live.solver.sample([float(tick)], modal=True)  # as the node publishes
        q1.append(now['q'][0, 0])
        gimbal.append(live.gimbal_state()['main'].angle_rad)
        # the live state takes the scalar exponential, the columns numpy's: the last bit
        assert gimbal[-1] == pytest.approx(now['gimbal'][0, 0], rel=1e-14, abs=1e-18)

    assert [c[0] for c in live.solver.toggles] == [c[0] for c in offline.flow_changes]

    def close(a, b):
        return np.abs(np.asarray(a) - b).max() <= 1e-12 * np.abs(b).max()

    assert close(q1, offline.extra['q_bending_1'])
    assert close(gimbal, offline.extra['gimbal_main_rad'])
    for name, parts in imu.items():
        got = np.concatenate(parts)
        want = offline.imu[name].angular_velocity
        assert len(got) >= len(want) - 1 and close(got, want[:len(got)]), name


def test_thrust_and_reaction_terms():
    """
    The generalized force of docs/model.md section 10, term by term.

    Just after a step command delta = 0 and delta'' = w_a^2 delta_c: the modal acceleration
    is (phi m l - phi' I) w_a^2 delta_c / M (the swinging engine and its reaction moment).
    Long after it, delta = delta_c and the static deflection is phi T delta_c / (M w^2).
    """
    data = one_mode(2.0, 0.5, inertia=100.0, slope=-0.1)
    sim = sim_of(data)
    sim.command(0.0, {'main': 0.01})
    w_a = 2 * math.pi * 15.0
    expected = (0.8 * 300.0 * 0.5 + 0.1 * 100.0) * w_a ** 2 * 0.01 / 500.0
    assert sim.solver.acceleration()[0] == pytest.approx(expected, rel=1e-12)
    sim.advance(20.0)
    w = 2 * math.pi * 2.0
    assert sim.solver.q[0] == pytest.approx(0.8 * 1e5 * 0.01 / (500.0 * w * w), rel=1e-9)


def test_thrust_scale_changed_live_agrees_with_the_reference(limited_run):
    """
    ``thrust_scale`` changed during the run (throttling) acts from its time on.

    The reference integrates the same commands with every engine's thrust scaled from the
    change times; the actuator does not depend on thrust, so the gimbal columns stay those of
    the unscaled run's (to round-off: each change starts a new closed form), and everything
    before the first change is the unscaled run bit for bit.
    """
    data, commands, times, unscaled, _ = limited_run
    changes = [(1.2, {'thrust_scale': 0.5}), (3.0, {'thrust_scale': 1.7})]
    out = sim_of(data).run(times=times, flight=flight_of(commands), changes=changes)
    ref = reference_engines(data, commands, times, thrust_scale=[(1.2, 0.5), (3.0, 1.7)])
    q = np.column_stack([out.extra['q_bending_1'], out.extra['q_bending_2']])
    assert np.abs(q - ref['q']).max() <= TOL * np.abs(ref['q']).max()
    qdot = np.column_stack([out.extra['qdot_bending_1'], out.extra['qdot_bending_2']])
    assert np.abs(qdot - ref['qdot']).max() <= TOL * np.abs(ref['qdot']).max()
    gimbal = unscaled.extra['gimbal_main_rad']
    assert np.abs(out.extra['gimbal_main_rad'] - gimbal).max() <= 1e-12 * np.abs(gimbal).max()
    before = times < 1.2
    assert np.array_equal(out.extra['q_bending_1'][before],
                          unscaled.extra['q_bending_1'][before])
    assert not np.allclose(out.extra['q_bending_1'], unscaled.extra['q_bending_1'])


def test_thrust_scale_at_start_is_the_file_thrust_times_the_factor():
    """A start-up thrust_scale gives the bits of a file whose thrust_n is scaled (0.5: exact)."""
    data = example()
    commands = [(0.05, {'main': math.radians(3.0)}), (0.4, {'main': math.radians(-1.0)})]
    times = np.arange(0.0, 1.0, 0.001)
    scaled = Simulation(make_parameters({'thrust_scale': 0.5}),
                        vehicle=vehicle_from_mapping(data), always_active=False)
    out = scaled.run(times=times, flight=flight_of(commands))
    data['engines'][0]['thrust_n'] = float(data['engines'][0]['thrust_n']) * 0.5
    want = sim_of(data).run(times=times, flight=flight_of(commands))
    for name, column in zip(want.column_names, want.columns()):
        assert np.array_equal(out.columns()[out.column_names.index(name)], column), name
    state = scaled.gimbal_state()['main']
    assert state.lateral_force_n == data['engines'][0]['thrust_n'] * state.angle_rad


def test_two_engines_with_their_own_actuators_agree_with_the_reference():
    """Two engines (different stations, actuators and limits), one of them rate-limited."""
    data = example()
    for mode, (shape, slope) in zip(data['modes'], [(0.7, -0.05), (-0.4, 0.2)]):
        mode['shape']['vernier'] = shape
        mode['slope']['vernier'] = slope
    data['engines'].append({
        'name': 'vernier', 'station': 'vernier', 'thrust_n': 5e4, 'mass_kg': 80.0,
        'cg_offset_m': 0.3, 'inertia_kg_m2': 10.0,
        'actuator': {'frequency_hz': 25.0, 'damping_ratio': 0.5, 'rate_limit_deg_s': 60.0,
                     'position_limit_deg': 8.0}})
    commands = [(0.05, {'main': math.radians(3.0), 'vernier': math.radians(-2.0)}),
                (0.6, {'vernier': math.radians(6.0)}), (0.61, {'main': math.radians(-1.0)}),
                (1.2, {'main': 0.0, 'vernier': 0.0})]
    times = np.arange(0.0, 2.0, 0.001)
    flight = Flight(np.array([0.0]), np.array([0.5]), np.array([0.0]), source='test',
                    commands={'main': np.radians([3.0, 3.0, -1.0, 0.0]),
                              'vernier': np.radians([-2.0, 6.0, 6.0, 0.0])},
                    command_time_s=np.array([t for t, _ in commands]))
    out = sim_of(data).run(times=times, flight=flight)
    ref = reference_engines(data, commands, times)
    assert min(ref['limited_fraction']) > 0.02
    q = np.column_stack([out.extra['q_bending_1'], out.extra['q_bending_2']])
    assert np.abs(q - ref['q']).max() <= TOL * np.abs(ref['q']).max()
    for k, name in enumerate(('main', 'vernier')):
        got = out.extra[f'gimbal_{name}_rad']
        assert np.abs(got - ref['delta'][:, k]).max() <= TOL * np.abs(ref['delta']).max()
    assert out.column_names[-4:] == ('gimbal_main_rad', 'gimbal_main_rate_rad_s',
                                     'gimbal_vernier_rad', 'gimbal_vernier_rate_rad_s')


@pytest.mark.parametrize('seed', [0, 2, 9])
def test_random_actuators_and_steps_agree_with_the_reference(seed):
    """
    Random actuators and steps beyond both limits (seeds that once found bugs).

    Seed 0: a command held at the limit exactly where the law's delta'' vanishes (a limited
    piece of zero length: it must not chatter); seed 2: a command reversing the law while
    rate-limited (the opposite limit is reached before s delta' turns).
    """
    rng = np.random.default_rng(seed)
    data = example()
    act = data['engines'][0]['actuator']
    act.update(frequency_hz=float(rng.uniform(3, 40)),
               damping_ratio=float(rng.uniform(0.05, 0.95)),
               rate_limit_deg_s=float(rng.uniform(2, 60)),
               position_limit_deg=float(rng.uniform(1, 8)))
    n = int(rng.integers(3, 40))
    t_cmd = np.sort(rng.uniform(0, 3.0, n))
    angles = np.radians(rng.uniform(-10, 10, n))
    if seed % 3 == 0:
        t_cmd = np.unique(np.round(t_cmd, 2))   # on the output grid
        angles = angles[:t_cmd.size]
    commands = [(float(t), {'main': float(a)}) for t, a in zip(t_cmd, angles)]
    times = np.arange(0.0, 3.5, 0.001)
    out = sim_of(data).run(times=times, flight=flight_of(commands))
    ref = reference_engines(data, commands, times)
    q = np.column_stack([out.extra['q_bending_1'], out.extra['q_bending_2']])
    limit = math.radians(act['rate_limit_deg_s'])
    rate = out.extra['gimbal_main_rate_rad_s']
    assert np.abs(q - ref['q']).max() <= TOL * np.abs(ref['q']).max()
    assert (np.abs(out.extra['gimbal_main_rad'] - ref['delta'][:, 0]).max()
            <= TOL * np.abs(ref['delta']).max())
    assert np.abs(rate - ref['delta_dot'][:, 0]).max() <= 1e-8 * limit
    assert np.abs(rate).max() <= limit * (1 + 1e-12)
    assert ref['limited_fraction'][0] > 0.05
