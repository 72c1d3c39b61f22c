# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make ascent``'s first seconds, from the recordings: real nodes in lockstep over DDS.

tools/ascent.py designs the loop at max-q (the notch on the mode the bare loop destabilizes,
half the notched loop's largest stable gain) and flies the ascent with the notch fixed at its
max-q frequency and scheduled. From lift-off the second mode sits 1 Hz below the fixed notch:
with the sensor's 20 ms latency the loop destabilizes it, while the scheduled notch keeps it
damped. The recordings must show what the frozen-time sampled loop (core.frequency_response,
which shares no code with the solver) predicts: each mode's growth rate fitted over the
window, within the spread of the prediction across the window (the plant changes while it
runs) plus 0.02 1/s for the fit of a few seconds. The run stops before the unstable mode
reaches the gyro's range and the actuator's rate limit (at about 10 s), where the loop stops
being linear.
"""

import math
import sys

import numpy as np
import pytest
from ros_helpers import ROOT

sys.path.insert(0, str(ROOT / 'tools'))
import ascent  # noqa: E402, I100  (tools/ascent.py: make ascent's own functions)

pytestmark = pytest.mark.ros
LAYER = 'ros'   # its nodes start in tools/hil.py, where test/suite_layers.py does not look
DURATION = 7.0
FIT_FROM = 2.0      # s: after the start-up transient of the actuator and the notch


@pytest.fixture(scope='module')
def setup():
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.flights import read_flight
    vehicle = load_vehicle(ascent.VEHICLE)
    return vehicle, ascent.design(vehicle, read_flight(ascent.FLIGHT))


def fly(tmp_path, vehicle, design, scheduled: bool):
    from lv_aeroelastic.storage.runfiles import read_run
    bag = tmp_path / ('scheduled' if scheduled else 'fixed')
    ascent.run_lockstep(bag, ascent.node_args(bag, DURATION),
                        ascent.fsw_args(design, vehicle, scheduled), timeout=300)
    return read_run(bag)


def fitted(run, vehicle, index: int) -> float:
    t = run.time_s
    keep = t >= FIT_FROM
    return float(np.polyfit(t[keep], np.log(ascent.mode_amplitude(run, vehicle, index)[keep]),
                            1)[0])


def check_against_the_loop(run, vehicle, design, scheduled: bool, index: int) -> float:
    """Assert mode ``index``'s recorded growth is the frozen-time loop's; return it."""
    ends = [ascent.mode_growth(vehicle, tau, design.gain,
                               float(ascent.notch_at(design, scheduled, tau)),
                               design.delay_frames)[index] for tau in (FIT_FROM, DURATION)]
    mid = ascent.mode_growth(vehicle, 0.5 * (FIT_FROM + DURATION), design.gain,
                             float(ascent.notch_at(design, scheduled, 0.5 * (FIT_FROM
                                                                             + DURATION))),
                             design.delay_frames)[index]
    rate = fitted(run, vehicle, index)
    assert abs(rate - mid) <= abs(ends[0] - ends[1]) + 0.02, (index, rate, mid, ends)
    return rate


def test_the_design_is_made_at_max_q_by_its_rules(setup):
    vehicle, d = setup
    assert d.mode == 1 and math.isclose(d.max_q_time_s, 74.0) and d.delay_frames == 8
    assert d.gain == 0.5 * d.notched_gain_limit > d.bare_gain_limit
    assert ascent.stable(vehicle, d.max_q_time_s, d.gain, d.notch_hz, d.delay_frames)
    assert not ascent.stable(vehicle, d.max_q_time_s, 1.01 * d.notched_gain_limit, d.notch_hz,
                             d.delay_frames)
    # at the bare loop's limit, the notched mode is the one that goes
    growth = ascent.mode_growth(vehicle, d.max_q_time_s, 1.01 * d.bare_gain_limit, None,
                                d.delay_frames)
    assert growth[d.mode] > 0.0 > growth[1 - d.mode]


def test_the_fixed_notch_lets_the_second_mode_grow_the_scheduled_one_does_not(tmp_path, setup):
    vehicle, d = setup
    fixed, scheduled = fly(tmp_path, vehicle, d, False), fly(tmp_path, vehicle, d, True)
    for run in (fixed, scheduled):
        assert run.time_s[-1] >= DURATION - 1e-9
        # still linear: below the actuator's rate limit and the gyro's range
        limit = math.radians(vehicle.engines[0].actuator.rate_limit_deg_s)
        assert np.abs(run.extra['gimbal_main_rate_rad_s']).max() < limit
        assert np.abs(run.imu[ascent.SENSOR].angular_velocity[:, 1]).max() < 0.1745
        np.testing.assert_allclose(run.extra['frequency_bending_2_hz'][0], 7.162, rtol=1e-3)
    grows = check_against_the_loop(fixed, vehicle, d, False, d.mode)
    assert grows > 0.5
    # with the notch on it the second mode is damped: what it shows is the first mode's
    # forcing through the loop, so its growth is not its own pole's; it stays small
    end = fixed.time_s >= DURATION - 0.5
    assert ascent.mode_amplitude(scheduled, vehicle, d.mode)[end].max() < \
        0.01 * ascent.mode_amplitude(fixed, vehicle, d.mode)[end].max()
    # the first mode grows slowly in both (below the tail-wags-dog zero the loop takes
    # damping from it) at the rate the loop predicts
    for run, sched in ((fixed, False), (scheduled, True)):
        assert 0.0 < check_against_the_loop(run, vehicle, d, sched, 0) < 0.2
