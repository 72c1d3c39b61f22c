# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Sweeps of a scheduled vehicle (docs/sweeps.md, "Scheduled vehicles").

Such cases run in the batch kernel, whose schedule source gives the scalar path's answers
(test_batch_schedule checks that on random schedules); here the sweep's side: the scale form
``schedule.<column>: {scale: <distribution>}`` multiplies every row of the column by the
case's factor, ``flight_time_offset_s`` moves the case along the schedule, and each row is
the plain scalar run of its vehicle built from the file.
"""

import dataclasses
import json
import re

from lv_aeroelastic import cli
from lv_aeroelastic.core.case import ANSWERS, run_case, simulate_case
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle, load_vehicle_mapping
from lv_aeroelastic.sweep import batch
from lv_aeroelastic.sweep.bulk_vehicle import vehicle_cases
from lv_aeroelastic.sweep.engine import solve_cases
from lv_aeroelastic.sweep.spec import SweepSpec
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

CONFIG = config_dir()
ASCENT = CONFIG / 'vehicles' / 'ascent_example.yaml'
TWO_MODE = CONFIG / 'vehicles' / 'two_mode_example.yaml'
FLIGHT = {'mach_start': 0.84, 'mach_end': 0.97, 'acceleration_g': 3.0, 'aoa_deg': 0.5}
AFTER = 0.2
F1 = 'schedule.modes.bending_1.frequency_hz'
SLOPE = 'schedule.modes.bending_1.slope.imu'
THRUST = 'schedule.engines.main.thrust_n'


def spec_data(dispersions, cases=4, base=None):
    return {'cases': cases, 'seed': 3, 'base': base or {'vehicle': str(ASCENT)},
            'flight': FLIGHT, 'after_exit_s': AFTER, 'dispersions': dispersions}


def column(vehicle, path):
    return vehicle.schedule.columns[path[len('schedule.'):]]


def scaled_vehicle(base, factors):
    """Return the file's vehicle with columns times factors, built without the spec's code."""
    columns = dict(base.schedule.columns)
    for path, factor in factors.items():
        columns[path[len('schedule.'):]] = factor * columns[path[len('schedule.'):]]
    return dataclasses.replace(base, schedule=dataclasses.replace(base.schedule,
                                                                  columns=columns))


def test_a_scheduled_sweep_runs_in_the_kernel_and_each_row_is_its_case(tmp_path, capsys):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(json.dumps(spec_data({F1: {'scale': {'normal': [1.0, 0.05]}},
                                          'flight_time_offset_s': {'uniform': [40.0, 70.0]}},
                                         cases=3)))
    out = tmp_path / 'sweep'
    # the default solver (auto), which gives the kernel every case it supports
    assert cli.main(['sweep', str(spec), '--out', str(out), '--workers', '1',
                     '--no-progress', '--no-plot']) == 0
    err = capsys.readouterr().err
    assert 'scalar path' not in err, err
    rows = pq.read_table(out / 'cases.parquet').to_pylist()
    assert [r['status'] for r in rows] == ['ok'] * 3
    assert {(r['solver'], r['scalar_reason']) for r in rows} == {('batch', None)}
    summary = json.loads((out / 'summary.json').read_text())
    assert not summary.get('scalar_cases')
    assert summary['solver'] == {'scalar': 0, 'batch': 3}
    # each row is the plain scalar run of its vehicle, built here from the file and the row
    # (to the kernel's 1e-9: docs/sweeps.md)
    base = load_vehicle(ASCENT)
    names = ANSWERS + ('peak_imu_rate_rad_s',)
    for row in rows:
        vehicle = scaled_vehicle(base, {F1: row[F1]})
        params = make_parameters({'flight_time_offset_s': row['flight_time_offset_s'],
                                  'buffet_seed': row['buffet_seed']})
        answers = run_case(params, FLIGHT, AFTER, vehicle=vehicle)
        for n in names:
            assert (row[n] is None) == (answers[n] is None), n
            assert row[n] is None or row[n] == pytest.approx(answers[n], rel=1e-9, abs=0.0), n
    assert len({r['peak_in_regime'] for r in rows}) == 3   # the dispersions reach the answers
    # and sweep rerun reproduces a row exactly
    assert cli.main(['sweep', 'rerun', str(out), '1', '--out', str(tmp_path / 'bag'),
                     '--no-plot']) == 0
    result = json.loads(capsys.readouterr().out)
    assert result['matches_row'] is True and result[F1] == rows[1][F1]


def test_the_batch_kernel_takes_a_schedule_and_scalar_still_answers_alike():
    s = SweepSpec(spec_data({}))
    case = s.case(0)
    assert batch.unsupported_reason(case.solver_input()) is None
    batched, = solve_cases([case], 'batch')
    scalar, = solve_cases([case], 'scalar')
    assert (batched['solver'], scalar['solver']) == ('batch', 'scalar')
    assert batched['status'] == scalar['status'] == 'ok'
    assert batched['peak_in_regime'] == pytest.approx(scalar['peak_in_regime'], rel=1e-9)
    # and the schedule is not ignored: without it the kernel answers otherwise
    plain = dataclasses.replace(case, vehicle=dataclasses.replace(case.vehicle, schedule=None))
    assert solve_cases([plain], 'batch')[0]['peak_in_regime'] != pytest.approx(
        batched['peak_in_regime'], rel=1e-6)


def test_scale_multiplies_every_row_and_the_frequency_in_force_follows():
    s = SweepSpec(spec_data({F1: {'scale': {'normal': [1.0, 0.05]}},
                             SLOPE: {'scale': {'uniform': [0.8, 1.2]}},
                             THRUST: {'scale': {'grid': [0.9, 1.1]}},
                             'flight_time_offset_s': {'grid': [50.0, 61.0]}}))
    base = load_vehicle(ASCENT)
    f1_factors = set()
    for k in range(4):
        case = s.case(k)
        assert case.error is None, case.error
        v = case.values
        assert v[THRUST] == (0.9, 1.1)[k % 2]
        assert case.params.flight_time_offset_s == (50.0, 61.0)[(k // 2) % 2]
        for path in (F1, SLOPE, THRUST):
            assert np.array_equal(column(case.vehicle, path), v[path] * column(base, path))
        other = 'schedule.modes.bending_2.frequency_hz'
        assert np.array_equal(column(case.vehicle, other), column(base, other))
        np.testing.assert_array_equal(case.vehicle.schedule.time_s, base.schedule.time_s)
        assert case.vehicle.modes == base.modes   # the constants are not scaled
        f1_factors.add(v[F1])
    assert len(f1_factors) == 4
    # the solver meets the scaled column at the case's flight time (t + flight_time_offset_s):
    # the frequency in force is the scaled schedule at each 10 ms interval's midpoint
    case = s.case(3)
    run = simulate_case(case.params, case.flight, case.after_exit_s, rate_hz=200.0,
                        vehicle=case.vehicle)
    t = run.output.time_s
    mid = 61.0 + (np.floor(t * 100.0 + 1e-9) + 0.5) / 100.0
    expected = np.interp(mid, base.schedule.time_s, case.values[F1] * column(base, F1))
    np.testing.assert_allclose(run.output.extra['frequency_bending_1_hz'], expected,
                               rtol=1e-12)


def test_every_column_kind_scales_and_a_bad_factor_fails_only_its_case():
    data = load_vehicle_mapping(ASCENT)
    rows = len(data['schedule']['time_s'])
    data['schedule']['modes']['bending_2'].update(
        damping_ratio=[0.008] * rows, generalized_mass_kg=[5000.0] * rows,
        shape={'fairing': [0.6] * rows})
    paths = {'schedule.modes.bending_2.damping_ratio': {'uniform': [0.5, 2.0]},
             'schedule.modes.bending_2.generalized_mass_kg': {'loguniform': [0.8, 1.25]},
             'schedule.modes.bending_2.shape.fairing': {'truncnormal': [1.0, 0.1, 0.7, 1.3]},
             # sd 1 around 0: about half the factors make the frequency non-positive
             F1: {'normal': [0.0, 1.0]}}
    s = SweepSpec(spec_data({k: {'scale': d} for k, d in paths.items()}, cases=12,
                            base={'vehicle_data': data}))
    base = s.vehicle
    bad = good = 0
    for k in range(12):
        case = s.case(k)
        if case.values[F1] * column(base, F1).min() < 0.01:
            bad += 1
            assert case.error is not None and case.vehicle is None
            assert re.search(r'schedule\.modes\.bending_1\.frequency_hz\[0\] = \S+ is outside '
                             r'\[0\.01, 500\]', case.error), case.error
            continue
        good += 1
        assert case.error is None, case.error
        for path in paths:
            assert np.array_equal(column(case.vehicle, path),
                                  case.values[path] * column(base, path)), path
    assert bad and good


@pytest.mark.parametrize('dispersions, needle', [
    ({'schedule.modes.bending_1.frequncy_hz': {'scale': {'normal': [1.0, 0.1]}}},
     "did you mean 'schedule.modes.bending_1.frequency_hz'?"),
    ({'schedule.modes.bending_1.slope.imx': {'scale': {'normal': [1.0, 0.1]}}},
     "did you mean 'schedule.modes.bending_1.slope.imu'?"),
    ({'schedule.modes.bending_1.damping_ratio': {'scale': {'normal': [1.0, 0.1]}}},
     "the schedule has no column 'modes.bending_1.damping_ratio'"),
    ({'modes.bending_1.frequency_hz': {'scale': {'normal': [1.0, 0.1]}}},
     "'modes.bending_1.frequency_hz' is no schedule column; did you mean "
     "'schedule.modes.bending_1.frequency_hz'?"),
    ({'flow_lag_s': {'scale': {'normal': [1.0, 0.1]}}}, 'is no schedule column'),
    ({F1: {'normal': [1.0, 0.1]}}, 'is a schedule column (one value per row)'),
    ({F1: {'scale': [1.0, 0.1]}}, "expected the factor's distribution"),
    ({F1: {'scale': {'grid': [1.0, 'x']}}}, 'expected finite numbers'),
    ({F1: {'scale': {'normall': [1.0, 0.1]}}}, "did you mean 'normal'?"),
    ({F1: {'scal': {'normal': [1.0, 0.1]}}}, "did you mean 'scale'?"),
    ({'schedule.time_s': {'scale': {'normal': [1.0, 0.1]}}}, 'flight_time_offset_s'),
    ({'schedule.time_s': {'uniform': [1.0, 2.0]}}, 'flight_time_offset_s'),
    ({'schedule.update_rate_hz': {'scale': {'normal': [1.0, 0.1]}}}, 'is a single value'),
    ({'schedule.modes.bending_1': {'uniform': [1.0, 2.0]}}, 'names a section'),
])
def test_a_wrong_schedule_dispersion_is_refused_in_one_line(dispersions, needle):
    with pytest.raises(ParameterError) as refused:
        SweepSpec(spec_data(dispersions))
    line = str(refused.value)
    assert needle in line and '\n' not in line, line


def test_scale_without_a_schedule_is_refused(tmp_path, capsys):
    with pytest.raises(ParameterError, match='the vehicle has no schedule: section'):
        SweepSpec(spec_data({F1: {'scale': {'normal': [1.0, 0.1]}}},
                            base={'vehicle': str(TWO_MODE)}))
    with pytest.raises(ParameterError, match=re.escape('needs base: {vehicle: FILE}')):
        SweepSpec(spec_data({F1: {'scale': {'normal': [1.0, 0.1]}}},
                            base={'params': str(CONFIG / 'paper_example.yaml')}))
    spec = tmp_path / 'spec.yaml'    # the command line: exit 2, one line
    spec.write_text(json.dumps(spec_data({F1: {'uniform': [2.0, 3.0]}})))
    assert cli.main(['sweep', str(spec), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and '{scale: <distribution>}' in err, err


def test_a_schedule_csv_is_read_in_and_the_resolved_spec_carries_it(tmp_path):
    data = load_vehicle_mapping(ASCENT)
    schedule = data['schedule']
    times = schedule['time_s']
    f1 = schedule['modes']['bending_1']['frequency_hz']
    thrust = schedule['engines']['main']['thrust_n']
    (tmp_path / 'modes.csv').write_text('time_s,bending_1.frequency_hz,main.thrust_n\n' + ''.join(
        f'{t!r},{f!r},{n!r}\n' for t, f, n in zip(times, f1, thrust)))
    data['schedule'] = {'file': 'modes.csv', 'update_rate_hz': 50.0}
    dispersions = {F1: {'scale': {'uniform': [0.9, 1.1]}}}
    # base.vehicle_data: the CSV beside the spec
    path = tmp_path / 'spec.yaml'
    path.write_text(json.dumps(spec_data(dispersions, base={'vehicle_data': data})))
    s = SweepSpec.from_file(path)
    assert str((tmp_path / 'modes.csv').resolve()) in s.inputs
    # base.vehicle: the CSV beside the vehicle file
    (tmp_path / 'vehicle.yaml').write_text(yaml.safe_dump(data))
    from_file = SweepSpec(spec_data(dispersions, base={'vehicle': str(tmp_path / 'vehicle.yaml')}))
    again = SweepSpec(s.resolved())   # spec.yaml of a sweep: inline, no CSV needed
    assert again.resolved()['base']['vehicle_data']['schedule']['time_s'] == times
    for k in range(3):
        case = s.case(k)
        np.testing.assert_array_equal(column(case.vehicle, F1),
                                      case.values[F1] * np.array(f1))
        assert case.vehicle.schedule.update_rate_hz == 50.0
        for other in (from_file.case(k), again.case(k)):
            assert other.values == case.values
            np.testing.assert_array_equal(column(other.vehicle, F1), column(case.vehicle, F1))
    (tmp_path / 'modes.csv').unlink()
    with pytest.raises(ParameterError, match='cannot find the schedule file') as refused:
        SweepSpec.from_file(path)
    assert '\n' not in str(refused.value)


def test_update_rate_is_a_value_and_a_voided_dispersion_is_warned_of():
    s = SweepSpec(spec_data({'schedule.update_rate_hz': {'grid': [20.0, 50.0]},
                             'modes.bending_1.frequency_hz': {'uniform': [2.5, 2.7]},
                             'modes.0.shape.imu': {'uniform': [0.8, 0.9]}}))
    assert [s.case(k).vehicle.schedule.update_rate_hz for k in range(3)] == [20.0, 50.0, 20.0]
    voided = [w for w in s.warnings if 'the drawn constant is not the value in force' in w]
    # the scheduled frequency is warned of; the unscheduled shape at the imu is not
    assert len(voided) == 1 and voided[0].startswith('dispersions.modes.bending_1.frequency_hz')
    assert SweepSpec(spec_data({}, base={'vehicle': str(ASCENT), 'set': {
        'schedule.update_rate_hz': 25.0}})).vehicle.schedule.update_rate_hz == 25.0
    paper = SweepSpec(spec_data({'flight_time_offset_s': {'uniform': [0.0, 10.0]}},
                                base={'params': str(CONFIG / 'paper_example.yaml')}))
    assert any('changes nothing' in w for w in paper.warnings)


def test_bulk_built_cases_keep_the_schedule_and_scale_goes_case_by_case():
    constant = SweepSpec(spec_data({'flow.critical_deflection_m': {'uniform': [0.001, 0.003]}}))
    built = vehicle_cases(constant, 0, 3)
    assert built is not None
    for k, case in enumerate(built):   # the schedule carried as SweepSpec.case carries it
        schedule, own = case.vehicle.schedule, constant.case(k).vehicle.schedule
        assert schedule.names == own.names and schedule.update_rate_hz == own.update_rate_hz
        for name in own.names:
            np.testing.assert_array_equal(schedule.columns[name], own.columns[name])
        assert batch.unsupported_reason(case.solver_input()) is None
    scaled = SweepSpec(spec_data({F1: {'scale': {'uniform': [0.9, 1.1]}}}))
    assert vehicle_cases(scaled, 0, 3) is None   # SweepSpec.case applies the factor


def test_a_scale_factor_is_labelled_dimensionless():
    from lv_aeroelastic.sweep.plot import unit_of
    assert unit_of('schedule.modes.bending_1.frequency_hz') == '-'
    assert unit_of('schedule.engines.main.thrust_n') == '-'
    assert unit_of('schedule.update_rate_hz') == 'Hz'
