# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The example flight software's law: its parameters and its bending notch (docs/model.md 10).

``flight_software_example`` (the ROS node) runs it; ``lv_aeroelastic bode`` models it from the
same parameters file, so the loop analysed is the loop that runs: one parameter table, one
notch discretization.
"""

from __future__ import annotations

import bisect
import math
from typing import Any, Mapping

from .frequency_response import Controller
from .params import check_keys, check_table, ParamSpec
from ..errors import ParameterError

NODE_NAME = 'flight_software_example'

FSW_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('imu', str, 'imu_fwd', '', 'the sensor whose gyro the loop reads (imu/<imu>)',
              group='node', live=False),
    ParamSpec('axis', str, 'y', '', 'angular_velocity component (pitch plane: y)',
              group='node', live=False, choices=('x', 'y', 'z')),
    ParamSpec('engine', str, 'main', '', "engine to command ('': empty commands)",
              group='node', live=False),
    ParamSpec('gain', float, 0.0, 'rad/(rad/s)', 'rate gain K: delta_c = K N(z) omega',
              -100.0, 100.0, group='node', live=False),
    ParamSpec('notch', bool, False, '', 'apply the second-order bending notch',
              group='node', live=False),
    ParamSpec('notch_frequency_hz', float, 1.8, 'Hz', 'notch centre frequency', 0.01, 1000.0,
              group='node', live=False),
    ParamSpec('notch_depth', float, 0.02, '', 'zeta_z of the zeros (0: infinitely deep)',
              0.0, 1.0, group='node', live=False),
    ParamSpec('notch_width', float, 0.5, '', 'zeta_p of the poles (wider with more)',
              0.01, 2.0, group='node', live=False),
    ParamSpec('imu_rate_hz', float, 400.0, 'Hz', "the sensor's reading rate: the filter is "
              'discretized at it, lockstep frames wait for the reading on its grid',
              1.0, 100000.0, group='node', live=False),
    # docs/model.md 11: the sensor's transport delay, and a notch scheduled over flight time
    ParamSpec('imu_latency_s', float, 0.0, 's', "the sensor's latency_s: in lockstep frame t_j "
              'is answered from the readings delivered by then (stamped <= t_j - latency)',
              0.0, 10.0, group='node', live=False),
    ParamSpec('notch_schedule_time_s', tuple, (), 's',
              'flight times of the notch schedule (increasing; empty: notch_frequency_hz)',
              -1e6, 1e6, group='node', live=False),
    ParamSpec('notch_schedule_frequency_hz', tuple, (), 'Hz',
              'notch centre frequency at those flight times (linear, held at the ends)',
              0.01, 1000.0, group='node', live=False),
    ParamSpec('flight_time_offset_s', float, 0.0, 's',
              'flight time of the first reading (flight time = stamp + this)', -1e6, 1e6,
              group='node', live=False),
)
FSW_SPEC_BY_NAME = {spec.name: spec for spec in FSW_SPECS}


def notch_coefficients(frequency_hz: float, depth: float, width: float, rate_hz: float
                       ) -> tuple[float, float, float, float, float]:
    """
    Return the bending notch's biquad (b0, b1, b2, a1, a2), normalized so a0 = 1.

    N(s) = (s^2 + 2 depth w_n s + w_n^2) / (s^2 + 2 width w_n s + w_n^2) by the bilinear
    transform prewarped at w_n (the notch sits exactly at its frequency at ``rate_hz``).
    """
    w = 2.0 * math.pi * frequency_hz
    if w >= math.pi * rate_hz:
        raise ParameterError(f'notch_frequency_hz = {frequency_hz:g} Hz is not below the '
                             f'Nyquist frequency {rate_hz / 2:g} Hz of imu_rate_hz')
    c = w / math.tan(w / (2.0 * rate_hz))
    cc, ww = c * c, w * w
    b = (cc + 2 * depth * w * c + ww, 2 * (ww - cc), cc - 2 * depth * w * c + ww)
    a = (cc + 2 * width * w * c + ww, 2 * (ww - cc), cc - 2 * width * w * c + ww)
    return b[0] / a[0], b[1] / a[0], b[2] / a[0], a[1] / a[0], a[2] / a[0]


def fsw_values(values: Mapping[str, Any], where: str = NODE_NAME) -> dict[str, Any]:
    """Return every parameter of the example flight software, checked, defaults in."""
    check_keys(values, where, FSW_SPEC_BY_NAME)
    out = {}
    for spec in FSW_SPECS:
        try:
            out[spec.name] = spec.check(values.get(spec.name, spec.default))
        except ParameterError as err:
            raise ParameterError(f'{where}: {err}') from None
    try:
        NotchSchedule.from_values(out)
    except ParameterError as err:
        raise ParameterError(f'{where}: {err}') from None
    return out


class NotchSchedule:
    """
    The notch centre frequency over flight time: linear between rows, held at the ends.

    Flight time tau = t + ``flight_time_offset_s``, t the reading's time from the run's start
    (docs/model.md 11). Without rows the frequency is ``notch_frequency_hz`` throughout.
    """

    def __init__(self, times: tuple, frequencies: tuple, offset_s: float = 0.0):
        self.times, self.frequencies, self.offset_s = tuple(times), tuple(frequencies), offset_s

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> 'NotchSchedule | None':
        """Return the schedule of checked parameters, None without one; refuse a bad one."""
        times, freqs = values['notch_schedule_time_s'], values['notch_schedule_frequency_hz']
        if not times and not freqs:
            return None
        check_table('notch_schedule_time_s', times, 'notch_schedule_frequency_hz', freqs)
        if not values['notch']:
            raise ParameterError('notch_schedule_time_s: a notch schedule needs notch:=true')
        for f in freqs:   # every frequency must be below the Nyquist frequency
            notch_coefficients(f, values['notch_depth'], values['notch_width'],
                               values['imu_rate_hz'])
        return cls(times, freqs, values['flight_time_offset_s'])

    def frequency_hz(self, t_s: float) -> float:
        """Return the notch frequency at t_s from the run's start (flight time t_s + offset)."""
        tau, times, freqs = t_s + self.offset_s, self.times, self.frequencies
        if tau <= times[0]:
            return freqs[0]
        if tau >= times[-1]:
            return freqs[-1]
        k = bisect.bisect_right(times, tau) - 1
        share = (tau - times[k]) / (times[k + 1] - times[k])
        return freqs[k] + share * (freqs[k + 1] - freqs[k])


def controller(values: Mapping[str, Any]) -> Controller:
    """Return the law of checked parameters (:func:`fsw_values`) as a :class:`Controller`."""
    notch = notch_coefficients(values['notch_frequency_hz'], values['notch_depth'],
                               values['notch_width'], values['imu_rate_hz']) \
        if values['notch'] else None
    return Controller(values['gain'], values['imu_rate_hz'], notch)
