# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The vectorized paper-mode chunk (sweep/bulk.py) gives the per-case path's rows bit for bit.

The per-case path (``engine.case_rows``: ``SweepSpec.case`` and ``make_parameters`` per case,
then the batch kernel through ``solve_cases``) is the reference; the bulk path shares its
generators and kernel, but draws, validates and builds the kernel's inputs as arrays, so
every row must be equal: ``pyarrow.Table.equals`` on whole tables (values, nulls, types).
"""

from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep import bulk
from lv_aeroelastic.sweep.engine import batch_module, case_rows, run_chunk
from lv_aeroelastic.sweep.results import rows_table, schema
from lv_aeroelastic.sweep.spec import SweepSpec
import pytest

pytestmark = pytest.mark.skipif(batch_module() is None, reason='no batch kernel')
CONFIG = config_dir()


def reference(spec, start, stop):
    return rows_table(case_rows(spec, range(start, stop), 'auto'), schema(spec))


def test_paper_20000_spec_equals_the_per_case_path():
    """config/sweeps/paper_20000.yaml's spec: 400 cases, two chunks in the middle of the run."""
    spec = SweepSpec.from_file(CONFIG / 'sweeps' / 'paper_20000.yaml', cases=200000)
    assert bulk.eligible(spec)
    for start, stop in ((0, 150), (123456, 123706)):
        got = bulk.bulk_table(spec, start, stop, lambda ks: case_rows(spec, ks, 'auto'))
        want = reference(spec, start, stop)
        assert got.equals(want), (start, stop)
        assert set(got.column('solver').to_pylist()) == {'batch'}
    _, _, table = run_chunk(spec.resolved(), 5000, 5100)
    assert table.equals(reference(spec, 5000, 5100))


def test_refused_and_out_of_range_cases_keep_their_rows():
    """
    Refused draws and edge cases give the per-case path's rows too.

    Draws that make_parameters or flight_spec refuse, a flight leaving the Mach range, a
    regime never entered, a tail window, a bias, hysteresis, flight grids.
    """
    spec = SweepSpec({
        'cases': 300, 'seed': 21,
        'base': {'parameters': {'aoa_per_unit_z_deg': 0.4, 'hysteresis': 0.05}},
        'flight': {'mach_start': 0.8, 'mach_end': 1.0, 'acceleration_g': 3.0},
        'after_exit_s': 0.4,
        'dispersions': {
            'frequency_hz': {'uniform': [0.5, 3.0]},
            'critical_deflection': {'normal': [0.2, 0.2]},          # ~16 % refused (< 0)
            'damping_ratio': {'truncnormal': [0.01, 0.001, 0.02, 0.03]},  # 10 sd away
            'mach_max': {'uniform': [0.8, 1.0]},                    # some below mach_min
            'flight.aoa_deg': {'normal': [1.0, 3.0]},               # some never enter
            'flight.mach_end': {'grid': [1.0, 51.0]},               # 51: refused
            'flight.acceleration_g': {'truncnormal': [3.0, 1.0, 0.0, 6.0]},
            'flow_lag_s': {'grid': [0.005, 0.02, 2.0]},             # 2.0: refused
        }})
    assert bulk.eligible(spec)
    got = bulk.bulk_table(spec, 0, 300, lambda ks: case_rows(spec, ks, 'auto'))
    want = reference(spec, 0, 300)
    assert got.equals(want)
    status = want.column('status').to_pylist()
    assert 30 < sum(s != 'ok' for s in status) < 280      # both kinds are really there
    assert any(s == 'ok' and t == 0.0 for s, t in zip(
        status, want.column('time_in_regime_s').to_pylist()))


@pytest.mark.parametrize('change', [
    {'base': {'parameters': {'model': 'linearized'}}},
    {'base': {'parameters': {'buffet_psd_frequency_hz': [1.0, 10.0],
                             'buffet_psd': [1e-4, 1e-4]}}},
    {'flight': {'mach_start': 0.9, 'acceleration_g': 0.0, 'duration_s': 2.0}},
    {'dispersions': {'rate_hz': {'uniform': [100.0, 200.0]}}},
    {'dispersions': {'model': {'grid': ['nonlinear', 'linearized']}}},
    {'base': {'vehicle': str(CONFIG / 'vehicles' / 'two_mode_example.yaml')}},
])
def test_other_specs_go_the_per_case_way(change):
    data = {'cases': 10, 'seed': 1, **change}
    spec = SweepSpec(data)
    assert not bulk.eligible(spec)
    assert bulk.bulk_table(spec, 0, 10, lambda ks: []) is None
