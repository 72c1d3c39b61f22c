# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The aerodynamic forces follow the dynamic pressure (docs/model.md 11).

F = (qbar / qbar_ref) (F0 xi + b), qbar held from each altitude or qbar input, against an
independent reference.
"""

import copy

from lv_aeroelastic.core.atmosphere import dynamic_pressure_pa
from lv_aeroelastic.core.flight import Flight
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
import numpy as np
import pytest
from reference_modal import reference_modal, TWO_MODE

DEFAULTS = make_parameters()
QBAR_REF = 20000.0


def scaled_vehicle():
    data = copy.deepcopy(TWO_MODE)
    data['flow']['reference_dynamic_pressure_pa'] = QBAR_REF
    return data


def flight(times, **columns):
    """Mach 0.9 at zero angle of attack (inside the regime throughout), with the columns."""
    times = np.asarray(times, dtype=float)
    return Flight(times, np.full(times.size, 0.9), np.zeros(times.size), source='test',
                  **columns)


def test_the_force_follows_a_given_qbar_as_the_independent_reference():
    """
    The dynamic pressure steps at the flight's rows; the modes as reference_modal integrates.

    The reference restarts DOP853 at every step of the scale (it shares no code with the
    solver); the tolerances are test_modes' (its error is ~1e-9 of y_s).
    """
    rows = np.arange(0.0, 12.0, 0.7)
    qbar = QBAR_REF * (1.0 + 0.6 * np.sin(rows * 1.3))
    data = scaled_vehicle()
    times = np.arange(0.0, 12.0, 1e-3)
    ref = reference_modal(data, 12.0, times, force_scale=(rows, qbar / QBAR_REF))
    v = vehicle_from_mapping(data, 'scaled')
    out = Simulation(DEFAULTS, vehicle=v).run(times=times,
                                              flight=flight(rows, dynamic_pressure_pa=qbar))
    y_s = v.static_deflection_m
    y = out.extra['fairing_deflection_m']
    assert np.max(np.abs(y - ref['fairing_deflection_m'])) < 1e-6 * y_s
    assert np.max(np.abs(out.force - ref['force'] * ref['force_scale'])) < 1e-6
    for s in v.sensors:
        theirs = ref[f'accel_{s.name}']
        assert np.max(np.abs(out.extra[f'{s.name}_accel_m_s2'] - theirs)) < \
            1e-6 * np.abs(theirs).max()
    assert len(out.flow_changes) > 4
    np.testing.assert_array_equal(out.extra['dynamic_pressure_pa'],
                                  qbar[np.searchsorted(rows, times, side='right') - 1])
    # and it matters: without the scale the run is another one
    plain = reference_modal(data, 12.0, times)
    assert np.max(np.abs(plain['fairing_deflection_m'] - ref['fairing_deflection_m'])) > \
        0.1 * y_s


def test_an_altitude_gives_qbar_from_the_standard_atmosphere_and_mach():
    """An altitude gives 0.7 p(h) M^2 at each row: the run equals the run given that qbar."""
    rows = np.arange(0.0, 6.0, 0.25)
    altitude = 6000.0 + 800.0 * rows
    v = vehicle_from_mapping(scaled_vehicle(), 'scaled')
    times = np.arange(0.0, 6.0, 1e-3)
    by_altitude = Simulation(DEFAULTS, vehicle=v).run(times=times,
                                                      flight=flight(rows, altitude_m=altitude))
    qbar = np.array([dynamic_pressure_pa(0.9, h) for h in altitude])
    given = Simulation(DEFAULTS, vehicle=v).run(times=times,
                                                flight=flight(rows, dynamic_pressure_pa=qbar))
    np.testing.assert_array_equal(by_altitude.displacement, given.displacement)
    np.testing.assert_array_equal(by_altitude.force, given.force)


def test_without_a_reference_or_an_input_nothing_changes():
    """No qbar_ref, or no altitude or qbar yet: the scale is 1, the run bit for bit the same."""
    times = np.arange(0.0, 5.0, 1e-3)
    rows = np.arange(0.0, 5.0, 0.5)
    plain = vehicle_from_mapping(TWO_MODE, 'plain')
    base = Simulation(DEFAULTS, vehicle=plain).run(times=times, flight=flight(rows))
    ignored = Simulation(DEFAULTS, vehicle=plain).run(
        times=times, flight=flight(rows, dynamic_pressure_pa=np.full(rows.size, 5000.0)))
    np.testing.assert_array_equal(base.displacement, ignored.displacement)
    scaled = vehicle_from_mapping(scaled_vehicle(), 'scaled')
    none_yet = Simulation(DEFAULTS, vehicle=scaled).run(times=times, flight=flight(rows))
    np.testing.assert_array_equal(base.displacement, none_yet.displacement)


def test_a_scale_change_keeps_q_and_q_dot_continuous():
    """The force jumps at a qbar step; q and q' do not (the step is an event, not a restart)."""
    v = vehicle_from_mapping(scaled_vehicle(), 'scaled')
    rows = np.array([0.0, 1.0])
    eps = 1e-9
    times = np.array([1.0 - eps, 1.0, 1.0 + eps])
    out = Simulation(DEFAULTS, vehicle=v).run(times=times, flight=flight(
        rows, dynamic_pressure_pa=np.array([QBAR_REF, 3 * QBAR_REF])))
    q = out.extra['q_bending_1']
    assert abs(q[2] - q[0]) < 1e-6 * abs(q[0]) + 1e-12
    assert out.force[0] != 0.0 and out.force[2] == pytest.approx(3 * out.force[0])


def test_the_run_summary_says_the_scale_or_why_it_is_one(tmp_path):
    """The summary of a run with qbar_ref gives the scale at the end, or that it stayed 1."""
    from lv_aeroelastic.storage.run_stream import simulate_to_files
    v = vehicle_from_mapping(scaled_vehicle(), 'scaled')
    quiet = simulate_to_files(Simulation(make_parameters(), vehicle=v), 0.5, 100.0,
                              csv=tmp_path / 'quiet.csv')
    assert quiet['dynamic_pressure'] == \
        'no altitude or dynamic pressure input yet: force scale 1'
    run = simulate_to_files(Simulation(make_parameters(), vehicle=v), 0.5, 100.0,
                            flight=flight([0.0, 0.2], dynamic_pressure_pa=[5000.0, 30000.0]),
                            csv=tmp_path / 'scaled.csv')
    assert run['dynamic_pressure'] == 'qbar 30000 Pa, force scale 1.5'
    plain = simulate_to_files(Simulation(make_parameters(), vehicle=vehicle_from_mapping(
        TWO_MODE, 'plain')), 0.5, 100.0, csv=tmp_path / 'plain.csv')
    assert 'dynamic_pressure' not in plain   # no qbar_ref: the paper's form, nothing scaled
