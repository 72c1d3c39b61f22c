# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Every vehicle value is a dispersion path: engines, their actuators and sensors too."""

import re

from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.sweep.engine import solve_cases
from lv_aeroelastic.sweep.spec import SweepSpec
import pytest

CONFIG = config_dir()
VEHICLE = CONFIG / 'vehicles' / 'hil_example.yaml'
FLIGHT = {'mach_start': 0.78, 'mach_end': 1.04, 'acceleration_g': 1.0,
          'speed_of_sound_mps': 304.8, 'aoa_deg': 0.5,
          'commands': str(CONFIG / 'flights' / 'transonic_1g_gimbal.csv')}
ENGINE_PATHS = {
    'engines.main.thrust_n': {'normal': [6.0e5, 6.0e4]},
    'engines.0.mass_kg': {'uniform': [1000.0, 1400.0]},
    'engines.main.cg_offset_m': {'uniform': [0.6, 1.0]},
    'engines.main.inertia_kg_m2': {'grid': [700.0, 900.0, 1100.0]},
    'engines.main.actuator.frequency_hz': {'uniform': [10.0, 20.0]},
    'engines.main.actuator.rate_limit_deg_s': {'uniform': [10.0, 30.0]},
    'sensors.imu_fwd.gyro_noise_density': {'uniform': [0.0, 1e-4]},
    'sensors.1.accel_turn_on_bias_sigma': {'loguniform': [1e-4, 1e-2]},
}


def spec(dispersions, cases=6):
    return SweepSpec({'cases': cases, 'seed': 7, 'base': {'vehicle': str(VEHICLE)},
                      'flight': FLIGHT, 'after_exit_s': 0.2, 'dispersions': dispersions})


def test_engine_actuator_and_sensor_values_reach_the_case_vehicle():
    s = spec(ENGINE_PATHS)
    for k in range(6):
        case = s.case(k)
        assert case.error is None, case.error
        engine, v = case.vehicle.engines[0], case.values
        assert engine.thrust_n == v['engines.main.thrust_n']
        assert engine.mass_kg == v['engines.0.mass_kg']
        assert engine.cg_offset_m == v['engines.main.cg_offset_m']
        assert engine.inertia_kg_m2 == (700.0, 900.0, 1100.0)[k % 3]
        assert engine.actuator.frequency_hz == v['engines.main.actuator.frequency_hz']
        assert engine.actuator.rate_limit_deg_s == v['engines.main.actuator.rate_limit_deg_s']
        fwd, aft = case.vehicle.sensors
        assert fwd.gyro_noise_density == v['sensors.imu_fwd.gyro_noise_density']
        assert aft.accel_turn_on_bias_sigma == v['sensors.1.accel_turn_on_bias_sigma']
    # the draws are not one value: each path is really dispersed
    assert len({s.case(k).vehicle.engines[0].thrust_n for k in range(6)}) == 6


@pytest.mark.parametrize('path,needle', [
    ('engines.main.thrust', "did you mean 'thrust_n'?"),
    ('engines.aux.thrust_n', "no item 'aux'"),
    ('engines.main.actuator.rate_limit', "did you mean 'rate_limit_deg_s'?"),
    ('engines.main.actuator', 'names a section'),
    ('sensors.imu_fwd.gyro_noise_densty', "did you mean 'gyro_noise_density'?"),
    ('sensors.imu_mid.gyro_noise_density', "no item 'imu_mid'"),
])
def test_a_wrong_engine_or_sensor_path_is_refused_up_front(path, needle):
    with pytest.raises(ParameterError, match=re.escape(needle)):
        spec({path: {'uniform': [0.1, 0.2]}})


def test_a_drawn_engine_value_out_of_range_fails_only_its_case():
    s = spec({'engines.main.actuator.position_limit_deg': {'normal': [5.0, 40.0]}}, cases=40)
    cases = [s.case(k) for k in range(40)]
    bad = [c for c in cases if c.error is not None]
    good = [c for c in cases if c.error is None]
    assert bad and good
    for c in bad:
        drawn = c.values['engines.main.actuator.position_limit_deg']
        assert not 1e-3 <= drawn <= 45.0
        assert 'position_limit_deg' in c.error
    for c in good:
        assert c.vehicle.engines[0].actuator.position_limit_deg == \
            c.values['engines.main.actuator.position_limit_deg']


def test_dispersed_engine_values_change_the_answers_as_the_scalar_path_does():
    s = spec({'engines.main.thrust_n': {'uniform': [3.0e5, 9.0e5]},
              'engines.main.actuator.frequency_hz': {'uniform': [8.0, 20.0]}}, cases=3)
    cases = [s.case(k) for k in range(3)]
    batch = solve_cases(cases, 'auto')
    scalar = solve_cases(cases, 'scalar')
    assert [r['solver'] for r in batch] == ['batch'] * 3
    peaks = [r['peak_imu_fwd_rate_rad_s'] for r in scalar]
    assert len(set(peaks)) == 3
    for b, r in zip(batch, scalar):
        for key in ('peak_in_regime', 'peak_after_exit', 'peak_imu_fwd_rate_rad_s'):
            assert b[key] == pytest.approx(r[key], rel=1e-9), key
