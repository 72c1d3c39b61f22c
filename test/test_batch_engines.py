# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The compiled engine forcing (core/engine_pairs.py) against the core's scalar segment.

And the vehicle kernel with engines commanded by the flight against the scalar path
(core.case.run_case) on random vehicles, engines and commands, to 1e-9 relative: the sub-step
values that bracket the events come from recurrences and may differ from the scalar path's
in the last bits, every event and answer is taken on the same closed form (in practice the
answers agree to a few ulps); 1e-9 is the bound docs/sweeps.md states and a million times below any
modelling error (a missed command, a wrong forcing term, an event a sub-step late).

The actuator is one algorithm for both paths (core.engine_kernel). Its pieces, event times
and states are those of a plain-Python transcription (test/reference_actuator.py, the scalar
actuator before the solver took the compiled one) to 1e-12 relative, over random actuators
driven through many command steps so that both limits are hit (the physics itself is checked
against an independent integration in test_engines_physics). The forcing differs in form:
the scalar segment (core.engine_forcing) folds each free engine's exponential into its closed
form, the kernel keeps divided-difference pairs, so the two must agree on every value to
round-off (1e-12 relative of the largest value: a compiled exp/cos/sin may differ in the last
bit, and that is still a million times below any modelling error).
"""

import math
from pathlib import Path
import re

from lv_aeroelastic.core import engine_kernel as ek
from lv_aeroelastic.core import engine_pairs as be
from lv_aeroelastic.core.actuator import ActuatorBank, Piece
from lv_aeroelastic.core.case import run_case
from lv_aeroelastic.core.engine_forcing import EngineModes, EngineSegment
from lv_aeroelastic.core.engines import ActuatorSpec, Engine
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.segment import ModalSystem, Segment
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.errors import LvAeroelasticError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.sweep import batch
from lv_aeroelastic.sweep.spec import SweepSpec
import numpy as np
import pytest
from random_cases import random_after_exit, random_flight, random_vehicle
from reference_actuator import ReferenceActuator, root
from test_batch_vehicle import difference
import yaml

TOL = 1e-12


def random_engine(rng) -> Engine:
    """Return an engine whose actuator limits are hit by commands of a few degrees."""
    spec = ActuatorSpec(frequency_hz=float(rng.uniform(3.0, 25.0)),
                        damping_ratio=float(rng.uniform(0.2, 0.95)),
                        rate_limit_deg_s=float(rng.uniform(5.0, 60.0)),
                        position_limit_deg=float(rng.uniform(2.0, 8.0)))
    return Engine('main', 'gimbal', 6e5, 1200.0, 0.8, 900.0, spec)


class Compiled:
    """The compiled actuator's arrays for one engine."""

    def __init__(self, engine):
        self.const = ek.actuator_constants(engine)[None, :]   # engine 0 of one
        self.state = np.zeros((1, 5))
        self.piece = np.zeros((1, 5))
        self.amp = np.zeros(1, dtype=complex)


def close(a, b, scale):
    return abs(a - b) <= TOL * max(scale, abs(b))


def test_the_actuator_pieces_and_events_are_the_references():
    """Random command steps: the reference's pieces, event times and states, limits hit."""
    kinds = {'rest': ek.REST_KIND, 'free': ek.FREE, 'limited': ek.LIMITED_KIND}
    seen = dict.fromkeys(kinds, 0)
    events = exact = 0
    for seed in range(30):
        rng = np.random.default_rng([15, seed])
        engine = random_engine(rng)
        spec = engine.actuator
        ref = ReferenceActuator(spec.frequency_hz, spec.damping_ratio, spec.rate_limit_deg_s,
                                spec.position_limit_deg)
        got = Compiled(engine)
        limit = ref.position_limit
        for step in range(80):
            if rng.uniform() < 0.3:
                value = float(rng.uniform(-1.6, 1.6) * limit)
                assert ek.act_command(got.state, got.const, 0, value) == ref.set_command(value)
            piece = ref.start()
            ek.act_start(got.state, got.const, got.piece, got.amp, 0)
            seen[piece.kind] += 1
            assert got.piece[0, ek.KIND] == kinds[piece.kind]
            for field, key in ((ek.P_COMMAND, 'command'), (ek.DELTA0, 'delta0'),
                               (ek.RATE0, 'rate0'), (ek.SLOPE, 'slope')):
                assert got.piece[0, field] == getattr(piece, key)
            assert got.amp[0] == piece.amp
            horizon = float(rng.uniform(0.2, 1.5)) * ref.window
            t_ref = ref.event_time(piece, horizon, root)
            t_got = ek.act_event_time(got.piece, got.amp, got.const, 0, horizon)
            assert (t_ref == math.inf) == (t_got == math.inf)
            event = t_ref < horizon
            if t_ref != math.inf:
                assert close(t_got, t_ref, ref.window)
                exact += t_got == t_ref
            tau = max(t_ref, 0.0) if event else horizon * float(rng.uniform(0.1, 1.0))
            events += event
            ref.finish(piece, tau, event)
            ek.act_finish(got.state, got.piece, got.amp, got.const, 0, tau, event)
            state = got.state[0]
            assert close(state[ek.DELTA], ref.delta, limit)
            assert close(state[ek.RATE], ref.rate, ref.rate_limit)
            assert state[ek.LIMITED] == ref.limited
            assert bool(state[ek.LEFT]) == ref._left
            # carry the reference's state on, so that a last-bit difference cannot grow
            state[ek.DELTA], state[ek.RATE] = ref.delta, ref.rate
    assert min(seen.values()) > 20 and events > 100   # every kind and many limit events
    assert exact > events // 2                         # mostly the scalar's very bits


def started(engine, command: float, delta: float):
    """Start a lone engine's piece from a command and an angle (fractions of its limit)."""
    bank = ActuatorBank([engine])
    actuator = bank.actuators[0]
    actuator.set_command(command * actuator.position_limit)
    actuator.delta = delta * actuator.position_limit
    rows, amp, _, _ = bank.start()
    return Piece.from_arrays(rows, amp, 0, actuator.lam), rows, amp, actuator


def two_mode_system(rng):
    """Return a random two-mode vehicle with an engine at the gimbal station, its system."""
    modes = []
    for i in range(2):
        modes.append({'name': f'm{i}', 'frequency_hz': float(rng.uniform(1.0, 12.0)),
                      'damping_ratio': float(rng.uniform(0.005, 0.05)),
                      'generalized_mass_kg': float(rng.uniform(2000.0, 9000.0)),
                      'shape': {'fairing': 1.0, 'gimbal': float(rng.uniform(-1.0, 1.0))},
                      'slope': {'fairing': 0.1, 'gimbal': float(rng.uniform(-0.3, 0.3))}})
    vehicle = vehicle_from_mapping({
        'fairing_station': 'fairing', 'modes': modes,
        'flow': {'force_n': 4000.0, 'critical_deflection_m': 0.002, 'flow_lag_s': 0.01}})
    return vehicle, ModalSystem(vehicle)


@pytest.mark.parametrize('resonant', [False, True])
def test_the_forcing_terms_are_the_engine_segments(resonant):
    """Pairs (resonance included), y_f and its derivatives, q and q' at random offsets."""
    worst = 0.0
    for seed in range(20):
        rng = np.random.default_rng([152, seed, resonant])
        vehicle, system = two_mode_system(rng)
        engine = random_engine(rng)
        if resonant:   # the actuator's pole on the first mode's
            mode = vehicle.modes[0]
            engine = Engine('main', 'gimbal', 6e5, 1200.0, 0.8, 900.0, ActuatorSpec(
                mode.frequency_hz, mode.damping_ratio, 1e4, 8.0))
        piece, rows, amp, actuator = started(
            engine, float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-0.5, 0.5)))
        assert piece.kind == 'free'
        coeffs = [engine.modal_coefficients(vehicle.modes)]
        q0, v0 = rng.normal(0.0, 1e-3, 2), rng.normal(0.0, 1e-2, 2)
        mass = np.array([m.generalized_mass_kg for m in vehicle.modes])
        seg = EngineSegment(system, 0.0, q0, v0, 0.3, 1.0, 10.0, 5.0, False, rows, amp,
                            EngineModes(system, False, coeffs, [actuator.lam]), mass)
        got = Compiled(engine)
        got.state[0] = [piece.delta0, piece.rate0, piece.command, 0.0, 0.0]
        ek.act_start(got.state, got.const, got.piece, got.amp, 0)
        pieces = got.piece
        ce, ke = (np.array([c]) for c in coeffs[0])
        n = 2
        ea, eb = np.zeros(n), np.zeros(n)
        pz, pf = np.zeros((2, 7), dtype=complex), np.zeros((2, 6))
        count = be.pieces_forcing(1, n, pieces, got.amp, got.const, ce, ke, seg.sigma,
                                  seg.wd, seg.phi, seg.two_zw, seg.w2, ea, eb, pz, pf)
        assert count == 2   # one divided-difference pair per (mode, engine)
        assert (ea == np.array(seg.ea)).all() and (eb == np.array(seg.eb)).all()
        if resonant:
            assert pz[0, 2] == 0.0
        # the kernel's segment: the polynomial forcing in the closed form plus its pairs;
        # the scalar one folds the non-resonant exponentials into its closed form instead,
        # so the two agree on every value to round-off, not term by term
        base = Segment(system, 0.0, q0, v0, 0.3, 1.0, 10.0, 5.0, False,
                       [(a, b, 0.0, 0.0) for a, b in zip(ea.tolist(), eb.tolist())])
        for tau in rng.uniform(0.0, 0.5, 20).tolist() + [0.0]:
            ref = (seg.y(tau), seg.yd(tau), seg.ydd(tau))
            terms = be.fairing_terms(count, pz, pf, tau)
            mine = (base.y(tau) + terms[0], base.yd(tau) + terms[1], base.ydd(tau) + terms[2])
            scale = max(abs(x) for x in ref) + 1e-300
            worst = max(worst, max(abs(a - b) / scale for a, b in zip(mine, ref)))
            q_ref, v_ref = seg.state(tau)
            q, v = base.state(tau)
            be.add_modal(count, pz, pf, tau, q, v)
            worst = max(worst, float(np.max(np.abs(q - q_ref)) / np.max(np.abs(q_ref))),
                        float(np.max(np.abs(v - v_ref)) / np.max(np.abs(v_ref))))
    assert worst <= TOL


def fairing_jerk(seg, h: float = 1e-4) -> float:
    """
    d3y_f/dt3 at tau = 0: a finite difference of the segment's modal acceleration phi q''.

    q'' comes from the modal equation at the closed form's q, q' (Segment.acceleration at
    Segment.state); the central difference at h and h / 2 is Richardson-extrapolated (error
    O(h^4)).
    """
    def acc(tau):
        return float(seg.phi @ seg.acceleration(tau, *seg.state(tau)))

    def central(step):
        return (acc(step) - acc(-step)) / (2.0 * step)

    return (4.0 * central(h / 2.0) - central(h)) / 3.0


def test_the_third_derivative_terms_are_the_segments():
    """The kernel's d3y_f/dt3 at tau = 0 is the slope of the segment's acceleration."""
    rng = np.random.default_rng(7)
    vehicle, system = two_mode_system(rng)
    engine = random_engine(rng)
    _, rows, amp, actuator = started(engine, 0.5, 0.0)
    coeffs = [engine.modal_coefficients(vehicle.modes)]
    mass = np.array([m.generalized_mass_kg for m in vehicle.modes])
    q0, v0 = np.array([1e-3, -2e-3]), np.array([0.01, 0.02])
    seg = EngineSegment(system, 0.0, q0, v0, 0.3, 1.0, 10.0, 5.0, False, rows, amp,
                        EngineModes(system, False, coeffs, [actuator.lam]), mass)
    got = Compiled(engine)
    got.state[0, ek.COMMAND] = actuator.command
    ek.act_start(got.state, got.const, got.piece, got.amp, 0)
    ce, ke = (np.array([c]) for c in coeffs[0])
    ea, eb = np.zeros(2), np.zeros(2)
    pz, pf = np.zeros((2, 7), dtype=complex), np.zeros((2, 6))
    count = be.pieces_forcing(1, 2, got.piece, got.amp, got.const, ce, ke,
                              seg.sigma, seg.wd, seg.phi, seg.two_zw, seg.w2, ea, eb, pz, pf)
    acc0, f1 = ea + eb * 0.0, seg.gain * seg.b + eb
    be.third_terms(count, pz, pf, acc0, f1)
    qdd = seg.gain * seg.a + acc0 - seg.two_zw * v0 - seg.w2 * q0
    third = float(seg.phi @ (f1 - seg.two_zw * qdd - seg.w2 * v0))
    want = fairing_jerk(seg)
    # a free actuator (its exponential takes part) and a near-resonant pair
    assert abs(want) > 1.0 and seg.free and seg.pairs
    assert third == pytest.approx(want, rel=1e-8)
    assert seg.third() == pytest.approx(want, rel=1e-8)
    assert third == pytest.approx(seg.third(), rel=1e-12)


def random_engine_case(rng) -> dict:
    """Return a random vehicle with 1-2 engines whose flight commands hit the limits."""
    data, flight = random_engine_data(rng)
    params = make_parameters({'buffet_seed': int(rng.integers(0, 2 ** 40)),
                              'aoa_per_unit_z_deg': float(rng.choice([0.0, 0.0, 0.5]))})
    return {'params': params, 'flight': flight, 'after_exit_s': random_after_exit(rng),
            'vehicle': vehicle_from_mapping(data)}


def random_engine_data(rng) -> tuple[dict, dict]:
    """Return (vehicle mapping, flight) of :func:`random_engine_case`."""
    data = random_vehicle(rng, buffet=bool(rng.uniform() < 0.4))
    for mode in data['modes']:
        mode['shape']['gimbal'] = float(rng.uniform(-1.0, 1.0))
        mode['slope']['gimbal'] = float(rng.uniform(-0.3, 0.3))
    names = [f'e{k}' for k in range(int(rng.integers(1, 3)))]
    data['engines'] = [{
        'name': name, 'station': 'gimbal', 'thrust_n': float(rng.uniform(5e4, 6e5)),
        'mass_kg': float(rng.uniform(0.0, 1500.0)), 'cg_offset_m': float(rng.uniform(0.0, 1.0)),
        'inertia_kg_m2': float(rng.uniform(0.0, 1000.0)),
        'actuator': {'frequency_hz': float(rng.uniform(4.0, 20.0)),
                     'damping_ratio': float(rng.uniform(0.3, 0.9)),
                     'rate_limit_deg_s': float(rng.uniform(5.0, 40.0)),
                     'position_limit_deg': float(rng.uniform(1.0, 5.0))}} for name in names]
    flight = random_flight(rng)
    count = int(rng.integers(5, 40))
    times = np.sort(rng.uniform(0.0, 9.0, count))
    times = np.unique(np.round(times, int(rng.choice([2, 3, 6]))))
    commands = {'time_s': times.tolist()}
    for name in names[:int(rng.integers(1, len(names) + 1))]:
        commands[name] = np.radians(rng.uniform(-7.0, 7.0, times.size)).tolist()
    flight['commands'] = commands
    return data, flight


@pytest.mark.parametrize('block', range(2))
def test_commanded_engine_cases_give_the_scalar_answers(block, monkeypatch):
    """Random vehicles, engines and commands: the kernel's answers are the scalar path's."""
    rng = np.random.default_rng([153, block])
    cases = [random_engine_case(rng) for _ in range(25)]
    assert all(batch.unsupported_reason(c) is None for c in cases)
    got = batch.solve_batch(cases)
    events = []
    finish = ActuatorBank.finish

    def counting(self, piece, amp, tau, toggles=()):
        events.extend((('rest', 'free', 'limited')[int(piece[e, 0])], True) for e in toggles)
        return finish(self, piece, amp, tau, toggles)
    monkeypatch.setattr(ActuatorBank, 'finish', counting)
    worst = 0.0
    for c, answer in zip(cases, got):
        d = difference(answer, run_case(c))
        worst = max(worst, d)
    # the scalar segment folds the non-resonant engine exponentials into its closed form, the
    # kernel keeps a divided difference per (mode, engine): round-off apart (median ~2e-15,
    # worst 3e-13 measured over these 50 cases), never an event apart (that would be >1e-6)
    assert worst <= 1e-9
    assert sum(a['peak_in_regime'] is not None for a in got) >= 20   # not vacuous
    # both ways in and out of the rate limit, many times over
    assert events.count(('free', True)) > 20 and events.count(('limited', True)) > 20


def test_the_engine_sweep_is_built_in_bulk_as_case_by_case():
    """The commanded-engine spec's cases in bulk (sweep/bulk_vehicle.py) are SweepSpec.case's."""
    from lv_aeroelastic.sweep import bulk_vehicle
    spec = SweepSpec.from_file(config_dir() / 'sweeps' / 'vehicle_engine_1000.yaml')
    assert bulk_vehicle.eligible(spec)
    got = bulk_vehicle.vehicle_cases(spec, 0, 60)
    want = [spec.case(k) for k in range(60)]
    assert got == want
    assert all(c.vehicle.engines and c.flight['commands']['main'] for c in got)


ENGINE_SPEC = Path(__file__).resolve().parent.parent / 'config' / 'sweeps' / \
    'vehicle_engine_1000.yaml'


def test_the_engine_sweep_spec_equals_the_scalar_path():
    """The shipped commanded-engine spec: 6 cases through the kernel and the scalar way."""
    spec = SweepSpec.from_file(ENGINE_SPEC, cases=6)
    cases = [c.solver_input() for c in spec.cases_between(0, 6)]
    assert len(cases[0]['flight']['commands']['time_s']) == 501
    got = batch.solve_batch(cases)
    assert max(difference(a, run_case(c)) for a, c in zip(got, cases)) <= 1e-9
    assert all(a['peak_in_regime'] is not None and a['peak_imu_aft_rate_rad_s'] > 0.0
               for a in got)


def test_the_commands_change_the_answers_and_survive_the_resolved_spec():
    """Commands are applied (the answers move) and spec.yaml's inline table rebuilds them."""
    spec = SweepSpec.from_file(ENGINE_SPEC, cases=3)
    again = SweepSpec(yaml.safe_load(yaml.safe_dump(spec.resolved(), sort_keys=False)))
    assert [again.case(k) for k in range(3)] == [spec.case(k) for k in range(3)]
    with_commands = spec.case(0).solver_input()
    without = dict(with_commands, flight={k: v for k, v in with_commands['flight'].items()
                                          if k != 'commands'})
    a, b = batch.solve_batch([with_commands, without])
    assert a['peak_after_exit'] > 2.0 * b['peak_after_exit']


def test_commands_for_an_unknown_engine_are_refused_before_any_case_runs():
    """As simulate refuses them: one line, the same words, before any case runs."""
    data = load_vehicle_mapping(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    with pytest.raises(LvAeroelasticError, match="gimbal command for unknown engine 'aux'; "
                       'engines: main'):
        SweepSpec({'cases': 2, 'base': {'vehicle_data': data}, 'after_exit_s': 0.2,
                   'flight': {'commands': {'time_s': [0.0, 1.0], 'aux': [0.01, 0.0]}}})


@pytest.mark.parametrize('flight, message', [
    ({'commands': 'config/flights/transonic_1g.csv'}, 'has no gimbal_<engine>_rad column'),
    ({'commands': 'config/flights/nowhere.csv'}, "cannot find 'config/flights/nowhere.csv'"),
    ({'commands': {'time_s': [0.0, 0.0], 'main': [0.0, 0.1]}}, 'times must be >= 0 and incr'),
    ({'commands': {'time_s': [0.0, 1.0], 'main': [0.0]}}, 'one value per time_s'),
    ({'commands': {'time_s': [0.0], 'main': ['x']}}, "commands.main[0] = 'x' is not a number"),
    ({'commands': {'time_s': [0.0], 'main': [[1.0]]}}, 'commands.main[0] = [1.0] is not a n'),
    ({'commands': [1, 2]}, 'flight.commands: expected {time_s'),
])
def test_bad_commands_are_refused_in_one_line(flight, message):
    data = load_vehicle_mapping(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    with pytest.raises(LvAeroelasticError, match=re.escape(message)) as err:
        SweepSpec({'cases': 1, 'base': {'vehicle_data': data}, 'flight': flight},
                  base_dir=config_dir().parent)
    assert '\n' not in str(err.value)


def test_commands_need_a_vehicle():
    with pytest.raises(LvAeroelasticError, match='gimbal commands need a vehicle'):
        SweepSpec({'cases': 1, 'flight': {'commands': {'time_s': [0.0], 'main': [0.0]}}})


def test_commands_after_the_flight_do_not_move_the_flight_end():
    """A regime never left ends at the last Mach sample, even with commands after it."""
    data = load_vehicle_mapping(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    flight = {'mach_start': 0.86, 'acceleration_g': 0.0, 'duration_s': 1.0,
              'commands': {'time_s': [0.2, 1.4], 'main': [0.02, -0.02]}}
    answers = run_case(make_parameters(), flight, 0.5, vehicle=vehicle_from_mapping(data))
    assert answers['status'] == 'ok' and answers['time_in_regime_s'] == 1.0


def test_the_thrust_scale_parameter_reaches_the_kernel():
    """thrust_scale (docs/model.md 10, T_e times it) in a case: kernel answers equal scalar's."""
    import dataclasses
    spec = SweepSpec.from_file(ENGINE_SPEC, cases=4)
    base = [c.solver_input() for c in spec.cases_between(0, 4)]
    scaled = [dict(c, params=dataclasses.replace(c['params'], thrust_scale=s))
              for c, s in zip(base, (0.0, 0.5, 1.5, 2.0))]
    got = batch.solve_batch(scaled)
    assert max(difference(a, run_case(c)) for a, c in zip(got, scaled)) <= 1e-9
    nominal = batch.solve_batch(base)
    assert all(a['peak_after_exit'] != b['peak_after_exit'] for a, b in zip(got, nominal))


def test_a_missing_commands_file_is_named_by_its_key(tmp_path):
    """flight.commands: FILE that does not exist: one line naming flight.commands."""
    spec = yaml.safe_load(ENGINE_SPEC.read_text())
    spec['flight']['commands'] = str(tmp_path / 'nowhere.csv')
    with pytest.raises(LvAeroelasticError, match=r'^flight\.commands: cannot find'):
        SweepSpec(spec, ENGINE_SPEC.parent)
