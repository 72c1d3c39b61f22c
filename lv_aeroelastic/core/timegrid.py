# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Time in one place: how sample and event times are made and compared.

The rule. Times are float seconds and are compared **exactly**, never through a tolerance:
an event or sample at ``t`` is due by ``t_end`` when ``t <= t_end`` as floats. Every grid
(a sensor's readings, the buffet samples, a run's output samples) makes its k-th time with
one formula, :func:`grid_time` ``t0 + k / rate``, and the samples due by a time are counted
against exactly those floats (:func:`grid_count`), so a sample that is "due" is never later
than the time it is due by, and the solver is never asked to go back.

Why it matters: a tolerance in the count (``floor((t - t0) rate + 1e-9)``, as the sensors'
grid had it) said that the reading at ``3552 / 400 = 8.88`` was due by
``t_end = 7.88 + 1.0 = 8.879999999999999``: the solver advanced to 8.88 for it and was then
asked for t_end, one ulp earlier ("cannot go back in time from 8.88 to
8.879999999999999", about 1 % of the vehicle cases of a sweep, and a live node could meet it
at any tick).

The one tolerance left is not a comparison of times: turning a user's duration into a number
of samples (:func:`samples_in`) counts ``--duration 2.3 --rate 100`` as 231 samples although
``2.3 * 100`` is ``229.99999999999997``; the samples' times then come from :func:`grid_time`.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import ParameterError

DURATION_SLACK = 1e-9
"""Fraction of a sample period by which a duration may fall short of its last sample."""


def grid_time(t0: float, k: int, rate: float) -> float:
    """Time of sample k of the grid that starts at t0 with ``rate`` samples per second."""
    return t0 + k / rate


def grid_times(t0: float, k0: int, k1: int, rate: float) -> np.ndarray:
    """Return the times of samples k0 .. k1 - 1: the floats of :func:`grid_time`, as an array."""
    return t0 + np.arange(k0, max(k0, k1)) / rate


def grid_count(t0: float, rate: float, t: float) -> int:
    """
    Return how many samples k >= 0 of the grid are due by t: ``grid_time(k) <= t`` exactly.

    The float estimate ``(t - t0) rate`` may be off by one either way; the count is then
    corrected against the grid's own times, so it agrees with every exact comparison.
    """
    if t < t0:
        return 0
    k = int(math.floor((t - t0) * rate)) + 1
    while k > 0 and grid_time(t0, k - 1, rate) > t:
        k -= 1
    while grid_time(t0, k, rate) <= t:
        k += 1
    return k


def grid_index(t0: float, rate: float, t: float) -> int:
    """Index of the grid interval that holds t: the last sample at or before t (0 before t0)."""
    return max(0, grid_count(t0, rate, t) - 1)


def samples_in(duration: float, rate: float) -> int:
    """Return the number of samples of a run of ``duration`` at ``rate``, its end included."""
    return int(math.floor(duration * rate + DURATION_SLACK)) + 1


# Simulation.run holds every column of every sample at once (a vehicle's modal columns and
# IMU readings: a few hundred bytes a sample); past this a run goes through blocks()
RUN_MAX_SAMPLES = 50_000_000


def check_sampling(duration: float, rate_hz: float) -> None:
    """Raise ParameterError unless a run of ``duration`` s at ``rate_hz`` can be sampled."""
    if isinstance(duration, bool) or not isinstance(duration, numbers.Real) or \
            not 0.0 <= duration < math.inf:
        raise ParameterError(f'duration must be a finite number of seconds >= 0, got '
                             f'{duration!r}')
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, numbers.Real) or \
            not 0.0 < rate_hz < math.inf:
        raise ParameterError(f'rate must be a finite number of Hz > 0, got {rate_hz!r}')


__all__ = ['check_sampling', 'grid_count', 'grid_index', 'grid_time', 'grid_times',
           'RUN_MAX_SAMPLES', 'samples_in']
