# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Several bending modes in physical units (docs/model.md sec. 7): vehicle files and the solver."""

import copy

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.solver import ExactSolver
from lv_aeroelastic.core.vehicle import set_dotted, vehicle_from_mapping
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle, load_vehicle_mapping
import numpy as np
import pytest
from reference_modal import reference_modal, SECOND_MODE_HEAVY, TWO_MODE

DEFAULTS = make_parameters()

THREE_MODE_HYSTERESIS = {
    'fairing_station': 'nose',
    'flow': {'force_n': 900.0, 'critical_deflection_m': 0.0008, 'flow_lag_s': 0.015,
             'hysteresis_m': 0.0002},
    'modes': [
        {'name': 'm1', 'frequency_hz': 1.5, 'damping_ratio': 0.012, 'generalized_mass_kg': 3000,
         'shape': {'nose': 1.0, 'imu': 0.5}, 'slope': {'nose': 0.05, 'imu': 0.06},
         'initial_displacement': 0.003},
        {'name': 'm2', 'frequency_hz': 4.0, 'damping_ratio': 0.02, 'generalized_mass_kg': 2000,
         'shape': {'nose': -0.7, 'imu': 0.4}, 'slope': {'nose': 0.1, 'imu': -0.2},
         'initial_velocity': 0.01},
        {'name': 'm3', 'frequency_hz': 9.5, 'damping_ratio': 0.02, 'generalized_mass_kg': 1500,
         'shape': {'nose': 0.5, 'imu': -0.6}, 'slope': {'nose': -0.3, 'imu': 0.25}},
    ],
    'sensors': [{'name': 'imu', 'plane': 'yaw'}],
}


def test_paper_mode_file_equals_the_normalized_paper_run():
    """config/vehicles/paper_mode.yaml is Eq. (1) itself: displacement equal to 1e-9."""
    paper = make_parameters({'critical_deflection': 0.5, 'initial_displacement': 1.0})
    vehicle = load_vehicle(config_dir() / 'vehicles' / 'paper_mode.yaml')
    assert vehicle.static_deflection_m == pytest.approx(1.0, rel=1e-15)
    times = np.arange(0.0, 60.0, 1e-3)
    a = Simulation(paper).run(times=times)
    b = Simulation(paper, vehicle=vehicle).run(times=times)
    assert np.max(np.abs(a.displacement - b.displacement)) < 1e-9
    assert np.max(np.abs(a.force - b.force)) < 1e-9
    assert np.abs(a.displacement).max() > 3.5     # it did grow toward the limit cycle


@pytest.mark.parametrize('name,vehicle', [('two_mode', TWO_MODE),
                                          ('second_mode_heavy', SECOND_MODE_HEAVY),
                                          ('three_mode_hysteresis', THREE_MODE_HYSTERESIS)])
def test_modes_match_the_independent_reference(name, vehicle):
    """
    The N-mode solver against the independent DOP853 reference (test/reference_modal.py).

    The closed form is exact; the reference integrates at rtol 1e-11, so differences are its
    error (it reports ~1e-9 of y_s on these vehicles). 1e-6 of the static deflection (and of
    each signal's own scale) leaves three decades of margin and still catches a wrong event.
    """
    v = vehicle_from_mapping(vehicle, name)
    times = np.arange(0.0, 12.0, 1e-3)
    ref = reference_modal(vehicle, 12.0, times)
    sim = Simulation(DEFAULTS, vehicle=v)
    out = sim.run(times=times)
    y_s = v.static_deflection_m
    y = out.extra['fairing_deflection_m']
    assert np.max(np.abs(y - ref['fairing_deflection_m'])) < 1e-6 * y_s
    assert np.max(np.abs(out.displacement - ref['fairing_deflection_m'] / y_s)) < 1e-6
    assert np.max(np.abs(out.force - ref['force'])) < 1e-6
    for i, mode in enumerate(v.modes):
        scale = np.abs(ref['q'][:, i]).max()
        assert np.max(np.abs(out.extra[f'q_{mode.name}'] - ref['q'][:, i])) < 1e-6 * scale
    for s in v.sensors:
        for key, ours in (('rate', f'{s.name}_rate_rad_s'), ('accel', f'{s.name}_accel_m_s2')):
            theirs = ref[f'{key}_{s.name}']
            assert np.max(np.abs(out.extra[ours] - theirs)) < 1e-6 * np.abs(theirs).max()
    assert len(out.flow_changes) > 4                  # the flow did alternate


def test_second_mode_share_and_dominant_mode():
    v = vehicle_from_mapping(SECOND_MODE_HEAVY)
    share = np.array(v.participation()) / sum(v.participation())
    assert share[1] > 0.5 and v.dominant_mode == 1


def test_n_mode_trajectory_is_rate_independent():
    v = vehicle_from_mapping(THREE_MODE_HYSTERESIS)
    slow = np.arange(1000) / 100
    fast = np.arange(50000) / 5000
    a = ExactSolver(DEFAULTS, vehicle=v).sample(slow, modal=True)
    b = ExactSolver(DEFAULTS, vehicle=v).sample(fast, modal=True)
    common = np.arange(0, 50000, 50)
    scale = np.abs(a['q']).max()
    assert np.max(np.abs(a['q'] - b['q'][common])) <= 1e-12 * scale


def test_imu_noise_is_seeded_and_has_the_configured_density():
    vehicle = load_vehicle(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    runs = [Simulation(DEFAULTS, vehicle=vehicle).run(30.0, 200.0) for _ in range(2)]
    a, b = (r.imu['imu_aft'] for r in runs)
    assert np.array_equal(a.angular_velocity, b.angular_velocity)
    assert a.time_s.size == 30 * 400 + 1 and a.time_s[1] == 1 / 400
    clean = runs[0]
    # imu_aft: white noise only; gyro on angular_velocity.y (pitch plane)
    rate = np.interp(a.time_s, clean.time_s, clean.extra['imu_aft_rate_rad_s'])
    noise = a.angular_velocity[:, 1] - rate
    # interpolating the 200 Hz clean rate leaves an error far below the noise (sigma = 6e-3)
    expected = 0.0003 * np.sqrt(400.0)
    assert np.std(noise) == pytest.approx(expected, rel=0.05)   # 12000 samples: 1.3 % sd
    assert np.all(a.angular_velocity[:, [0, 2]] == 0.0)


def test_blocks_do_not_change_the_run():
    vehicle = load_vehicle(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    whole = Simulation(DEFAULTS, vehicle=vehicle).run(10.0, 1000.0)
    parts = list(Simulation(DEFAULTS, vehicle=vehicle).blocks(10.0, 1000.0, block_samples=777))
    assert len(parts) > 10
    joined = np.concatenate([p.displacement for p in parts])
    assert np.array_equal(joined, whole.displacement)
    gyro = np.concatenate([p.imu['imu_fwd'].angular_velocity for p in parts])
    assert np.array_equal(gyro, whole.imu['imu_fwd'].angular_velocity)


@pytest.mark.parametrize('path,value,words', [
    ('flow.force_n', -1.0, ['flow.force_n', '-1.0', 'range']),
    ('modes.0.frequency_hz', float('nan'), ['modes[0].frequency_hz', 'finite']),
    ('modes.bending_2.damping_ratio', 1.5, ['damping_ratio', '1.5', '0.99']),
    ('modes.0.colour', 'red', ['unknown key', 'colour']),
    ('sensors.0.plane', 'roll', ['plane', 'roll']),
])
def test_vehicle_values_are_validated(path, value, words):
    data = load_vehicle_mapping(config_dir() / 'vehicles' / 'two_mode_example.yaml')
    with pytest.raises(ParameterError) as err:
        vehicle_from_mapping(set_dotted(data, path, value), 'two_mode_example.yaml')
    for word in words:
        assert word in str(err.value)


def test_sensor_station_missing_from_a_mode_is_refused():
    data = copy.deepcopy(TWO_MODE)
    del data['modes'][1]['shape']['imu_aft']
    message = "modes\\[1\\].shape has no value at station 'imu_aft'"
    with pytest.raises(ParameterError, match=message):
        vehicle_from_mapping(data)
