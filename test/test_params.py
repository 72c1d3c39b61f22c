# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Parameters: one description, validated everywhere, ROS params-file YAML."""

from lv_aeroelastic.core.params import make_parameters, Parameters, parse_assignments, SPECS
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_params_file
import pytest


def test_specs_and_dataclass_agree():
    p = Parameters()
    assert [s.name for s in SPECS] == list(p.__dataclass_fields__)
    for spec in SPECS:
        assert spec.check(spec.default) == spec.default


@pytest.mark.parametrize('name,value,words', [
    ('damping_ratio', 1.0, ['damping_ratio', '1.0', '[0.0001, 0.99]']),
    ('damping_ratio', 0.0, ['damping_ratio', '0.0']),
    ('flow_lag_s', -0.01, ['flow_lag_s', '-0.01', 's']),
    ('critical_deflection', -1, ['critical_deflection', '-1']),
    ('frequency_hz', 'fast', ['frequency_hz', 'expected a number']),
    ('frequency_hz', float('nan'), ['frequency_hz', 'finite']),
    ('rate_hz', True, ['rate_hz', 'expected a number']),
])
def test_invalid_values_are_refused_with_the_reason(name, value, words):
    with pytest.raises(ParameterError) as err:
        make_parameters({name: value})
    for word in words:
        assert word in str(err.value)


def test_unknown_and_inconsistent():
    with pytest.raises(ParameterError, match='unknown parameter'):
        make_parameters({'frequency': 2.0})
    # a typo is named with its near miss; a name like nothing known is not guessed at
    with pytest.raises(ParameterError, match="did you mean 'frequency_hz'"):
        make_parameters({'frequncy_hz': 2.0})
    with pytest.raises(ParameterError) as err:
        make_parameters({'colour': 'red'})
    assert 'did you mean' not in str(err.value)
    with pytest.raises(ParameterError, match='mach_min'):
        make_parameters({'mach_min': 0.95, 'mach_max': 0.9})


def test_shipped_params_files_load():
    for name in ('paper_example.yaml', 'default_vehicle.yaml'):
        p = make_parameters(load_params_file(config_dir() / name))
        assert p.frequency_hz == 2.0 and p.critical_deflection in (0.25, 0.5)


def test_params_file_shapes(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    damping_ratio: 0.02\n'
                 '/ns/aeroelastic_node:\n  ros__parameters:\n    damping_ratio: 0.03\n'
                 '    use_sim_time: true\n')
    assert load_params_file(f) == {'damping_ratio': 0.03}
    f.write_text('other_node:\n  ros__parameters:\n    damping_ratio: 0.02\n')
    with pytest.raises(ParameterError, match='no section'):
        load_params_file(f)
    f.write_text('a: [unclosed\n')
    with pytest.raises(ParameterError, match='not valid YAML'):
        load_params_file(f)


def test_parse_assignments():
    assert parse_assignments(['damping_ratio=0.02', 'record_path=out/x']) == {
        'damping_ratio': 0.02, 'record_path': 'out/x'}
    with pytest.raises(ParameterError, match='KEY=VALUE'):
        parse_assignments(['damping_ratio'])
