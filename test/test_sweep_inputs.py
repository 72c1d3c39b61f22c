# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Sweep specs that could give silently wrong results: tail draws, dotted paths.

The truncated normal is checked against its exact moments computed here independently: the
mean and variance by quadrature of the density written from the window's own bound (no
underflow however far out it lies), sharing nothing with the code's log-space inversion.
"""

import math
import re

from lv_aeroelastic.core.vehicle import set_dotted
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.sweep.spec import SweepSpec, truncnormal_ppf
import numpy as np
import pytest
from scipy.integrate import quad

CONFIG = config_dir()
VEHICLE = CONFIG / 'vehicles' / 'two_mode_example.yaml'


def exact_moments(a: float, b: float) -> tuple[float, float]:
    """
    Mean and sd of the standard normal restricted to [a, b], by quadrature.

    For a window at or above the mean the density is written from its lower bound,
    ``exp(-(a + t)^2 / 2) = exp(-a^2 / 2) exp(-a t - t^2 / 2)``, and the constant cancels, so
    nothing underflows however far out the window is; t is integrated up to where the weight
    has fallen below exp(-50). A window below the mean is the mirror image.
    """
    if b <= 0.0:
        mean, sd = exact_moments(-b, -a)
        return -mean, sd
    if a < 0.0:
        def weight(x):
            return math.exp(-x * x / 2.0)
        lo, hi, shift = a, b, 0.0
    else:
        def weight(x):
            return math.exp(-a * x - x * x / 2.0)
        lo, hi, shift = 0.0, min(b - a, 50.0 / (a + 1.0)), a
    m0, m1, m2 = (quad(lambda x, k=k: x ** k * weight(x), lo, hi, epsabs=0.0, epsrel=1e-12,
                       limit=200)[0] for k in (0, 1, 2))
    mean = m1 / m0
    return shift + mean, math.sqrt(m2 / m0 - mean * mean)


@pytest.mark.parametrize('a', [0.0, 0.5, 3.0, 8.0, 20.0, 37.5, 60.0])
@pytest.mark.parametrize('side', [1.0, -1.0])
def test_truncnormal_any_window_has_the_exact_moments(a, side):
    """Windows [a, a + w] sd (and mirrored) from 0 to 60 sd: mean and range of 20000 draws."""
    n = 20000
    u = np.random.default_rng(int(a * 10) + (side > 0)).uniform(size=n)
    mean, sd, width = 1.0, 0.01, 1.0
    lo, hi = sorted((mean + side * sd * a, mean + side * sd * (a + width)))
    x = truncnormal_ppf(u, mean, sd, lo, hi)
    assert np.isfinite(x).all() and x.min() >= lo and x.max() <= hi
    m, s = exact_moments((lo - mean) / sd, (hi - mean) / sd)
    # the sample mean is within 5 standard errors; the spread is really there
    assert abs((x.mean() - mean) / sd - m) < 5 * s / math.sqrt(n)
    assert x.std() / sd == pytest.approx(s, rel=0.05)
    assert np.all(np.diff(truncnormal_ppf(np.sort(u), mean, sd, lo, hi)) >= 0.0)  # monotone


def test_the_issue_example_is_not_a_constant():
    """``truncnormal: [1.0, 0.01, 5.0, 6.0]`` (400 sd out) gave 6.0 for every case."""
    spec = SweepSpec({'cases': 2000, 'dispersions': {
        'frequency_hz': {'truncnormal': [1.0, 0.01, 5.0, 6.0]}}})
    x = np.array([spec.case(k).values['frequency_hz'] for k in range(2000)])
    assert x.min() >= 5.0 and x.max() <= 6.0 and len(set(x.tolist())) == 2000
    m, s = exact_moments(400.0, 500.0)         # mean 400.0025 sd, spread 0.0025 sd
    assert abs((x.mean() - 1.0) / 0.01 - m) < 5 * s / math.sqrt(2000)
    assert x.std() / 0.01 == pytest.approx(s, rel=0.1)


def test_vehicle_path_must_name_an_existing_value():
    spec = {'cases': 2, 'base': {'vehicle': str(VEHICLE)}}
    for path, needle in (('modes.bending_1.shape.new_station', "unknown key 'new_station'"),
                         ('modes.0.slope.nowhere', "unknown key 'nowhere'"),
                         ('flow.no_such', "unknown key 'no_such'"),
                         ('modes.0.frequncy_hz', "did you mean 'frequency_hz'?"),
                         ('modes.bending_1.shape', 'names a section'),
                         ('modes.bending_9.frequency_hz', "no item 'bending_9'")):
        with pytest.raises(ParameterError, match=re.escape(needle)):
            SweepSpec({**spec, 'dispersions': {path: {'uniform': [0.1, 0.2]}}})
    # a station the mode has, and a key the file leaves at its default, are dispersed
    ok = SweepSpec({**spec, 'dispersions': {
        'modes.bending_1.shape.imu_fwd': {'uniform': [0.8, 0.9]},
        'modes.bending_2.initial_velocity': {'uniform': [0.0, 0.001]},
        'flow.hysteresis_m': {'grid': [0.0, 0.0001]}}})
    case = ok.case(1)
    assert case.error is None
    assert 0.8 <= case.vehicle.modes[0].shape['imu_fwd'] <= 0.9
    assert 0.0 <= case.vehicle.modes[1].initial_velocity <= 0.001
    assert case.vehicle.hysteresis_m == 0.0001
    with pytest.raises(ParameterError, match="unknown key 'new_station'"):
        set_dotted(load_vehicle_mapping(VEHICLE), 'modes.0.shape.new_station', 1.0)
    with pytest.raises(ParameterError, match="unknown key 'nope'"):
        SweepSpec({'cases': 1, 'base': {'vehicle': str(VEHICLE), 'set': {'flow.nope': 1.0}}})


@pytest.mark.parametrize('name,grid,needle', [
    ('frequency_hz', [1.0, 'two'], "frequency_hz takes numbers, got 'two'"),
    ('flow_lag_s', ['0.01'], "flow_lag_s takes numbers, got '0.01'"),
    ('damping_ratio', [True], 'damping_ratio takes numbers, got True'),
    ('flight.aoa_deg', [0.0, 'high'], "flight.aoa_deg takes numbers, got 'high'"),
    ('sensor_qos', [1, 0], 'sensor_qos takes true or false, got 1'),
    ('model', ['nonlinear', 3], 'model takes strings, got 3'),
])
def test_grid_of_the_wrong_kind_is_refused_up_front(name, grid, needle):
    with pytest.raises(ParameterError, match=re.escape(needle)):
        SweepSpec({'cases': 3, 'dispersions': {name: {'grid': grid}}})


def test_vehicle_grid_of_strings_is_refused():
    with pytest.raises(ParameterError, match=re.escape(
            "modes.0.frequency_hz takes numbers, got 'fast'")):
        SweepSpec({'cases': 2, 'base': {'vehicle': str(VEHICLE)}, 'dispersions': {
            'modes.0.frequency_hz': {'grid': [1.8, 'fast']}}})
