# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Sweep specs that used to give silently wrong results (issue 13): tail draws, dotted paths.

The truncated normal is checked against its exact moments computed here independently: the
mean ``mu + sd (phi(a) - phi(b)) / Z`` and variance with ``Z = Phi(b) - Phi(a)``, evaluated
with mpmath at 50 digits (no underflow however far the window lies), not with the code's
log-space inversion.
"""

import math
import re

from lv_aeroelastic.core.vehicle import set_dotted
from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.sweep.spec import SweepSpec, truncnormal_ppf
import mpmath
import numpy as np
import pytest

CONFIG = config_dir()
VEHICLE = CONFIG / 'vehicles' / 'two_mode_example.yaml'


def exact_moments(a: float, b: float) -> tuple[float, float]:
    """Mean and sd of the standard normal restricted to [a, b] (mpmath, 50 digits)."""
    mpmath.mp.dps = 50
    a, b = mpmath.mpf(a), mpmath.mpf(b)
    phi = lambda x: mpmath.exp(-x * x / 2) / mpmath.sqrt(2 * mpmath.pi)  # noqa: E731
    r2 = mpmath.sqrt(2)
    # Z from the tail the window lies in (erfc of mpmath has no underflow): no cancellation
    if a >= 0:
        z = (mpmath.erfc(a / r2) - mpmath.erfc(b / r2)) / 2
    elif b <= 0:
        z = (mpmath.erfc(-b / r2) - mpmath.erfc(-a / r2)) / 2
    else:
        z = mpmath.ncdf(b) - mpmath.ncdf(a)
    mean = (phi(a) - phi(b)) / z
    var = 1 + (a * phi(a) - b * phi(b)) / z - mean ** 2
    return float(mean), float(mpmath.sqrt(var))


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
    for path, needle in (('modes.bending_1.shape.new_station', "no 'new_station' there"),
                         ('modes.0.slope.nowhere', "no 'nowhere' there"),
                         ('flow.no_such', "no 'no_such' there"),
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
    with pytest.raises(ParameterError, match="no 'new_station' there"):
        set_dotted(load_vehicle_mapping(VEHICLE), 'modes.0.shape.new_station', 1.0)
    with pytest.raises(ParameterError, match="no 'nope' there"):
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
