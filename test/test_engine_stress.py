# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Seeded stress of the exact solver with engines (docs/model.md section 10): no hang, no wrong rate.

Random gimbal command sequences (steps that hit the rate and position limits, both signs,
at arbitrary times, on the output grid, on the buffet samples, repeated equal commands, and
commands placed at, one ulp before and a few 1e-13 s before the times the rate limit is
entered or left), offline (a Flight with commands) and live-style (command at t, advance to
the next 1 kHz tick, or lockstep frames of 1/400 s), on two_mode_example.yaml and
hil_example.yaml, with and without buffet. Every run is guarded by an event count (not wall
time): more than MAX_EVENTS solver events fails the test instead of hanging it. The rate
never exceeds its limit, and a few runs agree with reference_engines.py (independent).
"""

import copy
import math

from lv_aeroelastic.core import solver as solver_module
from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.errors import SolverError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
import numpy as np
import pytest
from reference_engines import reference_engines

MAX_EVENTS = 200000
DEFAULTS = make_parameters()
VEHICLES = ('two_mode_example.yaml', 'hil_example.yaml')
BUFFET = {'seed': 3, 'rate_hz': 200, 'psd_frequency_hz': [1.0, 10.0, 50.0],
          'psd': [3000.0, 3000.0, 120.0], 'mach': [0.7, 0.85, 0.9, 0.95, 1.1],
          'rms_scale': [0.2, 0.8, 1.0, 0.8, 0.3]}
RATE = 1000.0


class TooManyEvents(AssertionError):
    """A run took more solver events than any sane run of its length."""


@pytest.fixture(autouse=True)
def event_guard(monkeypatch):
    """Fail (not hang) a run whose solver takes more than MAX_EVENTS events."""
    close = solver_module.ExactSolver._close

    def guarded(self, seg):
        close(self, seg)
        if self.events > MAX_EVENTS:
            raise TooManyEvents(f'{self.events} solver events by t = {self.t!r} '
                                f'(last {seg.kind})')
    monkeypatch.setattr(solver_module.ExactSolver, '_close', guarded)


def mapping(name, buffet=False):
    data = copy.deepcopy(load_vehicle_mapping(config_dir() / 'vehicles' / name))
    if buffet:
        data['buffet'] = dict(BUFFET)
    return data


def make_sim(data):
    return Simulation(DEFAULTS, vehicle=vehicle_from_mapping(data), always_active=False)


def limits(data):
    act = data['engines'][0]['actuator']
    return math.radians(act['rate_limit_deg_s']), math.radians(act['position_limit_deg'])


def random_commands(rng, duration, position_limit, buffet_rate=200.0):
    """(t, angle) pairs, increasing t: every kind of time and size the module docstring lists."""
    out = []
    t = 0.0
    while True:
        t += float(rng.choice([rng.uniform(0.0, 0.15), 0.0, rng.uniform(0.0, 0.002)]))
        kind = int(rng.integers(4))
        if kind == 1:
            t = math.ceil(t * RATE) / RATE  # on the output grid
        elif kind == 2:
            t = math.ceil(t * buffet_rate) / buffet_rate  # on a buffet sample
        if t >= duration:
            return out
        size = float(rng.choice([0.2, 0.8, 1.5, 3.0])) * position_limit
        angle = float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.0, size))
        if out and rng.uniform() < 0.15:
            angle = out[-1][1]  # a repeated equal command
        out.append((t, angle))


def flight_of(commands, mach=0.5):
    return Flight(np.array([0.0]), np.array([mach]), np.array([0.0]),
                  commands={'main': np.array([a for _, a in commands])},
                  command_time_s=np.array([t for t, _ in commands]), source='stress')


def assert_rate_held(rate, rate_limit):
    assert np.all(np.isfinite(rate))
    assert np.abs(rate).max() <= rate_limit * (1.0 + 1e-9)


def actuator_event_times(data, commands, duration):
    """Return the times the rate limit is entered or left in a run of ``commands``."""
    sim = make_sim(data)
    solver = sim.solver
    seen = []
    close = solver_module.ExactSolver._close

    def spy(seg):
        if seg.kind == 'actuator':
            seen.append(seg.t_end)
        close(solver, seg)
    solver._close = spy
    for t, angle in commands:
        sim.command(t, {'main': angle})
    sim.advance(duration)
    return seen


@pytest.mark.parametrize('name', VEHICLES)
@pytest.mark.parametrize('buffet', [False, True])
@pytest.mark.parametrize('seed', [1, 2])
def test_offline_random_commands(name, buffet, seed):
    data = mapping(name, buffet)
    rate_limit, position_limit = limits(data)
    rng = np.random.default_rng(seed)
    duration = 1.5
    commands = random_commands(rng, duration, position_limit)
    out = make_sim(data).run(duration=duration, rate_hz=RATE,
                             flight=flight_of(commands, 0.9 if buffet else 0.5))
    assert out.time_s.size == int(duration * RATE) + 1
    assert_rate_held(out.extra['gimbal_main_rate_rad_s'], rate_limit)
    assert np.abs(out.extra['gimbal_main_rad']).max() <= position_limit * (1.0 + 1e-9)


@pytest.mark.parametrize('name', VEHICLES)
@pytest.mark.parametrize('buffet', [False, True])
@pytest.mark.parametrize('frame', [1.0 / RATE, 1.0 / 400.0])
def test_live_random_commands(name, buffet, frame):
    """Command at a tick (held from the frame time) or between ticks, then advance a frame."""
    data = mapping(name, buffet)
    rate_limit, position_limit = limits(data)
    rng = np.random.default_rng(7)
    sim = make_sim(data)
    if buffet:
        sim.apply_inputs(0.0, 0.9, 0.0)
    frames = int(1.0 / frame)
    seen = 0.0
    for j in range(frames):
        t = j * frame
        if rng.uniform() < 0.3:
            at = t if rng.uniform() < 0.7 else t + float(rng.uniform(0.0, frame))
            size = float(rng.choice([0.3, 1.0, 2.0])) * position_limit
            sim.command(at, {'main': float(rng.uniform(-size, size))})
        sim.advance((j + 1) * frame)
        state = sim.gimbal_state()['main']
        seen = max(seen, abs(state.rate_rad_s))
        assert math.isfinite(state.angle_rad)
    assert seen <= rate_limit * (1.0 + 1e-9)
    assert seen > 0.5 * rate_limit  # the steps were big enough to matter


@pytest.mark.parametrize('name', VEHICLES)
def test_commands_at_the_rate_limit_events(name):
    """
    A second command at, one ulp before, or 1e-13 s before the limit is entered or left.

    The rate at such a time is within round-off of the limit; the actuator must decide
    entering or leaving the same way as it searches for the next entry. Before the fix a
    command 1e-13 s before the entry made the free piece search only for a return to the
    limit after a minimum of the rate, so the rate ran through the limit (8.8 R).
    """
    data = mapping(name)
    rate_limit, position_limit = limits(data)
    first = [(0.1, 0.8 * position_limit)]
    events = actuator_event_times(data, first, 0.4)
    assert len(events) >= 2  # entered, then left
    for t_event in events[:2]:
        for at in (t_event, np.nextafter(t_event, 0.0), t_event - 1e-13, t_event - 3e-12):
            for second in (0.9 * position_limit, 0.8 * position_limit, -position_limit,
                           0.5 * position_limit):
                commands = first + [(float(at), second)]
                sim = make_sim(data)
                for t, angle in commands:
                    sim.command(t, {'main': angle})
                top = 0.0
                for tick in np.arange(float(at), 0.6, 0.0005):
                    sim.advance(float(tick))
                    top = max(top, abs(sim.gimbal_state()['main'].rate_rad_s))
                assert top <= rate_limit * (1.0 + 1e-9), (t_event, at, second, top)


@pytest.mark.parametrize('name', VEHICLES)
@pytest.mark.parametrize('buffet', [False, True])
def test_random_commands_near_the_limit_events(name, buffet):
    """Random commands, then more at (or 1e-15 .. 3e-12 s before) that run's limit events."""
    data = mapping(name, buffet)
    rate_limit, position_limit = limits(data)
    rng = np.random.default_rng(11)
    commands = random_commands(rng, 1.5, position_limit)
    events = actuator_event_times(data, commands, 1.5)
    assert len(events) >= 4
    for t_event in events[::max(1, len(events) // 8)]:
        back = float(rng.choice([0.0, 1e-15, 1e-13, 3e-12]))
        commands.append((max(0.0, t_event - back),
                         float(rng.uniform(-1.5, 1.5)) * position_limit))
    commands.sort(key=lambda c: c[0])
    out = make_sim(data).run(duration=1.5, rate_hz=RATE,
                             flight=flight_of(commands, 0.9 if buffet else 0.5))
    assert_rate_held(out.extra['gimbal_main_rate_rad_s'], rate_limit)


def test_the_reported_step_finishes():
    """The report: 0.01 rad at a flight row's time 0.2 s on hil_example.yaml (rate-limited)."""
    data = mapping('hil_example.yaml')
    rate_limit, _ = limits(data)
    flight = Flight(np.array([0.0, 0.2]), np.array([0.6, 0.6]), np.radians([0.5, 0.5]),
                    commands={'main': np.array([0.0, 0.01])},
                    command_time_s=np.array([0.0, 0.2]), source='report')
    out = make_sim(data).run(duration=0.3, rate_hz=RATE, flight=flight)
    rate = out.extra['gimbal_main_rate_rad_s']
    assert np.abs(rate).max() == pytest.approx(rate_limit, rel=1e-12)  # it was rate-limited
    assert_rate_held(rate, rate_limit)


@pytest.mark.parametrize('name, seed', [('two_mode_example.yaml', 3),
                                        ('hil_example.yaml', 4)])
def test_random_commands_agree_with_the_reference(name, seed):
    """Outside the regime, without buffet: against scipy DOP853 (1e-9 of the largest value)."""
    data = mapping(name)
    rate_limit, position_limit = limits(data)
    rng = np.random.default_rng(seed)
    commands = random_commands(rng, 1.0, position_limit)
    commands += [(float(t), a) for t, a in
                 [(c[0] + 1e-13, -c[1]) for c in commands[:2]] if t < 1.0]
    commands.sort(key=lambda c: c[0])
    times = np.arange(0.0, 1.0, 0.002)
    out = make_sim(data).run(times=times, flight=flight_of(commands))
    plain = copy.deepcopy(data)
    plain['engines'][0]['thrust_n'] = float(plain['engines'][0]['thrust_n'])  # YAML '6.0e5'
    ref = reference_engines(plain, [(t, {'main': a}) for t, a in commands], times)
    delta = out.extra['gimbal_main_rad']
    assert np.abs(delta - ref['delta'][:, 0]).max() <= 1e-9 * np.abs(ref['delta']).max()
    q = np.column_stack([out.extra[f'q_{m["name"]}'] for m in data['modes']])
    assert np.abs(q - ref['q']).max() <= 1e-9 * np.abs(ref['q']).max()
    assert ref['limited_fraction'][0] > 0.05  # the rate limit was really hit


def test_no_progress_raises_instead_of_spinning(monkeypatch):
    """The guard: the same instant over and over is refused with the package's error."""
    data = mapping('two_mode_example.yaml')
    sim = make_sim(data)
    sim.command(0.1, {'main': 0.01})
    solver = sim.solver
    build = solver_module.ExactSolver._build

    def stuck(self):
        seg = build(self)
        seg.t_end, seg.kind, seg.toggles = self.t, 'actuator', ()  # an event of zero length
        return seg
    monkeypatch.setattr(solver_module.ExactSolver, '_build', stuck)
    with pytest.raises(SolverError, match='no progress'):
        solver.advance(0.2)
    assert solver.t == 0.1
    assert solver.events == solver_module.MAX_STALLED_EVENTS - 1
