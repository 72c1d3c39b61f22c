# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Sweep specs as a careless user writes them: typos get a suggestion, every answer has levels.

A vehicle sweep's per-sensor answers (``peak_<sensor>_rate_rad_s``, with their p99.87 in
summary.json) were refused as exceedance levels ("is not an answer"). A misspelt parameter,
flight key, distribution or answer is refused naming the near miss first, in one line. Spec
parsing and a 3-case scalar sweep only: no kernel compile.
"""

import json

from lv_aeroelastic import cli
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep.spec import SweepSpec
import pytest

CONFIG = config_dir()
PAPER = {'cases': 3, 'seed': 1, 'base': {'params': str(CONFIG / 'paper_example.yaml')},
         'flight': {'mach_start': 0.84, 'mach_end': 0.97, 'acceleration_g': 3.0,
                    'aoa_deg': 0.5},
         'after_exit_s': 0.2, 'dispersions': {'frequency_hz': {'uniform': [1.0, 2.0]}}}
VEHICLE = {**PAPER, 'base': {'vehicle': str(CONFIG / 'vehicles' / 'two_mode_example.yaml')},
           'dispersions': {'flow.critical_deflection_m': {'uniform': [0.0005, 0.004]}}}


def test_a_sensor_answer_takes_exceedance_levels(tmp_path, capsys):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(json.dumps({**VEHICLE, 'levels': {'peak_imu_fwd_rate_rad_s': [0.0, 1e9]}}))
    out = tmp_path / 'sweep'
    assert cli.main(['sweep', str(spec), '--out', str(out), '--solver', 'scalar', '--workers',
                     '1', '--no-progress', '--no-plot']) == 0, capsys.readouterr().err
    exceedance = json.loads((out / 'summary.json').read_text())['exceedance']
    assert exceedance['peak_imu_fwd_rate_rad_s'] == {'0': 1.0, '1e+09': 0.0}


def test_a_paper_sweep_has_no_sensor_answers():
    with pytest.raises(ParameterError, match="'peak_imu_fwd_rate_rad_s' is not an answer"):
        SweepSpec({**PAPER, 'levels': {'peak_imu_fwd_rate_rad_s': [1.0]}})


@pytest.mark.parametrize('change, suggestion', [
    ({'dispersions': {'frequncy_hz': {'uniform': [1.0, 2.0]}}}, "did you mean 'frequency_hz'?"),
    ({'dispersions': {'flight.acceleraton_g': {'uniform': [1.0, 2.0]}}},
     "did you mean 'acceleration_g'?"),
    ({'dispersions': {'frequency_hz': {'unifrom': [1.0, 2.0]}}}, "did you mean 'uniform'?"),
    ({'levels': {'peak_in_regim': [1.0]}}, "did you mean 'peak_in_regime'?"),
])
def test_a_typo_is_refused_with_the_name_meant(change, suggestion):
    with pytest.raises(ParameterError) as refused:
        SweepSpec({**PAPER, **change})
    line = str(refused.value)
    assert suggestion in line and '\n' not in line, line
    assert line.index(suggestion) < 120, line   # before the list of every name


def test_no_suggestion_for_a_name_near_nothing():
    with pytest.raises(ParameterError) as refused:
        SweepSpec({**PAPER, 'dispersions': {'xyz': {'uniform': [1.0, 2.0]}}})
    assert 'did you mean' not in str(refused.value)
